//! One run of `wave_speed`: the linearised discrete prediction, the run and its fit.

use std::f64::consts::PI;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::solver::{EnergyUpdate, Solver, SolverConfig, State};
use sph_core::{Domain, Mat, Particles, Vect};

use super::fit::fit_frequency;
use super::{Elastic, Job, Outcome, CFL, ETA, PERIODS, STRAIN, WAVELENGTH};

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

    // Lattice.
    let counts: [usize; 3] = [ppw, across, across];
    let mut domain = Domain::<D>::open();
    domain.periodic[0] = Some((0.0, WAVELENGTH));
    if !job.geom.is_bar() {
        for kk in 1..D {
            domain.periodic[kk] = Some((0.0, counts[kk] as f64 * dx));
        }
    }
    let centre = 0.5 * b;
    let mut p = Particles::<D>::new();
    let total: usize = counts[..D].iter().product();
    let mass = mat.rho0 * dx.powi(D as i32);
    for flat in 0..total {
        let mut x = Vect::<D>::zeros();
        let mut r = flat;
        for kk in 0..D {
            x[kk] = ((r % counts[kk]) as f64 + 0.5) * dx;
            r /= counts[kk];
        }
        let mut v = Vect::<D>::zeros();
        v[0] = v0 * (k * x[0]).sin();
        if job.geom.is_bar() {
            // Poisson lateral velocity of the same mode: v_y = -nu (y - y_c) dv_x/dx.
            let dvx = v0 * k * (k * x[0]).cos();
            for kk in 1..D {
                v[kk] = -el.nu * (x[kk] - centre) * dvx;
            }
        }
        p.push(x, v, mass, mat.rho0, h, 0, 0);
    }
    let n = p.len();
    let x0 = p.x.clone();
    let sin_k: Vec<f64> = x0.iter().map(|x| (k * x[0]).sin()).collect();
    let norm: f64 = sin_k.iter().map(|s| mass * s * s).sum();

    let (c_discrete, long_wave) = if job.geom.is_bar() {
        (None, None)
    } else {
        let vol = vec![dx.powi(D as i32); n];
        discrete_speed::<D>(&x0, &vol, &p.g, &domain, job.corr, k, c_l, dt)
    };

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
        particles: n,
        steps,
        dt,
        c_exact,
        c_reference,
        c_measured: Err("not run".to_owned()),
        c_discrete,
        long_wave,
        fit_residual: f64::NAN,
        energy_change: f64::NAN,
        fallbacks: 0,
        mean_neighbours: f64::NAN,
        wall_seconds: f64::NAN,
    };
    let amplitude = |s: &Solver<D>| -> f64 {
        let pp = &s.state.particles;
        let mut acc = 0.0;
        for i in 0..pp.len() {
            acc += pp.m[i] * pp.v[i][0] * sin_k[pp.id[i] as usize];
        }
        acc / norm
    };

    let start = Instant::now();
    let state = State::new(p, vec![None; n]);
    let mut solver = match Solver::new(state, vec![mat], domain, config) {
        Ok(s) => s,
        Err(e) => {
            out.c_measured = Err(format!("setup: {e}"));
            return out;
        }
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
