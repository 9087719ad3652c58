//! The CSV tables of `plate_impact_1d` (the runs, the exact states) and the number and cell
//! helpers of the report.

use super::{Case, Errors, Exact, Outcome, Variant};
use crate::check::{Cell, Table};
use crate::report::fmt_num;

fn opt_cell(x: Option<f64>) -> Cell {
    match x {
        Some(v) => Cell::Num(v),
        None => Cell::Failed("not measured".to_owned()),
    }
}

pub(super) fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), fmt_num)
}

pub(super) fn pct(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), |v| format!("{}%", fmt_num(100.0 * v)))
}

/// Observed order `ln(e_a / e_b) / ln(dx_a / dx_b)`.
pub(super) fn order(ea: Option<f64>, eb: Option<f64>, dxa: f64, dxb: f64) -> Option<f64> {
    let (a, b) = (ea?.abs(), eb?.abs());
    if a > 0.0 && b > 0.0 {
        Some((a / b).ln() / (dxa / dxb).ln())
    } else {
        None
    }
}

pub(super) fn baseline_runs(runs: &[Outcome], ci: usize) -> Vec<&Outcome> {
    let mut v: Vec<&Outcome> = runs
        .iter()
        .filter(|r| r.job.ci == ci && r.job.variant == Variant::BASELINE)
        .collect();
    v.sort_by_key(|r| r.job.n);
    v
}

pub(super) fn results_table(runs: &[Outcome]) -> Table {
    let mut header: Vec<String> = [
        "case",
        "variant",
        "particles_per_plate",
        "particles",
        "dx_m",
        "steps",
        "wall_s",
        "precursor_x_t1_m",
        "precursor_x_t2_m",
        "plastic_x_t1_m",
        "plastic_x_t2_m",
        "precursor_speed_m_s",
        "plastic_speed_m_s",
        "hel_width_dx",
        "hel_stress_pa",
        "hel_density",
        "hel_velocity_m_s",
        "hel_sxx_pa",
        "final_stress_pa",
        "final_density",
        "final_velocity_m_s",
        "final_sxx_pa",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (name, _) in Errors::default().all() {
        header.push(format!("{name}_rel_err"));
    }
    for c in [
        "energy_rel_err",
        "momentum_rel_err",
        "symmetry_rel_err",
        "odd_even_velocity_rel",
        "fallbacks",
        "error",
    ] {
        header.push(c.to_owned());
    }
    let mut t = Table {
        name: "results".to_owned(),
        header,
        rows: Vec::new(),
    };
    for r in runs {
        let mut row: Vec<Cell> = vec![
            r.job.case.key().into(),
            r.job.variant.name().into(),
            r.job.n.into(),
            r.particles.into(),
            r.dx.into(),
            r.steps.into(),
            r.wall_seconds.into(),
            opt_cell(r.pre_x[0]),
            opt_cell(r.pre_x[1]),
            opt_cell(r.pl_x[0]),
            opt_cell(r.pl_x[1]),
            opt_cell(r.pre_speed),
            opt_cell(r.pl_speed),
            r.hel_width_dx.into(),
            opt_cell(r.hel.map(|p| p.stress)),
            opt_cell(r.hel.map(|p| p.density)),
            opt_cell(r.hel.map(|p| p.velocity)),
            opt_cell(r.hel.map(|p| p.sxx)),
            opt_cell(r.fin.map(|p| p.stress)),
            opt_cell(r.fin.map(|p| p.density)),
            opt_cell(r.fin.map(|p| p.velocity)),
            opt_cell(r.fin.map(|p| p.sxx)),
        ];
        for (_, v) in r.err.all() {
            row.push(opt_cell(v));
        }
        row.push(r.energy_err.into());
        row.push(r.momentum_err.into());
        row.push(r.symmetry_err.into());
        row.push(r.odd_even_velocity.into());
        row.push(r.fallbacks_total.into());
        row.push(r.error.clone().unwrap_or_default().into());
        t.push(row);
    }
    t
}

pub(super) fn exact_table(cases: &[Case], exacts: &[Exact]) -> Table {
    let mut t = Table::new(
        "exact",
        &[
            "case",
            "precursor_speed_m_s",
            "plastic_speed_m_s",
            "precursor_xi_m_s",
            "plastic_xi_m_s",
            "hel_stress_pa",
            "hel_density",
            "hel_velocity_m_s",
            "hel_energy_j_kg",
            "final_stress_pa",
            "final_pressure_pa",
            "final_density",
            "final_velocity_m_s",
            "final_energy_j_kg",
            "t1_s",
            "t2_s",
            "hel_width_t2_m",
            "c_l_m_s",
            "c_b_m_s",
        ],
    );
    for (c, e) in cases.iter().zip(exacts) {
        let (pre, pl) = (e.precursor(), e.plastic());
        let (h, f) = (&pre.behind, &pl.behind);
        let [t1, t2] = e.times();
        t.push(vec![
            c.key().into(),
            pre.speed.into(),
            pl.speed.into(),
            pre.xi.into(),
            pl.xi.into(),
            h.longitudinal_stress.into(),
            h.density.into(),
            h.particle_velocity.into(),
            h.internal_energy.into(),
            f.longitudinal_stress.into(),
            f.pressure.into(),
            f.density.into(),
            f.particle_velocity.into(),
            f.internal_energy.into(),
            t1.into(),
            t2.into(),
            e.hel_width().into(),
            e.sol.longitudinal_sound_speed.into(),
            e.sol.bulk_sound_speed.into(),
        ]);
    }
    t
}
