//! The runs of `plate_impact_1d`: the exact solution of a case, one run and its
//! measurements, and the parallel driver.

use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::operator::Correction;
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::Scene;
use sph_core::solver::EnergyUpdate;

use super::measure::symmetry_error;
use super::{exact_material, Case, Errors, Exact, Job, Outcome, Profile, CFL, PLATE_THICKNESS, T_FRACTIONS};
use crate::box_scene::{smoothing_kind, BoxBody, BoxScene};
use crate::check::CheckError;
use crate::exact::{solve_symmetric_impact, Regime, Wave};
use crate::progress;

impl Exact {
    pub(super) fn of(case: &Case) -> Result<Self, CheckError> {
        let mat = case.eos.material();
        let pm = exact_material(&mat).map_err(CheckError::Setup)?;
        let sol = solve_symmetric_impact(&pm, case.speed).map_err(|e| CheckError::Setup(e.to_string()))?;
        if sol.regime != Regime::TwoWave {
            return Err(CheckError::Setup(format!(
                "{}: expected the two-wave regime, the exact solution is {:?}",
                case.label(),
                sol.regime
            )));
        }
        Ok(Exact { sol, mat })
    }

    pub(super) fn precursor(&self) -> &Wave {
        &self.sol.waves[0]
    }

    pub(super) fn plastic(&self) -> &Wave {
        &self.sol.waves[1]
    }

    /// Measurement times.
    pub(super) fn times(&self) -> [f64; 2] {
        let t_rear = PLATE_THICKNESS / self.precursor().speed;
        [T_FRACTIONS[0] * t_rear, T_FRACTIONS[1] * t_rear]
    }

    /// Plateau windows at time `t`: (HEL, final).
    pub(super) fn windows(&self, t: f64) -> ((f64, f64), (f64, f64)) {
        let x_pre = self.precursor().xi * t;
        let x_pl = self.plastic().xi * t;
        let w = x_pre - x_pl;
        ((x_pl + 0.25 * w, x_pre - 0.25 * w), (0.25 * x_pl, 0.75 * x_pl))
    }

    /// Crossing levels: precursor, plastic wave.
    fn levels(&self) -> (f64, f64) {
        let hel = self.precursor().behind.longitudinal_stress;
        let fin = self.plastic().behind.longitudinal_stress;
        (0.5 * hel, 0.5 * (hel + fin))
    }

    /// Exact width of the HEL plateau at `t2` (m).
    pub(super) fn hel_width(&self) -> f64 {
        (self.precursor().xi - self.plastic().xi) * self.times()[1]
    }
}

/// The scene of a job: two plates of `n` particles each, `[-T, 0]` at `+V/2` and `[0, T]` at
/// `-V/2` (each on its own lattice from its lower face: particles at `-T + (k + 1/2) dx` and
/// `(k + 1/2) dx`), fpm, compatible energy update.
fn scene_of(job: &Job, exact: &Exact) -> Result<Scene, String> {
    let dx = PLATE_THICKNESS / job.n as f64;
    let half = 0.5 * job.case.speed;
    let mut s = BoxScene {
        name: format!("plate-impact-1d-{}", job.case.key()),
        dim: 1,
        dx,
        h_over_dx: job.variant.eta,
        origin: None,
        materials: vec![exact.mat.clone()],
        bodies: vec![
            BoxBody::new("left", vec![-PLATE_THICKNESS], vec![0.0], vec![half]),
            BoxBody::new("right", vec![0.0], vec![PLATE_THICKNESS], vec![-half]),
        ],
    }
    .scene()?;
    s.discretisation.smoothing = smoothing_kind(job.variant.smoothing)?;
    s.discretisation.correction = Correction::Fpm;
    s.time.cfl = CFL;
    s.time.energy_update = EnergyUpdate::Compatible;
    s.viscosity = job.variant.viscosity;
    s.hourglass = job.variant.hourglass;
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

fn run_job(job: &Job, exact: &Exact) -> Outcome {
    let n = job.n;
    let dx = PLATE_THICKNESS / n as f64;
    let speed = job.case.speed;
    let np = 2 * n;
    let mut out = Outcome {
        job: *job,
        dx,
        particles: np,
        steps: 0,
        wall_seconds: 0.0,
        pre_x: [None; 2],
        pl_x: [None; 2],
        pre_speed: None,
        pl_speed: None,
        hel: None,
        fin: None,
        err: Errors::default(),
        hel_width_dx: exact.hel_width() / dx,
        energy_err: f64::NAN,
        momentum_err: f64::NAN,
        symmetry_err: f64::NAN,
        odd_even_velocity: f64::NAN,
        fallbacks_total: 0,
        profile: Profile::default(),
        error: None,
    };
    let start = Instant::now();
    let built = scene_of(job, exact)
        .and_then(|scene| build_solver::<1>(&scene, solver_config(&scene)).map_err(|e| e.to_string()));
    let mut solver = match built {
        Ok((s, _)) => s,
        Err(e) => {
            out.error = Some(format!("setup: {e}"));
            return out;
        }
    };
    out.particles = solver.len();
    solver.discard_last_good();
    let d0 = solver.diagnostics();
    let times = exact.times();
    let (pre_level, pl_level) = exact.levels();
    let mut last = Profile::default();
    for (k, &t) in times.iter().enumerate() {
        if let Err(e) = solver.advance_to(t, |_| {}) {
            out.error = Some(format!("solver: {e}"));
            out.wall_seconds = start.elapsed().as_secs_f64();
            out.steps = solver.state.step;
            return out;
        }
        let prof = Profile::of(&solver, speed);
        out.pre_x[k] = prof.leading_crossing(pre_level);
        out.pl_x[k] = prof.crossing_outward_from(0.5 * exact.plastic().xi * t, pl_level);
        last = prof;
    }
    out.wall_seconds = start.elapsed().as_secs_f64();
    out.steps = solver.state.step;
    out.fallbacks_total = solver.fallbacks_total;
    let d = solver.diagnostics();
    out.energy_err = EnergyNorm::InitialKinetic.rel_err(&d, &d0);
    let p0: f64 = solver.state.particles.m.iter().map(|m| m * 0.5 * speed).sum();
    out.momentum_err = d.momentum[0].abs() / p0;
    out.symmetry_err = symmetry_error(&solver, exact.plastic().behind.longitudinal_stress);

    let dt = times[1] - times[0];
    let half = 0.5 * speed;
    let speed_of = |x: [Option<f64>; 2]| Some((x[1]? - x[0]?) / dt + half);
    out.pre_speed = speed_of(out.pre_x);
    out.pl_speed = speed_of(out.pl_x);
    let (w_hel, w_fin) = exact.windows(times[1]);
    out.hel = last.plateau(w_hel.0, w_hel.1);
    out.fin = last.plateau(w_fin.0, w_fin.1);
    out.odd_even_velocity = last.odd_even_velocity(w_fin.1) / half;

    let (pre, pl) = (exact.precursor(), exact.plastic());
    let rho0 = exact.mat.rho0;
    let rel = |m: Option<f64>, e: f64, scale: f64| m.map(|m| (m - e) / scale);
    let (h_ex, f_ex) = (&pre.behind, &pl.behind);
    out.err = Errors {
        precursor_speed: rel(out.pre_speed, pre.speed, pre.speed),
        plastic_speed: rel(out.pl_speed, pl.speed, pl.speed),
        hel_stress: rel(
            out.hel.map(|p| p.stress),
            h_ex.longitudinal_stress,
            h_ex.longitudinal_stress,
        ),
        final_stress: rel(
            out.fin.map(|p| p.stress),
            f_ex.longitudinal_stress,
            f_ex.longitudinal_stress,
        ),
        hel_density: rel(out.hel.map(|p| p.density), h_ex.density, h_ex.density - rho0),
        final_density: rel(out.fin.map(|p| p.density), f_ex.density, f_ex.density - rho0),
        hel_velocity: rel(
            out.hel.map(|p| p.velocity),
            h_ex.particle_velocity,
            h_ex.particle_velocity,
        ),
        final_velocity: rel(
            out.fin.map(|p| p.velocity),
            f_ex.particle_velocity,
            f_ex.particle_velocity,
        ),
    };
    out.profile = last;
    out
}

/// Run the jobs, `available_parallelism` at a time, each on a one-thread rayon pool (so its
/// wall time is the cost of one core), the most expensive first; results in job order.
pub(super) fn run_all(jobs: &[Job], exacts: &[Exact], progress: bool) -> Vec<Outcome> {
    let pb = progress::bar(jobs.len() as u64, "plate_impact_1d", progress);
    let out = crate::parallel::run_parallel(
        jobs,
        |job| job.n as f64,
        |job| {
            let o = run_job(job, &exacts[job.ci]);
            pb.inc(1);
            o
        },
    );
    pb.finish_and_clear();
    out
}
