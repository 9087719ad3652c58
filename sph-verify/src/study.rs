//! Building blocks of a declarative study (a check written as plan per tier, jobs, typed
//! rows, criteria): [`Criterion`] (a required or finding criterion on one physical quantity,
//! judged against a stated tolerance) and [`Refinement`] (observed order and Richardson
//! extrapolation of a quantity over a sequence of halvings of dx).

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

/// A quantity over resolutions refined by a constant ratio (here dx halved), its observed
/// order and Richardson extrapolation from the three finest levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// Value at the finest level.
    pub finest: f64,
    /// `|f_finest - f_previous| / |f_finest|`: the change over the last refinement.
    pub last_change: f64,
    /// Observed order `p = log(|f1 - f2| / |f2 - f3|) / log(ratio)` from the three finest
    /// levels, if they are monotone (otherwise no order exists).
    pub order: Option<f64>,
    /// Richardson estimate `f3 + (f3 - f2) / (ratio^p - 1)`, if the order exists and lies in
    /// `[0.5, 4]` (outside it the levels are not in the asymptotic range and no estimate is
    /// given).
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
