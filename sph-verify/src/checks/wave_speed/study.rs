//! The runs of `wave_speed` grouped into series by resolution: finest runs, observed orders,
//! residuals, differences between series, and the `c_L` tolerance.

use std::collections::BTreeMap;
use std::f64::consts::PI;

use super::{key, Job, Outcome, SeriesKey, Study, CL_TOL_CAP, CL_TOL_FACTOR, ETA};

impl Study {
    pub(super) fn new(runs: Vec<Outcome>) -> Self {
        let mut series: BTreeMap<SeriesKey, Vec<usize>> = BTreeMap::new();
        for (i, r) in runs.iter().enumerate() {
            series.entry(key(&r.job)).or_default().push(i);
        }
        for v in series.values_mut() {
            v.sort_by_key(|&i| runs[i].job.res);
        }
        Study { runs, series }
    }

    pub(super) fn get(&self, k: &SeriesKey) -> &[usize] {
        self.series.get(k).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Observed order between run `b` and the previous (coarser) run `a` of its series.
    pub(super) fn order_between(&self, a: usize, b: usize) -> Option<f64> {
        let (ra, rb) = (&self.runs[a], &self.runs[b]);
        let (ea, eb) = (ra.rel_err()?, rb.rel_err()?);
        if !(ea > 0.0 && eb > 0.0) {
            return None;
        }
        Some((ea / eb).ln() / (rb.job.ppw() as f64 / ra.job.ppw() as f64).ln())
    }

    /// The finest run of a series and the order between its two finest runs.
    pub(super) fn finest(&self, k: &SeriesKey) -> Option<(&Outcome, Option<f64>)> {
        let s = self.get(k);
        let last = *s.last()?;
        let order = if s.len() >= 2 {
            self.order_between(s[s.len() - 2], last)
        } else {
            None
        };
        Some((&self.runs[last], order))
    }
}

/// The `c_L` tolerance at `ppw` particles per wavelength.
pub(super) fn cl_tolerance(ppw: usize) -> f64 {
    let kh = 2.0 * PI * ETA / ppw as f64;
    (CL_TOL_FACTOR * kh * kh / 6.0).min(CL_TOL_CAP)
}

/// Largest fit residual of the runs accepted by `pick`.
pub(super) fn max_residual(study: &Study, pick: impl Fn(&Job) -> bool) -> f64 {
    study
        .runs
        .iter()
        .filter(|r| pick(&r.job) && r.fit_residual.is_finite())
        .map(|r| r.fit_residual)
        .fold(0.0, f64::max)
}

/// Largest difference of the relative errors of two series at equal resolution.
pub(super) fn pair_series_max(study: &Study, a: SeriesKey, b: SeriesKey) -> Option<f64> {
    let mut m: Option<f64> = None;
    for &i in study.get(&a) {
        let ra = &study.runs[i];
        for &j in study.get(&b) {
            let rb = &study.runs[j];
            if rb.job.res != ra.job.res {
                continue;
            }
            if let (Some(x), Some(y)) = (ra.signed_rel_err(), rb.signed_rel_err()) {
                let d = (x - y).abs();
                m = Some(m.map_or(d, |v: f64| v.max(d)));
            }
        }
    }
    m
}
