//! Check `taylor_anvil`: validation against published results. A copper bar (L0 = 32.4 mm,
//! R0 = 3.2 mm) hits a rigid frictionless wall at 227 m/s and is run to 80 us; its final
//! length and mushroom radius are compared with converged finite-element results (Simo 1992,
//! Zienkiewicz et al. 1998, Foulk et al. 2021): length 21.42-21.48 mm, radius 7.11-7.29 mm.
//!
//! Full 3D (the solver has no axisymmetric mode). The scene is `cases/taylor-anvil-3d.toml`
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
//! reached; at Standard and Full also the validation target (length within [`LENGTH_TARGET`]
//! and radius within [`RADIUS_TARGET`] of the band centres) for the tensor run at the finest
//! resolution of the tier. A scalar run (the baseline) that stops on a solver guard is a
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

/// Energy-budget error bound (every output of every run).
pub const ENERGY_TOL: f64 = 1e-8;
/// Validation target: relative length error against the band centre.
pub const LENGTH_TARGET: f64 = 0.01;
/// Validation target: relative radius error against the band centre.
pub const RADIUS_TARGET: f64 = 0.03;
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

fn rel(x_mm: f64, r: f64) -> f64 {
    (x_mm - r) / r
}

fn build_report(tier: Tier, plan: &Plan, runs: &[(Job, Outcome)]) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("taylor_anvil", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let mut md = String::new();
    let c_l = {
        let k: f64 = 117e9 / (3.0 * (1.0 - 2.0 * 0.35));
        let g = 117e9 / (2.0 * 1.35);
        ((k + 4.0 * g / 3.0) / 8930.0).sqrt()
    };
    let _ = writeln!(
        md,
        "Copper bar L0 = 32.4 mm, R0 = 3.2 mm, 227 m/s onto a rigid frictionless wall (penalty \
         wall, `sph_core::contact`), run to 80 us. Material `copper-taylor`: rho0 = 8930, linear \
         EOS K = 130 GPa (E = 117 GPa, nu = 0.35), G = 43.3 GPa, linear hardening Y0 = 400 MPa, \
         H = 100 MPa. Reference (converged FE: Simo 1992, Zienkiewicz et al. 1998, Foulk et al. \
         2021): final length {}-{} mm, final radius at the wall {}-{} mm; errors are against the \
         band centres {LENGTH_REF_MM} and {RADIUS_REF_MM} mm.\n\n\
         **Full 3D**: the solver has no axisymmetric mode, so the resolutions are coarse \
         (R0/dx = {:?} at this tier). Square lattice, h = 1.3 dx, fpm correction, CFL 0.3, \
         bulk viscosity linear 0.5, quadratic 1.0 (q = rho (0.5 c h |div v| + 1.0 h^2 \
         (div v)^2) in compression), compatible energy update. Hourglass control off, and on \
         (alpha = {HOURGLASS_ALPHA}) at R0/dx = {:?}.{}\n\n\
         Nominal step count: c_L = {} m/s, dt = 0.3 x 1.3 dx / (c_L + 227 m/s), so 80 us takes \
         {} steps at R0/dx = 4 with the initial h. Tensor smoothing shrinks h_min in the \
         compressed mushroom (the kernel aspect ratio grows to tens), so its real step is many \
         times smaller (see `steps` and `dt_min` below).\n",
        LENGTH_BAND_MM.0,
        LENGTH_BAND_MM.1,
        RADIUS_BAND_MM.0,
        RADIUS_BAND_MM.1,
        plan.ns,
        plan.hg,
        if plan.scalar_only.is_empty() {
            String::new()
        } else {
            format!(
                " Scalar smoothing alone also at R0/dx = {:?} (the tensor run's cost there is \
                 out of reach: see the steps below).",
                plan.scalar_only
            )
        },
        fmt_num(c_l),
        fmt_num((T_END / (0.3 * 1.3 * (R0 / 4.0) / (c_l + 227.0))).ceil()),
    );
    let _ = writeln!(
        md,
        "The lattice fills floor(L0/dx) layers, so its length at t = 0 is below L0 = {} mm when \
         L0/dx is not whole (R0/dx = 4: 40 layers, 32.0 mm), and the lattice disk's area differs \
         from pi R0^2 by a few per cent: a discretisation bias that the finer runs remove.\n",
        fmt_num(L0 * 1e3)
    );
    md.push_str(
        "**Definitions** (wall at z = 0, axis z). `length` = max z - min z + dx over all \
         particles (outermost centres plus half a spacing at each end; at t = 0 it is the \
         lattice's length, which is below L0 when L0/dx is not whole). `radius` = \
         sqrt(2 sum V r^2 / sum V) over the particles with z < min z + dx (the slab one spacing \
         thick at the wall; V = m / rho, r = sqrt(x^2 + y^2)): the footprint's second-moment \
         radius, which is exactly R for a disc of material of radius R filling the slab and \
         averages over the azimuth as the axisymmetric references do. It is not the outer \
         radius of the contact face itself: it reads low where the rim is thinner than the slab \
         or the foot narrows within it, and high where the rim is thicker. `radius (half slab)`, \
         the same over z < min z + dx/2, shows how much it depends on the slab (see the \
         caveats). `radius x R0/R(t=0)` = the radius scaled by the same measure's reading of \
         the undeformed lattice bar, which removes the lattice disc's area error (a few per \
         cent at coarse R0/dx) that the radius carries from the start; reported beside, not \
         compared. \
         **`length` and `radius` are compared with the reference.** Beside them: `radius_max` = \
         the largest r in the same slab plus dx/2 (outermost centre plus half a spacing; the \
         measure this check compared until 2026-12-13) and `radius_centres` = the largest r. On \
         the square lattice the disc's most protruding particle lies off the lattice axes, so \
         `radius_max` overstates even the undeformed bar (t = 0 column below: up to 14 % at \
         R0/dx = 3, 5 % at R0/dx = 8), and the foot stretches that bias with the material.\n\n",
    );
    let _ = writeln!(
        md,
        "**Pass** = every tensor run (the method under test) completes, and every run has an \
         energy-budget error |E(t) - E(0)| / KE(0) < {ENERGY_TOL:e} at every output it \
         reached{}. A scalar run (the baseline) that stops on a solver guard is a *finding*, not \
         a failure of the check (as in `impact`: the paper's claim is that scalar smoothing \
         breaks down); it is listed under *Failed runs* with step, time, particle and cause, \
         shows \"failed\" in every table and CSV, and is counted in `runs_failed_baseline`.\n",
        if tier == Tier::Quick {
            "; the quick tier (R0/dx = 2) is a smoke test, not the validation: the targets are \
             reported but not required"
        } else {
            "; and the validation target for the tensor run at the finest resolution: length \
             within 1 %, radius within 3 % of the band centres"
        }
    );

    let mut table = Table::new(
        "runs",
        &[
            "variant",
            "R0_over_dx",
            "dx_mm",
            "particles",
            "steps",
            "dt_min_s",
            "wall_s",
            "status",
            "length_t0_mm",
            "radius_t0_mm",
            "radius_max_t0_mm",
            "final_length_mm",
            "final_length_centres_mm",
            "length_rel_err",
            "final_radius_mm",
            "final_radius_half_slab_mm",
            "final_radius_max_mm",
            "final_radius_centres_mm",
            "final_radius_normalised_mm",
            "radius_rel_err",
            "radius_max_rel_err",
            "radius_normalised_rel_err",
            "eps_p_max",
            "aspect_max",
            "energy_err",
        ],
    );
    let mut hist = Table::new(
        "history",
        &[
            "variant",
            "R0_over_dx",
            "t_us",
            "length_mm",
            "radius_mm",
            "radius_half_slab_mm",
            "radius_max_mm",
            "energy_err",
        ],
    );
    let mut rows = Vec::new();
    let mut e_max = 0.0f64;
    let mut failed = Vec::new();
    for (job, o) in runs {
        let fs = o.final_shape();
        let scaled = |s: &Shape| normalised_radius(s.radius, o.initial.radius) * 1e3;
        let num = |f: &dyn Fn(&Shape) -> f64| -> Cell {
            fs.map_or(
                Cell::Failed(o.error.clone().unwrap_or_else(|| "incomplete".into())),
                |s| Cell::Num(f(&s)),
            )
        };
        let status = match &o.error {
            None if o.completed() => "ok".to_owned(),
            None => "failed: incomplete".to_owned(),
            Some(e) => format!("failed: {e}"),
        };
        if !o.completed() {
            failed.push((*job, o.error.clone().unwrap_or_else(|| "incomplete".into())));
        }
        e_max = e_max.max(o.energy_err());
        table.push(vec![
            job.variant().into(),
            job.n.into(),
            (job.dx() * 1e3).into(),
            o.particles.into(),
            o.steps.into(),
            if o.dt_min.is_finite() {
                o.dt_min.into()
            } else {
                Cell::Failed("no step".into())
            },
            o.wall.into(),
            status.clone().into(),
            (o.initial.length * 1e3).into(),
            (o.initial.radius * 1e3).into(),
            (o.initial.radius_max * 1e3).into(),
            num(&|s| s.length * 1e3),
            num(&|s| s.length_centres * 1e3),
            num(&|s| rel(s.length * 1e3, LENGTH_REF_MM)),
            num(&|s| s.radius * 1e3),
            num(&|s| s.radius_half_slab * 1e3),
            num(&|s| s.radius_max * 1e3),
            num(&|s| s.radius_centres * 1e3),
            num(&scaled),
            num(&|s| rel(s.radius * 1e3, RADIUS_REF_MM)),
            num(&|s| rel(s.radius_max * 1e3, RADIUS_REF_MM)),
            num(&|s| rel(scaled(s), RADIUS_REF_MM)),
            o.eps_p_max.into(),
            o.aspect_max.into(),
            o.energy_err().into(),
        ]);
        for (t, s, e) in &o.history {
            hist.push(vec![
                job.variant().into(),
                job.n.into(),
                (t * 1e6).into(),
                (s.length * 1e3).into(),
                (s.radius * 1e3).into(),
                (s.radius_half_slab * 1e3).into(),
                (s.radius_max * 1e3).into(),
                (*e).into(),
            ]);
        }
        let f = |g: &dyn Fn(&Shape) -> f64| fs.map_or("failed".to_owned(), |s| fmt_num(g(&s)));
        rows.push(vec![
            job.variant(),
            job.n.to_string(),
            o.particles.to_string(),
            o.steps.to_string(),
            fmt_num(o.wall),
            format!(
                "{} / {} / {}",
                fmt_num(o.initial.length * 1e3),
                fmt_num(o.initial.radius * 1e3),
                fmt_num(o.initial.radius_max * 1e3)
            ),
            f(&|s| s.length * 1e3),
            f(&|s| 100.0 * rel(s.length * 1e3, LENGTH_REF_MM)),
            f(&|s| s.radius * 1e3),
            f(&|s| 100.0 * rel(s.radius * 1e3, RADIUS_REF_MM)),
            f(&|s| s.radius_half_slab * 1e3),
            f(&|s| s.radius_max * 1e3),
            f(&|s| 100.0 * rel(s.radius_max * 1e3, RADIUS_REF_MM)),
            f(&|s| s.radius_centres * 1e3),
            f(&scaled),
            f(&|s| 100.0 * rel(scaled(s), RADIUS_REF_MM)),
            fmt_num(o.eps_p_max),
            fmt_num(o.aspect_max),
            fmt_num(o.energy_err()),
            status,
        ]);
    }
    md.push_str("## Runs\n\n");
    md.push_str(&md_table(
        &[
            "variant",
            "R0/dx",
            "particles",
            "steps",
            "wall s",
            "t=0 length / radius / radius_max mm",
            "final length mm",
            "length err %",
            "final radius mm",
            "radius err %",
            "radius (half slab) mm",
            "radius_max mm",
            "radius_max err %",
            "radius_centres mm",
            "radius x R0/R(t=0) mm",
            "its err %",
            "eps_p max",
            "aspect max",
            "energy err",
            "status",
        ],
        &rows,
    ));
    md.push('\n');

    let runs_method = runs.iter().filter(|(j, _)| j.is_method()).count();
    let runs_baseline = runs.len() - runs_method;
    let method_failed: Vec<&(Job, String)> = failed.iter().filter(|(j, _)| j.is_method()).collect();
    let baseline_failed: Vec<&(Job, String)> = failed.iter().filter(|(j, _)| !j.is_method()).collect();
    md.push_str("## Failed runs\n\n");
    if failed.is_empty() {
        md.push_str("None: every run reached t = 80 us.\n\n");
    } else {
        let frows: Vec<Vec<String>> = failed
            .iter()
            .map(|(j, st)| {
                vec![
                    j.variant(),
                    j.n.to_string(),
                    if j.is_method() {
                        "method"
                    } else {
                        "baseline (finding)"
                    }
                    .to_owned(),
                    format!("failed: {st}"),
                ]
            })
            .collect();
        md.push_str(&md_table(&["variant", "R0/dx", "role", "status"], &frows));
        let _ = writeln!(
            md,
            "\n{} of {} tensor runs failed (each fails the check), {} of {} scalar runs failed \
             (findings).\n",
            method_failed.len(),
            runs_method,
            baseline_failed.len(),
            runs_baseline
        );
    }

    // Headline metrics: finest completed main run per variant.
    let finest = plan.ns.iter().copied().max().unwrap_or(0);
    let mut target_lines = Vec::new();
    let mut target_met = false;
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        let Some((job, o)) = runs
            .iter()
            .find(|(j, _)| j.n == finest && j.smoothing == sm && j.hourglass.is_none())
        else {
            continue;
        };
        let key = job.variant();
        rep.metric(format!("{key}_energy_err"), o.energy_err());
        rep.metric(format!("{key}_wall_s"), o.wall);
        if let Some(s) = o.final_shape() {
            let (l, r) = (s.length * 1e3, s.radius * 1e3);
            let (el, er) = (rel(l, LENGTH_REF_MM), rel(r, RADIUS_REF_MM));
            rep.metric(format!("{key}_final_length_mm"), l);
            rep.metric(format!("{key}_final_radius_mm"), r);
            rep.metric(
                format!("{key}_final_radius_half_slab_mm"),
                s.radius_half_slab * 1e3,
            );
            rep.metric(format!("{key}_final_radius_max_mm"), s.radius_max * 1e3);
            rep.metric(format!("{key}_final_radius_centres_mm"), s.radius_centres * 1e3);
            rep.metric(
                format!("{key}_final_radius_normalised_mm"),
                normalised_radius(s.radius, o.initial.radius) * 1e3,
            );
            rep.metric(format!("{key}_length_rel_err"), el);
            rep.metric(format!("{key}_radius_rel_err"), er);
            let met = el.abs() <= LENGTH_TARGET && er.abs() <= RADIUS_TARGET;
            if sm == SmoothingKind::Tensor {
                target_met = met;
            }
            target_lines.push(format!(
                "{key} (R0/dx = {finest}): length {} mm ({:+.1} %), radius {} mm ({:+.1} %): \
                 target {} (radius_max {} mm, {:+.1} %)",
                fmt_num(l),
                100.0 * el,
                fmt_num(r),
                100.0 * er,
                if met { "met" } else { "NOT met" },
                fmt_num(s.radius_max * 1e3),
                100.0 * rel(s.radius_max * 1e3, RADIUS_REF_MM)
            ));
        } else {
            target_lines.push(format!("{key} (R0/dx = {finest}): run failed"));
        }
    }
    // The scalar alone is refined beyond the finest pair: its target at the finest resolution
    // it completes (reported; the check's target is the tensor's).
    if let Some((j, s)) = runs
        .iter()
        .filter(|(j, _)| {
            j.n > finest && j.smoothing == SmoothingKind::ConstantScalar && j.hourglass.is_none()
        })
        .filter_map(|(j, o)| o.final_shape().map(|s| (j, s)))
        .max_by_key(|(j, _)| j.n)
    {
        let (l, r) = (s.length * 1e3, s.radius * 1e3);
        let (el, er) = (rel(l, LENGTH_REF_MM), rel(r, RADIUS_REF_MM));
        let met = el.abs() <= LENGTH_TARGET && er.abs() <= RADIUS_TARGET;
        rep.metric("scalar_finest_completed_r0_over_dx", j.n as f64);
        target_lines.push(format!(
            "scalar, finest completed scalar-only run (R0/dx = {}): length {} mm ({:+.1} %), \
             radius {} mm ({:+.1} %): target {} (reported, not required)",
            j.n,
            fmt_num(l),
            100.0 * el,
            fmt_num(r),
            100.0 * er,
            if met { "met" } else { "NOT met" },
        ));
    }
    rep.metric("runs_total", runs.len() as f64);
    rep.metric("runs_failed", failed.len() as f64);
    rep.metric("runs_failed_method", method_failed.len() as f64);
    rep.metric("runs_failed_baseline", baseline_failed.len() as f64);
    rep.metric("runs_baseline", runs_baseline as f64);
    rep.metric("energy_err_max", e_max);
    rep.metric("validation_target_met", if target_met { 1.0 } else { 0.0 });
    rep.metric("finest_r0_over_dx", finest as f64);

    md.push_str("## Validation target\n\n");
    for l in &target_lines {
        let _ = writeln!(md, "* {l}");
    }
    let _ = writeln!(
        md,
        "\nTarget (at the finest resolution run): length within {} %, radius within {} % of the \
         band centres. {}\n",
        100.0 * LENGTH_TARGET,
        100.0 * RADIUS_TARGET,
        if target_met {
            "The tensor run meets it."
        } else {
            "The tensor run does **not** meet it at the resolutions run here."
        }
    );

    // Caveats: how much of the agreement the resolution can support.
    {
        let final_r = |n: usize, sm: SmoothingKind, hg: bool| {
            runs.iter()
                .find(|(j, _)| j.n == n && j.smoothing == sm && j.hourglass.is_some() == hg)
                .and_then(|(_, o)| o.final_shape())
                .map(|s| s.radius * 1e3)
        };
        let mut ns = plan.ns.clone();
        ns.sort_unstable();
        md.push_str("**Caveats.** ");
        let _ = write!(
            md,
            "At R0/dx = {finest} the outermost-particle estimates (`radius_centres`, \
             `radius_max`) differ by dx/2 = {} mm ({} % of the reference radius). ",
            fmt_num(0.5 * R0 / finest.max(1) as f64 * 1e3),
            fmt_num(50.0 * R0 / finest.max(1) as f64 * 1e3 / RADIUS_REF_MM)
        );
        // What the choice of measure does to the verdict, and the slab's influence.
        for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            let Some((o, s)) = runs
                .iter()
                .find(|(j, _)| j.n == finest && j.smoothing == sm && j.hourglass.is_none())
                .and_then(|(_, o)| o.final_shape().map(|s| (o, s)))
            else {
                continue;
            };
            let name = if sm == SmoothingKind::Tensor {
                "tensor"
            } else {
                "scalar"
            };
            let (er, em, eh, en) = (
                rel(s.radius * 1e3, RADIUS_REF_MM),
                rel(s.radius_max * 1e3, RADIUS_REF_MM),
                rel(s.radius_half_slab * 1e3, RADIUS_REF_MM),
                rel(normalised_radius(s.radius, o.initial.radius) * 1e3, RADIUS_REF_MM),
            );
            let verdict = |e: f64| {
                if e.abs() <= RADIUS_TARGET {
                    "met"
                } else {
                    "not met"
                }
            };
            let _ = write!(
                md,
                "The {name} radius target at R0/dx = {finest} is {} with the compared \
                 second-moment radius ({:+.1} %), {} with `radius_max` ({:+.1} %, the measure \
                 compared until 2026-12-13), {} with the half slab ({:+.1} %) and {} with the \
                 radius scaled by its t = 0 reading ({:+.1} %). ",
                verdict(er),
                100.0 * er,
                verdict(em),
                100.0 * em,
                verdict(eh),
                100.0 * eh,
                verdict(en),
                100.0 * en
            );
        }
        // Change of the radius over the last refinement of the scalar/tensor pair, as a
        // fraction of the reference: (coarser n, finer n, change).
        let last_change = |sm: SmoothingKind| -> Option<(usize, usize, f64)> {
            let [.., a, b] = ns[..] else { return None };
            let (ra, rb) = (final_r(a, sm, false)?, final_r(b, sm, false)?);
            Some((a, b, (rb - ra) / RADIUS_REF_MM))
        };
        for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            if let Some((a, b, d)) = last_change(sm) {
                let _ = write!(
                    md,
                    "{} radius changes by {} % from R0/dx = {a} to {b}. ",
                    if sm == SmoothingKind::Tensor {
                        "The tensor"
                    } else {
                        "The scalar"
                    },
                    fmt_num(100.0 * d)
                );
            }
        }
        // The scalar-only refinement beyond the finest pair.
        let mut sn: Vec<usize> = plan.scalar_only.iter().copied().filter(|&n| n > finest).collect();
        sn.sort_unstable();
        let mut prev = finest;
        for &n in &sn {
            match (
                final_r(prev, SmoothingKind::ConstantScalar, false),
                final_r(n, SmoothingKind::ConstantScalar, false),
            ) {
                (Some(ra), Some(rb)) => {
                    let e = rel(rb, RADIUS_REF_MM);
                    rep.metric(format!("scalar_r{n}_final_radius_mm"), rb);
                    let _ = write!(
                        md,
                        "Refined further with scalar smoothing alone, the scalar radius changes by \
                         {} % from R0/dx = {prev} to {n}, to {} mm ({:+.1} %, target {}). ",
                        fmt_num(100.0 * (rb - ra) / RADIUS_REF_MM),
                        fmt_num(rb),
                        100.0 * e,
                        if e.abs() <= RADIUS_TARGET {
                            "met"
                        } else {
                            "not met"
                        }
                    );
                }
                (None, Some(rb)) => {
                    rep.metric(format!("scalar_r{n}_final_radius_mm"), rb);
                    let _ = write!(
                        md,
                        "The scalar-only run at R0/dx = {n} reaches {} mm ({:+.1} %; the run at \
                         R0/dx = {prev} did not complete). ",
                        fmt_num(rb),
                        100.0 * rel(rb, RADIUS_REF_MM)
                    );
                }
                (_, None) => {
                    // Every incomplete run is in `failed`, with its cause.
                    let cause = failed
                        .iter()
                        .find(|(j, _)| j.n == n && !j.is_method() && j.hourglass.is_none())
                        .map_or("incomplete", |(_, c)| c.as_str());
                    let _ = write!(
                        md,
                        "The scalar-only run at R0/dx = {n} did not complete ({cause}; a \
                         finding, see *Failed runs*). "
                    );
                }
            }
            prev = n;
        }
        // Whether the scalar radius settles over all its completed resolutions (main and
        // scalar-only): settled here means it moved by less than 1 % of the reference over
        // its last completed refinement.
        {
            let mut all: Vec<usize> = plan.ns.iter().chain(&plan.scalar_only).copied().collect();
            all.sort_unstable();
            all.dedup();
            let done: Vec<(usize, f64)> = all
                .iter()
                .filter_map(|&n| final_r(n, SmoothingKind::ConstantScalar, false).map(|r| (n, r)))
                .collect();
            let broke: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&n| done.iter().all(|d| d.0 != n))
                .collect();
            if let [.., (na, ra), (nb, rb)] = done[..] {
                let d = (rb - ra) / RADIUS_REF_MM;
                let _ = write!(
                    md,
                    "The scalar radius at R0/dx = {}: {} mm; {} ({} % over its last completed \
                     refinement, R0/dx = {na} to {nb}){}. ",
                    done.iter()
                        .map(|d| d.0.to_string())
                        .collect::<Vec<_>>()
                        .join(", "),
                    done.iter().map(|d| fmt_num(d.1)).collect::<Vec<_>>().join(", "),
                    if d.abs() < 0.01 {
                        "it has settled"
                    } else {
                        "it is **not converged**"
                    },
                    fmt_num(100.0 * d),
                    if broke.is_empty() {
                        String::new()
                    } else {
                        format!(
                            ", and the scalar run breaks down at R0/dx = {}",
                            broke.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
                        )
                    }
                );
            }
        }
        for &n in &plan.hg {
            for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
                if let (Some(r0), Some(r1)) = (final_r(n, sm, false), final_r(n, sm, true)) {
                    let _ = write!(
                        md,
                        "Hourglass control (alpha = {HOURGLASS_ALPHA}) changes the {} radius at \
                         R0/dx = {n} by {} %. ",
                        if sm == SmoothingKind::Tensor {
                            "tensor"
                        } else {
                            "scalar"
                        },
                        fmt_num(100.0 * (r1 - r0) / RADIUS_REF_MM)
                    );
                }
            }
        }
        // Converged here means: the tensor radius moved by less than 1 % of the reference over
        // its last refinement.
        md.push_str(
            match last_change(SmoothingKind::Tensor).map(|(_, _, d)| d.abs()) {
                Some(d) if d < 0.01 => {
                    "The tensor radius moved by less than 1 % over its last refinement; the length is \
                 less sensitive to resolution than the radius.\n\n"
                }
                _ => {
                    "The tensor radius is not converged at the resolutions it can afford (it moved by \
                 1 % or more over its last refinement): a \
                 target met here is agreement at the finest affordable resolution, not a \
                 converged validation; the length is less sensitive (the lattice's own t = 0 \
                 length is 1.2 % short of L0 at R0/dx = 3 and 4).\n\n"
                }
            },
        );
    }

    // Plots against dx and run time.
    let series = |g: &dyn Fn(&Shape) -> f64, xf: &dyn Fn(&Job, &Outcome) -> f64| -> Vec<Series> {
        let mut out = Vec::new();
        for (sm, hg) in [
            (SmoothingKind::ConstantScalar, false),
            (SmoothingKind::Tensor, false),
            (SmoothingKind::ConstantScalar, true),
            (SmoothingKind::Tensor, true),
        ] {
            let pts: Vec<(f64, f64)> = runs
                .iter()
                .filter(|(j, _)| j.smoothing == sm && j.hourglass.is_some() == hg)
                .filter_map(|(j, o)| o.final_shape().map(|s| (xf(j, o), g(&s))))
                .collect();
            if !pts.is_empty() {
                let label = runs
                    .iter()
                    .find(|(j, _)| j.smoothing == sm && j.hourglass.is_some() == hg)
                    .map_or(String::new(), |(j, _)| j.variant());
                out.push(Series::new(label, pts));
            }
        }
        out
    };
    let dx_of = |j: &Job, _: &Outcome| j.dx() * 1e3;
    let wall_of = |_: &Job, o: &Outcome| o.wall;
    let dxs: Vec<f64> = plan
        .ns
        .iter()
        .chain(&plan.scalar_only)
        .map(|&n| R0 / n as f64 * 1e3)
        .collect();
    let (dlo, dhi) = (
        dxs.iter().copied().fold(f64::INFINITY, f64::min),
        dxs.iter().copied().fold(0.0, f64::max),
    );
    let walls: Vec<f64> = runs.iter().map(|(_, o)| o.wall).filter(|w| *w > 0.0).collect();
    let (wlo, whi) = (
        walls.iter().copied().fold(f64::INFINITY, f64::min).min(1e9),
        walls.iter().copied().fold(0.0, f64::max).max(1e-9),
    );
    for (what, g, band, xlabel, xf, lo, hi) in [
        (
            "length",
            (|s: &Shape| s.length * 1e3) as fn(&Shape) -> f64,
            LENGTH_BAND_MM,
            "dx (mm)",
            &dx_of as &dyn Fn(&Job, &Outcome) -> f64,
            dlo,
            dhi,
        ),
        (
            "radius",
            |s: &Shape| s.radius * 1e3,
            RADIUS_BAND_MM,
            "dx (mm)",
            &dx_of,
            dlo,
            dhi,
        ),
        (
            "length",
            |s: &Shape| s.length * 1e3,
            LENGTH_BAND_MM,
            "wall time (s)",
            &wall_of,
            wlo,
            whi,
        ),
        (
            "radius",
            |s: &Shape| s.radius * 1e3,
            RADIUS_BAND_MM,
            "wall time (s)",
            &wall_of,
            wlo,
            whi,
        ),
    ] {
        let mut s = series(&g, xf);
        s.push(Series::reference(
            "reference band low",
            vec![(lo, band.0), (hi, band.0)],
        ));
        s.push(Series::reference(
            "reference band high",
            vec![(lo, band.1), (hi, band.1)],
        ));
        let suffix = if xlabel.starts_with("dx") { "dx" } else { "wall" };
        let name = format!("{what}_vs_{suffix}");
        let svg = plot::linear(
            &format!("final {what} (mm) against {xlabel}, reference band"),
            xlabel,
            &format!("final {what} (mm)"),
            &s,
        )?;
        rep.plot(name, svg);
    }

    // Final shape, scalar beside tensor, at the finest resolution where both completed (a
    // failed run's particles are the state it stopped in, not t = 80 us).
    let pair_at = |n: usize| {
        let find = |sm: SmoothingKind| {
            runs.iter()
                .find(|(j, o)| j.n == n && j.smoothing == sm && j.hourglass.is_none() && o.completed())
        };
        find(SmoothingKind::ConstantScalar).zip(find(SmoothingKind::Tensor))
    };
    let mut both: Vec<usize> = runs.iter().map(|(j, _)| j.n).collect();
    both.sort_unstable();
    both.dedup();
    let shown = both.into_iter().rev().find_map(|n| pair_at(n).map(|p| (n, p)));
    if let Some((n_shown, ((ja, a), (_, b)))) = shown {
        if !a.side.is_empty() && !b.side.is_empty() {
            let hi = a
                .side_eps
                .iter()
                .chain(&b.side_eps)
                .copied()
                .fold(0.0f64, f64::max)
                .max(1e-6);
            let mode = ColourMode::Continuous { min: 0.0, max: hi };
            let (w, h) = (420u32, 560u32);
            let scale = (f64::from(h) * 0.8 / 25.0).min(f64::from(w) * 0.8 / 18.0);
            let rad = (0.45 * ja.dx() * 1e3 * scale).round().max(1.0) as u32;
            let frame = plot::ParticleFrame {
                title: "x-z side view (|y| < dx), eq. plastic strain",
                axes: ["x (mm)", "z (mm)"],
                size_px: (w, h),
                marker_radius_px: rad,
            };
            let pa = plot::scatter_particles(&frame, &a.side, &a.side_eps, mode);
            let pb = plot::scatter_particles(&frame, &b.side, &b.side_eps, mode);
            rep.plot(
                "final_shape",
                plot::side_by_side(
                    &pa,
                    &pb,
                    &format!("scalar h, t = 80 us, R0/dx = {n_shown}"),
                    &format!("tensor h, t = 80 us, R0/dx = {n_shown}"),
                ),
            );
        }
    }
    md.push_str("## Figures\n\n");
    for name in [
        "length_vs_dx",
        "radius_vs_dx",
        "length_vs_wall",
        "radius_vs_wall",
        "final_shape",
    ] {
        if rep.plots.iter().any(|p| p.name == name) {
            let _ = writeln!(md, "![{name}]({name}.svg)\n");
        }
    }
    md.push_str(
        "Tables: `runs.csv` (one row per run; a failed run is a row marked failed), \
         `history.csv` (length and radius every 10 us).\n",
    );
    rep.md(md);
    rep.table(table);
    rep.table(hist);

    let energy_ok = e_max < ENERGY_TOL;
    let validation_needed = tier != Tier::Quick;
    let pass = pass_policy(
        runs.len(),
        method_failed.len(),
        energy_ok,
        !validation_needed || target_met,
    );
    let list = |v: &[&(Job, String)]| {
        v.iter()
            .map(|(j, _)| format!("{} R0/dx={}", j.variant(), j.n))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let verdict = format!(
        "{} of {} runs completed (tensor runs failed: {}{}; scalar runs failed: {}{}), energy \
         error max {}{}; {}{}",
        runs.len() - failed.len(),
        runs.len(),
        method_failed.len(),
        if method_failed.is_empty() {
            String::new()
        } else {
            format!(" ({})", list(&method_failed))
        },
        baseline_failed.len(),
        if baseline_failed.is_empty() {
            String::new()
        } else {
            format!(" ({}, findings)", list(&baseline_failed))
        },
        fmt_num(e_max),
        if energy_ok { "" } else { " (above tolerance)" },
        target_lines.join("; "),
        if validation_needed {
            ""
        } else {
            " (quick tier: smoke test, target not required)"
        }
    );
    rep.verdict(pass, verdict);
    if !validation_needed {
        rep.smoke_test();
    }
    Ok(rep)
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
}
