//! The CSV tables of `energy` (`identity`, `runs`, `drift`, `diagnosis`) and the cell and
//! label helpers the report shares with them.

use super::plan::{smoothing_name, update_name};
use super::{Diagnosis, DriftRow, IdentityRow, RunResult, RunSpec};
use crate::check::{Cell, Table};
use crate::report::fmt_num;

fn opt_cell(x: Option<f64>) -> Cell {
    x.map_or_else(|| Cell::Text("-".into()), Cell::Num)
}

pub(super) fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), fmt_num)
}

/// A run's name in report lists: case (and speed), dimension, variant, smoothing, viscosity.
pub(super) fn run_label(spec: &RunSpec) -> String {
    format!(
        "{}{} {}D {} {} viscosity {}",
        spec.case.name(),
        spec.case
            .speed()
            .map_or_else(String::new, |v| format!(" {} m/s", fmt_num(v))),
        spec.dim,
        spec.variant.name(),
        smoothing_name(spec.smoothing),
        if spec.viscosity { "on" } else { "off" },
    )
}

/// The diagnosis reruns as a table.
pub(super) fn diagnosis_table(runs: &[RunResult], diag: &[Diagnosis]) -> Table {
    let mut t = Table::new(
        "diagnosis",
        &[
            "run",
            "rerun_with",
            "cfl",
            "hourglass",
            "steps",
            "end_time",
            "unstable_from_step",
            "energy_err",
            "energy_err_whole_run",
            "momentum_err",
            "angular_err",
            "fallbacks_total",
            "isolated_events",
            "error",
        ],
    );
    for d in diag {
        let r = &d.run;
        t.push(vec![
            run_label(&runs[d.of].spec).into(),
            d.what.into(),
            r.spec.cfl.into(),
            opt_cell(r.spec.hourglass),
            r.steps.into(),
            r.end_time.into(),
            opt_cell(r.unstable_from.map(|k| k as f64)),
            run_failed_cell(r, r.energy_err),
            run_failed_cell(r, r.energy_err_run),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
            r.fallbacks.into(),
            r.isolated.into(),
            r.error.clone().unwrap_or_default().into(),
        ]);
    }
    t
}

/// A measurement of a run; `failed` only if the run took no step at all.
fn run_failed_cell(r: &RunResult, x: f64) -> Cell {
    match &r.error {
        Some(e) if !r.measured() => Cell::Failed(format!("run failed: {e}")),
        _ => Cell::Num(x),
    }
}

/// The CSV tables `identity`, `runs` and `drift`.
pub(super) fn tables(ident: &[IdentityRow], runs: &[RunResult], drift: &[DriftRow]) -> Vec<Table> {
    let mut out = Vec::new();
    let mut t = Table::new(
        "identity",
        &[
            "dim",
            "set",
            "variant",
            "seed",
            "particles",
            "mean_neighbours",
            "fallbacks",
            "sum_v_dot_f",
            "sum_stress_power",
            "sum_abs_v_dot_f",
            "identity_err",
            "force_sum_err",
            "torque_err",
            "wall_seconds",
        ],
    );
    for r in ident {
        t.push(vec![
            r.dim.into(),
            r.set.into(),
            r.variant.name().into(),
            r.seed.into(),
            r.particles.into(),
            r.mean_neighbours.into(),
            r.fallbacks.into(),
            r.sum_vf.into(),
            r.sum_power.into(),
            r.scale.into(),
            r.err.into(),
            r.force_sum_err.into(),
            opt_cell(r.torque_err),
            r.wall.into(),
        ]);
    }
    out.push(t);

    let mut t = Table::new(
        "runs",
        &[
            "case",
            "dim",
            "variant",
            "smoothing",
            "viscosity",
            "particles",
            "steps",
            "energy_err",
            "momentum_err",
            "angular_err",
            "eps_p_max",
            "wall_seconds",
            "speed",
            "material",
            "end_time",
            "energy_err_final",
            "identity_err",
            "fallbacks_total",
            "isolated_events",
            "unstable_from_step",
            "energy_err_whole_run",
            "energy_err_held",
            "energy_growth",
            "momentum_err_whole_run",
            "angular_err_whole_run",
            "error",
        ],
    );
    for r in runs {
        let s = &r.spec;
        t.push(vec![
            s.case.name().into(),
            s.dim.into(),
            s.variant.name().into(),
            smoothing_name(s.smoothing).into(),
            if s.viscosity { "on" } else { "off" }.into(),
            r.particles.into(),
            r.steps.into(),
            run_failed_cell(r, r.energy_err),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
            run_failed_cell(r, r.eps_p_max),
            r.wall.into(),
            opt_cell(s.case.speed()),
            s.material.material().name.into(),
            r.end_time.into(),
            run_failed_cell(r, r.energy_err_final),
            run_failed_cell(r, r.identity_err),
            r.fallbacks.into(),
            r.isolated.into(),
            opt_cell(r.unstable_from.map(|k| k as f64)),
            run_failed_cell(r, r.energy_err_run),
            run_failed_cell(r, r.energy_err_held),
            run_failed_cell(r, r.energy_growth),
            run_failed_cell(r, r.momentum_err_run),
            run_failed_cell(r, r.angular_err_run),
            r.error.clone().unwrap_or_default().into(),
        ]);
    }
    out.push(t);

    let mut t = Table::new(
        "drift",
        &[
            "update",
            "dt",
            "energy_err",
            "observed_order",
            "wall_seconds",
            "steps",
            "end_time",
            "energy_err_final",
            "energy_change_final",
            "predicted_change",
            "momentum_err",
            "angular_err",
        ],
    );
    for d in drift {
        let r = &d.run;
        t.push(vec![
            update_name(d.update).into(),
            d.dt.into(),
            run_failed_cell(r, r.energy_err),
            match (d.order, d.dt == drift[0].dt) {
                (_, true) => Cell::Text(String::new()),
                (Some(p), _) => Cell::Num(p),
                (None, _) => Cell::Text("round-off".into()),
            },
            r.wall.into(),
            r.steps.into(),
            r.end_time.into(),
            run_failed_cell(r, r.energy_err_final),
            run_failed_cell(r, r.energy_change_final),
            opt_cell(r.predicted_change),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
        ]);
    }
    out.push(t);
    out
}
