//! The convergence rule of check `impact` (METHOD.md §15.6): crater depth, bar length and
//! mushroom width of the main 2D runs (paper steel, fpm, no hourglass control) at the paper's
//! figure time, refined over the tier's resolutions `N` (`dx = 76 um / N`). At the full tier
//! the tensor runs (the method under test) must change each of them by at most [`CONV_TOL`]
//! between the two finest resolutions (required); the scalar runs are findings, and below the
//! full tier every one is a finding (the verdict there is a smoke test). Observed orders and
//! Richardson estimates use spacings `1 / N` (`Refinement::of_resolutions`: the ladder
//! `10, 19, 38, 76` is not a constant ratio).

use super::*;
use crate::study::{Criterion, Refinement, Weight};

/// Tolerance on the relative change of each geometry metric over the last refinement (the
/// same bound as check `impact_rz`).
pub const CONV_TOL: f64 = 0.02;

/// The geometry metrics judged (shared with `impact_rz`).
use crate::impact_metrics::GEOMETRY_METRICS as GEOMETRY;

/// One refinement sequence: speed, smoothing, resolutions, and per geometry metric its
/// refinement (`None` if a level is missing, failed before the figure time, or fewer than two
/// levels exist).
pub(super) struct Sequence {
    v: u32,
    smoothing: SmoothingKind,
    ns: Vec<usize>,
    refinements: Vec<Option<Refinement>>,
}

/// The sequences of the main 2D runs, per speed and smoothing.
pub(super) fn sequences(plan: &Plan, runs: &[Outcome]) -> Vec<Sequence> {
    let mut out = Vec::new();
    for (speed, ns) in [(speed_800(), &plan.n800), (speed_200(), &plan.n200)] {
        for smoothing in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            let samples: Option<Vec<&Sample>> = ns
                .iter()
                .map(|&n| {
                    runs.iter()
                        .find(|r| {
                            r.job.dim == 2
                                && r.job.is_main()
                                && r.job.speed.v == speed.v
                                && r.job.smoothing == smoothing
                                && r.job.n == n
                        })
                        .and_then(|r| r.at(speed.fig_t))
                })
                .collect();
            let levels: Vec<f64> = ns.iter().map(|&n| n as f64).collect();
            let refinements = GEOMETRY
                .iter()
                .map(|(_, f)| {
                    samples.as_ref().and_then(|s| {
                        Refinement::of_resolutions(&s.iter().map(|x| f(&x.m)).collect::<Vec<_>>(), &levels)
                    })
                })
                .collect();
            out.push(Sequence {
                v: speed.v,
                smoothing,
                ns: ns.clone(),
                refinements,
            });
        }
    }
    out
}

fn smoothing_key(s: SmoothingKind) -> &'static str {
    if s == SmoothingKind::Tensor {
        "tensor"
    } else {
        "scalar"
    }
}

/// The criteria `v<speed>_<smoothing>_<metric>_last_change`: required for the tensor at the
/// full tier, findings otherwise. Sequences of one level give none.
pub(super) fn criteria(tier: Tier, seqs: &[Sequence]) -> Vec<Criterion> {
    let mut c = Vec::new();
    for s in seqs.iter().filter(|s| s.ns.len() >= 2) {
        let w = if tier == Tier::Full && s.smoothing == SmoothingKind::Tensor {
            Weight::Required
        } else {
            Weight::Finding
        };
        let (prev, finest) = (s.ns[s.ns.len() - 2], s.ns[s.ns.len() - 1]);
        for ((q, _), r) in GEOMETRY.iter().zip(&s.refinements) {
            c.push(Criterion::new(
                w,
                format!("v{}_{}_{q}_last_change", s.v, smoothing_key(s.smoothing)),
                format!(
                    "{} m/s 2D, {}: relative change of the {} at the figure time from N = \
                     {prev} to {finest}",
                    s.v,
                    smoothing_key(s.smoothing),
                    q.replace('_', " ")
                ),
                r.map(|r| r.last_change),
                CONV_TOL,
            ));
        }
    }
    c
}

/// The "Convergence of the geometry" section: the refinement table and the criteria, with
/// their metrics (`<criterion>`, and `v<speed>_<smoothing>_<metric>_order` /
/// `..._extrapolated_um` where they exist).
pub(super) fn convergence_md(md: &mut String, rep: &mut CheckReport, seqs: &[Sequence], crit: &[Criterion]) {
    md.push_str("## Convergence of the geometry\n\n");
    let _ = writeln!(
        md,
        "The main 2D runs (paper steel, fpm, no hourglass control) at the figure time (800 m/s: \
         0.03 us, 200 m/s: 0.55 us). At the full tier the tensor's crater depth, bar length and \
         mushroom width must each change by at most {} % between the two finest resolutions \
         (required); the scalar's are findings. Orders and Richardson estimates from the three \
         finest levels with spacings 1/N (no order where they are not monotone, no estimate \
         where the order is outside [0.5, 4]).\n",
        100.0 * CONV_TOL
    );
    let opt = |x: Option<f64>| x.map_or_else(|| "n/a".into(), fmt_num);
    let mut rows = Vec::new();
    for s in seqs {
        for ((q, _), r) in GEOMETRY.iter().zip(&s.refinements) {
            let key = format!("v{}_{}_{q}", s.v, smoothing_key(s.smoothing));
            if let Some(r) = r {
                if let Some(p) = r.order {
                    rep.metric(format!("{key}_order"), p);
                }
                if let Some(e) = r.extrapolated {
                    rep.metric(format!("{key}_extrapolated_um"), e * 1e6);
                }
            }
            rows.push(vec![
                s.v.to_string(),
                smoothing_key(s.smoothing).into(),
                q.replace('_', " "),
                format!("{:?}", s.ns),
                match r {
                    Some(r) => fmt_num(r.finest * 1e6),
                    None if s.ns.len() < 2 => "one level".into(),
                    None => "incomplete".into(),
                },
                opt(r.and_then(|r| r.order)),
                opt(r.and_then(|r| r.extrapolated).map(|e| e * 1e6)),
                opt(r.map(|r| 100.0 * r.last_change)),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "v (m/s)",
            "smoothing",
            "quantity",
            "N",
            "finest (um)",
            "order",
            "Richardson (um)",
            "last change (%)",
        ],
        &rows,
    ));
    md.push_str("\n\n");
    md.push_str(&crate::study::criteria_table(crit));
    md.push('\n');
    for c in crit {
        if let Some(v) = c.value {
            rep.metric(c.name.clone(), v);
        }
    }
}
