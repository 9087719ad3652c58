//! Check `taylor_rz`: the Taylor anvil converged in the axisymmetric geometry (METHOD.md §16),
//! the geometry the problem has. A copper bar (L0 = 32.4 mm, R0 = 3.2 mm) hits a rigid
//! frictionless wall at 227 m/s and is run to 80 us; the final length and mushroom radius are
//! refined to convergence (dx halved each level), extrapolated (observed order, Richardson)
//! and compared with converged finite-element results (Simo 1992, Zienkiewicz et al. 1998,
//! Foulk et al. 2021): length 21.42-21.48 mm, radius 7.11-7.29 mm. The 3D runs of
//! `taylor_anvil` at the same dx are the cross-check.
//!
//! The stabilisation study ([`Stab`], METHOD.md §10.4): the constant-scalar runs at
//! `Plan::stabilised` are repeated with hourglass control over the initial configuration and
//! with its reference renewed; the renewed control must change length, radius and peak
//! plastic strain by at most [`STAB_BOUNDS`] at the finest of them (required at Standard and
//! Full), the fixed one is reported.
//!
//! The check is a declarative study: [`plan`] lists the jobs per tier, [`run_job`] gives one
//! typed [`Row`] per job, `criteria` judges the rows (required criteria decide the verdict,
//! findings are reported), and the report is generated from the rows.
//!
//! Scene `cases/taylor-anvil-rz.toml` (compiled in) with `dx = R0 / n`; at `n = 8, 16, 32, 64`
//! the lattice fills the bar's length (`L0 / dx = 81 n / 8`) and radius exactly, so mass and
//! kinetic energy are the bar's own (METHOD.md §16.1); at `n = 4` the bar is 40 layers
//! (32.0 mm, as in 3D). Definitions (wall at z = 0): `length` = `max z - min z + dx`;
//! `radius` = `max r + dx/2` over all particles: the mushroom's largest radius (R0 exactly for
//! the undeformed bar). It lies at the wall or within about 0.4 mm of it: with the
//! frictionless wall the rim of the contact face lifts slightly, so the radius of the lowest
//! layer alone is not monotone in dx (6.7 mm at R0/dx = 32 against 7.1 mm one layer up);
//! `radius_moment` =
//! `sqrt(2 sum V r^2 / sum V)` over the slab `z < min z + dx` (the 3D check's definition; in
//! RZ the per-radian volume weights each ring by its circumference, as the 3D volumes do; the
//! RZ-against-3D radius criterion compares it, as the one definition both geometries compute
//! alike); `radius_face` = the outermost centre of that slab plus dx/2 (the radius at the
//! wall itself, reported with its own refinement) and `lip_height` = the height of the
//! outermost particle above the lowest one (how far the widest point sits above the foot).

use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::measure::{body_measures, BodyAxes};
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::{Scene, SmoothingKind};
use sph_core::smoothing::AnisotropyLimiter;
use sph_core::solver::{Geometry, Solver};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::checks::taylor_anvil::{LENGTH_BAND_MM, LENGTH_REF_MM, RADIUS_BAND_MM, RADIUS_REF_MM};
use crate::format::{fmt_num, md_table};
use crate::plot::{self, Series};
use crate::study::{all_required_met, unmet_required, Criterion, Refinement, Weight};

mod report;
use report::report;

/// Energy-budget error bound `|E - E0| / K0` of every RZ run (round-off).
pub const ENERGY_TOL: f64 = 1e-12;
/// Validation target: extrapolated length within this of the band centre.
pub const LENGTH_TARGET: f64 = 0.01;
/// Validation target: extrapolated radius within this of the band centre.
pub const RADIUS_TARGET: f64 = 0.03;
/// Convergence target: change over the last refinement (length and radius).
pub const LAST_CHANGE_TARGET: f64 = 0.01;
/// RZ against 3D at the same dx: largest relative difference of length and of radius.
pub const RZ_VS_3D_TOL: f64 = 0.03;
/// Aspect-ratio cap of the limited tensor runs.
pub const LIMITED_ASPECT: f64 = 4.0;

const R0: f64 = 3.2e-3;
const T_END: f64 = 80e-6;
const CASE_RZ: &str = include_str!("../../../cases/taylor-anvil-rz.toml");
const CASE_3D: &str = include_str!("../../../cases/taylor-anvil-3d.toml");

/// The check.
pub struct TaylorRz;

/// Geometry of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geom {
    /// Axisymmetric.
    Rz,
    /// Full 3D (the cross-check).
    ThreeD,
}

/// Hourglass stabilisation of a run (METHOD.md §10).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Stab {
    /// None (the refinement runs).
    #[default]
    Off,
    /// Hourglass control over the initial configuration, `alpha` = [`STAB_ALPHA`].
    Fixed,
    /// The same with the reference renewed at Green strain [`STAB_RESET_STRAIN`] (§10.4).
    Renewed,
}

impl Stab {
    /// Name in tables and metrics.
    pub fn name(self) -> &'static str {
        match self {
            Stab::Off => "off",
            Stab::Fixed => "hourglass",
            Stab::Renewed => "hourglass_renewed",
        }
    }
}

/// Hourglass-control coefficient of the stabilisation study.
pub const STAB_ALPHA: f64 = 0.1;
/// Reset strain of the renewed-reference runs.
pub const STAB_RESET_STRAIN: f64 = 0.05;
/// Bounds on the change the stabilisation may make (issue: length, radius, peak plastic
/// strain), against the unstabilised run at the same resolution.
pub const STAB_BOUNDS: (f64, f64, f64) = (0.01, 0.02, 0.05);

/// One run: geometry, smoothing, `dx = R0 / n`, stabilisation.
#[derive(Clone, Copy, Debug)]
pub struct Job {
    /// Geometry.
    pub geom: Geom,
    /// Smoothing model.
    pub smoothing: SmoothingKind,
    /// `R0 / dx`.
    pub n: usize,
    /// Stabilisation (off in the refinement and cross-check runs).
    pub stab: Stab,
}

impl Job {
    fn dx(&self) -> f64 {
        R0 / self.n as f64
    }
    fn model(&self) -> String {
        match self.stab {
            Stab::Off => self.smoothing.name().to_string(),
            st => format!("{} + {}", self.smoothing.name(), st.name()),
        }
    }
    /// Rough cost (particle-steps): particles ~ n^2 (RZ) or n^3 (3D), steps ~ n, and the
    /// tensor's collapsing step.
    fn cost(&self) -> f64 {
        let n = self.n as f64;
        let g = match self.geom {
            Geom::Rz => n * n * n,
            Geom::ThreeD => 12.0 * n * n * n * n,
        };
        g * match self.smoothing {
            SmoothingKind::Tensor => 15.0,
            SmoothingKind::TensorLimited => 3.0,
            _ => 1.0,
        } * if self.stab == Stab::Off { 1.0 } else { 2.0 }
    }
}

/// The result of one job.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time (s, one thread).
    pub wall: f64,
    /// Final length (m).
    pub length: f64,
    /// Final mushroom radius (m).
    pub radius: f64,
    /// Final second-moment radius (m).
    pub radius_moment: f64,
    /// Final radius of the face: the outermost centre within dx of the lowest particle, plus
    /// dx/2 (m); the analogue of the reference's radius at the wall, reported beside `radius`.
    pub radius_face: f64,
    /// Height of the widest point above the foot: the axial coordinate of the outermost
    /// particle minus the lowest one (m); a lip lifted off the wall shows as a few dx.
    pub lip_height: f64,
    /// Largest `|E - E0| / K0` over the outputs.
    pub energy_err: f64,
    /// Smallest time step.
    pub dt_min: f64,
    /// Largest kernel aspect ratio.
    pub aspect_max: f64,
    /// Largest equivalent plastic strain.
    pub eps_p_max: f64,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
}

/// The jobs of a tier: RZ refinement per smoothing model, and the 3D cross-check pairs.
pub struct Plan {
    /// `(smoothing, R0/dx levels)` of the RZ runs, each level twice as fine.
    pub rz: Vec<(SmoothingKind, Vec<usize>)>,
    /// Resolutions of the constant-scalar RZ-against-3D pairs.
    pub cross_3d: Vec<usize>,
    /// The validation (extrapolated target) is required at this tier; at Quick the check is
    /// a smoke test (energy and completion only).
    pub validate: bool,
    /// Constant-scalar RZ resolutions run again with each stabilisation ([`Stab`]): what it
    /// changes against the unstabilised run at the same dx.
    pub stabilised: Vec<usize>,
}

/// The plan of a tier.
pub fn plan(tier: Tier) -> Plan {
    use SmoothingKind::*;
    match tier {
        Tier::Quick => Plan {
            rz: vec![(ConstantScalar, vec![4, 8])],
            cross_3d: vec![],
            validate: false,
            stabilised: vec![4],
        },
        Tier::Standard => Plan {
            rz: vec![(ConstantScalar, vec![8, 16, 32]), (Tensor, vec![8])],
            cross_3d: vec![4],
            validate: true,
            stabilised: vec![8, 16],
        },
        Tier::Full => Plan {
            rz: vec![
                (ConstantScalar, vec![8, 16, 32, 64]),
                (TensorLimited, vec![8, 16, 32]),
                (Tensor, vec![8, 16]),
            ],
            cross_3d: vec![4, 8],
            validate: true,
            stabilised: vec![8, 16, 32],
        },
    }
}

fn jobs(plan: &Plan) -> Vec<Job> {
    let mut v = Vec::new();
    for (smoothing, ns) in &plan.rz {
        for &n in ns {
            v.push(Job {
                geom: Geom::Rz,
                smoothing: *smoothing,
                n,
                stab: Stab::Off,
            });
        }
    }
    for &n in &plan.cross_3d {
        for geom in [Geom::Rz, Geom::ThreeD] {
            let job = Job {
                geom,
                smoothing: SmoothingKind::ConstantScalar,
                n,
                stab: Stab::Off,
            };
            if !v.iter().any(|j: &Job| {
                j.geom == geom && j.n == n && j.smoothing == job.smoothing && j.stab == Stab::Off
            }) {
                v.push(job);
            }
        }
    }
    for &n in &plan.stabilised {
        for stab in [Stab::Fixed, Stab::Renewed] {
            v.push(Job {
                geom: Geom::Rz,
                smoothing: SmoothingKind::ConstantScalar,
                n,
                stab,
            });
        }
        // The unstabilised run to compare with, if the refinement does not hold it.
        if !v.iter().any(|j| {
            j.geom == Geom::Rz
                && j.n == n
                && j.smoothing == SmoothingKind::ConstantScalar
                && j.stab == Stab::Off
        }) {
            v.push(Job {
                geom: Geom::Rz,
                smoothing: SmoothingKind::ConstantScalar,
                n,
                stab: Stab::Off,
            });
        }
    }
    v
}

/// The scene of a job: the case file with the job's dx, smoothing, stabilisation and output
/// times (validated).
pub fn scene_of(job: &Job) -> Result<Scene, String> {
    let (case, name) = match job.geom {
        Geom::Rz => (CASE_RZ, "taylor-anvil-rz.toml"),
        Geom::ThreeD => (CASE_3D, "taylor-anvil-3d.toml"),
    };
    let mut s = Scene::from_toml_str(case, name).map_err(|e| e.to_string())?;
    s.discretisation.dx = job.dx();
    s.discretisation.smoothing = job.smoothing;
    if job.smoothing == SmoothingKind::TensorLimited {
        s.discretisation.limiter = Some(AnisotropyLimiter {
            max_aspect_ratio: Some(LIMITED_ASPECT),
            ..Default::default()
        });
    }
    match job.stab {
        Stab::Off => {}
        Stab::Fixed => s.hourglass = Some(STAB_ALPHA),
        Stab::Renewed => {
            s.hourglass = Some(STAB_ALPHA);
            s.hourglass_reset_strain = Some(STAB_RESET_STRAIN);
        }
    }
    s.time.end = T_END;
    s.time.output_every = None;
    s.time.output_times = (1..=8).map(|k| k as f64 * 10e-6).collect();
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

/// Length, mushroom radius, second-moment radius at the wall, face radius and lip height
/// (written into `row`), from the measurements a scene run writes to `bodies.csv`
/// (`sph_core::measure`): the bar is body 0, its axis the origin of the lateral coordinates
/// (`r = 0` in RZ).
fn measure<const D: usize>(solver: &Solver<D>, geometry: Geometry, dx: f64, row: &mut Row) {
    let axes = BodyAxes {
        centre: vec![[0.0, 0.0]],
        axisymmetric: geometry == Geometry::Axisymmetric,
    };
    let m = &body_measures(solver, &axes, dx)[0];
    row.length = m.length + dx;
    row.radius = m.radius_outer + 0.5 * dx;
    row.radius_moment = m.face_radius_equivalent;
    row.radius_face = m.face_radius_outer + 0.5 * dx;
    let p = &solver.state.particles;
    let widest = (0..p.len())
        .filter(|&i| p.body[i] == 0)
        .max_by(|&a, &b| axes.lateral(0, &p.x[a]).total_cmp(&axes.lateral(0, &p.x[b])));
    row.lip_height = widest.map_or(0.0, |i| p.x[i][D - 1] - m.axial_min);
}

/// Run a Taylor scene of spacing `dx` into `row` (its wall time is the caller's).
pub fn run_dim<const D: usize>(scene: &Scene, dx: f64, row: &mut Row) {
    let (mut solver, _) = match build_solver::<D>(scene, solver_config(scene)) {
        Ok(x) => x,
        Err(e) => {
            row.error = Some(format!("setup: {e}"));
            return;
        }
    };
    solver.discard_last_good();
    row.particles = solver.len();
    row.dt_min = f64::INFINITY;
    let d0 = solver.diagnostics();
    for t in scene.output_schedule() {
        let mut dt_min = row.dt_min;
        let r = solver.advance_to(t, |s| dt_min = dt_min.min(s.dt_last));
        row.dt_min = dt_min;
        if let Err(e) = r {
            row.error = Some(format!("solver: {e}"));
            break;
        }
        let d = solver.diagnostics();
        row.energy_err = row.energy_err.max(EnergyNorm::InitialKinetic.rel_err(&d, &d0));
        row.aspect_max = row.aspect_max.max(d.aspect_max);
        row.eps_p_max = d.eps_p_max;
    }
    measure(&solver, scene.geometry, dx, row);
    row.steps = solver.state.step;
}

/// Run one job (errors become the row's `error`).
pub fn run_job(job: &Job) -> Row {
    let start = Instant::now();
    let mut row = Row::default();
    match scene_of(job) {
        Ok(scene) => match job.geom {
            Geom::Rz => run_dim::<2>(&scene, job.dx(), &mut row),
            Geom::ThreeD => run_dim::<3>(&scene, job.dx(), &mut row),
        },
        Err(e) => row.error = Some(format!("scene: {e}")),
    }
    row.wall = start.elapsed().as_secs_f64();
    row
}

/// The refinement of one RZ model's length and radius (levels in plan order).
struct ModelResult {
    smoothing: SmoothingKind,
    ns: Vec<usize>,
    length: Option<Refinement>,
    radius: Option<Refinement>,
    /// The face radius (`Row::radius_face`), reported beside the compared radius.
    radius_face: Option<Refinement>,
}

fn model_results(plan: &Plan, runs: &[(Job, Row)]) -> Vec<ModelResult> {
    plan.rz
        .iter()
        .map(|(smoothing, ns)| {
            let rows: Vec<&Row> = ns
                .iter()
                .filter_map(|&n| {
                    runs.iter()
                        .find(|(j, _)| {
                            j.geom == Geom::Rz && j.smoothing == *smoothing && j.n == n && j.stab == Stab::Off
                        })
                        .map(|(_, r)| r)
                })
                .collect();
            let complete = rows.len() == ns.len() && rows.iter().all(|r| r.error.is_none());
            let of = |f: fn(&Row) -> f64| {
                complete
                    .then(|| Refinement::of(&rows.iter().map(|r| f(r)).collect::<Vec<_>>(), 2.0))
                    .flatten()
            };
            ModelResult {
                smoothing: *smoothing,
                ns: ns.clone(),
                length: of(|r| r.length),
                radius: of(|r| r.radius),
                radius_face: of(|r| r.radius_face),
            }
        })
        .collect()
}

fn rel_err(x: f64, reference_mm: f64) -> f64 {
    (x * 1e3 - reference_mm).abs() / reference_mm
}

/// The criteria: energy to round-off in every RZ run (required at every tier); at Standard and
/// Full the constant-scalar model converged (last refinement) and its extrapolation within the
/// targets, the finest level (Full: >= 32), and RZ against 3D at the finest cross-check
/// resolution (required at Full); the other models' numbers as findings.
fn criteria(plan: &Plan, runs: &[(Job, Row)], models: &[ModelResult]) -> Vec<Criterion> {
    let mut c = Vec::new();
    let rz: Vec<&Row> = runs
        .iter()
        .filter(|(j, _)| j.geom == Geom::Rz)
        .map(|(_, r)| r)
        .collect();
    let complete = rz.iter().all(|r| r.error.is_none());
    let e_max = rz.iter().map(|r| r.energy_err).fold(0.0, f64::max);
    c.push(Criterion::required(
        "rz_energy_drift_max",
        "largest |E - E0| / K0 over every output of every RZ run (every run completed)",
        complete.then_some(e_max),
        ENERGY_TOL,
    ));
    c.extend(stab_criteria(plan, runs));
    if !plan.validate {
        return c;
    }
    for m in models {
        let name = m.smoothing.name().replace('-', "_");
        let recommended = m.smoothing == SmoothingKind::ConstantScalar;
        let w = if recommended {
            Weight::Required
        } else {
            Weight::Finding
        };
        let ext = |r: &Option<Refinement>| r.and_then(|r| r.extrapolated);
        c.push(Criterion::new(
            w,
            format!("taylor_rz_{name}_length_extrapolated_rel_err"),
            format!("Richardson length vs {LENGTH_REF_MM} mm"),
            ext(&m.length).map(|l| rel_err(l, LENGTH_REF_MM)),
            LENGTH_TARGET,
        ));
        c.push(Criterion::new(
            w,
            format!("taylor_rz_{name}_radius_extrapolated_rel_err"),
            format!("Richardson radius vs {RADIUS_REF_MM} mm"),
            ext(&m.radius).map(|r| rel_err(r, RADIUS_REF_MM)),
            RADIUS_TARGET,
        ));
        let last = match (m.length, m.radius) {
            (Some(l), Some(r)) => Some(l.last_change.max(r.last_change)),
            _ => None,
        };
        c.push(Criterion::new(
            w,
            format!("taylor_rz_{name}_last_refinement_change"),
            "larger of the length and radius changes over the last halving of dx",
            last,
            LAST_CHANGE_TARGET,
        ));
    }
    let finest = plan
        .rz
        .iter()
        .find(|(s, _)| *s == SmoothingKind::ConstantScalar)
        .and_then(|(_, ns)| ns.last().copied())
        .unwrap_or(0);
    let target_finest = 32;
    c.push(Criterion::required(
        "taylor_rz_finest_r0_over_dx_shortfall",
        format!("R0/dx of the finest constant-scalar run is {finest}; shortfall below {target_finest}"),
        Some((target_finest as f64 - finest as f64).max(0.0)),
        0.0,
    ));
    if let Some(&n) = plan.cross_3d.last() {
        let find = |g: Geom| {
            runs.iter()
                .find(|(j, r)| {
                    j.geom == g
                        && j.n == n
                        && j.smoothing == SmoothingKind::ConstantScalar
                        && j.stab == Stab::Off
                        && r.error.is_none()
                })
                .map(|(_, r)| r)
        };
        let (a, b) = (find(Geom::Rz), find(Geom::ThreeD));
        let diff = |f: fn(&Row) -> f64| a.zip(b).map(|(a, b)| (f(a) - f(b)).abs() / f(b));
        let w = if n >= 8 { Weight::Required } else { Weight::Finding };
        c.push(Criterion::new(
            w,
            "rz_vs_3d_taylor_length_rel_diff",
            format!("|L_rz - L_3d| / L_3d, constant scalar, R0/dx = {n}"),
            diff(|r| r.length),
            RZ_VS_3D_TOL,
        ));
        // Like for like: the footprint's second-moment radius is computed alike in both
        // geometries; the largest radius is not (on the 3D square lattice the most protruding
        // particle lies off the axes, 3.36 mm for the undeformed bar at R0/dx = 8), so its
        // difference is a finding.
        c.push(Criterion::new(
            w,
            "rz_vs_3d_taylor_radius_moment_rel_diff",
            format!(
                "|R_rz - R_3d| / R_3d (footprint second-moment radius, `radius_moment`), \
                 constant scalar, R0/dx = {n}"
            ),
            diff(|r| r.radius_moment),
            RZ_VS_3D_TOL,
        ));
        c.push(Criterion::finding(
            "rz_vs_3d_taylor_radius_max_rel_diff",
            format!(
                "|R_rz - R_3d| / R_3d (largest radius `max r + dx/2`; biased in 3D by the \
                 lattice), constant scalar, R0/dx = {n}"
            ),
            diff(|r| r.radius),
            RZ_VS_3D_TOL,
        ));
    }
    c
}

/// The changes `(length, radius, peak plastic strain)` a stabilisation makes at `R0/dx = n`,
/// relative to the unstabilised constant-scalar run there (`None` if either run failed).
fn stab_change(runs: &[(Job, Row)], n: usize, stab: Stab) -> Option<(f64, f64, f64)> {
    let find = |st: Stab| {
        runs.iter()
            .find(|(j, r)| {
                j.geom == Geom::Rz
                    && j.smoothing == SmoothingKind::ConstantScalar
                    && j.n == n
                    && j.stab == st
                    && r.error.is_none()
            })
            .map(|(_, r)| r)
    };
    let (a, b) = (find(Stab::Off)?, find(stab)?);
    let rel = |x: f64, y: f64| (y - x) / x;
    Some((
        rel(a.length, b.length),
        rel(a.radius, b.radius),
        rel(a.eps_p_max, b.eps_p_max),
    ))
}

/// The stabilisation study at the finest stabilised resolution: the renewed-reference
/// hourglass control (the proposed stabilisation, METHOD.md §10.4) must change length,
/// radius and peak plastic strain by at most [`STAB_BOUNDS`] (required at Standard and Full,
/// a finding at Quick); the fixed reference's changes are findings.
fn stab_criteria(plan: &Plan, runs: &[(Job, Row)]) -> Vec<Criterion> {
    let mut c = Vec::new();
    let Some(&n) = plan.stabilised.last() else {
        return c;
    };
    for (stab, prefix) in [(Stab::Renewed, "stabilised"), (Stab::Fixed, "hourglass_fixed")] {
        let w = if stab == Stab::Renewed && plan.validate {
            Weight::Required
        } else {
            Weight::Finding
        };
        let ch = stab_change(runs, n, stab);
        for (k, (q, bound)) in [
            ("length", STAB_BOUNDS.0),
            ("radius", STAB_BOUNDS.1),
            ("eps_p", STAB_BOUNDS.2),
        ]
        .into_iter()
        .enumerate()
        {
            c.push(Criterion::new(
                w,
                format!("{prefix}_taylor_{q}_change"),
                format!(
                    "|change| of the {q} by {} at R0/dx = {n} (constant scalar)",
                    stab.name()
                ),
                ch.map(|t| [t.0, t.1, t.2][k].abs()),
                bound,
            ));
        }
    }
    c
}

impl Check for TaylorRz {
    fn name(&self) -> &'static str {
        "taylor_rz"
    }

    fn description(&self) -> &'static str {
        "Taylor anvil converged in RZ: copper bar 32.4 x 3.2 mm at 227 m/s on a rigid wall, dx \
         halved to R0/dx = 32-64, observed order and Richardson extrapolation of length and \
         radius against converged FE results; RZ against 3D at the same dx"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = crate::progress::bar(jobs.len() as u64, "taylor_rz", ctx.progress);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(length_mm: f64, radius_mm: f64) -> Row {
        Row {
            length: length_mm * 1e-3,
            radius: radius_mm * 1e-3,
            energy_err: 1e-15,
            ..Default::default()
        }
    }

    fn scalar_runs(values: &[(usize, f64, f64)]) -> Vec<(Job, Row)> {
        values
            .iter()
            .map(|&(n, l, r)| {
                (
                    Job {
                        geom: Geom::Rz,
                        smoothing: SmoothingKind::ConstantScalar,
                        n,
                        stab: Stab::Off,
                    },
                    row(l, r),
                )
            })
            .collect()
    }

    fn plan_of(ns: Vec<usize>) -> Plan {
        Plan {
            rz: vec![(SmoothingKind::ConstantScalar, ns)],
            cross_3d: vec![],
            validate: true,
            stabilised: vec![],
        }
    }

    #[test]
    fn converged_sequence_within_the_band_passes() {
        // Length converging to 21.45 at first order, radius to 7.2.
        let runs = scalar_runs(&[(8, 21.85, 7.6), (16, 21.65, 7.4), (32, 21.55, 7.3)]);
        let p = plan_of(vec![8, 16, 32]);
        let m = model_results(&p, &runs);
        let c = criteria(&p, &runs, &m);
        let l = m[0].length.unwrap();
        assert!((l.extrapolated.unwrap() * 1e3 - 21.45).abs() < 1e-9);
        // The last change is 0.46 % (length) and 1.4 % (radius): not converged by the rule.
        assert!(!all_required_met(&c));
        assert!(c
            .iter()
            .any(|c| c.name.ends_with("last_refinement_change") && !c.met()));
    }

    #[test]
    fn a_failed_run_fails_the_energy_and_refinement_criteria() {
        let mut runs = scalar_runs(&[(8, 21.8, 7.0), (16, 21.6, 7.1), (32, 21.5, 7.15)]);
        runs[2].1.error = Some("solver: crossed the axis".into());
        let p = plan_of(vec![8, 16, 32]);
        let m = model_results(&p, &runs);
        let c = criteria(&p, &runs, &m);
        assert!(m[0].length.is_none());
        assert!(!all_required_met(&c));
        let energy = c.iter().find(|c| c.name == "rz_energy_drift_max").unwrap();
        assert!(energy.value.is_none());
    }

    #[test]
    fn a_stabilisation_that_changes_the_radius_by_more_than_its_bound_fails() {
        let mut runs = scalar_runs(&[(8, 21.0, 7.0)]);
        let job = |stab| Job {
            geom: Geom::Rz,
            smoothing: SmoothingKind::ConstantScalar,
            n: 8,
            stab,
        };
        runs.push((job(Stab::Renewed), row(21.1, 7.1)));
        runs.push((job(Stab::Fixed), row(21.2, 6.0)));
        let p = Plan {
            stabilised: vec![8],
            ..plan_of(vec![8])
        };
        let c = stab_criteria(&p, &runs);
        let get = |name: &str| c.iter().find(|c| c.name == name).unwrap();
        // Renewed: length +0.48 %, radius +1.4 %: within 1 % / 2 %.
        assert!(get("stabilised_taylor_length_change").met());
        assert!(get("stabilised_taylor_radius_change").met());
        assert_eq!(get("stabilised_taylor_radius_change").weight, Weight::Required);
        // Fixed: radius -14 %: reported, not met.
        let fixed = get("hourglass_fixed_taylor_radius_change");
        assert!(!fixed.met() && fixed.weight == Weight::Finding);
        runs[1].0.stab = Stab::Off;
        runs[1].1.radius = 9e-3;
        runs.retain(|(j, _)| j.stab != Stab::Renewed || j.n != 8);
        let c = stab_criteria(&p, &runs);
        assert!(c
            .iter()
            .find(|c| c.name == "stabilised_taylor_radius_change")
            .unwrap()
            .value
            .is_none());
    }

    #[test]
    fn quick_tier_is_a_smoke_test_on_energy_only() {
        let runs = scalar_runs(&[(4, 25.0, 5.0), (8, 24.0, 5.5)]);
        let p = Plan {
            validate: false,
            ..plan_of(vec![4, 8])
        };
        let rep = report(Tier::Quick, &p, &runs);
        assert!(rep.pass, "{}", rep.verdict);
        assert!(rep.verdict.starts_with("smoke test"), "{}", rep.verdict);
        assert!(rep.smoke, "the quick tier is marked a smoke test");
    }

    /// Regression (the cross-check compared the largest radius, which the 3D square lattice
    /// biases: 8.28 mm in 3D against 6.80 mm in RZ at R0/dx = 8): the required radius
    /// criterion compares the footprint's second-moment radius; the largest radius is a
    /// finding.
    #[test]
    fn rz_against_3d_compares_the_second_moment_radius() {
        let mut runs = scalar_runs(&[(8, 21.77, 6.80)]);
        runs[0].1.radius_moment = 7.00e-3;
        let mut three_d = runs[0].clone();
        three_d.0.geom = Geom::ThreeD;
        three_d.1.length = 21.50e-3;
        three_d.1.radius = 8.28e-3;
        three_d.1.radius_moment = 7.10e-3;
        runs.push(three_d);
        let mut p = plan_of(vec![8]);
        p.cross_3d = vec![8];
        let m = model_results(&p, &runs);
        let c = criteria(&p, &runs, &m);
        let get = |k: &str| c.iter().find(|c| c.name == k).expect(k);
        let r = get("rz_vs_3d_taylor_radius_moment_rel_diff");
        assert_eq!(r.weight, Weight::Required);
        assert!((r.value.unwrap() - 0.1 / 7.1).abs() < 1e-12 && r.met());
        let r = get("rz_vs_3d_taylor_radius_max_rel_diff");
        assert_eq!(r.weight, Weight::Finding);
        assert!(!r.met());
    }
}
