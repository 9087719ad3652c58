//! Check `consistency`: C1 consistency of the corrected gradients (METHOD.md §15.1).
//!
//! On the box particle sets of [`sph_core::testsets`] (regular lattice, lattice jittered by
//! ±0.15 dx and ±0.3 dx, lattice with random anisotropic smoothing tensors), in 1D, 2D and 3D,
//! for the corrections `fpm`, `gradient-only` and `none`, and at a sequence of resolutions,
//! the check measures the error of the interpolated value and of the gradient of
//!
//! * a linear field `f = 0.5 + x - 0.5 y + 0.25 z` (truncated to the dimension), which `fpm`
//!   must reproduce to round-off (values and gradients) and `gradient-only` in its gradient;
//! * a smooth non-linear field, the 2D field of METHOD.md §15.1 `sin 2x cos y + x y`,
//!   extended to the family `f_D = sin(2 x_1) prod_{k>=2} cos(x_k) + sum_{k>=2} x_{k-1} x_k`, i.e.
//!   `sin 2x` in 1D and `sin 2x cos y cos z + x y + y z` in 3D (so `f_3(x, y, 0) = f_2(x, y)`
//!   and `f_2(x, 0) = f_1(x)`),
//!
//! per particle class (interior, surface, corner, their union "boundary", and all), the
//! observed order between successive resolutions and the wall time of the operator build
//! (neighbour search included) plus its application. Free-surface and corner particles are the
//! surface and corner classes of the box sets ([`PointClass`]).
//!
//! Errors (per particle `i` of a set `S`):
//! `e_value,i = |f~_i - f(x_i)| / max_{j in S} |f(x_j)|`,
//! `e_grad,i = |grad~ f_i - grad f(x_i)|_2 / max_{j in S} |grad f(x_j)|_2`;
//! per class `C`, `L2 = sqrt(mean_{i in C} e_i^2)` and `Linf = max_{i in C} e_i`.
//! Observed order between resolutions `a` (coarser) and `b`:
//! `p = ln(E_a / E_b) / ln(dx_a / dx_b)` of the gradient L2 error.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

use sph_core::operator::{build_from_tensors, Correction, Fallbacks, OperatorConfig};
use sph_core::testsets::{box_set, Distribution, PointClass};
use sph_core::{Domain, Vect};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{loglog, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

mod report;
use report::build_report;

/// The check.
pub struct Consistency;

/// Smoothing length in lattice spacings (METHOD.md §15.1: `h = 1.3 dx`).
pub const ETA: f64 = 1.3;

/// Relative errors below this are round-off: no observed order is computed from them.
pub const ROUND_OFF: f64 = 1e-11;

/// Acceptance: `fpm` linear-field errors (relative, L-infinity over every set and class).
pub const LINEAR_TOL: f64 = 1e-10;

/// Acceptance: `fpm` observed gradient order on the smooth field, 2D regular-lattice interior.
pub const MIN_INTERIOR_ORDER: f64 = 1.8;

/// The particle distributions of the study.
const DISTRIBUTIONS: [Distribution; 4] = [
    Distribution::Lattice,
    Distribution::Jittered(0.15),
    Distribution::Jittered(0.3),
    Distribution::Anisotropic,
];

/// The test fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Field {
    Linear,
    Smooth,
}

impl Field {
    const ALL: [Field; 2] = [Field::Linear, Field::Smooth];

    fn name(self) -> &'static str {
        match self {
            Field::Linear => "linear",
            Field::Smooth => "smooth",
        }
    }

    /// Value and gradient at `x`.
    fn eval<const D: usize>(self, x: &Vect<D>) -> (f64, Vect<D>) {
        match self {
            Field::Linear => {
                let a = linear_coefficients::<D>();
                (0.5 + a.dot(x), a)
            }
            Field::Smooth => {
                // f = sin(2 x0) prod_{k>=1} cos(x_k) + sum_{k>=1} x_{k-1} x_k.
                let prod_cos: f64 = (1..D).map(|k| x[k].cos()).product();
                let s2 = (2.0 * x[0]).sin();
                let mut f = s2 * prod_cos;
                for k in 1..D {
                    f += x[k - 1] * x[k];
                }
                let mut g = Vect::<D>::zeros();
                g[0] = 2.0 * (2.0 * x[0]).cos() * prod_cos;
                for k in 1..D {
                    let others: f64 = (1..D).filter(|&m| m != k).map(|m| x[m].cos()).product();
                    g[k] = -s2 * x[k].sin() * others;
                }
                // Gradient of the bilinear chain.
                for k in 1..D {
                    g[k - 1] += x[k];
                    g[k] += x[k - 1];
                }
                (f, g)
            }
        }
    }
}

fn linear_coefficients<const D: usize>() -> Vect<D> {
    const A: [f64; 3] = [1.0, -0.5, 0.25];
    Vect::<D>::from_fn(|k, _| A[k])
}

/// Particle classes the errors are reported on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Class {
    All,
    Interior,
    Surface,
    Corner,
    /// Surface and corner together: every particle with a face within its support.
    Boundary,
}

impl Class {
    const ALL: [Class; 5] = [
        Class::All,
        Class::Interior,
        Class::Surface,
        Class::Corner,
        Class::Boundary,
    ];

    fn name(self) -> &'static str {
        match self {
            Class::All => "all",
            Class::Interior => "interior",
            Class::Surface => "surface",
            Class::Corner => "corner",
            Class::Boundary => "boundary",
        }
    }

    fn contains(self, c: PointClass) -> bool {
        match self {
            Class::All => true,
            Class::Interior => c == PointClass::Interior,
            Class::Surface => c == PointClass::Surface,
            Class::Corner => c == PointClass::Corner,
            Class::Boundary => c != PointClass::Interior,
        }
    }
}

/// Error statistics of one class.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Stats {
    count: usize,
    value_l2: f64,
    value_linf: f64,
    grad_l2: f64,
    grad_linf: f64,
}

/// One operator build on one particle set, with the errors of both fields.
#[derive(Clone, Debug)]
struct Run {
    dim: usize,
    dist: String,
    variant: Correction,
    n: usize,
    dx: f64,
    particles: usize,
    mean_neighbours: f64,
    /// Wall seconds of neighbour search plus operator build (minimum over repetitions).
    build_s: f64,
    /// Wall seconds of interpolation plus gradient, per field (minimum over repetitions).
    apply_s: BTreeMap<Field, f64>,
    reps: usize,
    fallbacks: Fallbacks,
    stats: BTreeMap<(Field, Class), Stats>,
    /// `max |grad f|` over the set, per field (the gradient error's normalisation).
    grad_scale: BTreeMap<Field, f64>,
    /// `max |f|` over the set, per field (the value error's normalisation).
    value_scale: BTreeMap<Field, f64>,
}

impl Run {
    fn wall(&self, field: Field) -> f64 {
        self.build_s + self.apply_s.get(&field).copied().unwrap_or(0.0)
    }

    /// The round-off unit of a relative gradient error on this set,
    /// `eps max|f| / (h max|grad f|)`: a difference of values carrying relative round-off
    /// `eps`, divided by a length `h`.
    fn grad_round_off_unit(&self, field: Field) -> f64 {
        let fmax = self.value_scale.get(&field).copied().unwrap_or(f64::NAN);
        let gmax = self.grad_scale.get(&field).copied().unwrap_or(f64::NAN);
        f64::EPSILON * fmax / (ETA * self.dx * gmax)
    }

    /// Largest gradient / value Linf over the classes of this run for `field`.
    fn max_linf(&self, field: Field) -> (f64, f64) {
        self.stats
            .iter()
            .filter(|((f, _), _)| *f == field)
            .fold((0.0f64, 0.0f64), |(g, v), (_, s)| {
                (g.max(s.grad_linf), v.max(s.value_linf))
            })
    }
}

/// Resolutions (particles per side) of each dimension, and the minimum time over which each
/// run is repeated for its timing.
struct Plan {
    res: [Vec<usize>; 3],
    min_time: f64,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            res: [vec![20, 40, 80], vec![10, 20, 40], vec![8, 12, 16]],
            min_time: 0.0,
        },
        Tier::Standard => Plan {
            res: [vec![20, 40, 80, 160, 320], vec![20, 40, 80], vec![8, 12, 16, 24]],
            min_time: 0.02,
        },
        Tier::Full => Plan {
            res: [
                vec![20, 40, 80, 160, 320, 640, 1280],
                vec![20, 40, 80, 160],
                vec![8, 12, 16, 24, 32],
            ],
            min_time: 0.05,
        },
    }
}

/// The distributions used in dimension `d` (in 1D the anisotropic set is the regular lattice:
/// a traceless symmetric 1x1 perturbation is zero, so it is left out).
fn distributions(d: usize) -> Vec<Distribution> {
    DISTRIBUTIONS
        .iter()
        .copied()
        .filter(|&x| !(d == 1 && x == Distribution::Anisotropic))
        .collect()
}

fn seed(d: usize, dist_index: usize, n: usize) -> u64 {
    (1000 * d + 100 * dist_index + n) as u64
}

fn run_one<const D: usize>(
    n: usize,
    dist: Distribution,
    seed: u64,
    variant: Correction,
    min_time: f64,
) -> Run {
    let set = box_set::<D>(n, ETA, dist, seed);
    let np = set.x.len();
    let domain = Domain::<D>::open();
    let config = OperatorConfig {
        correction: variant,
        ..Default::default()
    };
    let exact: BTreeMap<Field, (Vec<f64>, Vec<Vect<D>>)> = Field::ALL
        .iter()
        .map(|&f| {
            let (v, g): (Vec<f64>, Vec<Vect<D>>) = set.x.iter().map(|x| f.eval(x)).unzip();
            (f, (v, g))
        })
        .collect();
    let mut val = vec![0.0; np];
    let mut grad = vec![Vect::<D>::zeros(); np];
    let mut build_s = f64::INFINITY;
    let mut apply_s: BTreeMap<Field, f64> = BTreeMap::new();
    let mut results: BTreeMap<Field, (Vec<f64>, Vec<Vect<D>>)> = BTreeMap::new();
    let mut reps = 0;
    let mut spent = 0.0;
    let (fallbacks, mean_neighbours) = loop {
        let t = Instant::now();
        let op = build_from_tensors(&set.x, &set.vol, &set.g, &domain, config);
        let tb = t.elapsed().as_secs_f64();
        build_s = build_s.min(tb);
        spent += tb;
        for (&field, (fv, _)) in &exact {
            let t = Instant::now();
            op.interpolate(fv, &mut val);
            op.gradient(fv, &mut grad);
            let ta = t.elapsed().as_secs_f64();
            spent += ta;
            let e = apply_s.entry(field).or_insert(f64::INFINITY);
            *e = e.min(ta);
            results.insert(field, (val.clone(), grad.clone()));
        }
        reps += 1;
        if spent >= min_time || reps >= 20 {
            break (op.fallbacks, op.nl.pairs() as f64 / np as f64);
        }
    };
    let mut stats = BTreeMap::new();
    let mut grad_scale = BTreeMap::new();
    let mut value_scale = BTreeMap::new();
    for (&field, (fv, fg)) in &exact {
        let (cv, cg) = &results[&field];
        let fmax = fv.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gmax = fg.iter().fold(0.0f64, |m, g| m.max(g.norm()));
        grad_scale.insert(field, gmax);
        value_scale.insert(field, fmax);
        let ev: Vec<f64> = (0..np).map(|i| (cv[i] - fv[i]).abs() / fmax).collect();
        let eg: Vec<f64> = (0..np).map(|i| (cg[i] - fg[i]).norm() / gmax).collect();
        for class in Class::ALL {
            let mut s = Stats::default();
            let (mut sv, mut sg) = (0.0, 0.0);
            for i in 0..np {
                if class.contains(set.class[i]) {
                    s.count += 1;
                    sv += ev[i] * ev[i];
                    sg += eg[i] * eg[i];
                    s.value_linf = s.value_linf.max(ev[i]);
                    s.grad_linf = s.grad_linf.max(eg[i]);
                }
            }
            if s.count == 0 {
                continue;
            }
            s.value_l2 = (sv / s.count as f64).sqrt();
            s.grad_l2 = (sg / s.count as f64).sqrt();
            stats.insert((field, class), s);
        }
    }
    Run {
        dim: D,
        dist: dist.name(),
        variant,
        n,
        dx: set.dx,
        particles: np,
        mean_neighbours,
        build_s,
        apply_s,
        reps,
        fallbacks,
        stats,
        grad_scale,
        value_scale,
    }
}

/// Observed order from errors `e0` at spacing `dx0` (coarser) and `e1` at `dx1`; `None` when
/// either error is round-off sized or not positive.
fn order(e0: f64, e1: f64, dx0: f64, dx1: f64) -> Option<f64> {
    if e0 < ROUND_OFF || e1 < ROUND_OFF || !(e0.is_finite() && e1.is_finite()) {
        return None;
    }
    Some((e0 / e1).ln() / (dx0 / dx1).ln())
}

/// Key of a convergence series.
type SeriesKey = (usize, String, &'static str, Field, Class);

/// The runs of one series (same dimension, distribution, variant, field, class) by
/// resolution, with the stats.
struct Study {
    runs: Vec<Run>,
    series: BTreeMap<SeriesKey, Vec<(usize, Stats)>>,
}

impl Study {
    fn new(runs: Vec<Run>) -> Self {
        let mut series: BTreeMap<SeriesKey, Vec<(usize, Stats)>> = BTreeMap::new();
        for (k, r) in runs.iter().enumerate() {
            for (&(field, class), s) in &r.stats {
                series
                    .entry((r.dim, r.dist.clone(), r.variant.name(), field, class))
                    .or_default()
                    .push((k, *s));
            }
        }
        for v in series.values_mut() {
            v.sort_by_key(|(k, _)| runs[*k].n);
        }
        Study { runs, series }
    }

    fn get(&self, dim: usize, dist: &str, v: Correction, f: Field, c: Class) -> &[(usize, Stats)] {
        self.series
            .get(&(dim, dist.to_owned(), v.name(), f, c))
            .map(Vec::as_slice)
            .unwrap_or(&[])
    }

    /// Gradient-L2 order between the two finest resolutions of a series.
    fn finest_order(&self, dim: usize, dist: &str, v: Correction, f: Field, c: Class) -> Option<f64> {
        let s = self.get(dim, dist, v, f, c);
        if s.len() < 2 {
            return None;
        }
        let (a, b) = (&s[s.len() - 2], &s[s.len() - 1]);
        order(a.1.grad_l2, b.1.grad_l2, self.runs[a.0].dx, self.runs[b.0].dx)
    }

    /// Stats at the finest resolution of a series.
    fn finest(&self, dim: usize, dist: &str, v: Correction, f: Field, c: Class) -> Option<Stats> {
        self.get(dim, dist, v, f, c).last().map(|x| x.1)
    }

    /// Max over every run of `v` and the classes accepted by `class_ok` of `pick(stats)`.
    fn max_over(
        &self,
        v: Correction,
        f: Field,
        class_ok: impl Fn(Class) -> bool,
        pick: impl Fn(&Stats) -> f64,
    ) -> f64 {
        self.runs
            .iter()
            .filter(|r| r.variant == v)
            .flat_map(|r| r.stats.iter())
            .filter(|((ff, c), _)| *ff == f && class_ok(*c))
            .map(|(_, s)| pick(s))
            .fold(0.0, f64::max)
    }

    /// Max over the runs of `v` of the linear-field gradient Linf in round-off units, and the
    /// (dimension, n) of the runs whose gradient Linf exceeds `limit`, with their unit.
    fn linear_round_off(&self, v: Correction, limit: f64) -> (f64, Vec<(usize, usize, f64)>) {
        let mut units = 0.0f64;
        let mut above: Vec<(usize, usize, f64)> = Vec::new();
        for r in self.runs.iter().filter(|r| r.variant == v) {
            let u = r.grad_round_off_unit(Field::Linear);
            let (g, _) = r.max_linf(Field::Linear);
            units = units.max(g / u);
            if g > limit && !above.iter().any(|a| a.0 == r.dim && a.1 == r.n) {
                above.push((r.dim, r.n, u));
            }
        }
        (units, above)
    }

    fn fallbacks(&self, v: Correction) -> usize {
        self.runs
            .iter()
            .filter(|r| r.variant == v)
            .map(|r| r.fallbacks.total())
            .sum()
    }
}

fn metric_prefix(v: Correction) -> &'static str {
    match v {
        Correction::Fpm => "fpm",
        Correction::GradientOnly => "gradient_only",
        Correction::None => "none",
    }
}

fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), fmt_num)
}

fn cell_order(x: Option<f64>, first: bool) -> Cell {
    match (first, x) {
        (true, _) => Cell::Text(String::new()),
        (false, Some(p)) => Cell::Num(p),
        (false, None) => Cell::Text("round-off".to_owned()),
    }
}

impl Check for Consistency {
    fn name(&self) -> &'static str {
        "consistency"
    }

    fn description(&self) -> &'static str {
        "C1 consistency of the corrected gradients: linear fields to round-off, observed order \
         on a smooth field, fpm / gradient-only / none on lattice, jittered, free-surface, \
         corner and anisotropic sets in 1D/2D/3D"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        // The work list: (dim, distribution index, n, variant).
        let mut jobs = Vec::new();
        for d in 1..=3 {
            for (di, dist) in distributions(d).into_iter().enumerate() {
                for &n in &plan.res[d - 1] {
                    for v in Correction::ALL {
                        jobs.push((d, di, dist, n, v));
                    }
                }
            }
        }
        // Runs are sequential so that each one's wall time is not disturbed by the others
        // (the operator build and application are parallel inside).
        let pb = progress::bar(jobs.len() as u64, "consistency", ctx.progress);
        let mut runs = Vec::with_capacity(jobs.len());
        for &(d, di, dist, n, v) in &jobs {
            let s = seed(d, di, n);
            let r = match d {
                1 => run_one::<1>(n, dist, s, v, plan.min_time),
                2 => run_one::<2>(n, dist, s, v, plan.min_time),
                _ => run_one::<3>(n, dist, s, v, plan.min_time),
            };
            runs.push(r);
            pb.inc(1);
        }
        pb.finish_and_clear();
        let study = Study::new(runs);
        build_report(ctx.tier, &plan, &study)
    }
}

fn results_table(study: &Study) -> Table {
    let mut t = Table::new(
        "results",
        &[
            "dim",
            "distribution",
            "variant",
            "n_per_side",
            "particles",
            "class",
            "field",
            "value_l2",
            "value_linf",
            "grad_l2",
            "grad_linf",
            "grad_order",
            "wall_seconds",
            "class_particles",
            "grad_order_linf",
            "mean_neighbours",
            "fallbacks",
            "timing_reps",
        ],
    );
    // Rows in the order dimension, distribution, variant, resolution, class, field.
    let dist_rank = |name: &str| DISTRIBUTIONS.iter().position(|d| d.name() == name);
    let variant_rank = |name: &str| Correction::ALL.iter().position(|v| v.name() == name);
    let mut rows: Vec<(SortKey, Vec<Cell>)> = Vec::new();
    for ((dim, dist, vname, field, class), s) in &study.series {
        for (idx, (k, st)) in s.iter().enumerate() {
            let r = &study.runs[*k];
            let (o2, oinf) = if idx == 0 {
                (None, None)
            } else {
                let (kp, sp) = &s[idx - 1];
                let dxp = study.runs[*kp].dx;
                (
                    order(sp.grad_l2, st.grad_l2, dxp, r.dx),
                    order(sp.grad_linf, st.grad_linf, dxp, r.dx),
                )
            };
            let key = (*dim, dist_rank(dist), variant_rank(vname), r.n, *class, *field);
            rows.push((
                key,
                vec![
                    (*dim).into(),
                    dist.as_str().into(),
                    (*vname).into(),
                    r.n.into(),
                    r.particles.into(),
                    class.name().into(),
                    field.name().into(),
                    st.value_l2.into(),
                    st.value_linf.into(),
                    st.grad_l2.into(),
                    st.grad_linf.into(),
                    cell_order(o2, idx == 0),
                    r.wall(*field).into(),
                    st.count.into(),
                    cell_order(oinf, idx == 0),
                    r.mean_neighbours.into(),
                    r.fallbacks.total().into(),
                    r.reps.into(),
                ],
            ));
        }
    }
    rows.sort_by_key(|a| a.0);
    for (_, row) in rows {
        t.push(row);
    }
    t
}

/// Row order of results.csv.
type SortKey = (usize, Option<usize>, Option<usize>, usize, Class, Field);

/// Gradient error (L2) against dx for every variant, with slope-1 and slope-2 guides.
fn convergence_plot(study: &Study, dim: usize, dist: &str, class: Class) -> Result<String, CheckError> {
    let mut series = Vec::new();
    for v in Correction::ALL {
        let pts: Vec<(f64, f64)> = study
            .get(dim, dist, v, Field::Smooth, class)
            .iter()
            .map(|(k, s)| (study.runs[*k].dx, s.grad_l2))
            .collect();
        series.push(Series::new(v.name(), pts));
    }
    // Guides through the coarsest fpm point.
    if let Some(&(x0, y0)) = series[0].points.first() {
        let x1 = series[0].points.last().map_or(x0, |p| p.0);
        for p in [1.0, 2.0] {
            series.push(Series::reference(
                format!("slope {p}"),
                vec![(x0, y0), (x1, y0 * (x1 / x0).powf(p))],
            ));
        }
    }
    Ok(loglog(
        &format!(
            "{dim}D {dist}, {} particles: smooth-field gradient error",
            class.name()
        ),
        "dx",
        "gradient error (L2, relative)",
        &series,
    )?)
}

/// Work-precision: gradient error (L2) against wall seconds, per variant.
fn work_precision_plot(study: &Study, dim: usize, dist: &str, class: Class) -> Result<String, CheckError> {
    let series: Vec<Series> = Correction::ALL
        .iter()
        .map(|&v| {
            let pts = study
                .get(dim, dist, v, Field::Smooth, class)
                .iter()
                .map(|(k, s)| (study.runs[*k].wall(Field::Smooth), s.grad_l2))
                .collect();
            Series::new(v.name(), pts)
        })
        .collect();
    Ok(loglog(
        &format!(
            "{dim}D {dist}, {} particles: work-precision (smooth field)",
            class.name()
        ),
        "wall seconds (neighbour search + operator build + apply)",
        "gradient error (L2, relative)",
        &series,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_field_gradient_matches_central_differences() {
        fn check<const D: usize>() {
            let x = Vect::<D>::from_fn(|k, _| 0.3 + 0.17 * k as f64);
            let (_, g) = Field::Smooth.eval(&x);
            for k in 0..D {
                let mut xp = x;
                let mut xm = x;
                xp[k] += 1e-6;
                xm[k] -= 1e-6;
                let fd = (Field::Smooth.eval(&xp).0 - Field::Smooth.eval(&xm).0) / 2e-6;
                assert!((fd - g[k]).abs() < 1e-8, "D={D} k={k}: {fd} vs {}", g[k]);
            }
        }
        check::<1>();
        check::<2>();
        check::<3>();
        // The 2D field is METHOD.md §15.1's sin 2x cos y + x y.
        let x = Vect::<2>::new(0.4, 0.7);
        let f = (0.8f64).sin() * (0.7f64).cos() + 0.28;
        assert!((Field::Smooth.eval(&x).0 - f).abs() < 1e-15);
    }

    #[test]
    fn order_of_a_power_law() {
        let p = order(4e-2, 1e-2, 0.1, 0.05).unwrap();
        assert!((p - 2.0).abs() < 1e-12);
        assert!(order(1e-14, 1e-15, 0.1, 0.05).is_none());
    }
}
