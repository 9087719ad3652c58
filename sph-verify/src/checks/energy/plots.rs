//! The plots of `energy`: energy error against dt, run time and simulated time.

use sph_core::operator::Correction;
use sph_core::SmoothingModel;

use super::plan::update_name;
use super::{Case, DriftRow, RunResult};
use crate::check::CheckError;
use crate::plot::{loglog, Series};
use crate::report::fmt_num;

/// The plots: energy error against dt, against wall time, and against simulated time.
pub(super) fn plots(
    runs: &[RunResult],
    comp: &[&DriftRow],
    expl: &[&DriftRow],
) -> Result<Vec<(String, String)>, CheckError> {
    let mut out = Vec::new();
    let mut series = Vec::new();
    for rows in [comp, expl] {
        if let Some(first) = rows.first() {
            series.push(Series::new(
                update_name(first.update),
                rows.iter()
                    .filter(|d| d.run.ok())
                    .map(|d| (d.dt, d.run.energy_err))
                    .collect(),
            ));
        }
    }
    if let (Some(a), Some(b)) = (expl.first(), expl.last()) {
        let (x0, y0, x1) = (a.dt, a.run.energy_err, b.dt);
        for p in [1.0, 2.0] {
            series.push(Series::reference(
                format!("slope {p}"),
                vec![(x0, y0), (x1, y0 * (x1 / x0).powf(p))],
            ));
        }
    }
    out.push((
        "energy_err_vs_dt".to_owned(),
        loglog(
            "Drift of the energy against dt (2D vibration, fpm, tensor)",
            "dt (s)",
            "max |E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    let series: Vec<Series> = [comp, expl]
        .iter()
        .filter_map(|rows| {
            rows.first().map(|first| {
                Series::new(
                    update_name(first.update),
                    rows.iter()
                        .filter(|d| d.run.ok())
                        .map(|d| (d.run.wall, d.run.energy_err))
                        .collect(),
                )
            })
        })
        .collect();
    out.push((
        "energy_err_vs_wall".to_owned(),
        loglog(
            "Energy error against run time (drift study)",
            "wall seconds",
            "max |E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    let mut series = Vec::new();
    for d in [expl.first(), expl.last(), comp.first(), comp.last()]
        .into_iter()
        .flatten()
    {
        series.push(Series::new(
            format!("{} dt = {}", update_name(d.update), fmt_num(d.dt)),
            d.run.history.clone(),
        ));
    }
    if let Some(r) = runs.iter().find(|r| {
        r.spec.dim == 2
            && r.spec.variant == Correction::Fpm
            && r.spec.viscosity
            && matches!(r.spec.case, Case::Impact { .. })
            && r.spec.smoothing == SmoothingModel::Tensor
    }) {
        series.push(Series::new(
            "compatible, 2D impact (fpm, tensor, viscosity)",
            r.history.clone(),
        ));
    }
    out.push((
        "energy_err_history".to_owned(),
        loglog(
            "Energy error against simulated time",
            "t (s)",
            "|E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    Ok(out)
}
