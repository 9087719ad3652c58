//! The plots of `wave_speed`: error against resolution and against run time.

use super::{series_label, SeriesKey, Study};
use crate::check::CheckError;
use crate::plot::{loglog, Series};

/// Error against particles per wavelength, one curve per series accepted by `pick`, with a
/// slope-2 guide through the first curve's coarsest point.
pub(super) fn error_plot(
    study: &Study,
    title: &str,
    pick: impl Fn(&SeriesKey) -> bool,
) -> Result<String, CheckError> {
    let mut series = Vec::new();
    for (k, idx) in &study.series {
        if !pick(k) {
            continue;
        }
        let pts: Vec<(f64, f64)> = idx
            .iter()
            .filter_map(|&i| {
                let r = &study.runs[i];
                r.rel_err().map(|e| (r.job.ppw() as f64, e))
            })
            .collect();
        series.push(Series::new(series_label(k), pts));
    }
    if let Some(first) = series.first() {
        if let (Some(&(x0, y0)), Some(&(x1, _))) = (first.points.first(), first.points.last()) {
            // Offset by a factor 2 below the first curve, so that it stays visible.
            series.push(Series::reference(
                "slope -2 (guide)",
                vec![(x0, 0.5 * y0), (x1, 0.5 * y0 * (x0 / x1).powi(2))],
            ));
        }
    }
    Ok(loglog(
        title,
        "particles per wavelength",
        "|c - c_exact| / c_exact",
        &series,
    )?)
}

/// Error against wall seconds, one curve per series accepted by `pick`.
pub(super) fn work_plot(
    study: &Study,
    title: &str,
    pick: impl Fn(&SeriesKey) -> bool,
) -> Result<String, CheckError> {
    let series: Vec<Series> = study
        .series
        .iter()
        .filter(|(k, _)| pick(k))
        .map(|(k, idx)| {
            let pts = idx
                .iter()
                .filter_map(|&i| {
                    let r = &study.runs[i];
                    r.rel_err().map(|e| (r.wall_seconds, e))
                })
                .collect();
            Series::new(series_label(k), pts)
        })
        .collect();
    Ok(loglog(
        title,
        "wall seconds (set-up + steps)",
        "|c - c_exact| / c_exact",
        &series,
    )?)
}
