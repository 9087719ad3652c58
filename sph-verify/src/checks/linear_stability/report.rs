//! The Markdown section of the study: one function per subsection.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sph_core::linear_stability::*;

use super::acceptance::Criterion;
use super::cases::*;
use super::study::{plan, Study, ETAS};
use crate::check::Tier;
use crate::report::{fmt_num, md_table};

fn yes_no(b: bool) -> String {
    if b {
        "yes".into()
    } else {
        "**no**".into()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), fmt_num)
}

fn lattice_label(c: &CaseSpec) -> String {
    let n = c.lattice.n;
    let size = match c.dim {
        1 => format!("{n}"),
        2 => format!("{n}x{n}"),
        _ => format!("{n}^3"),
    };
    format!("{}D {size}", c.dim)
}

/// `omega / (c k)` of a curve point nearest to `kdx`.
fn curve_at(b: &BlochResult, dir: usize, kdx: f64) -> Option<(f64, Option<f64>)> {
    let (_, pts) = b.curves.get(dir)?;
    pts.iter()
        .min_by(|a, c| (a.0 - kdx).abs().total_cmp(&(c.0 - kdx).abs()))
        .map(|p| (p.1, p.2))
}

/// The metric `k` formatted, "-" if absent.
fn num(m: &BTreeMap<String, f64>, k: &str) -> String {
    m.get(k).copied().map_or("-".to_owned(), fmt_num)
}

/// The Markdown of the study, subsection by subsection.
pub(super) fn markdown(st: &Study, m: &BTreeMap<String, f64>, acc: &[Criterion], tier: Tier) -> String {
    let mut md = String::new();
    setup_md(&mut md, tier);
    acceptance_md(&mut md, acc);
    claims_md(&mut md, st, m);
    zero_modes_md(&mut md, st);
    tensile_md(&mut md, st);
    tensile_bloch_md(&mut md, st);
    dispersion_md(&mut md, st, m);
    hourglass_md(&mut md, st);
    fixed_volume_md(&mut md, st, m);
    checks_md(&mut md, st, m);
    md
}

/// The heading and the setup paragraph (lattices, material, operator, eigen-analysis, tolerances).
fn setup_md(md: &mut String, tier: Tier) {
    let _ = writeln!(
        md,
        "## Linear stability of the discrete operator (METHOD.md §15.4)\n"
    );
    let _ = writeln!(
        md,
        "**Setup.** Periodic lattices of spacing `dx = 1` (1D {:?}, 2D {:?}{}), regular and jittered by \
         ±{JITTER} dx (uniform per coordinate, fixed seed), constant scalar smoothing `h = 1.2 dx` and \
         `1.5 dx` (cubic spline), volumes `dx^D`. Nondimensional material `rho = 1`, `G = 1`, `nu = {POISSON}` \
         (`lambda = {}`), linear elastic `sigma = sigma0 + lambda tr(eps) I + 2 G eps`, plane strain in 2D, \
         uniaxial strain in 1D: `c_L = {}`, `c_S = {}`. Uniform isotropic pre-stress `sigma0 = s I` with \
         `s = +{PRESTRESS} G` (tension), 0, `-{PRESTRESS} G` (compression). For a displacement `u` the \
         operator is rebuilt at `x0 + u` (neighbour search and weights), with volumes from the solver's \
         continuity equation linearised, `V = V0 (1 + tr L0(u))`; `eps = sym(L(u))` from the rebuilt \
         operator, `F = -L^T(V sigma)` (plus the hourglass forces for `fpm-stabilised`, \
         [`sph_core::hourglass`] with `alpha = {HOURGLASS_ALPHA}` and the shear modulus). \
         `K = -dF/du` by central differences with step `2^-23 dx ≈ 1.2e-7 dx` (truncation \
         `(delta/h)^2 ≈ 1e-14`; the `O(1)` pre-stress term loses `eps dx/delta ≈ 2e-9` of itself, \
         `≈ 2e-12` of `K`; the hourglass forces, linear in `x`, use `2^-10 dx`), the geometric stiffness \
         of the pre-stress included. Eigenvalues `omega^2` of `M^-1/2 K M^-1/2` with faer: self-adjoint \
         solver when `K` is symmetric to `{}` (relative), general eigenvalues otherwise. **Zero mode**: \
         `|lambda| < {} lambda_max`; **spurious**: zero modes beyond the `D` translations; **negative**: \
         `Re lambda < -{} lambda_max` (the round-off bound: central differences ≤ 2e-12 and eigen-solver \
         `n eps ≈ 3e-13`, relative to `lambda_max`). Tier `{tier}`.\n",
        plan(tier).d1,
        plan(tier).d2,
        if plan(tier).d3.is_empty() {
            String::new()
        } else {
            format!(", 3D {:?} as (n, h/dx)", plan(tier).d3)
        },
        fmt_num(lame_lambda()),
        fmt_num(c_l()),
        fmt_num(c_s()),
        fmt_num(SYMMETRY_TOL),
        fmt_num(ZERO_TOL),
        fmt_num(NEGATIVE_TOL),
    );
}

/// The "Acceptance" table.
fn acceptance_md(md: &mut String, acc: &[Criterion]) {
    let _ = writeln!(md, "### Acceptance\n");
    let rows: Vec<Vec<String>> = acc
        .iter()
        .map(|(w, meas, ok)| vec![w.clone(), meas.clone(), yes_no(*ok)])
        .collect();
    md.push_str(&md_table(&["criterion", "measured", "met"], &rows));
}

/// The table of METHOD.md §10.1's claims on spurious zero-energy modes against the numbers, and
/// how "agrees" is decided.
fn claims_md(md: &mut String, st: &Study, m: &BTreeMap<String, f64>) {
    // ---- METHOD.md §10.1 claims
    let _ = writeln!(
        md,
        "\n### METHOD.md §10.1 \"spurious zero-energy modes\" against our numbers\n"
    );
    let mut rows: Vec<Vec<String>> = Vec::new();
    zero_count_claims(&mut rows, st);
    nyquist_claim(&mut rows, st, m);
    jittered_claims(&mut rows, st);
    stabilised_claim(&mut rows, st);
    md.push_str(&md_table(&["METHOD.md says", "measured", "agrees"], &rows));
    let _ = writeln!(
        md,
        "\n\"Agrees\" uses: counts exactly; \"exactly zero\" = below 1e-10 and Nyquist share > 0.99; \
         \"about 1e-5\" = within [1e-6, 1e-4]; \"about 1e-3\" = within [1e-4, 1e-2]. The near-Nyquist \
         waves are resolved lattice waves whose frequency the particle-collocated gradient underestimates \
         badly (`omega/(c k)` → 0 towards `k dx = pi`, see the dispersion below), so \"softest physical \
         mode\" depends on what one calls physical: here, the longest wave the lattice holds (`{}` of the \
         largest on the 8x8 h = 1.2 dx lattice) is far stiffer than 1e-3; the first mode after the zero \
         cluster is 1e-3 at h = 1.2 dx on the regular lattice only.",
        num(m, "acoustic_mode_ratio_fpm")
    );
}

/// The claim rows on the count of zero eigenvalues of the 8x8 lattice, per h.
fn zero_count_claims(rows: &mut Vec<Vec<String>>, st: &Study) {
    let z = Prestress::Zero;
    for eta in ETAS {
        let counts: Vec<(Variant, usize)> = [Variant::Fpm, Variant::GradientOnly, Variant::None]
            .iter()
            .filter_map(|&v| st.case(2, 8, eta, false, v, z).map(|c| (v, c.zero)))
            .collect();
        let text = counts
            .iter()
            .map(|(v, n)| format!("{} {n}", v.name()))
            .collect::<Vec<_>>()
            .join(", ");
        rows.push(vec![
            format!("8x8 periodic 2D lattice, h = {eta} dx: 8 zero eigenvalues, 2 translations + 6 spurious"),
            format!("zero eigenvalues: {text}"),
            yes_no(counts.len() == 3 && counts.iter().all(|(_, n)| *n == 8)),
        ]);
    }
}

/// The claim row on the odd-even (Nyquist) pattern's zero corrected gradient.
fn nyquist_claim(rows: &mut Vec<Vec<String>>, st: &Study, m: &BTreeMap<String, f64>) {
    let z = Prestress::Zero;
    let grad = m.get("zero_mode_gradient_ratio_max").copied();
    let share = st
        .cases
        .iter()
        .filter(|c| c.spec.lattice.jitter == 0.0 && c.spec.prestress == z && c.spec.dim == 2)
        .filter(|c| !c.spec.variant.stabilised())
        .filter_map(|c| c.cluster_nyquist_share)
        .fold(f64::NAN, f64::min);
    rows.push(vec![
        "the odd-even (Nyquist) pattern has an exactly zero corrected gradient; artificial viscosity \
         (from the same L) does not see it"
            .into(),
        format!(
            "every zero mode: |L(phi)| / |L(phi_max)| ≤ {} (strain rate and tr L, hence the bulk \
             viscosity, vanish); the non-translation part of the null space lies on the Nyquist wave \
             vectors (components in {{0, pi/dx}}): share {} (1 = entirely, smallest over the 2D lattices)",
            opt(grad),
            fmt_num(share)
        ),
        yes_no(grad.is_some_and(|g| g < 1e-10) && share > 0.99),
    ]);
}

/// The claim rows on the near-zero modes of the jittered lattice against the softest physical
/// mode.
fn jittered_claims(rows: &mut Vec<Vec<String>>, st: &Study) {
    let z = Prestress::Zero;
    if let Some(c) = st.case(2, 8, 1.5, true, Variant::Fpm, z) {
        rows.push(vec![
            "jittered ±0.2 dx, h = 1.5 dx: near-zero ones, about 1e-5 of the largest eigenvalue".into(),
            format!(
                "the 6 lowest beyond the translations: {} to {} of lambda_max (Nyquist share {}, \
                 zone-edge share {}: perturbed zone-edge waves, not only the Nyquist points)",
                fmt_num(c.cluster.0),
                fmt_num(c.cluster.1),
                opt(c.cluster_nyquist_share),
                opt(c.cluster_edge_share)
            ),
            yes_no(c.cluster.0 >= 1e-6 && c.cluster.1 <= 1e-4),
        ]);
        let lat = st.case(2, 8, 1.5, false, Variant::Fpm, z);
        let lat12 = st.case(2, 8, 1.2, false, Variant::Fpm, z);
        rows.push(vec![
            "... against about 1e-3 for the softest physical mode".into(),
            format!(
                "jittered h = 1.5 dx: the next eigenvalue is {} and the softest mode dominated by a \
                 non-Nyquist wave is {} (|k| dx = {}), i.e. no gap; the longest wave is at {}. Regular \
                 lattice: softest non-zero {} at h = 1.5 dx (the whole zone edge k_x = pi/dx is nearly \
                 zero-energy there: its largest omega^2 is {} of the zone's), {} at h = 1.2 dx",
                fmt_num(c.after_cluster),
                opt(c.softest_non_nyquist.map(|x| x.0)),
                opt(c.softest_non_nyquist.map(|x| x.1)),
                opt(c.acoustic_ratio),
                opt(lat.map(|l| l.softest_nonzero_ratio)),
                opt(st.bloch(2, 1.5, Variant::Fpm, z).and_then(|b| b.edge_band)),
                opt(lat12.map(|l| l.softest_nonzero_ratio)),
            ),
            yes_no((1e-4..=1e-2).contains(&c.after_cluster)),
        ]);
    }
}

/// The claim row on the hourglass stabilisation.
fn stabilised_claim(rows: &mut Vec<Vec<String>>, st: &Study) {
    let z = Prestress::Zero;
    if let Some(c) = st.case(2, 8, 1.2, false, Variant::FpmStabilised, z) {
        let fl = st.bloch(2, 1.2, Variant::Fpm, z).map(|b| b.long_wave.0);
        let sl = st.bloch(2, 1.2, Variant::FpmStabilised, z).map(|b| b.long_wave.0);
        rows.push(vec![
            "the stabilisation removes them and vanishes on linear fields".into(),
            format!(
                "fpm-stabilised (alpha = {HOURGLASS_ALPHA}): {} spurious zero modes, softest non-zero {}; \
                 long-wave c_L error {} (fpm {})",
                c.spurious,
                fmt_num(c.softest_nonzero_ratio),
                opt(sl),
                opt(fl)
            ),
            yes_no(c.spurious == 0),
        ]);
    }
}

/// The table of spurious zero-energy modes (unstressed), per lattice, h and variant.
fn zero_modes_md(md: &mut String, st: &Study) {
    let z = Prestress::Zero;
    // ---- zero modes
    let _ = writeln!(md, "\n### Spurious zero-energy modes (unstressed)\n");
    let _ = writeln!(
        md,
        "`cluster` = the `(2^D - 1) D` eigenvalues after the `D` lowest (the translations; on a regular \
         lattice these are the spurious modes), over `lambda_max`; `next` = the eigenvalue after them; \
         `softest non-Nyquist` = the softest mode whose dominant plane wave is not a Nyquist vector \
         (`|k*| dx` in brackets); `longest wave` = the softest mode dominated by `|k| = 2 pi / (n dx)`; `Nyquist share` / `edge share` \
         = power of the lowest `D + (2^D - 1) D` modes on the Nyquist wave vectors / on the zone edges \
         (some component `pi/dx`), divided by `(2^D - 1) D` (1: the spurious modes are exactly those \
         patterns).\n"
    );
    let mut rows = Vec::new();
    for c in st.cases.iter().filter(|c| {
        c.spec.prestress == z
            && c.spec.volume == VolumeModel::Continuity
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        rows.push(vec![
            lattice_label(&c.spec),
            fmt_num(c.spec.lattice.eta),
            c.spec.lattice.set_name(),
            c.spec.variant.name().into(),
            c.zero.to_string(),
            c.spurious.to_string(),
            format!("{} .. {}", fmt_num(c.cluster.0), fmt_num(c.cluster.1)),
            fmt_num(c.after_cluster),
            c.softest_non_nyquist
                .map_or("-".into(), |(r, k)| format!("{} ({})", fmt_num(r), fmt_num(k))),
            opt(c.acoustic_ratio),
            opt(c.cluster_nyquist_share),
            opt(c.cluster_edge_share),
        ]);
    }
    md.push_str(&md_table(
        &[
            "lattice",
            "h/dx",
            "set",
            "variant",
            "zero",
            "spurious",
            "cluster",
            "next",
            "softest non-Nyquist",
            "longest wave",
            "Nyquist share",
            "edge share",
        ],
        &rows,
    ));
}

/// The table of negative eigenvalues under pre-stress, per lattice, h and variant.
fn tensile_md(md: &mut String, st: &Study) {
    let z = Prestress::Zero;
    // ---- tensile instability
    let _ = writeln!(
        md,
        "\n### Tensile instability: negative eigenvalues under pre-stress\n"
    );
    let _ = writeln!(
        md,
        "Counts of `Re lambda < -{} lambda_max` (most negative `lambda / lambda_max` in brackets) at \
         `sigma0 = ±{PRESTRESS} G I`; `asym` = asymmetry of `K` under pre-stress (the geometric stiffness of \
         a rebuilt corrected operator is not symmetric: `fpm` and `gradient-only` use general eigenvalues); \
         `residual` = `max |F(0)| / (|s| dx)`: a jittered set under uniform pre-stress is not in equilibrium, \
         so its linearisation is about a non-equilibrium state (reported, not interpreted).\n",
        fmt_num(NEGATIVE_TOL)
    );
    let mut rows = Vec::new();
    for c in st.cases.iter().filter(|c| {
        c.spec.prestress == Prestress::Tension
            && c.spec.volume == VolumeModel::Continuity
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &c.spec;
        let comp = st.case(
            s.dim,
            s.lattice.n,
            s.lattice.eta,
            s.lattice.jitter > 0.0,
            s.variant,
            Prestress::Compression,
        );
        let zero = st.case(
            s.dim,
            s.lattice.n,
            s.lattice.eta,
            s.lattice.jitter > 0.0,
            s.variant,
            z,
        );
        rows.push(vec![
            lattice_label(s),
            fmt_num(s.lattice.eta),
            s.lattice.set_name(),
            s.variant.name().into(),
            format!("{} ({})", c.negative, fmt_num(c.min_ratio)),
            zero.map_or("-".into(), |z| z.negative.to_string()),
            comp.map_or("-".into(), |k| {
                format!("{} ({})", k.negative, fmt_num(k.min_ratio))
            }),
            fmt_num(c.asymmetry),
            (c.complex + comp.map_or(0, |k| k.complex)).to_string(),
            fmt_num(c.residual),
        ]);
    }
    md.push_str(&md_table(
        &[
            "lattice",
            "h/dx",
            "set",
            "variant",
            "tension",
            "zero",
            "compression",
            "asym",
            "complex",
            "residual",
        ],
        &rows,
    ));
}

/// The Bloch table of the infinite lattice under pre-stress and which waves are unstable.
fn tensile_bloch_md(md: &mut String, st: &Study) {
    let z = Prestress::Zero;
    let _ = writeln!(
        md,
        "\nThe infinite regular lattice (Bloch analysis on a {}-particle-per-side box, larger than the `6 h` \
         stencil of `K` under pre-stress): smallest `omega^2` over the Brillouin zone (`c_S^2 / dx^2` units; \
         largest ≈ {}), where, and the share of the zone that is unstable.\n",
        bloch_box(1.2),
        st.bloch(2, 1.2, Variant::Fpm, z).map_or("-".into(), |b| fmt_num(b.bz_max))
    );
    let mut rows = Vec::new();
    for b in st.blochs.iter().filter(|b| {
        b.spec.prestress == Prestress::Tension
            && b.spec.volume == VolumeModel::Continuity
            && (!b.spec.variant.stabilised() || b.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &b.spec;
        let comp = st.bloch(s.dim, s.eta, s.variant, Prestress::Compression);
        let kfmt = |k: &[f64]| {
            format!(
                "({})",
                k.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", ")
            )
        };
        let cell = |b: &BlochResult| {
            format!(
                "{} at {}; {} at {}",
                fmt_num(b.bz_min),
                kfmt(&b.bz_min_k),
                fmt_num(b.bz_softening.0),
                kfmt(&b.bz_softening.1)
            )
        };
        rows.push(vec![
            format!("{}D", s.dim),
            fmt_num(s.eta),
            s.variant.name().into(),
            cell(b),
            fmt_num(b.bz_negative_fraction),
            comp.map_or("-".into(), cell),
            comp.map_or("-".into(), |c| fmt_num(c.bz_negative_fraction)),
        ]);
    }
    md.push_str(&md_table(
        &[
            "dim",
            "h/dx",
            "variant",
            "tension: min omega^2 at k dx; min omega^2/(c_S k)^2 at k dx",
            "unstable share",
            "compression: the same",
            "unstable share",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "
The unstable waves are the (near-)zero-energy ones: the Nyquist points `(pi, 0)`, `(0, pi)` in \
         tension, and in compression at h = 1.5 dx the soft zone-edge band next to `(pi, pi)`. Their \
         material stiffness vanishes or nearly so, so the geometric stiffness of a `1e-3 G` pre-stress \
         decides the sign. At h = 1.5 dx in 1D the Nyquist mode is marginal in tension too \
         (`~-2e-11`): its odd neighbours sit at `q = 2/3`, the inflection point of the cubic spline, and \
         `q = 2`, where Swegle's criterion `sigma W''` vanishes."
    );
}

/// The dispersion table against the continuum (unstressed) and its reading.
fn dispersion_md(md: &mut String, st: &Study, m: &BTreeMap<String, f64>) {
    let z = Prestress::Zero;
    // ---- dispersion
    let _ = writeln!(md, "\n### Dispersion against the continuum (unstressed)\n");
    let _ = writeln!(
        md,
        "`omega / (c k)` of the Bloch matrix of the infinite regular lattice along `x` (continuum: 1). On \
         a regular lattice every variant gives `omega^2 = c^2 |s(k)|^2` for both branches, `s(k) = sum_d V \
         g(d) sin(k . d)` the gradient's symbol, so the longitudinal and shear ratios coincide (the \
         stabilised variant adds shear stiffness at short waves). `edge band` = largest `omega^2` on the \
         zone edge `k_x = pi/dx` over the largest in the zone.\n"
    );
    let mut rows = Vec::new();
    for b in st.blochs.iter().filter(|b| {
        b.spec.prestress == z
            && b.spec.volume == VolumeModel::Continuity
            && (!b.spec.variant.stabilised() || b.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &b.spec;
        let at = |kdx: f64| {
            curve_at(b, 0, kdx).map_or("-".into(), |(l, sh)| match sh {
                Some(sh) => format!("{} / {}", fmt_num(l), fmt_num(sh)),
                None => fmt_num(l),
            })
        };
        rows.push(vec![
            format!("{}D", s.dim),
            fmt_num(s.eta),
            s.variant.name().into(),
            fmt_num(b.long_wave.0),
            opt(b.long_wave.1),
            at(std::f64::consts::PI / 4.0),
            at(std::f64::consts::PI / 2.0),
            at(3.0 * std::f64::consts::PI / 4.0),
            opt(b.edge_band),
        ]);
    }
    md.push_str(&md_table(
        &[
            "dim",
            "h/dx",
            "variant",
            &format!("c_L error at k dx = {LONG_WAVE_KDX}"),
            "c_S error",
            "L / S at k dx = pi/4",
            "pi/2",
            "3 pi/4",
            "edge band",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nThe continuum dispersion is met at long waves (`c_L` error {} for fpm at h = 1.2 dx, growing like \
         `(k h)^2`); plain SPH (`none`) does not converge to `c` (its gradient is not normalised: {} at \
         h = 1.2 dx). All variants fall to `omega = 0` at the Nyquist points. On jittered lattices the \
         eigenvectors are projected on the lattice's plane waves (plot `linear_stability_jittered_modes_*`).",
        num(m, "long_wave_cL_rel_err_fpm"),
        num(m, "long_wave_cL_rel_err_none")
    );
}

/// The hourglass-control table: per coefficient and h, spurious modes, softest eigenvalue,
/// negative eigenvalues, long-wave error, shear ratio.
fn hourglass_md(md: &mut String, st: &Study) {
    let z = Prestress::Zero;
    // ---- hourglass control
    let _ = writeln!(md, "\n### Hourglass control (`sph_core::hourglass`)\n");
    let _ = writeln!(
        md,
        "`fpm-stabilised` adds the conservative hourglass forces (energy over the reference \
         configuration, zero on affine motion) to `F(u)`. Per coefficient `alpha` (8x8 lattices; Bloch \
         for the long-wave error and the shear ratio at `k dx = pi`): spurious zero modes that remain, \
         softest non-zero eigenvalue, negative eigenvalues under ±{PRESTRESS} G.\n"
    );
    let mut alphas: Vec<f64> = st
        .cases
        .iter()
        .filter(|c| c.spec.variant.stabilised())
        .map(|c| c.spec.alpha)
        .collect();
    alphas.sort_by(f64::total_cmp);
    alphas.dedup();
    let mut rows = Vec::new();
    for &a in &alphas {
        for eta in ETAS {
            let v = Variant::FpmStabilised;
            let l = st.case_alpha(2, 8, eta, false, v, z, a);
            let j = st.case_alpha(2, 8, eta, true, v, z, a);
            let t = st.case_alpha(2, 8, eta, false, v, Prestress::Tension, a);
            let c = st.case_alpha(2, 8, eta, false, v, Prestress::Compression, a);
            let b = st.bloch_alpha(2, eta, v, z, a);
            rows.push(vec![
                fmt_num(a),
                fmt_num(eta),
                l.map_or("-".into(), |x| x.spurious.to_string()),
                l.map_or("-".into(), |x| fmt_num(x.softest_nonzero_ratio)),
                j.map_or("-".into(), |x| x.spurious.to_string()),
                j.map_or("-".into(), |x| fmt_num(x.softest_nonzero_ratio)),
                t.map_or("-".into(), |x| x.negative.to_string()),
                c.map_or("-".into(), |x| x.negative.to_string()),
                b.map_or("-".into(), |x| fmt_num(x.long_wave.0)),
                b.and_then(|x| curve_at(x, 0, std::f64::consts::PI))
                    .and_then(|x| x.1)
                    .map_or("-".into(), fmt_num),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "alpha",
            "h/dx",
            "spurious (lattice)",
            "softest (lattice)",
            "spurious (jittered)",
            "softest (jittered)",
            "negative, tension",
            "negative, compression",
            "c_L error at k dx = 0.1",
            "omega_S/(c_S k) at k dx = pi",
        ],
        &rows,
    ));
}

/// The sensitivity to fixed volumes: negative eigenvalues and long-wave shifts against the
/// continuum.
fn fixed_volume_md(md: &mut String, st: &Study, m: &BTreeMap<String, f64>) {
    let z = Prestress::Zero;
    // ---- fixed volumes
    let _ = writeln!(md, "\n### Sensitivity: volumes held fixed\n");
    let _ = writeln!(
        md,
        "With `V = V0` instead of the continuity update (not what the solver does). Negative eigenvalues \
         (most negative ratio) on the 8x8 lattices: the same counts, nearly the same values, because the \
         unstable modes are the (near-)zero-energy ones, whose divergence vanishes, so the volume update does \
         not act on them. It acts on the long waves: in the continuum the pre-stress terms of \
         `int V sigma : grad(dv)` cancel for a uniform `sigma0` when `V` follows `det F`, and leave \
         `omega_L^2 = c_L^2 k^2 - s k^2 / rho` (shear unchanged) when `V` is fixed. The shift of \
         `omega / (c k)` at `k dx = {LONG_WAVE_KDX}` caused by the pre-stress (Bloch, against the \
         unstressed value) checks the geometric stiffness against that: continuum `0` with continuity \
         volumes, `sqrt(1 -+ {PRESTRESS} / {}) - 1 = -+{}` (tension / compression) for the longitudinal \
         branch with fixed volumes.\n",
        fmt_num(RHO * c_l() * c_l()),
        fmt_num(1.0 - (1.0 - PRESTRESS * SHEAR / (RHO * c_l() * c_l())).sqrt()),
    );
    let mut rows = Vec::new();
    for eta in ETAS {
        for v in [Variant::Fpm, Variant::None] {
            let mut row = vec![fmt_num(eta), v.name().to_owned()];
            for p in [Prestress::Tension, Prestress::Compression] {
                let f = st.fixed_volume(eta, v, p);
                let c = st.case(2, 8, eta, false, v, p);
                row.push(c.map_or("-".into(), |x| {
                    format!("{} ({})", x.negative, fmt_num(x.min_ratio))
                }));
                row.push(f.map_or("-".into(), |x| {
                    format!("{} ({})", x.negative, fmt_num(x.min_ratio))
                }));
            }
            let base = st.bloch(2, eta, v, z).map(|b| b.long_wave);
            for p in [Prestress::Tension, Prestress::Compression] {
                for b in [st.bloch(2, eta, v, p), st.bloch_fixed(eta, v, p)] {
                    let cell = match (b, base) {
                        (Some(b), Some(b0)) => format!(
                            "{} / {}",
                            fmt_num(b.long_wave.0 - b0.0),
                            match (b.long_wave.1, b0.1) {
                                (Some(a), Some(c)) => fmt_num(a - c),
                                _ => "-".into(),
                            }
                        ),
                        _ => "-".into(),
                    };
                    row.push(cell);
                }
            }
            rows.push(row);
        }
    }
    md.push_str(&md_table(
        &[
            "h/dx",
            "variant",
            "negative, tension, continuity",
            "tension, fixed",
            "compression, continuity",
            "compression, fixed",
            "long-wave shift L / S, tension, continuity",
            "tension, fixed",
            "compression, continuity",
            "compression, fixed",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nfpm matches the continuum: shift {} with fixed volumes against {}, {} with continuity volumes \
         against 0 (h = 1.2 dx, tension). `none` misses both: its gradient is not linearly consistent.",
        num(m, "prestress_long_wave_shift_fpm_fixed_volume"),
        fmt_num(fixed_volume_shift_continuum()),
        num(m, "prestress_long_wave_shift_fpm"),
    );
}

/// The checks of the analysis itself (finite differences, Bloch, symmetry, fallbacks, cost) and
/// the list of tables.
fn checks_md(md: &mut String, st: &Study, m: &BTreeMap<String, f64>) {
    // ---- checks of the analysis
    let assembly: f64 = st.cases.iter().map(|c| c.assembly_s).sum();
    let eigen: f64 = st.cases.iter().map(|c| c.eigen_s).sum();
    let bloch: f64 = st.blochs.iter().map(|b| b.seconds).sum();
    let imag = st.blochs.iter().map(|b| b.imag_rel).fold(0.0, f64::max);
    let fallbacks: usize = st.cases.iter().map(|c| c.fallbacks).sum();
    let _ = writeln!(
        md,
        "\n### Checks of the analysis\n\n\
         - central-difference `K` against the analytically assembled material stiffness (unstressed, \
           unstabilised): max relative difference {};\n\
         - Bloch spectrum at the lattice's own wave vectors against the full eigen-solution (regular \
           lattices, symmetric `K`): {} of `lambda_max`;\n\
         - largest asymmetry of an unstressed `K`: {}; under pre-stress (fpm, 8x8, h = 1.2 dx): {};\n\
         - imaginary part of the Bloch matrix (centrosymmetric lattice): ≤ {} of its real part;\n\
         - correction fallbacks at `x0`: {fallbacks};\n\
         - {} eigen-analyses ({} s assembling `K`, {} s eigen-solving), {} Bloch analyses ({} s).\n",
        num(m, "fd_vs_analytic_max"),
        num(m, "bloch_vs_full_max"),
        num(m, "stiffness_asymmetry_unstressed_max"),
        num(m, "stiffness_asymmetry_fpm_tension"),
        fmt_num(imag),
        st.cases.len(),
        fmt_num(assembly),
        fmt_num(eigen),
        st.blochs.len(),
        fmt_num(bloch),
    );
    let _ = writeln!(
        md,
        "Full tables: `linear_stability_spectra.csv` (every eigen-analysis), `linear_stability_bloch.csv`, \
         `linear_stability_dispersion.csv`, `linear_stability_modes.csv` (plane-wave projection of every \
         mode of the 2D unstressed fpm analyses)."
    );
}
