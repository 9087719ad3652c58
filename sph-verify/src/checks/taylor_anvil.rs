//! Check `taylor_anvil`: validation against published results. A copper bar (L0 = 32.4 mm,
//! R0 = 3.2 mm) hits a rigid frictionless wall at 227 m/s and is run to 80 us; its final
//! length and mushroom radius are compared with converged finite-element results (Simo 1992,
//! Zienkiewicz et al. 1998, Foulk et al. 2021): length 21.42-21.48 mm, radius 7.11-7.29 mm.
//!
//! Full 3D (the axisymmetric runs are check `taylor_rz`). The scene is `cases/taylor-anvil-3d.toml`
//! (compiled in) with `dx = R0 / n`, the smoothing (constant scalar, tensor; fpm correction)
//! and the hourglass control varied here. Standard and Full also refine the scalar run alone
//! beyond the finest scalar/tensor pair (the tensor's step collapses with the kernel aspect
//! ratio, so it cannot follow), to show where the radius of the discretised problem settles.
//!
//! Definitions (the wall is the plane z = 0, the bar axis is z):
//! * `length` = `max z - min z + dx` over all particles: the distance between the outermost
//!   particle centres plus half a lattice spacing at each end (each particle is the centre of a
//!   cell of width dx). This is the length compared with the reference. The bare centre
//!   distance `max z - min z` is reported as `length_centres`.
//! * `radius` = `sqrt(2 sum V r^2 / sum V)` over the particles with `z < min z + dx` (the slab
//!   one spacing thick at the wall; `V = m / rho`, `r = sqrt(x^2 + y^2)`): the footprint's
//!   second-moment radius, which is exactly `R` for a disc of material of radius `R` filling the
//!   slab. This is the radius compared. It averages over the azimuth, as the axisymmetric
//!   references do, and it reads R0 (to the lattice's area error) for the undeformed bar.
//! * `radius_half_slab`: the same over the slab `z < min z + dx/2`, reported to show how much
//!   the compared value depends on the slab. The slab is anchored at the lowest particle.
//! * `radius_max` = `max r + dx/2` over the same particles (outermost centre plus half a
//!   spacing) and `radius_centres` = `max r`: reported beside it. On the square lattice the most
//!   protruding particle of the disc is not on a lattice axis, so `radius_max` overstates the
//!   undeformed bar's radius (3.36 mm for R0 = 3.2 mm at R0/dx = 8) and that bias is stretched
//!   with the foot. All three are reported at t = 0 too, so the lattice's own bias is visible.
//! * `radius x R0/R(t=0)` (`normalised_radius`): the compared radius scaled by its own t = 0
//!   reading, removing the lattice disc's area error; reported, not compared.
//!
//! Pass (`pass_policy`): every tensor run (the method under test) completes; every run has
//! an energy-budget error `|E(t) - E(0)| / KE(0)` below [`ENERGY_TOL`] at every output it
//! reached; at Standard and Full also the validation target for the tensor run: length within
//! [`LENGTH_TARGET`] and radius within [`RADIUS_TARGET`] of the band centres at the finest
//! resolution of the tier, and converged (the larger of the length and radius changes over the
//! last refinement at most [`LAST_CHANGE_TARGET`]). A scalar run (the baseline) that stops on a solver guard is a
//! finding, reported with step, time, particle and cause and counted in
//! `runs_failed_baseline`, as in `impact`: the paper's claim is that scalar smoothing breaks
//! down. The quick tier is a smoke test (a very coarse bar, R0/dx = 2), not the validation.

use std::fmt::Write as _;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::measure::{body_measures, face_radii, BodyAxes};
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::{Scene, SmoothingKind};
use sph_core::solver::Solver;

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{self, ColourMode, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};
use crate::study::Refinement;

mod report;
use report::build_report;

/// Energy-budget error bound (every output of every run).
pub const ENERGY_TOL: f64 = 1e-8;
/// Validation target: relative length error against the band centre.
pub const LENGTH_TARGET: f64 = 0.01;
/// Validation target: relative radius error against the band centre.
pub const RADIUS_TARGET: f64 = 0.03;
/// Convergence target: the larger of the length and radius changes over the last refinement
/// of the tier's ladder (the tensor run).
pub const LAST_CHANGE_TARGET: f64 = 0.01;
/// Hourglass-control coefficient of the hourglass runs.
pub const HOURGLASS_ALPHA: f64 = 0.1;
/// Reference final length band (mm).
pub const LENGTH_BAND_MM: (f64, f64) = (21.42, 21.48);
/// Reference final radius band (mm).
pub const RADIUS_BAND_MM: (f64, f64) = (7.11, 7.29);
/// Band centres (mm).
pub const LENGTH_REF_MM: f64 = 21.45;
/// Band centres (mm).
pub const RADIUS_REF_MM: f64 = 7.20;

const R0: f64 = 3.2e-3;
const L0: f64 = 32.4e-3;
const T_END: f64 = 80e-6;
const CASE: &str = include_str!("../../../cases/taylor-anvil-3d.toml");

/// The check.
pub struct TaylorAnvil;

#[derive(Clone, Copy, Debug)]
struct Job {
    /// `dx = R0 / n`.
    n: usize,
    smoothing: SmoothingKind,
    hourglass: Option<f64>,
}

impl Job {
    fn dx(&self) -> f64 {
        R0 / self.n as f64
    }
    fn variant(&self) -> String {
        let mut s = match self.smoothing {
            SmoothingKind::ConstantScalar => "scalar".to_owned(),
            SmoothingKind::Tensor => "tensor".to_owned(),
            other => other.name().to_owned(),
        };
        if self.hourglass.is_some() {
            s.push_str("_hg");
        }
        s
    }
    /// Tensor smoothing is the method under test; constant scalar smoothing is the baseline
    /// whose breakdown is a finding, not a failure of the check.
    fn is_method(&self) -> bool {
        self.smoothing == SmoothingKind::Tensor
    }
}

/// The check's verdict: at least one run, no tensor (method) run failed, every energy-budget
/// error below [`ENERGY_TOL`], and the validation target met where it is required. Failed
/// scalar (baseline) runs do not enter: they are findings.
fn pass_policy(runs: usize, method_failed: usize, energy_ok: bool, target_ok: bool) -> bool {
    runs > 0 && method_failed == 0 && energy_ok && target_ok
}

/// Geometry of one state (m).
#[derive(Clone, Copy, Debug, Default)]
struct Shape {
    length: f64,
    length_centres: f64,
    /// Second-moment footprint radius (the one compared).
    radius: f64,
    /// The same over a slab half as thick (its sensitivity to the slab).
    radius_half_slab: f64,
    /// Outermost centre at the wall plus dx/2.
    radius_max: f64,
    /// Outermost centre at the wall.
    radius_centres: f64,
}

/// Length and footprint radii of one state (definitions in the module doc), from the
/// measurements a scene run writes to `bodies.csv` (`sph_core::measure`): the bar is body 0,
/// its axis `x = y = 0`.
fn measure(solver: &Solver<3>, dx: f64) -> Shape {
    let axes = BodyAxes {
        centre: vec![[0.0, 0.0]],
        axisymmetric: false,
    };
    let m = &body_measures(solver, &axes, dx)[0];
    let half_slab = face_radii(&solver.state.particles, &axes, &[m.axial_min], 0.5 * dx)[0].1;
    Shape {
        length: m.length + dx,
        length_centres: m.length,
        radius: m.face_radius_equivalent,
        radius_half_slab: half_slab,
        radius_max: m.face_radius_outer + 0.5 * dx,
        radius_centres: m.face_radius_outer,
    }
}

#[derive(Clone, Debug, Default)]
struct Outcome {
    particles: usize,
    steps: u64,
    wall: f64,
    initial: Shape,
    /// (t, shape, energy error) at each output.
    history: Vec<(f64, Shape, f64)>,
    eps_p_max: f64,
    aspect_max: f64,
    dt_min: f64,
    /// Side view: (x, z) in mm and eps_p for |y| < dx.
    side: Vec<(f64, f64)>,
    side_eps: Vec<f64>,
    error: Option<String>,
}

impl Outcome {
    fn completed(&self) -> bool {
        self.error.is_none()
            && self
                .history
                .last()
                .is_some_and(|h| (h.0 - T_END).abs() < 1e-9 * T_END)
    }
    fn final_shape(&self) -> Option<Shape> {
        self.completed()
            .then(|| self.history.last().map(|h| h.1))
            .flatten()
    }
    fn energy_err(&self) -> f64 {
        self.history.iter().map(|h| h.2).fold(0.0, f64::max)
    }
}

fn scene_of(job: &Job) -> Result<Scene, String> {
    let mut s = Scene::from_toml_str(CASE, "taylor-anvil-3d.toml").map_err(|e| e.to_string())?;
    s.discretisation.dx = job.dx();
    s.discretisation.smoothing = job.smoothing;
    s.time.end = T_END;
    s.time.output_every = None;
    s.time.output_times = (1..=8).map(|k| k as f64 * 10e-6).collect();
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

fn run_job(job: &Job) -> Outcome {
    let mut out = Outcome {
        dt_min: f64::INFINITY,
        ..Default::default()
    };
    let start = Instant::now();
    let scene = match scene_of(job) {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(format!("scene: {e}"));
            return out;
        }
    };
    let mut config = solver_config(&scene);
    config.hourglass = job.hourglass;
    let (mut solver, _init) = match build_solver::<3>(&scene, config) {
        Ok(x) => x,
        Err(e) => {
            out.error = Some(format!("setup: {e}"));
            return out;
        }
    };
    solver.discard_last_good();
    out.particles = solver.len();
    let dx = job.dx();
    out.initial = measure(&solver, dx);
    let d0 = solver.diagnostics();
    for t in scene.output_schedule() {
        let mut dt_min = out.dt_min;
        if let Err(e) = solver.advance_to(t, |s| dt_min = dt_min.min(s.dt_last)) {
            out.error = Some(format!("solver: {e}"));
            out.dt_min = dt_min;
            break;
        }
        out.dt_min = dt_min;
        let d = solver.diagnostics();
        let err = EnergyNorm::InitialKinetic.rel_err(&d, &d0);
        out.history.push((t, measure(&solver, dx), err));
        out.eps_p_max = d.eps_p_max;
        out.aspect_max = out.aspect_max.max(d.aspect_max);
    }
    let p = &solver.state.particles;
    for i in 0..p.len() {
        if p.x[i][1].abs() < dx {
            out.side.push((p.x[i][0] * 1e3, p.x[i][2] * 1e3));
            out.side_eps.push(solver.state.eps_p(i));
        }
    }
    out.steps = solver.state.step;
    out.wall = start.elapsed().as_secs_f64();
    out
}

struct Plan {
    ns: Vec<usize>,
    /// Resolutions of the hourglass-control runs (scalar and tensor).
    hg: Vec<usize>,
    /// Finer resolutions run with scalar smoothing only (the tensor's step collapses with the
    /// kernel aspect ratio, so only the scalar can be refined further): where the radius of
    /// the problem settles.
    scalar_only: Vec<usize>,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            ns: vec![2],
            hg: vec![],
            scalar_only: vec![],
        },
        Tier::Standard => Plan {
            ns: vec![2, 3, 4],
            hg: vec![3],
            scalar_only: vec![6],
        },
        Tier::Full => Plan {
            ns: vec![2, 3, 4, 6, 8],
            hg: vec![4, 6],
            scalar_only: vec![12, 16],
        },
    }
}

fn jobs(plan: &Plan) -> Vec<Job> {
    let mut v = Vec::new();
    for &n in &plan.ns {
        for smoothing in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            v.push(Job {
                n,
                smoothing,
                hourglass: None,
            });
        }
    }
    for &n in &plan.hg {
        for smoothing in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            v.push(Job {
                n,
                smoothing,
                hourglass: Some(HOURGLASS_ALPHA),
            });
        }
    }
    for &n in &plan.scalar_only {
        v.push(Job {
            n,
            smoothing: SmoothingKind::ConstantScalar,
            hourglass: None,
        });
    }
    v
}

/// The final radius scaled by the lattice's own reading of the undeformed bar,
/// `R R0 / R(t = 0)`: removes the lattice disc's area error (a few per cent at coarse R0/dx),
/// which the measured R carries from the start.
fn normalised_radius(final_radius: f64, initial_radius: f64) -> f64 {
    if initial_radius > 0.0 {
        final_radius * R0 / initial_radius
    } else {
        f64::NAN
    }
}

impl Check for TaylorAnvil {
    fn name(&self) -> &'static str {
        "taylor_anvil"
    }

    fn description(&self) -> &'static str {
        "Taylor anvil (validation): copper bar 32.4 x 3.2 mm at 227 m/s on a rigid frictionless \
         wall, 3D, to 80 us; final length and mushroom radius against converged FE results \
         (Simo 1992, Zienkiewicz et al. 1998, Foulk et al. 2021), scalar and tensor smoothing, \
         against resolution and run time"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = progress::bar(jobs.len() as u64, "taylor_anvil", ctx.progress);
        let mut runs = Vec::new();
        for job in &jobs {
            pb.set_message(format!("{} R0/dx={}", job.variant(), job.n));
            runs.push((*job, run_job(job)));
            pb.inc(1);
        }
        pb.finish_and_clear();
        build_report(ctx.tier, &plan, &runs)
    }
}

/// Relative error of `x_mm` against the reference `r` (same unit).
fn rel(x_mm: f64, r: f64) -> f64 {
    (x_mm - r) / r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_policy_ignores_scalar_failures_only() {
        assert!(pass_policy(16, 0, true, true));
        assert!(
            !pass_policy(16, 1, true, true),
            "a tensor failure fails the check"
        );
        assert!(
            !pass_policy(16, 0, false, true),
            "an energy-budget error fails the check"
        );
        assert!(
            !pass_policy(16, 0, true, false),
            "a missed validation target fails the check"
        );
        assert!(!pass_policy(0, 0, true, true), "no runs");
    }

    #[test]
    fn tensor_is_the_method_scalar_the_baseline() {
        let mut j = Job {
            n: 4,
            smoothing: SmoothingKind::Tensor,
            hourglass: Some(HOURGLASS_ALPHA),
        };
        assert!(j.is_method());
        j.smoothing = SmoothingKind::ConstantScalar;
        assert!(!j.is_method());
    }

    /// A synthetic outcome: the bar at t = 0 and, if `radius_mm` is given, every output to
    /// 80 us with that final radius (length on the band centre); otherwise a solver failure
    /// after the first output.
    fn outcome(radius_mm: Option<f64>) -> Outcome {
        let shape = |r: f64| Shape {
            length: LENGTH_REF_MM * 1e-3,
            length_centres: LENGTH_REF_MM * 1e-3,
            radius: r,
            radius_half_slab: r,
            radius_max: r,
            radius_centres: r,
        };
        let mut o = Outcome {
            particles: 100,
            steps: 10,
            wall: 1.0,
            initial: shape(R0),
            dt_min: 1e-8,
            ..Default::default()
        };
        match radius_mm {
            Some(r) => {
                for k in 1..=8 {
                    o.history.push((k as f64 * 10e-6, shape(r * 1e-3), 1e-12));
                }
            }
            None => {
                o.history.push((10e-6, shape(R0), 1e-12));
                o.error = Some("solver: step 7, t = 1.5e-5 s, particle 3: lost all neighbours".into());
            }
        }
        o
    }

    #[test]
    fn failed_scalar_only_run_is_a_reported_finding_not_a_failure() {
        let plan = Plan {
            ns: vec![2, 3],
            hg: vec![],
            scalar_only: vec![4, 6],
        };
        let runs: Vec<(Job, Outcome)> = jobs(&plan)
            .into_iter()
            .map(|j| {
                let r = match (j.smoothing, j.n) {
                    (SmoothingKind::Tensor, _) => Some(RADIUS_REF_MM),
                    (_, 2) => Some(7.0),
                    (_, 3) => Some(7.2),
                    (_, 4) => Some(6.6),
                    _ => None,
                };
                (j, outcome(r))
            })
            .collect();
        let rep = build_report(Tier::Standard, &plan, &runs).expect("report");
        assert!(rep.pass, "{}", rep.verdict);
        let m = |k: &str| rep.metrics.get(k).copied();
        assert_eq!(m("runs_failed"), Some(1.0));
        assert_eq!(m("runs_failed_method"), Some(0.0));
        assert_eq!(m("runs_failed_baseline"), Some(1.0));
        assert_eq!(m("scalar_finest_completed_r0_over_dx"), Some(4.0));
        let md = &rep.markdown;
        assert!(md.contains("## Failed runs"), "{md}");
        assert!(md.contains("particle 3: lost all neighbours"), "{md}");
        assert!(md.contains("it is **not converged**"), "{md}");
        assert!(md.contains("breaks down at R0/dx = 6"), "{md}");
        assert!(md.contains("did not complete (solver: step 7"), "{md}");
        assert!(md.contains("| failed: solver: step 7"), "{md}");
        assert!(
            rep.verdict.contains("scalar R0/dx=6, findings"),
            "{}",
            rep.verdict
        );

        // A scalar-only run that completes after a coarser one failed is reported as reached.
        let mut gap = runs.clone();
        for (j, o) in gap.iter_mut().filter(|(j, _)| j.n >= 4) {
            *o = outcome((j.n == 6).then_some(6.9));
        }
        let md = build_report(Tier::Standard, &plan, &gap)
            .expect("report")
            .markdown;
        assert!(md.contains("R0/dx = 6 reaches 6.9 mm"), "{md}");
        assert!(md.contains("R0/dx = 4 did not complete (solver"), "{md}");
        assert!(md.contains("breaks down at R0/dx = 4."), "{md}");

        // The same failure in a tensor run fails the check.
        let mut runs = runs;
        let t = runs
            .iter_mut()
            .find(|(j, _)| j.is_method() && j.n == 2)
            .expect("tensor run");
        t.1 = outcome(None);
        let rep = build_report(Tier::Standard, &plan, &runs).expect("report");
        assert!(!rep.pass, "{}", rep.verdict);
    }

    /// Regression (issue: the verdict rested on one resolution): a tensor ladder whose finest
    /// run lies in the band but still moves by more than 1 % over the last refinement fails;
    /// the same ladder settled within 1 % passes, with its order and estimate reported.
    #[test]
    fn tensor_within_the_band_but_not_converged_fails() {
        let plan = Plan {
            ns: vec![2, 3, 4],
            hg: vec![],
            scalar_only: vec![],
        };
        let ladder = |r: [f64; 3]| -> Vec<(Job, Outcome)> {
            jobs(&plan)
                .into_iter()
                .map(|j| {
                    let k = plan.ns.iter().position(|&n| n == j.n).expect("level");
                    (j, outcome(Some(r[k])))
                })
                .collect()
        };
        // Radius 6.60, 6.90, 7.05 mm: 7.05 is within 3 % of 7.2, the last change 2.1 %.
        let rep = build_report(Tier::Standard, &plan, &ladder([6.6, 6.9, 7.05])).expect("report");
        assert!(!rep.pass, "{}", rep.verdict);
        assert_eq!(rep.metrics.get("validation_band_met").copied(), Some(1.0));
        assert_eq!(rep.metrics.get("tensor_converged").copied(), Some(0.0));
        let change = rep.metrics["tensor_last_refinement_change"];
        assert!((change - 0.15 / 7.05).abs() < 1e-12, "{change}");
        assert!(
            rep.verdict.contains(
                "tensor refinement R0/dx = 3 to 4: length changes 0.00 %, radius 2.13 % (NOT converged"
            ),
            "{}",
            rep.verdict
        );
        // Radius 7.0, 7.15, 7.19 mm: last change 0.56 %, monotone: converged, passes.
        let rep = build_report(Tier::Standard, &plan, &ladder([7.0, 7.15, 7.19])).expect("report");
        assert!(rep.pass, "{}", rep.verdict);
        assert_eq!(rep.metrics.get("tensor_converged").copied(), Some(1.0));
        assert!(rep.metrics.contains_key("tensor_radius_order"));
    }
}
