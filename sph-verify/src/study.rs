//! Building blocks of a declarative study (a check written as plan per tier, jobs, typed
//! rows, criteria): [`Criterion`] (a required or finding criterion on one physical quantity,
//! judged against a stated tolerance) and [`Refinement`] (observed order and Richardson
//! extrapolation of a quantity over a sequence of refinements of dx).

use crate::format::{fmt_num, md_table};

/// How a criterion counts in the verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weight {
    /// Fails the check when not met (or when its value could not be measured).
    Required,
    /// Reported with its outcome; never fails the check.
    Finding,
}

/// One criterion: `value <= tolerance` (both positive quantities, e.g. a relative error).
#[derive(Clone, Debug)]
pub struct Criterion {
    /// Metric name (also the metrics.json key of `value`).
    pub name: String,
    /// Required or finding.
    pub weight: Weight,
    /// What it measures, in words.
    pub what: String,
    /// The measured value; `None` if it could not be measured (a failed run, a
    /// non-monotone sequence), which fails a required criterion.
    pub value: Option<f64>,
    /// Upper bound.
    pub tolerance: f64,
}

impl Criterion {
    /// A required criterion.
    pub fn required(
        name: impl Into<String>,
        what: impl Into<String>,
        value: Option<f64>,
        tolerance: f64,
    ) -> Self {
        Self {
            name: name.into(),
            weight: Weight::Required,
            what: what.into(),
            value: value.filter(|v| v.is_finite()),
            tolerance,
        }
    }

    /// A criterion of the given weight.
    pub fn new(
        weight: Weight,
        name: impl Into<String>,
        what: impl Into<String>,
        value: Option<f64>,
        tolerance: f64,
    ) -> Self {
        Self {
            weight,
            ..Self::required(name, what, value, tolerance)
        }
    }

    /// A finding (reported, not judged into the verdict).
    pub fn finding(
        name: impl Into<String>,
        what: impl Into<String>,
        value: Option<f64>,
        tolerance: f64,
    ) -> Self {
        Self {
            weight: Weight::Finding,
            ..Self::required(name, what, value, tolerance)
        }
    }

    /// True if measured and within the tolerance.
    pub fn met(&self) -> bool {
        self.value.is_some_and(|v| v <= self.tolerance)
    }
}

/// All required criteria met (and at least one required criterion exists).
pub fn all_required_met(criteria: &[Criterion]) -> bool {
    let mut any = false;
    for c in criteria.iter().filter(|c| c.weight == Weight::Required) {
        any = true;
        if !c.met() {
            return false;
        }
    }
    any
}

/// Names of the required criteria that are not met (the "not met" list of a verdict).
pub fn unmet_required(criteria: &[Criterion]) -> Vec<String> {
    criteria
        .iter()
        .filter(|c| c.weight == Weight::Required && !c.met())
        .map(|c| c.name.clone())
        .collect()
}

/// The criteria as a Markdown table (name, kind, what, value, tolerance, outcome).
pub fn criteria_table(criteria: &[Criterion]) -> String {
    let rows: Vec<Vec<String>> = criteria
        .iter()
        .map(|c| {
            vec![
                format!("`{}`", c.name),
                match c.weight {
                    Weight::Required => "required".into(),
                    Weight::Finding => "finding".into(),
                },
                c.what.clone(),
                c.value.map_or_else(|| "not measured".into(), fmt_num),
                format!("<= {}", fmt_num(c.tolerance)),
                match (c.met(), c.weight) {
                    (true, _) => "met".into(),
                    (false, Weight::Required) => "**NOT MET**".into(),
                    (false, Weight::Finding) => "not met".into(),
                },
            ]
        })
        .collect();
    md_table(
        &["criterion", "kind", "what", "value", "tolerance", "outcome"],
        &rows,
    )
}

/// A quantity over a sequence of resolutions (dx halved: [`Refinement::of`]; any increasing
/// ladder: [`Refinement::of_resolutions`]), its observed order and Richardson extrapolation
/// from the three finest levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// Value at the finest level.
    pub finest: f64,
    /// `|f_finest - f_previous| / |f_finest|`: the change over the last refinement.
    pub last_change: f64,
    /// Observed order from the three finest levels (at a constant ratio
    /// `p = log(|f1 - f2| / |f2 - f3|) / log(ratio)`; negative when the changes grow), if they
    /// are monotone (otherwise no order exists).
    pub order: Option<f64>,
    /// Richardson estimate (at a constant ratio `f3 + (f3 - f2) / (ratio^p - 1)`), if the
    /// order exists and lies in `[0.5, 4]` (outside it the levels are not in the asymptotic
    /// range and no estimate is given).
    pub extrapolated: Option<f64>,
}

impl Refinement {
    /// From values at successive refinements (coarsest first, each `ratio` finer than the
    /// previous); `None` with fewer than two levels.
    pub fn of(values: &[f64], ratio: f64) -> Option<Self> {
        let n = values.len();
        if n < 2 || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let (f2, f3) = (values[n - 2], values[n - 1]);
        let last_change = (f3 - f2).abs() / f3.abs();
        let (order, extrapolated) = if n >= 3 {
            let f1 = values[n - 3];
            let (d1, d2) = (f2 - f1, f3 - f2);
            if d1 != 0.0 && d2 != 0.0 && d1.signum() == d2.signum() {
                let p = (d1 / d2).ln() / ratio.ln();
                let ext = (0.5..=4.0).contains(&p).then(|| f3 + d2 / (ratio.powf(p) - 1.0));
                (Some(p), ext)
            } else {
                (None, None)
            }
        } else {
            (None, None)
        };
        Some(Self {
            finest: f3,
            last_change,
            order,
            extrapolated,
        })
    }

    /// From values at resolutions `ns` (e.g. `R0 / dx`, increasing, coarsest first) whose
    /// ratios need not be constant (`2, 3, 4, 6, 8`; `5, 10, 19, 38`). With spacings
    /// `h_k = 1 / n_k`, the observed order `p` solves
    /// `(f2 - f1) / (f3 - f2) = (h1^p - h2^p) / (h2^p - h3^p)` over the three finest levels
    /// (bisection on `p` in `[-10, 10]`; the right side grows with `p`, and at `p = 0` it is
    /// its limit `ln(h1 / h2) / ln(h2 / h3)`), and the Richardson estimate is
    /// `f3 + (f3 - f2) h3^p / (h2^p - h3^p)`; both reduce to [`Refinement::of`]'s at a
    /// constant ratio. A negative order means the changes grow (diverging). The same rules as
    /// there: no order unless the three finest levels are monotone (and none outside
    /// `[-10, 10]`), no estimate unless `p` lies in `[0.5, 4]`. `None` with fewer than two
    /// levels, a non-finite value or resolutions that do not increase.
    pub fn of_resolutions(values: &[f64], ns: &[f64]) -> Option<Self> {
        let n = values.len();
        if n < 2
            || ns.len() != n
            || values.iter().any(|v| !v.is_finite())
            || ns.windows(2).any(|w| !(w[1] > w[0] && w[0] > 0.0))
        {
            return None;
        }
        let (f2, f3) = (values[n - 2], values[n - 1]);
        let last_change = (f3 - f2).abs() / f3.abs();
        let mut order = None;
        let mut extrapolated = None;
        if n >= 3 {
            let f1 = values[n - 3];
            let (d1, d2) = (f2 - f1, f3 - f2);
            let (h1, h2, h3) = (1.0 / ns[n - 3], 1.0 / ns[n - 2], 1.0 / ns[n - 1]);
            if d1 != 0.0 && d2 != 0.0 && d1.signum() == d2.signum() {
                let target = d1 / d2;
                let ratio_at = |p: f64| {
                    if p.abs() < 1e-9 {
                        (h1 / h2).ln() / (h2 / h3).ln()
                    } else {
                        (h1.powf(p) - h2.powf(p)) / (h2.powf(p) - h3.powf(p))
                    }
                };
                let (mut lo, mut hi) = (-10.0_f64, 10.0_f64);
                if (ratio_at(lo)..=ratio_at(hi)).contains(&target) {
                    for _ in 0..200 {
                        let mid = 0.5 * (lo + hi);
                        if ratio_at(mid) < target {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let p = 0.5 * (lo + hi);
                    order = Some(p);
                    extrapolated = (0.5..=4.0)
                        .contains(&p)
                        .then(|| f3 + d2 * h3.powf(p) / (h2.powf(p) - h3.powf(p)));
                }
            }
        }
        Some(Self {
            finest: f3,
            last_change,
            order,
            extrapolated,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_recovers_a_power_law_limit_and_order() {
        // f(h) = 3 + 0.5 h^1.5 at h = 1, 1/2, 1/4, 1/8.
        let f: Vec<f64> = [1.0, 0.5, 0.25, 0.125]
            .iter()
            .map(|h: &f64| 3.0 + 0.5 * h.powf(1.5))
            .collect();
        let r = Refinement::of(&f, 2.0).unwrap();
        assert!((r.order.unwrap() - 1.5).abs() < 1e-12);
        assert!((r.extrapolated.unwrap() - 3.0).abs() < 1e-12);
        assert!((r.last_change - (f[2] - f[3]) / f[3]).abs() < 1e-15);
    }

    #[test]
    fn uneven_refinement_recovers_a_power_law_limit_and_order() {
        // f(n) = 7 + 2 n^-1.3 at the 3D Taylor ladder n = 2, 3, 4, 6, 8.
        let ns = [2.0, 3.0, 4.0, 6.0, 8.0];
        let f: Vec<f64> = ns.iter().map(|n: &f64| 7.0 + 2.0 * n.powf(-1.3)).collect();
        let r = Refinement::of_resolutions(&f, &ns).unwrap();
        assert!((r.order.unwrap() - 1.3).abs() < 1e-9, "{r:?}");
        assert!((r.extrapolated.unwrap() - 7.0).abs() < 1e-9, "{r:?}");
        assert!((r.last_change - (f[3] - f[4]).abs() / f[4]).abs() < 1e-15);
        // At a constant ratio it is the halving rule.
        let g = [1.0, 0.5, 0.25].map(|h: f64| 3.0 + 0.5 * h.powf(1.5));
        let a = Refinement::of(&g, 2.0).unwrap();
        let b = Refinement::of_resolutions(&g, &[1.0, 2.0, 4.0]).unwrap();
        assert!((a.order.unwrap() - b.order.unwrap()).abs() < 1e-9);
        assert!((a.extrapolated.unwrap() - b.extrapolated.unwrap()).abs() < 1e-9);
        // Non-monotone levels: no order; resolutions that do not increase: nothing.
        assert!(Refinement::of_resolutions(&[7.19, 7.25, 6.57], &[6.0, 8.0, 12.0])
            .unwrap()
            .order
            .is_none());
        assert!(Refinement::of_resolutions(&[1.0, 2.0], &[4.0, 4.0]).is_none());
        // Growing changes (the 3D tensor radius 6.901, 7.017, 7.298 mm at 4, 6, 8): a negative
        // order, as `of` gives at a constant ratio, and no estimate.
        let r = Refinement::of_resolutions(&[6.901, 7.017, 7.298], &[4.0, 6.0, 8.0]).unwrap();
        assert!(r.order.unwrap() < 0.0 && r.extrapolated.is_none(), "{r:?}");
        let g = [1.0, 1.1, 1.4];
        let a = Refinement::of(&g, 2.0).unwrap().order.unwrap();
        let b = Refinement::of_resolutions(&g, &[1.0, 2.0, 4.0])
            .unwrap()
            .order
            .unwrap();
        assert!(a < 0.0 && (a - b).abs() < 1e-9, "{a} {b}");
    }

    #[test]
    fn non_monotone_levels_have_no_order_and_no_estimate() {
        let r = Refinement::of(&[7.19, 7.25, 6.57], 2.0).unwrap();
        assert!(r.order.is_none() && r.extrapolated.is_none());
        // An order far outside the asymptotic range gives no estimate either.
        let r = Refinement::of(&[1.0, 1.0001, 1.1001], 2.0).unwrap();
        assert!(r.order.is_some() && r.extrapolated.is_none());
    }

    #[test]
    fn a_required_criterion_without_a_value_fails_a_finding_never_does() {
        let c = vec![
            Criterion::required("a", "", Some(0.5), 1.0),
            Criterion::finding("b", "", Some(2.0), 1.0),
        ];
        assert!(all_required_met(&c));
        let c = vec![Criterion::required("a", "", None, 1.0)];
        assert!(!all_required_met(&c));
        let c = vec![Criterion::required("a", "", Some(f64::NAN), 1.0)];
        assert!(!all_required_met(&c));
        assert!(!all_required_met(&[Criterion::finding("b", "", Some(0.0), 1.0)]));
    }
}
