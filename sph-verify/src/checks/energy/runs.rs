//! Parts 2 and 3 of `energy`: the particle sets and the solver of a run, and the run itself
//! with its conservation measurements.

use std::time::Instant;

use sph_core::diagnostics::{cross3, pad3, EnergyNorm};
use sph_core::run::{build_solver_with, solver_config};
use sph_core::scene::Scene;
use sph_core::solver::{EnergyUpdate, IsolatedParticles, Solver};
use sph_core::{Mat, Vect};

use super::{norm3, sub3, Case, RunResult, RunSpec, DX, ETA, UNSTABLE_EXCESS, VISCOSITY};
use crate::box_scene::{smoothing_kind, BoxBody, BoxScene};

/// The velocity of the vibration at `x` in a block of side `l`: a sine shear, a uniform
/// expansion and a rigid rotation, `v_k = 20 sin(pi xi_(k+1)) + 30 (xi_k - 1/2)` m/s plus
/// `omega x (x - x_c)` with `|omega| L/2 = 15 m/s`, `xi = x / L`.
fn vibration_velocity<const D: usize>(x: &Vect<D>, l: f64) -> Vect<D> {
    let omega = [0.3, -0.5, 1.0];
    let onorm = norm3(omega);
    let w = 15.0 / (0.5 * l) / onorm;
    let mut v = Vect::<D>::zeros();
    for k in 0..D {
        v[k] = 20.0 * (std::f64::consts::PI * x[(k + 1) % D] / l).sin() + 30.0 * (x[k] / l - 0.5);
    }
    let rc = pad3(&x.map(|c| c - 0.5 * l));
    let om = if D == 2 {
        [0.0, 0.0, w * onorm]
    } else {
        [w * omega[0], w * omega[1], w * omega[2]]
    };
    let rot = cross3(om, rc);
    for k in 0..D {
        v[k] += rot[k];
    }
    v
}

/// The scene of a run, `D = spec.dim`: one square lattice of spacing `DX` anchored at the
/// origin (so that the target below `x_(D-1) = 0` and the projectile above it are one
/// lattice). The vibration is a free block `[0, n DX]^D` (its velocity field is set by
/// [`build_solver`]); the impact a target block of `target` spacings per axis below
/// `x_(D-1) = 0` and a projectile block on top of it (shifted off-centre by 2 spacings along
/// `x_0`) moving at `-speed` along `x_(D-1)`.
pub(super) fn scene_of(spec: &RunSpec) -> Result<Scene, String> {
    let dim = spec.dim;
    let up = dim - 1;
    let zero = vec![0.0; dim];
    let bodies = match spec.case {
        Case::Vibration => {
            let l = spec.target[0] as f64 * DX;
            vec![BoxBody::new("block", zero.clone(), vec![l; dim], zero.clone())]
        }
        Case::Impact { speed } => {
            let (t, p) = (&spec.target, &spec.projectile);
            let (mut t_min, mut t_max) = (zero.clone(), zero.clone());
            let (mut p_min, mut p_max) = (zero.clone(), zero.clone());
            for k in 0..dim {
                if k == up {
                    t_min[k] = -(t[k] as f64) * DX;
                    p_max[k] = p[k] as f64 * DX;
                } else {
                    let shift = (t[k] - p[k]) / 2 + if k == 0 { 2 } else { 0 };
                    t_max[k] = t[k] as f64 * DX;
                    p_min[k] = shift as f64 * DX;
                    p_max[k] = (shift + p[k]) as f64 * DX;
                }
            }
            let mut v = zero.clone();
            v[up] = -speed;
            vec![
                BoxBody::new("target", t_min, t_max, zero.clone()),
                BoxBody::new("projectile", p_min, p_max, v),
            ]
        }
    };
    let mut s = BoxScene {
        name: format!("energy-{}", spec.case.name()),
        dim,
        dx: DX,
        h_over_dx: ETA,
        origin: Some(zero),
        materials: vec![spec.material.material()],
        bodies,
    }
    .scene()?;
    let d = &mut s.discretisation;
    d.smoothing = smoothing_kind(spec.smoothing)?;
    d.correction = spec.variant;
    // `dt` and `cfl` may come together (the solver takes `dt` if given).
    s.time.cfl = spec.cfl;
    s.time.dt = spec.fixed_dt;
    s.time.energy_update = spec.update;
    // A particle knocked out of its neighbourhood (spall of the weaker variants at 800 m/s)
    // flies on ballistically, counted in `isolated_events`: the budget is what this check
    // measures, and a lone particle keeps it.
    s.time.isolated = IsolatedParticles::Ballistic;
    s.viscosity = spec.viscosity.then_some(VISCOSITY);
    s.hourglass = spec.hourglass;
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

pub(super) fn build_solver<const D: usize>(spec: &RunSpec) -> Result<Solver<D>, String> {
    let scene = scene_of(spec)?;
    let l = spec.target[0] as f64 * DX;
    let vibration = spec.case == Case::Vibration;
    let (mut s, _) = build_solver_with::<D>(&scene, solver_config(&scene), |init| {
        if vibration {
            let p = &mut init.particles;
            for i in 0..p.len() {
                p.v[i] = vibration_velocity(&p.x[i], l);
            }
        }
    })
    .map_err(|e| format!("setup: {e}"))?;
    s.discard_last_good();
    Ok(s)
}

/// Momentum and angular momentum about `c` of the current state.
fn momenta<const D: usize>(s: &Solver<D>, c: &Vect<D>) -> ([f64; 3], [f64; 3]) {
    let p = &s.state.particles;
    let mut mom = [0.0; 3];
    let mut ang = [0.0; 3];
    for i in 0..p.len() {
        let mv = pad3(&(p.v[i] * p.m[i]));
        let j = cross3(pad3(&(p.x[i] - c)), mv);
        for k in 0..3 {
            mom[k] += mv[k];
            ang[k] += j[k];
        }
    }
    (mom, ang)
}

/// The semi-discrete identity on the solver's current state: forces and `L(v)` of the same
/// operator, relative to `sum |v . F|`.
fn solver_identity<const D: usize>(s: &Solver<D>) -> f64 {
    let v = &s.state.particles.v;
    let sv = s.stress_volume();
    let mut a = 0.0;
    let mut b = 0.0;
    let mut scale = 0.0;
    for i in 0..v.len() {
        let vf = v[i].dot(&s.forces()[i]);
        a += vf;
        scale += vf.abs();
        let l = &s.velocity_gradient()[i];
        b += sv[i].dot(&((l + l.transpose()) * 0.5));
    }
    if scale > 0.0 {
        (a + b).abs() / scale
    } else {
        0.0
    }
}

fn run_one<const D: usize>(spec: &RunSpec) -> RunResult {
    let mut res = RunResult {
        spec: spec.clone(),
        particles: 0,
        steps: 0,
        end_time: 0.0,
        energy_err: 0.0,
        energy_err_run: 0.0,
        energy_err_held: 0.0,
        energy_growth: 1.0,
        energy_err_final: 0.0,
        energy_change_final: 0.0,
        predicted_change: None,
        momentum_err: 0.0,
        angular_err: 0.0,
        momentum_err_run: 0.0,
        angular_err_run: 0.0,
        identity_err: 0.0,
        eps_p_max: 0.0,
        fallbacks: 0,
        isolated: 0,
        unstable_from: None,
        wall: 0.0,
        history: Vec::new(),
        error: None,
    };
    let t_setup = Instant::now();
    let mut s = match build_solver::<D>(spec) {
        Ok(s) => s,
        Err(e) => {
            res.error = Some(e);
            return res;
        }
    };
    res.wall += t_setup.elapsed().as_secs_f64();
    let p = &s.state.particles;
    res.particles = p.len();
    let mtot: f64 = p.m.iter().sum();
    let c: Vect<D> = p.x.iter().zip(&p.m).map(|(x, m)| x * *m).sum::<Vect<D>>() / mtot;
    let pscale: f64 = p.m.iter().zip(&p.v).map(|(m, v)| m * v.norm()).sum();
    let jscale: f64 = (0..p.len())
        .map(|i| p.m[i] * (p.x[i] - c).norm() * p.v[i].norm())
        .sum();
    let d0 = s.diagnostics();
    let e_ref = EnergyNorm::InitialKineticInternal.scale(&d0);
    let mut held = e_ref + d0.boundary_work.abs();
    let (p0, j0) = momenta(&s, &c);
    res.identity_err = solver_identity(&s);
    let explicit = spec.update == EnergyUpdate::Explicit;
    // Stress-volume and velocity gradient of the previous step by particle id (the solver
    // re-sorts its particles).
    let by_id = |s: &Solver<D>| -> (Vec<Mat<D>>, Vec<Mat<D>>) {
        let n = s.len();
        let mut sv = vec![Mat::<D>::zeros(); n];
        let mut l = vec![Mat::<D>::zeros(); n];
        for (k, &id) in s.state.particles.id.iter().enumerate() {
            sv[id as usize] = s.stress_volume()[k];
            l[id as usize] = s.velocity_gradient()[k];
        }
        (sv, l)
    };
    let mut prev = if explicit { Some(by_id(&s)) } else { None };
    let mut predicted = 0.0;
    for _ in 0..spec.steps {
        let t = Instant::now();
        let r = s.step();
        res.wall += t.elapsed().as_secs_f64();
        if let Err(e) = r {
            res.error = Some(e.to_string());
            break;
        }
        if let Some((sv0, l0)) = &prev {
            let (sv1, l1) = by_id(&s);
            let dt = s.dt_last;
            for i in 0..sv1.len() {
                let l = (l0[i] + l1[i]) * 0.5;
                predicted -= 0.5 * dt * (sv1[i] - sv0[i]).dot(&((l + l.transpose()) * 0.5));
            }
            prev = Some((sv1, l1));
        }
        let d = s.diagnostics();
        let signed = (d.total - d0.total) / e_ref;
        let e = signed.abs();
        held = held.max(d.kinetic + d.internal.abs() + d.boundary_work.abs());
        res.energy_err_held = res.energy_err_held.max((d.total - d0.total).abs() / held);
        res.energy_err_run = res.energy_err_run.max(e);
        res.energy_err_final = e;
        res.energy_change_final = signed;
        res.history.push((d.t, e));
        let (pm, jm) = momenta(&s, &c);
        let (em, ej) = (norm3(sub3(pm, p0)) / pscale, norm3(sub3(jm, j0)) / jscale);
        res.momentum_err_run = res.momentum_err_run.max(em);
        res.angular_err_run = res.angular_err_run.max(ej);
        // The conservation targets judge the stable window (see `RunResult::energy_err`),
        // which includes the onset step itself: a jump in energy cannot hide as an onset.
        if res.unstable_from.is_none() {
            res.energy_err = res.energy_err.max(e);
            res.momentum_err = res.momentum_err.max(em);
            res.angular_err = res.angular_err.max(ej);
            // Only where energy is conserved does a kinetic-energy excess mean instability
            // (the explicit update drifts by construction).
            if !explicit && d.kinetic > (d0.kinetic + d0.internal) * (1.0 + UNSTABLE_EXCESS) {
                res.unstable_from = Some(s.state.step);
            }
        }
        res.identity_err = res.identity_err.max(solver_identity(&s));
        res.eps_p_max = d.eps_p_max;
    }
    res.energy_growth = held / e_ref;
    if explicit {
        res.predicted_change = Some(predicted / e_ref);
    }
    res.steps = s.state.step;
    res.end_time = s.state.t;
    res.fallbacks = s.fallbacks_total;
    res.isolated = s.isolated_events;
    res
}

pub(super) fn run_dispatch(spec: &RunSpec) -> RunResult {
    match spec.dim {
        2 => run_one::<2>(spec),
        3 => run_one::<3>(spec),
        _ => run_one::<1>(spec),
    }
}

/// Observed order between errors at `dt` and `dt / 2`; `None` when either is round-off.
pub(super) fn order(e_coarse: f64, e_fine: f64) -> Option<f64> {
    (e_coarse > 1e-13 && e_fine > 1e-13 && e_coarse.is_finite() && e_fine.is_finite())
        .then(|| (e_coarse / e_fine).log2())
}
