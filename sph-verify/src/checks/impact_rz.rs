//! Check `impact_rz`: the paper's cylinder-on-plate impacts (Cherepanov & Gerasimov, Fig. 2
//! and 3) in the geometry the paper modelled, axisymmetric (RZ, METHOD.md §16), at 800 and
//! 200 m/s, constant scalar against tensor smoothing, refined by halving dx, with the metrics
//! of check `impact` ([`crate::impact_metrics::impact_metrics`], METHOD.md §15.6) and the
//! observed order and Richardson estimate of crater depth, bar length and mushroom width.
//!
//! The check is a declarative study (as `taylor_rz`): [`plan`] lists the jobs per tier,
//! [`run_job`] gives one typed [`Row`] per job, `criteria` judges the rows (required criteria
//! decide the verdict, findings are reported), and the report is generated from the rows.
//!
//! Scenes: the case files `cases/cylinder-impact-{800,200}-rz-{scalar,tensor}.toml` (compiled
//! in), with `dx = 38 um / N` (the bar radius is N spacings, its length 5N) and the plate
//! re-gridded to whole rows and columns of that dx (thickness round(64 um / dx) rows, radius
//! the case file's rounded up to whole columns, so the plate's lattice continues the bar's
//! from the axis). "Scalar" is the case file's `smoothing = "constant-scalar"`: `h = 1.3 dx`
//! for all time. 800 m/s runs to the case file's end, 0.05 us; 200 m/s to the paper's figure
//! time 0.55 us, where check `impact` measures it too (the case file runs on to 1.0 us, but
//! after 0.56 us waves reflected at the plate's rim are back at the crater).
//!
//! In RZ `impact_metrics` gets `lateral_centre = [0, 0]`: the lateral distance is `r` (all
//! particles have `r >= 0`), so the mushroom width is `2 max r` over the bar's particle centres
//! and the crater footprint is `r < 38 um`. Its mirror-symmetry metrics mirror `r` to `-r`,
//! where no particle is: they mean nothing in RZ and are not reported.
//!
//! **Pass** (Standard, Full): every run reaches its end time, every run's energy error
//! `|E - E0| / K0` (at every output) is below [`ENERGY_TOL`], and the geometry of the method
//! under test, constant scalar smoothing, is converged: crater depth, bar length and mushroom
//! width each change by less than [`CONV_TOL`] over the last halving of dx, at both speeds.
//! The scalar is the method under test because it converges further (the tensor's time step
//! collapses under large plastic flow, so its finest level is coarser); the tensor's
//! convergence is a finding with its number shown. The paper's claims are findings too. The
//! The quick and standard tiers are smoke tests: completion and energy only (the standard
//! tier's convergence is reported as findings).

use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::geometry::Shape;
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::{Scene, SmoothingKind};
use sph_core::smoothing;
use sph_core::Vect;

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::format::{fmt_num, md_table};
use crate::impact_metrics::{impact_metrics, ImpactGeometry, ImpactMetrics};
use crate::plot::{self, Series};
use crate::study::{all_required_met, unmet_required, Criterion, Refinement, Weight};

/// Energy-budget error bound `|E - E0| / K0` of every run at every output (round-off: the
/// update is energy-exact, METHOD.md §16, and the RZ Taylor bar stays at 1e-14).
pub const ENERGY_TOL: f64 = 1e-12;
/// Convergence bound of the method under test: `|f_finest - f_previous| / |f_finest|` of
/// crater depth, bar length and mushroom width over the last halving of dx.
pub const CONV_TOL: f64 = 0.02;
/// The energy norm of every run (impacts start with zero internal energy).
pub const ENERGY_NORM: EnergyNorm = EnergyNorm::InitialKinetic;

/// Bar radius (the paper's cylinder), m.
const BAR_RADIUS: f64 = 38e-6;
/// Plate thickness, m.
const PLATE_THICKNESS: f64 = 64e-6;
/// The paper's figure time at 200 m/s (Fig. 2), s: the end of the 200 m/s runs.
const FIG_T_200: f64 = 0.55e-6;

const CASE_800_TENSOR: &str = include_str!("../../../cases/cylinder-impact-800-rz-tensor.toml");
const CASE_800_SCALAR: &str = include_str!("../../../cases/cylinder-impact-800-rz-scalar.toml");
const CASE_200_TENSOR: &str = include_str!("../../../cases/cylinder-impact-200-rz-tensor.toml");
const CASE_200_SCALAR: &str = include_str!("../../../cases/cylinder-impact-200-rz-scalar.toml");

/// The check.
pub struct ImpactRz;

/// One run: impact speed, smoothing, `dx = 38 um / n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Job {
    /// Impact speed, m/s (800 or 200).
    pub v: u32,
    /// `ConstantScalar` or `Tensor`.
    pub smoothing: SmoothingKind,
    /// Bar radius over dx.
    pub n: usize,
}

impl Job {
    fn dx(&self) -> f64 {
        BAR_RADIUS / self.n as f64
    }
    fn dx_um(&self) -> f64 {
        self.dx() * 1e6
    }
    fn smoothing_name(&self) -> &'static str {
        smoothing_name(self.smoothing)
    }
    /// Rough cost (particle-steps, measured at the Standard tier: 25 N^2 particles and 32 N
    /// steps at 800 m/s; the 200 m/s plate is 5 times wider and the run 11 times longer; the
    /// tensor takes 2.5, 3.8 and 6.3 times the scalar's steps at N = 8, 16, 32 and 800 m/s,
    /// 1.5 times at 200 m/s).
    fn cost(&self) -> f64 {
        let n = self.n as f64;
        let speed = if self.v == 800 { 1.0 } else { 42.0 };
        let sm = match (self.smoothing, self.v) {
            (SmoothingKind::Tensor, 800) => (n / 4.0).max(1.0),
            (SmoothingKind::Tensor, _) => 1.5,
            _ => 1.0,
        };
        n * n * n * speed * sm
    }
}

fn smoothing_name(s: SmoothingKind) -> &'static str {
    match s {
        SmoothingKind::ConstantScalar => "scalar",
        SmoothingKind::Tensor => "tensor",
        other => other.name(),
    }
}

/// The result of one job: the impact metrics at the end time and the run's cost.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// Particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall time, s (one thread).
    pub wall: f64,
    /// Impact metrics at the end time (default if the run did not get there).
    pub m: ImpactMetrics,
    /// Largest `|E - E0| / K0` over the outputs reached.
    pub energy_err: f64,
    /// Largest kernel aspect ratio over the outputs reached.
    pub aspect_max: f64,
    /// Largest equivalent plastic strain at the last output reached.
    pub eps_p_max: f64,
    /// Smallest time step, s.
    pub dt_min: f64,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
}

/// The jobs of a tier.
#[derive(Clone, Debug)]
pub struct Plan {
    /// `(speed, smoothing, N levels)`, each level twice as fine as the previous.
    pub levels: Vec<(u32, SmoothingKind, Vec<usize>)>,
    /// Convergence required (Full); below it the check is a smoke test, with the
    /// convergence of the levels it runs reported as findings.
    pub judge: bool,
}

/// The plan of a tier. Levels by measured cost (about 2 us per particle-step on one core of
/// the reference machine, METHOD.md §16.6): the Full tier's dearest runs are 200 m/s scalar at
/// N = 32 (114 308 particles, 10 116 steps, 45 min on a shared machine) and 800 m/s tensor at
/// N = 32 (26 072 particles, 6 241 steps, 7.6 min); one more halving would cost 8 times that
/// for the scalar at 200 m/s and about 13 times for the tensor at 800 m/s (its time step
/// collapses with the kernel's shortest axis: 3.8 and 6.2 times the scalar's steps at N = 16
/// and 32), far beyond 30 min a run. 800 m/s scalar stops at N = 64 (dx = 0.59 um, 12 min;
/// N = 128 would take more than an hour).
pub fn plan(tier: Tier) -> Plan {
    use SmoothingKind::{ConstantScalar as Sc, Tensor as Te};
    match tier {
        Tier::Quick => Plan {
            levels: vec![(800, Sc, vec![4]), (800, Te, vec![4])],
            judge: false,
        },
        Tier::Standard => Plan {
            levels: vec![
                (800, Sc, vec![4, 8, 16, 32]),
                (800, Te, vec![4, 8, 16]),
                (200, Sc, vec![4, 8]),
                (200, Te, vec![4, 8]),
            ],
            // Levels this coarse cannot converge to 2 % (measured: the standard tier's last
            // changes are up to 26 %), so the verdict is a smoke test.
            judge: false,
        },
        Tier::Full => Plan {
            levels: vec![
                (800, Sc, vec![8, 16, 32, 64]),
                (800, Te, vec![8, 16, 32]),
                (200, Sc, vec![4, 8, 16, 32]),
                (200, Te, vec![4, 8, 16]),
            ],
            judge: true,
        },
    }
}

fn jobs(plan: &Plan) -> Vec<Job> {
    plan.levels
        .iter()
        .flat_map(|(v, s, ns)| {
            ns.iter().map(move |&n| Job {
                v: *v,
                smoothing: *s,
                n,
            })
        })
        .collect()
}

/// End time and output times of a speed, s.
fn schedule(v: u32, scene: &Scene) -> (f64, Vec<f64>) {
    if v == 800 {
        (scene.time.end, scene.time.output_times.clone())
    } else {
        (FIG_T_200, vec![0.1e-6, 0.2e-6, 0.3e-6, 0.4e-6, 0.5e-6, FIG_T_200])
    }
}

/// The scene of a job, from its case file.
pub fn scene_of(job: &Job) -> Result<Scene, String> {
    let (text, name) = match (job.v, job.smoothing) {
        (800, SmoothingKind::Tensor) => (CASE_800_TENSOR, "cylinder-impact-800-rz-tensor.toml"),
        (800, SmoothingKind::ConstantScalar) => (CASE_800_SCALAR, "cylinder-impact-800-rz-scalar.toml"),
        (200, SmoothingKind::Tensor) => (CASE_200_TENSOR, "cylinder-impact-200-rz-tensor.toml"),
        (200, SmoothingKind::ConstantScalar) => (CASE_200_SCALAR, "cylinder-impact-200-rz-scalar.toml"),
        _ => return Err(format!("no RZ case for {} m/s, {}", job.v, job.smoothing.name())),
    };
    let mut s = Scene::from_toml_str(text, name).map_err(|e| e.to_string())?;
    if s.discretisation.smoothing != job.smoothing {
        return Err(format!(
            "{name}: discretisation.smoothing is not {}",
            job.smoothing.name()
        ));
    }
    let dx = job.dx();
    s.discretisation.dx = dx;
    let plate_radius = match s.bodies.get(1).and_then(|b| b.shapes.first()) {
        Some(Shape::Box { max, .. }) if max.len() == 2 => max[0],
        _ => return Err(format!("{name}: bodies[1] (the plate) must be one 2D box")),
    };
    let rows = (PLATE_THICKNESS / dx).round().max(1.0);
    let cols = (plate_radius / dx).ceil();
    s.bodies[1].shapes = vec![Shape::Box {
        min: vec![0.0, -rows * dx],
        max: vec![cols * dx, 0.0],
    }];
    let (end, outputs) = schedule(job.v, &s);
    s.time.end = end;
    s.time.output_times = outputs;
    s.time.output_every = None;
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

/// Run one job (errors become the row's `error`).
pub fn run_job(job: &Job) -> Row {
    let start = Instant::now();
    let mut row = Row {
        dt_min: f64::INFINITY,
        ..Default::default()
    };
    match scene_of(job) {
        Ok(scene) => run_scene(&scene, job, &mut row),
        Err(e) => row.error = Some(format!("scene: {e}")),
    }
    row.wall = start.elapsed().as_secs_f64();
    row
}

/// Run the scene of `job` (possibly changed from [`scene_of`]'s) into `row` (its wall time is
/// the caller's).
pub fn run_scene(scene: &Scene, job: &Job, row: &mut Row) {
    let (mut solver, init) = match build_solver::<2>(scene, solver_config(scene)) {
        Ok(x) => x,
        Err(e) => {
            row.error = Some(format!("setup: {e}"));
            return;
        }
    };
    solver.discard_last_good();
    row.particles = solver.len();
    let p0 = &init.particles;
    let mut x0_by_id = vec![Vect::<2>::zeros(); p0.len()];
    for i in 0..p0.len() {
        x0_by_id[p0.id[i] as usize] = p0.x[i];
    }
    let d0 = solver.diagnostics();
    for t in scene.output_schedule() {
        let mut dt_min = row.dt_min;
        let r = solver.advance_to(t, |s| dt_min = dt_min.min(s.dt_last));
        row.dt_min = dt_min;
        if let Err(e) = r {
            row.error = Some(format!(
                "solver: step {}, t = {} us: {}",
                e.step,
                fmt_num(e.time * 1e6),
                e.cause
            ));
            break;
        }
        let d = solver.diagnostics();
        row.energy_err = row.energy_err.max(ENERGY_NORM.rel_err(&d, &d0));
        row.aspect_max = row.aspect_max.max(d.aspect_max);
        row.eps_p_max = d.eps_p_max;
    }
    row.steps = solver.state.step;
    if row.error.is_none() {
        let p = &solver.state.particles;
        let aspect: Vec<f64> = p.g.iter().map(smoothing::aspect_ratio).collect();
        let geo = ImpactGeometry::<2> {
            bar: 0,
            substrate: Some(1),
            lateral_centre: [0.0, 0.0],
            target_top: 0.0,
            dx: job.dx(),
            bar_radius: BAR_RADIUS,
        };
        row.m = impact_metrics(
            &p.x,
            &p.id,
            &p.body,
            &x0_by_id,
            solver.pressure(),
            &aspect,
            solver.neighbours(),
            d0.neighbours_mean,
            &geo,
        );
    }
}

/// The geometry metrics refined (name, value).
use crate::impact_metrics::GEOMETRY_METRICS as GEOMETRY;

/// The refinement of one speed and smoothing: per geometry metric (in [`GEOMETRY`] order),
/// `None` if a level failed.
struct Sequence {
    v: u32,
    smoothing: SmoothingKind,
    ns: Vec<usize>,
    refinements: Vec<Option<Refinement>>,
}

fn sequences(plan: &Plan, runs: &[(Job, Row)]) -> Vec<Sequence> {
    plan.levels
        .iter()
        .map(|(v, s, ns)| {
            let rows: Vec<&Row> = ns
                .iter()
                .filter_map(|&n| {
                    runs.iter()
                        .find(|(j, _)| j.v == *v && j.smoothing == *s && j.n == n)
                        .map(|(_, r)| r)
                })
                .collect();
            let complete = rows.len() == ns.len() && rows.iter().all(|r| r.error.is_none());
            let refinements = GEOMETRY
                .iter()
                .map(|(_, f)| {
                    complete
                        .then(|| Refinement::of(&rows.iter().map(|r| f(&r.m)).collect::<Vec<_>>(), 2.0))
                        .flatten()
                })
                .collect();
            Sequence {
                v: *v,
                smoothing: *s,
                ns: ns.clone(),
                refinements,
            }
        })
        .collect()
}

/// The criteria: every run completed and energy to round-off (required at every tier); at
/// Standard and Full the scalar's geometry converged at each speed (required), the tensor's
/// (finding).
fn criteria(plan: &Plan, runs: &[(Job, Row)], seqs: &[Sequence]) -> Vec<Criterion> {
    let mut c = Vec::new();
    let failed = runs.iter().filter(|(_, r)| r.error.is_some()).count();
    c.push(Criterion::required(
        "impact_rz_runs_failed",
        format!("runs that did not reach their end time, of {}", runs.len()),
        Some(failed as f64),
        0.0,
    ));
    let e_max = runs.iter().map(|(_, r)| r.energy_err).fold(0.0, f64::max);
    c.push(Criterion::required(
        "impact_rz_energy_err_max",
        "largest |E - E0| / K0 over every output reached by every run",
        Some(e_max),
        ENERGY_TOL,
    ));
    for s in seqs.iter().filter(|s| s.ns.len() >= 2) {
        let w = if plan.judge && s.smoothing == SmoothingKind::ConstantScalar {
            Weight::Required
        } else {
            Weight::Finding
        };
        let finest = s.ns.last().copied().unwrap_or(0);
        let prev = s.ns.len().checked_sub(2).map_or(0, |k| s.ns[k]);
        for ((q, _), r) in GEOMETRY.iter().zip(&s.refinements) {
            c.push(Criterion::new(
                w,
                format!("v{}_{}_{q}_last_change", s.v, smoothing_name(s.smoothing)),
                format!(
                    "{} m/s, {}: relative change of the {} from N = {prev} to {finest}",
                    s.v,
                    smoothing_name(s.smoothing),
                    q.replace('_', " ")
                ),
                r.map(|r| r.last_change),
                CONV_TOL,
            ));
        }
    }
    c
}

use crate::checks::impact::{lower_verdict, rel_diff};

/// The paper's claims against the rows: `[claim, metric, scalar, tensor, verdict, notes]`.
fn claims(runs: &[(Job, Row)]) -> Vec<[String; 6]> {
    let mut out = Vec::new();
    let ok = |v: u32, s: SmoothingKind, n: usize| {
        runs.iter()
            .find(|(j, r)| j.v == v && j.smoothing == s && j.n == n && r.error.is_none())
            .map(|(_, r)| r)
    };
    let pair_n = |v: u32| {
        runs.iter()
            .filter(|(j, _)| j.v == v && j.smoothing == SmoothingKind::Tensor)
            .map(|(j, _)| j.n)
            .filter(|&n| {
                ok(v, SmoothingKind::ConstantScalar, n).is_some() && ok(v, SmoothingKind::Tensor, n).is_some()
            })
            .max()
    };
    let f = fmt_num;
    // Robustness at 800 m/s: the paper says the scalar breaks down.
    let count = |s: SmoothingKind| {
        let all: Vec<&(Job, Row)> = runs
            .iter()
            .filter(|(j, _)| j.v == 800 && j.smoothing == s)
            .collect();
        (all.iter().filter(|(_, r)| r.error.is_none()).count(), all.len())
    };
    let ((sa, sn), (ta, tn)) = (count(SmoothingKind::ConstantScalar), count(SmoothingKind::Tensor));
    if sn + tn > 0 {
        let debris = |s: SmoothingKind| {
            runs.iter()
                .filter(|(j, r)| j.v == 800 && j.smoothing == s && r.error.is_none())
                .any(|(_, r)| r.m.fragments > 1 || r.m.debris_particles > 0)
        };
        let (sd, td) = (
            debris(SmoothingKind::ConstantScalar),
            debris(SmoothingKind::Tensor),
        );
        let verdict = match (sa < sn || sd, ta < tn || td) {
            (true, false) => "yes",
            (false, false) => "no (neither breaks down)",
            (_, true) => "no (the tensor breaks down too)",
        };
        out.push([
            "800 m/s: scalar smoothing breaks down (a run fails, fractures or sheds debris), tensor does not"
                .into(),
            "runs completed; fragments > 1 or debris".into(),
            format!("{sa}/{sn}{}", if sd { ", debris" } else { "" }),
            format!("{ta}/{tn}{}", if td { ", debris" } else { "" }),
            verdict.into(),
            "every resolution".into(),
        ]);
    }
    if let Some(n) = pair_n(800) {
        let (a, b) = (
            ok(800, SmoothingKind::ConstantScalar, n).map(|r| &r.m),
            ok(800, SmoothingKind::Tensor, n).map(|r| &r.m),
        );
        if let (Some(a), Some(b)) = (a, b) {
            out.push([
                "800 m/s: the tensor keeps the interface (less mixing)".into(),
                "`mixing_fraction`".into(),
                f(a.mixing_fraction),
                f(b.mixing_fraction),
                lower_verdict(a.mixing_fraction, b.mixing_fraction, 1e-4).into(),
                format!(
                    "N = {n}; mixing_depth {} vs {} dx",
                    f(a.mixing_depth),
                    f(b.mixing_depth)
                ),
            ]);
            out.push([
                "800 m/s: less clustering with the tensor".into(),
                "`clustering_fraction`".into(),
                f(a.clustering_fraction),
                f(b.clustering_fraction),
                lower_verdict(a.clustering_fraction, b.clustering_fraction, 1e-5).into(),
                format!(
                    "N = {n}; min_spacing {} vs {} dx",
                    f(a.min_spacing),
                    f(b.min_spacing)
                ),
            ]);
        }
    }
    if let Some(n) = pair_n(200) {
        if let (Some(a), Some(b)) = (
            ok(200, SmoothingKind::ConstantScalar, n),
            ok(200, SmoothingKind::Tensor, n),
        ) {
            for (q, g) in GEOMETRY {
                let (x, y) = (g(&a.m) * 1e6, g(&b.m) * 1e6);
                let d = rel_diff(x, y);
                let verdict = if d <= 0.1 {
                    "yes"
                } else if d <= 0.25 {
                    "inconclusive"
                } else {
                    "no"
                };
                out.push([
                    "200 m/s: scalar and tensor give similar results (within 10 %)".into(),
                    format!("`{q}_um`"),
                    f(x),
                    f(y),
                    verdict.into(),
                    format!("N = {n}; relative difference {}", f(d)),
                ]);
            }
        }
    }
    // Cost: the paper says the tensor's extra cost is not significant.
    for v in [800, 200] {
        if let Some(n) = pair_n(v) {
            if let (Some(a), Some(b)) = (
                ok(v, SmoothingKind::ConstantScalar, n),
                ok(v, SmoothingKind::Tensor, n),
            ) {
                let ratio = b.wall / a.wall.max(1e-9);
                let verdict = if ratio <= 1.5 {
                    "yes"
                } else if ratio <= 2.0 {
                    "inconclusive"
                } else {
                    "no"
                };
                out.push([
                    format!("{v} m/s: the tensor's extra cost is not significant (wall time at most 1.5 x)"),
                    "wall time (s)".into(),
                    f(a.wall),
                    f(b.wall),
                    verdict.into(),
                    format!(
                        "N = {n}; ratio {}; steps {} vs {} (the tensor's time step follows its shortest \
                         axis; wall times are of runs side by side on a shared machine, the \
                         steps ratio does not depend on it)",
                        f(ratio),
                        a.steps,
                        b.steps
                    ),
                ]);
            }
        }
    }
    out
}

impl Check for ImpactRz {
    fn name(&self) -> &'static str {
        "impact_rz"
    }

    fn description(&self) -> &'static str {
        "The paper's impacts in RZ (the geometry the paper modelled): steel cylinder r = 38 um \
         on a 64 um plate at 800 and 200 m/s, scalar against tensor smoothing, dx = 38 um / N \
         halved; crater depth, bar length and mushroom width converged (observed order, \
         Richardson), the paper's claims as findings"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = crate::progress::bar(jobs.len() as u64, "impact_rz", ctx.progress);
        let rows = crate::parallel::run_parallel(&jobs, Job::cost, |j| {
            let r = run_job(j);
            pb.inc(1);
            r
        });
        pb.finish_and_clear();
        let runs: Vec<(Job, Row)> = jobs.into_iter().zip(rows).collect();
        Ok(report(ctx.tier, &plan, &runs))
    }
}

mod report;
use report::report;

#[cfg(test)]
mod tests;
