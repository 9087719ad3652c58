//! The CSV tables of the study.

use sph_core::linear_stability::*;

use super::study::Study;
use crate::check::{Cell, Table};

/// The study's four CSV tables: spectra, Bloch analysis, dispersion curves and modes.
pub(super) fn tables(st: &Study) -> Vec<Table> {
    vec![
        spectra_table(st),
        bloch_table(st),
        dispersion_table(st),
        modes_table(st),
    ]
}

/// A number, or an empty cell when there is none.
fn opt(x: Option<f64>) -> Cell {
    x.map_or(Cell::Text(String::new()), Cell::Num)
}

/// A finite number, or an empty cell.
fn finite(x: f64) -> Cell {
    if x.is_finite() {
        Cell::Num(x)
    } else {
        Cell::Text(String::new())
    }
}

/// The stabilisation's alpha, empty for a variant without stabilisation.
fn alpha_cell(stabilised: bool, alpha: f64) -> Cell {
    if stabilised {
        Cell::Num(alpha)
    } else {
        Cell::Text(String::new())
    }
}

/// `linear_stability_spectra.csv`: one row per case (lattice, variant, spectrum summary).
fn spectra_table(st: &Study) -> Table {
    let mut spectra = Table::new(
        "linear_stability_spectra",
        &[
            "dim",
            "n",
            "eta",
            "set",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "particles",
            "dof",
            "mean_neighbours",
            "fallbacks",
            "asymmetry",
            "symmetric",
            "lambda_max",
            "min_ratio",
            "imag_max_ratio",
            "negative",
            "complex",
            "zero",
            "spurious",
            "cluster_min",
            "cluster_max",
            "after_cluster",
            "softest_nonzero",
            "softest_non_nyquist",
            "softest_non_nyquist_kdx",
            "longest_wave_ratio",
            "cluster_nyquist_share",
            "cluster_edge_share",
            "zero_mode_gradient_ratio",
            "equilibrium_residual",
            "fd_vs_analytic",
            "bloch_vs_full",
            "assembly_s",
            "eigen_s",
        ],
    );
    for c in &st.cases {
        let s = &c.spec;
        spectra.push(vec![
            s.dim.into(),
            s.lattice.n.into(),
            s.lattice.eta.into(),
            s.lattice.set_name().into(),
            s.variant.name().into(),
            s.prestress.name().into(),
            s.volume.name().into(),
            alpha_cell(s.variant.stabilised(), s.alpha),
            c.particles.into(),
            c.dof.into(),
            c.mean_neighbours.into(),
            c.fallbacks.into(),
            c.asymmetry.into(),
            (if c.symmetric { "yes" } else { "no" }).into(),
            c.lambda_max.into(),
            c.min_ratio.into(),
            c.imag_max_ratio.into(),
            c.negative.into(),
            c.complex.into(),
            c.zero.into(),
            c.spurious.into(),
            finite(c.cluster.0),
            finite(c.cluster.1),
            finite(c.after_cluster),
            finite(c.softest_nonzero_ratio),
            opt(c.softest_non_nyquist.map(|x| x.0)),
            opt(c.softest_non_nyquist.map(|x| x.1)),
            opt(c.acoustic_ratio),
            opt(c.cluster_nyquist_share),
            opt(c.cluster_edge_share),
            opt(c.zero_mode_gradient_ratio),
            c.residual.into(),
            opt(c.fd_vs_analytic),
            opt(c.bloch_vs_full),
            c.assembly_s.into(),
            c.eigen_s.into(),
        ]);
    }
    spectra
}

/// `linear_stability_bloch.csv`: one row per Bloch analysis (long waves, Brillouin zone).
fn bloch_table(st: &Study) -> Table {
    let mut bloch = Table::new(
        "linear_stability_bloch",
        &[
            "dim",
            "eta",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "box_n",
            "stencil_extent_dx",
            "long_wave_cL_err",
            "long_wave_cS_err",
            "bz_min_omega2",
            "bz_min_k",
            "bz_max_omega2",
            "bz_negative_fraction",
            "bz_min_softening",
            "bz_min_softening_k",
            "edge_band",
            "imag_rel",
            "seconds",
        ],
    );
    for b in &st.blochs {
        let s = &b.spec;
        bloch.push(vec![
            s.dim.into(),
            s.eta.into(),
            s.variant.name().into(),
            s.prestress.name().into(),
            s.volume.name().into(),
            alpha_cell(s.variant.stabilised(), s.alpha),
            b.box_n.into(),
            b.extent.into(),
            b.long_wave.0.into(),
            opt(b.long_wave.1),
            b.bz_min.into(),
            b.bz_min_k
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
                .into(),
            b.bz_max.into(),
            b.bz_negative_fraction.into(),
            b.bz_softening.0.into(),
            b.bz_softening
                .1
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
                .into(),
            opt(b.edge_band),
            b.imag_rel.into(),
            b.seconds.into(),
        ]);
    }
    bloch
}

/// `linear_stability_dispersion.csv`: the dispersion curves of every Bloch analysis.
fn dispersion_table(st: &Study) -> Table {
    let mut disp = Table::new(
        "linear_stability_dispersion",
        &[
            "dim",
            "eta",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "direction",
            "k_dx",
            "omega_L_over_cL_k",
            "omega_S_over_cS_k",
        ],
    );
    for b in &st.blochs {
        let s = &b.spec;
        for (dir, pts) in &b.curves {
            for &(k, l, sh) in pts {
                disp.push(vec![
                    s.dim.into(),
                    s.eta.into(),
                    s.variant.name().into(),
                    s.prestress.name().into(),
                    s.volume.name().into(),
                    alpha_cell(s.variant.stabilised(), s.alpha),
                    dir.as_str().into(),
                    k.into(),
                    l.into(),
                    opt(sh),
                ]);
            }
        }
    }
    disp
}

/// `linear_stability_modes.csv`: the modes of the 2D fpm cases (unstabilised or at the default alpha).
fn modes_table(st: &Study) -> Table {
    let mut modes = Table::new(
        "linear_stability_modes",
        &[
            "dim",
            "n",
            "eta",
            "set",
            "variant",
            "index",
            "lambda_over_max",
            "k_dx",
            "nyquist",
            "nyquist_share",
            "edge_share",
            "weight",
            "longitudinal",
            "omega_over_c_k",
        ],
    );
    for c in st.cases.iter().filter(|c| {
        c.spec.dim == 2
            && matches!(c.spec.variant, Variant::Fpm | Variant::FpmStabilised)
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &c.spec;
        for mi in &c.modes {
            let cc = if mi.longitudinal > 0.5 { c_l() } else { c_s() };
            modes.push(vec![
                s.dim.into(),
                s.lattice.n.into(),
                s.lattice.eta.into(),
                s.lattice.set_name().into(),
                s.variant.name().into(),
                mi.index.into(),
                mi.ratio.into(),
                mi.k.into(),
                (if mi.nyquist { "yes" } else { "no" }).into(),
                mi.nyquist_share.into(),
                mi.edge_share.into(),
                mi.weight.into(),
                mi.longitudinal.into(),
                if mi.k > 0.0 {
                    Cell::Num(mi.omega / (cc * mi.k / DX))
                } else {
                    Cell::Text(String::new())
                },
            ]);
        }
    }
    modes
}
