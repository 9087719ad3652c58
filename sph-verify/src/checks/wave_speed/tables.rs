//! The CSV table of `wave_speed`: one row per run.

use super::Study;
use crate::check::{Cell, Table};

fn opt_cell(x: Option<f64>) -> Cell {
    x.map_or_else(|| Cell::Text(String::new()), Cell::Num)
}

pub(super) fn results_table(study: &Study) -> Table {
    let mut t = Table::new(
        "results",
        &[
            "case",
            "dim",
            "material",
            "variant",
            "smoothing",
            "ppw",
            "particles",
            "steps",
            "c_measured",
            "c_exact",
            "rel_err",
            "observed_order",
            "wall_seconds",
            "signed_rel_err",
            "c_reference",
            "c_discrete",
            "rel_dev_from_discrete",
            "across",
            "dt",
            "fit_residual",
            "energy_rel_change",
            "fallbacks",
            "mean_neighbours",
            "long_wave_limit",
        ],
    );
    for idx in study.series.values() {
        for (pos, &i) in idx.iter().enumerate() {
            let r = &study.runs[i];
            let order = if pos == 0 {
                None
            } else {
                study.order_between(idx[pos - 1], i)
            };
            let j = &r.job;
            t.push(vec![
                j.geom.name().into(),
                j.geom.dim().into(),
                j.solid.name().into(),
                j.corr.name().into(),
                j.smooth.name().into(),
                j.ppw().into(),
                r.particles.into(),
                r.steps.into(),
                r.c_measured.clone().into(),
                r.c_exact.into(),
                r.rel_err()
                    .map_or_else(|| Cell::Failed("no measurement".into()), Cell::Num),
                opt_cell(order),
                r.wall_seconds.into(),
                opt_cell(r.signed_rel_err()),
                r.c_reference.into(),
                opt_cell(r.c_discrete),
                opt_cell(r.discrete_dev()),
                j.across().into(),
                r.dt.into(),
                if r.fit_residual.is_finite() {
                    Cell::Num(r.fit_residual)
                } else {
                    Cell::Text(String::new())
                },
                if r.energy_change.is_finite() {
                    Cell::Num(r.energy_change)
                } else {
                    Cell::Text(String::new())
                },
                r.fallbacks.into(),
                if r.mean_neighbours.is_finite() {
                    Cell::Num(r.mean_neighbours)
                } else {
                    Cell::Text(String::new())
                },
                opt_cell(r.long_wave),
            ]);
        }
    }
    t
}
