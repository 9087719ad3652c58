//! One run of `wave_speed`: its scene, the linearised discrete prediction, the run and its
//! fit.

use std::f64::consts::PI;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::material::Material;
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::run::build_solver_with;
use sph_core::scene::{InitialState, Scene, SmoothingKind};
use sph_core::solver::{EnergyUpdate, Solver, SolverConfig};
use sph_core::{Domain, Mat, Vect};

use super::fit::fit_frequency;
use super::{Elastic, Job, Outcome, Smooth, CFL, ETA, PERIODS, STRAIN, WAVELENGTH};
use crate::box_scene::{BoxBody, BoxScene};

/// Speed of the linearised discrete scheme for a laterally uniform longitudinal mode on the
/// periodic lattice `x0` (line and strips): `k_eff` from the operator's gradient of
/// `sin(k x)`, `Omega = c k_eff`, `cos(omega dt) = 1 - (Omega dt)^2 / 2`. Also returns the
/// long-wave limit of `k_eff / k` (and so of the semi-discrete `c / c_L`), the moment
/// `sum_j V_j g_ij,x (x_j - x_i)_x` of particle 0: 1 for a linearly consistent gradient.
fn discrete_speed<const D: usize>(
    x0: &[Vect<D>],
    vol: &[f64],
    g0: &[Mat<D>],
    domain: &Domain<D>,
    corr: Correction,
    k: f64,
    c: f64,
    dt: f64,
) -> (Option<f64>, Option<f64>) {
    let op = build_from_tensors(
        x0,
        vol,
        g0,
        domain,
        OperatorConfig {
            correction: corr,
            ..Default::default()
        },
    );
    let f: Vec<f64> = x0.iter().map(|x| (k * x[0]).sin()).collect();
    let mut grad = vec![Vect::<D>::zeros(); x0.len()];
    op.gradient(&f, &mut grad);
    let (mut num, mut den) = (0.0, 0.0);
    for (x, g) in x0.iter().zip(&grad) {
        let cs = (k * x[0]).cos();
        num += g[0] * cs;
        den += cs * cs;
    }
    let k_eff = num / den;
    let omega_semi = c * k_eff;
    let arg = 1.0 - 0.5 * (omega_semi * dt).powi(2);
    let c_disc = (-1.0..=1.0).contains(&arg).then(|| arg.acos() / dt / k);
    let nl = &op.nl;
    let long_wave = (!x0.is_empty()).then(|| {
        (nl.offsets[0]..nl.offsets[1])
            .map(|p| op.gv[p][0] * domain.delta(&x0[0], &x0[nl.j[p] as usize])[0])
            .sum::<f64>()
    });
    (c_disc, long_wave)
}

/// The scene of a run: the block `[0, lambda] x [0, b]^(D-1)` on a square lattice of
/// spacing `dx` (`h = ETA dx`), periodic along the wave and, for the line and strips, across
/// (the strips' `b = 6 dx` passes the 2-support-radii rule, METHOD.md §4).
fn scene_of(job: &Job, mat: &Material, dx: f64, b: f64) -> Result<Scene, String> {
    let dim = job.geom.dim();
    let mut max = vec![b; dim];
    max[0] = WAVELENGTH;
    let mut s = BoxScene {
        name: format!("wave-speed-{}", job.geom.name()),
        dim,
        dx,
        h_over_dx: ETA,
        origin: None,
        materials: vec![mat.clone()],
        bodies: vec![BoxBody::new("solid", vec![0.0; dim], max, vec![0.0; dim])],
    }
    .scene()?;
    // The run's smoothing and correction come from its `SolverConfig`; the scene's keys say
    // the same (the periodic rule is checked on them).
    s.discretisation.smoothing = match job.smooth {
        Smooth::Tensor => SmoothingKind::Tensor,
        Smooth::ConstantScalar => SmoothingKind::ConstantScalar,
        Smooth::DensityScaled => SmoothingKind::DensityScaled,
    };
    s.discretisation.correction = job.corr;
    s.domain.periodic[0] = Some((0.0, WAVELENGTH));
    if !job.geom.is_bar() {
        for k in 1..dim {
            s.domain.periodic[k] = Some((0.0, b));
        }
    }
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

fn run_job<const D: usize>(job: &Job) -> Outcome {
    let mat = job.solid.material();
    let el = Elastic::of(&mat);
    let ppw = job.ppw();
    let across = job.across();
    let dx = WAVELENGTH / ppw as f64;
    let h = ETA * dx;
    let k = 2.0 * PI / WAVELENGTH;
    let b = across as f64 * dx;
    let c_l = el.c_l();
    let (c_exact, c_reference) = if job.geom.is_bar() {
        (el.c_bar(b, WAVELENGTH), el.c_0())
    } else {
        (c_l, c_l)
    };
    let v0 = STRAIN * c_exact;
    let dt = CFL * h / c_l;
    let period = WAVELENGTH / c_exact;
    let steps = (PERIODS * period / dt).ceil() as usize;

    let config = SolverConfig {
        smoothing: job.smooth.model(),
        operator: OperatorConfig {
            correction: job.corr,
            ..Default::default()
        },
        cfl: CFL,
        fixed_dt: Some(dt),
        energy_update: EnergyUpdate::Compatible,
        viscosity: None,
        resort_every: 0,
        ..Default::default()
    };
    let mut out = Outcome {
        job: *job,
        particles: 0,
        steps,
        dt,
        c_exact,
        c_reference,
        c_measured: Err("not run".to_owned()),
        c_discrete: None,
        long_wave: None,
        fit_residual: f64::NAN,
        energy_change: f64::NAN,
        fallbacks: 0,
        mean_neighbours: f64::NAN,
        wall_seconds: f64::NAN,
    };

    let start = Instant::now();
    // The mode: `v_x = V0 sin(k x)`, in the bar with the Poisson lateral velocity of the
    // same mode, `v_y = -nu (y - y_c) dv_x/dx` (likewise `z`).
    let centre = 0.5 * b;
    let mode = |init: &mut InitialState<D>| {
        let p = &mut init.particles;
        for (x, v) in p.x.iter().zip(p.v.iter_mut()) {
            v[0] = v0 * (k * x[0]).sin();
            if job.geom.is_bar() {
                let dvx = v0 * k * (k * x[0]).cos();
                for kk in 1..D {
                    v[kk] = -el.nu * (x[kk] - centre) * dvx;
                }
            }
        }
    };
    let built = scene_of(job, &mat, dx, b)
        .and_then(|scene| build_solver_with::<D>(&scene, config, mode).map_err(|e| e.to_string()));
    let (mut solver, init) = match built {
        Ok(s) => s,
        Err(e) => {
            out.c_measured = Err(format!("setup: {e}"));
            return out;
        }
    };
    let p = &init.particles;
    let n = p.len();
    out.particles = n;
    let x0 = &p.x;
    let sin_k: Vec<f64> = x0.iter().map(|x| (k * x[0]).sin()).collect();
    let norm: f64 = sin_k.iter().zip(&p.m).map(|(s, m)| m * s * s).sum();
    if !job.geom.is_bar() {
        let vol = vec![dx.powi(D as i32); n];
        (out.c_discrete, out.long_wave) =
            discrete_speed::<D>(x0, &vol, &p.g, &init.domain, job.corr, k, c_l, dt);
    }
    let amplitude = |s: &Solver<D>| -> f64 {
        let pp = &s.state.particles;
        let mut acc = 0.0;
        for i in 0..pp.len() {
            acc += pp.m[i] * pp.v[i][0] * sin_k[pp.id[i] as usize];
        }
        acc / norm
    };

    solver.discard_last_good();
    let d0 = solver.diagnostics();
    out.mean_neighbours = d0.neighbours_mean;
    let mut a = Vec::with_capacity(steps + 1);
    a.push(amplitude(&solver));
    for _ in 0..steps {
        if let Err(e) = solver.step() {
            out.wall_seconds = start.elapsed().as_secs_f64();
            out.c_measured = Err(format!("solver stopped: {e}"));
            return out;
        }
        a.push(amplitude(&solver));
    }
    out.wall_seconds = start.elapsed().as_secs_f64();
    let d1 = solver.diagnostics();
    out.energy_change = EnergyNorm::InitialTotal.rel_err(&d1, &d0);
    out.fallbacks = solver.fallbacks_total;
    match fit_frequency(dt, &a, k * c_exact) {
        Ok((w, res)) => {
            out.c_measured = Ok(w / k);
            out.fit_residual = res;
        }
        Err(e) => out.c_measured = Err(e),
    }
    out
}

pub(super) fn run(job: &Job) -> Outcome {
    match job.geom.dim() {
        1 => run_job::<1>(job),
        2 => run_job::<2>(job),
        _ => run_job::<3>(job),
    }
}
