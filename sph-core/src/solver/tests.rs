//! Solver tests: conservation, contact, walls, neighbour reuse, isolated particles, hourglass.

use super::*;
use crate::material;
use crate::operator::{Correction, OperatorConfig};

/// A free steel block with a smooth, rotating, compressing initial velocity field.
fn block<const D: usize>(n: usize, mat: Material, config: SolverConfig) -> Solver<D> {
    let dx = 1e-3;
    let mut p = Particles::<D>::new();
    let rho0 = mat.rho0;
    for flat in 0..n.pow(D as u32) {
        let mut x = Vect::<D>::zeros();
        let mut r = flat;
        for k in 0..D {
            x[k] = ((r % n) as f64 + 0.5) * dx;
            r /= n;
        }
        let l = n as f64 * dx;
        let mut v = Vect::<D>::zeros();
        for k in 0..D {
            v[k] = 20.0 * (std::f64::consts::PI * x[(k + 1) % D] / l).sin() + 30.0 * (x[k] / l - 0.5);
        }
        p.push(x, v, rho0 * dx.powi(D as i32), rho0, 1.3 * dx, 0, 0);
    }
    let n = p.len();
    Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), config).unwrap()
}

fn energy_run<const D: usize>(
    n: usize,
    mat: Material,
    config: SolverConfig,
    steps: usize,
) -> (f64, f64, f64) {
    let mut s = block::<D>(n, mat, config);
    let d0 = s.diagnostics();
    let mut e_err: f64 = 0.0;
    let mut p_err: f64 = 0.0;
    let mut a_err: f64 = 0.0;
    let pscale: f64 = s
        .state
        .particles
        .m
        .iter()
        .zip(&s.state.particles.v)
        .map(|(m, v)| m * v.norm())
        .sum();
    let lscale = pscale * (n as f64 * 1e-3);
    for _ in 0..steps {
        s.step().unwrap();
        let d = s.diagnostics();
        e_err = e_err.max((d.total - d0.total).abs() / d0.kinetic);
        for k in 0..3 {
            p_err = p_err.max((d.momentum[k] - d0.momentum[k]).abs() / pscale);
            a_err = a_err.max((d.angular_momentum[k] - d0.angular_momentum[k]).abs() / lscale);
        }
    }
    (e_err, p_err, a_err)
}

#[test]
fn compatible_update_conserves_energy_and_momenta_to_round_off() {
    for smoothing in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
        let cfg = SolverConfig {
            smoothing,
            ..Default::default()
        };
        let (e, p, a) = energy_run::<2>(12, material::paper_steel_elastic(), cfg.clone(), 100);
        eprintln!("2D {smoothing:?}: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
        assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
        let (e, p, a) = energy_run::<3>(6, material::paper_steel(), cfg, 60);
        eprintln!("3D {smoothing:?}: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
        assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
    }
}

#[test]
fn explicit_update_does_not_conserve_energy_to_round_off() {
    let cfg = SolverConfig {
        energy_update: EnergyUpdate::Explicit,
        operator: OperatorConfig {
            correction: Correction::Fpm,
            ..Default::default()
        },
        ..Default::default()
    };
    let (e, _, _) = energy_run::<2>(10, material::paper_steel_elastic(), cfg, 60);
    assert!(e > 1e-8, "explicit update should not conserve to round-off: {e}");
}

/// Two elastic blocks approaching each other, or a block and a wall.
fn two_blocks(mode: ContactMode, speed: f64, gap_cells: f64) -> Solver<2> {
    let dx = 1e-3;
    let mat = material::paper_steel_elastic();
    let mut p = Particles::<2>::new();
    for b in 0..2u32 {
        for i in 0..8 {
            for j in 0..8 {
                let x0 = if b == 0 { 0.0 } else { (8.0 + gap_cells) * dx };
                let x = Vect::<2>::new(x0 + (i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                let v = Vect::<2>::new(if b == 0 { speed } else { -speed }, 0.0);
                p.push(x, v, mat.rho0 * dx * dx, mat.rho0, 1.3 * dx, b, 0);
            }
        }
    }
    let n = p.len();
    let cfg = SolverConfig {
        contact: mode,
        smoothing: SmoothingModel::ConstantScalar,
        ..Default::default()
    };
    Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg).unwrap()
}

#[test]
fn separable_bodies_rebound_and_the_budget_closes() {
    let mut s = two_blocks(ContactMode::Separable, 50.0, 0.2);
    assert!(s.plan().has("penalties"));
    let d0 = s.diagnostics();
    let mut max_err: f64 = 0.0;
    for _ in 0..1500 {
        s.step().unwrap();
        let d = s.diagnostics();
        max_err = max_err.max((d.total - d0.total).abs() / d0.kinetic);
    }
    // Body 0 moves left again after the collision.
    let p = &s.state.particles;
    let mom0: f64 = (0..p.len())
        .filter(|&i| p.body[i] == 0)
        .map(|i| p.m[i] * p.v[i][0])
        .sum();
    eprintln!("separable: body-0 momentum {mom0:.3e}, budget error {max_err:.2e}");
    assert!(mom0 < 0.0, "no rebound: body-0 momentum {mom0}");
    assert!(max_err < 1e-10, "budget error {max_err}");
    // Continuum coupling sticks: same setup, bodies start in contact.
    let c = two_blocks(ContactMode::Continuum, 50.0, 0.0);
    assert!(!c.plan().has("penalties"));
}

/// Bit-for-bit comparison of two runs' states.
fn assert_same_state<const D: usize>(a: &Solver<D>, b: &Solver<D>, what: &str) {
    let (pa, pb) = (&a.state.particles, &b.state.particles);
    assert_eq!(pa.x, pb.x, "{what}: positions");
    assert_eq!(pa.v, pb.v, "{what}: velocities");
    assert_eq!(pa.rho, pb.rho, "{what}: densities");
    assert_eq!(pa.g, pb.g, "{what}: smoothing tensors");
    assert_eq!(a.state.u, b.state.u, "{what}: internal energy");
    assert_eq!(
        a.state.deviatoric_stress(),
        b.state.deviatoric_stress(),
        "{what}: deviatoric stress"
    );
    assert_eq!(a.neighbours().j, b.neighbours().j, "{what}: neighbour lists");
}

/// `block` plus a rigid spin about the block's centre (edge speed `edge` m/s in the
/// 0-1 plane), so that displacements keep growing.
fn spinning_block<const D: usize>(n: usize, mat: Material, config: SolverConfig, edge: f64) -> Solver<D> {
    let mut s = block::<D>(n, mat, config);
    let half = 0.5 * n as f64 * 1e-3;
    let omega = edge / half;
    for (x, v) in s.state.particles.x.iter().zip(s.state.particles.v.iter_mut()) {
        v[0] -= omega * (x[1] - half);
        v[1] += omega * (x[0] - half);
    }
    let v = s.state.particles.v.clone();
    s.op.velocity_gradient(&v, &mut s.l_cur);
    s
}

#[test]
fn neighbour_skin_does_not_change_results() {
    // Without re-sorting, the validity bound alone triggers the searches.
    for (skin, resort_every) in [(0.05, 0), (0.15, 50), (0.4, 0)] {
        let cfg = |skin| SolverConfig {
            smoothing: SmoothingModel::Tensor,
            neighbour_skin: skin,
            resort_every,
            ..Default::default()
        };
        let mut a = spinning_block::<2>(12, material::paper_steel(), cfg(0.0), 50.0);
        let mut b = spinning_block::<2>(12, material::paper_steel(), cfg(skin), 50.0);
        for _ in 0..300 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_same_state(&a, &b, "2D");
        let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
        eprintln!("2D skin {skin}: {sr} searches, {ru} reuses");
        assert!(ru > 100 && sr > 1, "2D skin {skin}: {sr} searches, {ru} reuses");
        assert_eq!(a.verlet.reuses, 0);
        let mut a = spinning_block::<3>(6, material::paper_steel(), cfg(0.0), 50.0);
        let mut b = spinning_block::<3>(6, material::paper_steel(), cfg(skin), 50.0);
        for _ in 0..120 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_same_state(&a, &b, "3D");
        let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
        eprintln!("3D skin {skin}: {sr} searches, {ru} reuses");
        assert!(ru > 50, "3D skin {skin}: {sr} searches, {ru} reuses");
    }
    // Separable contact filters the full lists by body: same results too.
    let mut a = two_blocks(ContactMode::Separable, 50.0, 0.2);
    let mut b = two_blocks(ContactMode::Separable, 50.0, 0.2);
    a.verlet = VerletLists::new(0.0);
    b.verlet = VerletLists::new(0.15);
    for _ in 0..400 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_same_state(&a, &b, "separable");
    let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
    assert!(ru > 100, "separable: {sr} searches, {ru} reuses");
}

/// A block and one particle just inside the support of its corner particle, moving away
/// at 200 m/s.
fn block_with_escapee(isolated: IsolatedParticles) -> Solver<2> {
    let mat = material::paper_steel_elastic();
    let mut p = Particles::<2>::new();
    let dx = 1e-3;
    for i in 0..8 {
        for j in 0..8 {
            let x = Vect::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            p.push(
                x,
                Vect::<2>::zeros(),
                mat.rho0 * dx * dx,
                mat.rho0,
                1.3 * dx,
                0,
                0,
            );
        }
    }
    // 2.55 mm from the corner particle: inside its support (2h = 2.6 mm) only.
    let x = Vect::<2>::new(7.5e-3 + 1.8e-3, 7.5e-3 + 1.8e-3);
    let v = Vect::<2>::new(200.0, 200.0);
    p.push(x, v, mat.rho0 * dx * dx, mat.rho0, 1.3 * dx, 0, 0);
    let n = p.len();
    // Constant smoothing: a tensor support would stretch after it and keep it attached.
    let cfg = SolverConfig {
        isolated,
        smoothing: SmoothingModel::ConstantScalar,
        ..Default::default()
    };
    Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg).unwrap()
}

#[test]
fn isolated_particles_stop_the_run_or_fly_on_counted() {
    let mut s = block_with_escapee(IsolatedParticles::Stop);
    let err = (0..400)
        .find_map(|_| s.step().err())
        .expect("the escapee must trip the guard");
    assert_eq!(err.cause, FailureCause::LostNeighbours, "{err}");
    let mut s = block_with_escapee(IsolatedParticles::Ballistic);
    let d0 = s.diagnostics();
    for _ in 0..400 {
        s.step().unwrap();
    }
    let d = s.diagnostics();
    assert_eq!(s.isolated_events, 1);
    assert_eq!((d.isolated, d.isolated_events), (1, 1));
    // It flies on at constant velocity and the budget still closes.
    let i = (0..s.len()).find(|&i| s.op.nl.count(i) == 1).unwrap();
    let v = s.state.particles.v[i];
    assert!(v[0] > 100.0 && v[1] > 100.0, "{v:?}");
    let later = {
        s.step().unwrap();
        s.state.particles.v[(0..s.len()).find(|&i| s.op.nl.count(i) == 1).unwrap()]
    };
    assert_eq!(v, later, "no force on an isolated particle");
    let e = (d.total - d0.total).abs() / d0.kinetic;
    assert!(e < 1e-10, "energy error {e}");
}

#[test]
fn rigid_wall_reflects_a_block_and_books_its_work() {
    let dx = 1e-3;
    let mat = material::paper_steel_elastic();
    let mut p = Particles::<2>::new();
    for i in 0..8 {
        for j in 0..8 {
            let x = Vect::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.6) * dx);
            p.push(
                x,
                Vect::<2>::new(0.0, -30.0),
                mat.rho0 * dx * dx,
                mat.rho0,
                1.3 * dx,
                0,
                0,
            );
        }
    }
    let n = p.len();
    let cfg = SolverConfig {
        smoothing: SmoothingModel::Tensor,
        ..Default::default()
    };
    let wall = Wall {
        point: Vect::<2>::zeros(),
        normal: Vect::<2>::new(0.0, 2.0),
        sliding: false,
    };
    let mut s = Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg)
        .unwrap()
        .with_walls(vec![wall])
        .unwrap();
    let d0 = s.diagnostics();
    let mut max_err: f64 = 0.0;
    let mut min_y = f64::INFINITY;
    for _ in 0..1500 {
        s.step().unwrap();
        let d = s.diagnostics();
        max_err = max_err.max((d.total - d0.total).abs() / d0.kinetic);
        min_y = s.state.particles.x.iter().map(|x| x[1]).fold(min_y, f64::min);
    }
    let d = s.diagnostics();
    eprintln!(
        "wall: vy momentum {:.3e}, min y {min_y:.3e}, budget {max_err:.2e}",
        d.momentum[1]
    );
    assert!(d.momentum[1] > 0.0, "block did not bounce");
    assert!(min_y > -0.5 * dx, "particles went through the wall: {min_y}");
    assert!(max_err < 1e-10);
    // Physical energy (with the penalty's stored energy) is conserved to O(dt^2).
    let phys = d.kinetic + d.internal + d.penalty_energy;
    assert!(
        (phys - d0.kinetic).abs() / d0.kinetic < 0.05,
        "{phys} vs {}",
        d0.kinetic
    );
}

#[test]
fn hourglass_control_keeps_the_budget_exact() {
    for d in [2usize, 3] {
        let cfg = SolverConfig {
            hourglass: Some(0.1),
            ..Default::default()
        };
        let (e, p, a) = if d == 2 {
            energy_run::<2>(10, material::paper_steel(), cfg, 80)
        } else {
            energy_run::<3>(6, material::paper_steel(), cfg, 40)
        };
        eprintln!("hourglass {d}D: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
        assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
    }
}

/// Renewing the hourglass reference (METHOD.md §10.4) keeps energy and momenta exact, happens
/// when the strain since the reference passes the limit, and changes nothing when it never
/// does (bit-identical to the fixed reference).
#[test]
fn hourglass_reference_renewal_keeps_the_budget_exact() {
    let run = |reset: Option<f64>| {
        let cfg = SolverConfig {
            hourglass: Some(0.1),
            hourglass_reset_strain: reset,
            ..Default::default()
        };
        let mut s = block::<2>(10, material::paper_steel(), cfg);
        let d0 = s.diagnostics();
        let mut e_err: f64 = 0.0;
        for _ in 0..80 {
            s.step().unwrap();
            let d = s.diagnostics();
            e_err = e_err.max((d.total - d0.total).abs() / d0.kinetic);
        }
        (s.diagnostics().hourglass_resets, e_err, s.state_bits())
    };
    let (resets, e, bits) = run(Some(1e-4));
    assert!(resets > 2, "the reference is renewed: {resets}");
    assert!(e < 1e-10, "{e}");
    let (never, _, bits_never) = run(Some(1e3));
    let (_, _, bits_fixed) = run(None);
    assert_eq!(never, 0);
    assert_eq!(bits_never, bits_fixed, "a limit never reached changes nothing");
    assert_ne!(bits, bits_fixed);
    eprintln!("renewals {resets}, energy {e:.2e}");
}

#[test]
fn elastic_constant_scalar_single_body_allocates_no_optional_fields() {
    let cfg = SolverConfig {
        smoothing: SmoothingModel::ConstantScalar,
        ..Default::default()
    };
    let mut s = block::<2>(10, material::paper_steel_elastic(), cfg);
    let names: Vec<&str> = s.plan().packages.iter().map(|p| p.name()).collect();
    assert_eq!(names, ["eos", "strength"], "plan");
    let fields: Vec<&str> = s.state.fields.describe().iter().map(|f| f.name).collect();
    assert_eq!(fields, ["deviatoric_stress"], "registered fields");
    assert!(s.state.plastic_state().is_none() && s.state.prescribed().is_none());
    assert!(s.viscous_pressure().is_none());
    assert!(s.walls().is_empty());
    // Constant smoothing: the kernels are built once, through steps and re-sorts.
    for _ in 0..120 {
        s.step().unwrap();
    }
    assert_eq!(s.kernel_builds(), 1);
    // A plastic tensor run with viscosity and hourglass control declares all of them.
    let cfg = SolverConfig {
        smoothing: SmoothingModel::Tensor,
        viscosity: Some(Viscosity {
            linear: 0.5,
            quadratic: 1.0,
        }),
        hourglass: Some(0.1),
        ..Default::default()
    };
    let mut s = block::<2>(10, material::paper_steel(), cfg);
    let names: Vec<&str> = s.plan().packages.iter().map(|p| p.name()).collect();
    assert_eq!(names, ["eos", "viscosity", "strength", "smoothing", "hourglass"]);
    assert!(s.state.plastic_state().is_some() && s.viscous_pressure().is_some());
    for _ in 0..3 {
        s.step().unwrap();
    }
    assert_eq!(
        s.kernel_builds(),
        4,
        "evolving smoothing rebuilds the kernels every step"
    );
}

#[test]
fn last_good_state_is_a_recent_guarded_copy_not_one_per_step() {
    let cfg = SolverConfig {
        last_good_every: 10,
        ..Default::default()
    };
    let mut s = block::<2>(8, material::paper_steel(), cfg);
    for _ in 0..25 {
        s.step().unwrap();
    }
    let good = s.last_good().expect("a copy is kept");
    assert_eq!(good.step, 20, "copied at the start of step 20");
    assert!(
        good.deviatoric_stress().is_some(),
        "the copy carries every registered field"
    );
    s.discard_last_good();
    s.step().unwrap();
    assert!(s.last_good().is_none());
}

#[test]
fn evaluate_forces_reproduces_the_step_forces() {
    let mut s = block::<2>(8, material::paper_steel(), SolverConfig::default());
    for _ in 0..5 {
        s.step().unwrap();
    }
    let before = s.forces().to_vec();
    // The viscosity-free forces depend only on the state, so a fresh evaluation agrees.
    let after = s.evaluate_forces().unwrap().to_vec();
    assert_eq!(before, after);
}

/// A support radius above half a periodic length stops the run (METHOD.md §4): a 1D
/// periodic line of 2.6 mm supports runs on a 6 mm period and stops on a 5 mm one.
#[test]
fn support_past_half_the_period_stops_the_run() {
    let dx = 1e-3;
    let mat = material::paper_steel_elastic();
    for (n, stops) in [(6usize, false), (5, true)] {
        let mut p = Particles::<1>::new();
        for i in 0..n {
            let x = Vect::<1>::new((i as f64 + 0.5) * dx);
            let v = Vect::<1>::new(1.0 * (2.0 * std::f64::consts::PI * x[0] / (n as f64 * dx)).sin());
            p.push(x, v, mat.rho0 * dx, mat.rho0, 1.3 * dx, 0, 0);
        }
        let mut domain = Domain::<1>::open();
        domain.periodic[0] = Some((0.0, n as f64 * dx));
        let state = State::new(p, vec![None; n]);
        let mut s = Solver::new(state, vec![mat.clone()], domain, SolverConfig::default()).unwrap();
        match s.step() {
            Err(e) if stops => assert!(
                matches!(e.cause, FailureCause::SupportExceedsPeriod { axis: 0, .. }),
                "{e}"
            ),
            Ok(_) if !stops => {}
            other => panic!("period {n} dx: {other:?}"),
        }
    }
}
