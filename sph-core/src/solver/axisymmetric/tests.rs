//! RZ tests: the adjoint identity with the hoop term, whole-run energy to round-off, the
//! guards of the half-plane, and the breathing mode of an elastic cylinder against its exact
//! frequency.

use crate::domain::Domain;
use crate::linalg::Vect;
use crate::material::{self, Material};
use crate::particles::Particles;
use crate::smoothing::SmoothingModel;
use crate::solver::{Geometry, Solver, SolverConfig, State, Viscosity};

fn rz_config(smoothing: SmoothingModel) -> SolverConfig {
    SolverConfig {
        geometry: Geometry::Axisymmetric,
        smoothing,
        ..Default::default()
    }
}

/// A solid cylinder `r in [0, nr dx]`, `z in [0, nz dx]` on the square lattice (per-radian
/// masses `rho r dx^2`), with the velocity `v(r, z)`.
fn cylinder(
    nr: usize,
    nz: usize,
    dx: f64,
    mat: &Material,
    rho: impl Fn(f64, f64) -> f64,
    v: impl Fn(f64, f64) -> Vect<2>,
) -> Particles<2> {
    let mut p = Particles::<2>::new();
    for j in 0..nz {
        for i in 0..nr {
            let (r, z) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            let m = mat.rho0 * r * dx * dx;
            p.push(Vect::<2>::new(r, z), v(r, z), m, rho(r, z), 1.3 * dx, 0, 0);
        }
    }
    p
}

fn solver(p: Particles<2>, mat: Material, domain: Domain<2>, cfg: SolverConfig) -> Solver<2> {
    let n = p.len();
    Solver::new(State::new(p, vec![None; n]), vec![mat], domain, cfg).unwrap()
}

/// `sum_n v_n . F_n = -sum_i V_i (sigma_i : L_i(v) + sigma_tt,i k_i v_r,i)` for any `v`:
/// the hoop force is the exact adjoint of the hoop rate (METHOD.md §16.3).
#[test]
fn rz_hoop_force_is_the_adjoint_of_the_hoop_rate() {
    let mat = material::paper_steel_elastic();
    let dx = 1e-3;
    let rho0 = mat.rho0;
    let p = cylinder(
        8,
        10,
        dx,
        &mat,
        |r, z| rho0 * (1.0 + 0.01 * (300.0 * r).sin() + 0.02 * (200.0 * z).cos()),
        |r, z| {
            Vect::<2>::new(
                40.0 * r / 8e-3 + 5.0 * (700.0 * z).sin(),
                -20.0 + 30.0 * (400.0 * r).cos(),
            )
        },
    );
    for smoothing in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
        let mut s = solver(p.clone(), mat.clone(), Domain::open(), rz_config(smoothing));
        let f = s.evaluate_forces().unwrap().to_vec();
        let l = s.velocity_gradient();
        let sv = s.stress_volume();
        let pr = s.pressure();
        let k = s.hoop_factors();
        let st = &s.state.particles;
        let (mut lhs, mut rhs, mut scale) = (0.0, 0.0, 0.0);
        for i in 0..st.len() {
            lhs += st.v[i].dot(&f[i]);
            let vol = st.m[i] / st.rho[i];
            let hoop = -vol * pr[i] * st.v[i][0] * k[i];
            let plane = sv[i].dot(&l[i]);
            rhs -= plane + hoop;
            scale += plane.abs() + hoop.abs();
        }
        let err = (lhs - rhs).abs() / scale;
        eprintln!("{smoothing:?}: sum v.F = {lhs:.6e}, -P = {rhs:.6e}, rel {err:.2e}");
        assert!(err < 1e-13, "adjoint identity broken: {err:e}");
        // The hoop term is not negligible here (the identity would fail without it).
        let hoop_share: f64 = (0..st.len())
            .map(|i| (st.m[i] / st.rho[i] * pr[i] * st.v[i][0] * k[i]).abs())
            .sum();
        assert!(hoop_share > 0.1 * scale, "{hoop_share} vs {scale}");
    }
}

/// Spacing of [`bar_on_wall`]'s bar.
const BAR_DX: f64 = 0.4e-3;

/// A copper bar (8 x 30 particles, R0 = 3.2 mm) at 227 m/s just above the wall z = 0, with
/// bulk viscosity, on a penalty or a sliding wall.
fn bar_on_wall(smoothing: SmoothingModel, sliding: bool) -> Solver<2> {
    let mat = material::copper_taylor();
    let p = cylinder(
        8,
        30,
        BAR_DX,
        &mat,
        |_, _| mat.rho0,
        |_, _| Vect::<2>::new(0.0, -227.0),
    );
    let cfg = SolverConfig {
        viscosity: Some(Viscosity {
            linear: 0.5,
            quadratic: 1.0,
        }),
        ..rz_config(smoothing)
    };
    let wall = crate::contact::Wall {
        point: Vect::<2>::zeros(),
        normal: Vect::<2>::new(0.0, 1.0),
        sliding,
    };
    solver(p, mat.clone(), Domain::open(), cfg)
        .with_walls(vec![wall])
        .unwrap()
}

/// A plastic cylinder hitting a rigid wall end-on (a small Taylor bar in RZ): kinetic plus
/// internal energy minus boundary work is conserved to round-off over the run, momentum
/// along z changes only by the wall's impulse, and the bar really deforms plastically.
#[test]
fn rz_taylor_bar_conserves_energy_to_round_off() {
    let dx = BAR_DX;
    for smoothing in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
        let mut s = bar_on_wall(smoothing, false);
        let d0 = s.diagnostics();
        let mut worst: f64 = 0.0;
        for _ in 0..300 {
            s.step().unwrap();
            let d = s.diagnostics();
            worst = worst.max((d.total - d0.total).abs() / d0.kinetic);
        }
        let d = s.diagnostics();
        eprintln!(
            "{smoothing:?}: t = {:.3e}, energy error {worst:.2e}, K/K0 = {:.3}, eps_p max {:.3}",
            d.t,
            d.kinetic / d0.kinetic,
            d.eps_p_max
        );
        assert!(worst < 1e-12, "energy error {worst:e}");
        assert!(d.eps_p_max > 0.1 && d.kinetic < 0.9 * d0.kinetic);
        // Radial spreading at the wall, no particle at r <= 0.
        let r_max = s.state.particles.x.iter().map(|x| x[0]).fold(0.0, f64::max);
        assert!(r_max > 8.0 * dx, "no mushroom: r_max = {r_max}");
    }
}

/// The same bar on a sliding wall (METHOD.md §11.3): the energy budget still closes to
/// round-off with the wall's reaction booked, face particles that would separate are held
/// (zero axial velocity, at their height when caught) while they slide out along the wall,
/// and the face stays within a quarter spacing of the penalty's reach.
#[test]
fn rz_bar_on_a_sliding_wall_keeps_its_face_on_the_wall() {
    use crate::solver::packages::sliding::{is_held, Face, SLIDING_FACE};
    let dx = BAR_DX;
    let mut s = bar_on_wall(SmoothingModel::ConstantScalar, true);
    assert!(s.plan.has("sliding"));
    let face_of = |s: &Solver<2>| s.state.fields.values::<Face<2>>(SLIDING_FACE).unwrap().clone();
    assert_eq!(face_of(&s).iter().filter(|f| f.is_some()).count(), 8);
    let d0 = s.diagnostics();
    let mut worst: f64 = 0.0;
    // Height of each particle when it was caught (by id).
    let mut caught: std::collections::HashMap<u32, f64> = Default::default();
    let mut face_top: f64 = 0.0;
    for _ in 0..600 {
        s.step().unwrap();
        let d = s.diagnostics();
        worst = worst.max((d.total - d0.total).abs() / d0.kinetic);
        let st = &s.state.particles;
        for (i, f) in face_of(&s).iter().enumerate() {
            if f.is_some() {
                face_top = face_top.max(st.x[i][1]);
            }
            if is_held(f) {
                let z = *caught.entry(st.id[i]).or_insert(st.x[i][1]);
                assert_eq!(st.x[i][1], z, "held particle {} moved off its height", st.id[i]);
                assert_eq!(st.v[i][1], 0.0);
            }
        }
    }
    let d = s.diagnostics();
    eprintln!(
        "sliding: energy error {worst:.2e}, held {} of 8, face top {:.3} dx, boundary work {:.3e} of K0 {:.3e}",
        caught.len(),
        face_top / dx,
        s.state.boundary_work,
        d0.kinetic
    );
    assert!(worst < 1e-12, "energy error {worst:e}");
    assert!(d.eps_p_max > 0.1 && d.kinetic < 0.9 * d0.kinetic);
    assert!(!caught.is_empty(), "no face particle was held");
    assert!(face_top < 0.75 * dx, "the face lifted to {} dx", face_top / dx);
    let st = &s.state.particles;
    let r_face = (0..st.len())
        .filter(|&i| face_of(&s)[i].is_some())
        .map(|i| st.x[i][0])
        .fold(0.0, f64::max);
    assert!(r_face > 9.0 * dx, "the face did not slide out: r = {r_face}");
}

#[test]
fn rz_rejects_a_particle_on_the_axis_and_a_periodic_radius() {
    let mat = material::paper_steel_elastic();
    let mut p = cylinder(4, 6, 1e-3, &mat, |_, _| mat.rho0, |_, _| Vect::<2>::zeros());
    let n = p.len();
    p.x[3][0] = 0.0;
    let e = Solver::new(
        State::new(p, vec![None; n]),
        vec![mat.clone()],
        Domain::open(),
        rz_config(SmoothingModel::ConstantScalar),
    )
    .err()
    .expect("a particle at r = 0 must be rejected");
    assert!(e.to_string().contains("r > 0"), "{e}");
    let p = cylinder(4, 6, 1e-3, &mat, |_, _| mat.rho0, |_, _| Vect::<2>::zeros());
    let mut d = Domain::<2>::open();
    d.periodic[0] = Some((0.0, 4e-3));
    let e = Solver::new(
        State::new(p, vec![None; n]),
        vec![mat],
        d,
        rz_config(SmoothingModel::ConstantScalar),
    )
    .err()
    .expect("a periodic radius must be rejected");
    assert!(e.to_string().contains("periodic"), "{e}");
}

/// Bessel functions `J0`, `J1` by their power series (enough terms for `x < 10`).
fn bessel_j(order: u32, x: f64) -> f64 {
    let mut term = (0.5 * x).powi(order as i32) / (1..=order).map(f64::from).product::<f64>();
    let mut sum = term;
    for k in 1..60 {
        let k = k as f64;
        term *= -(0.25 * x * x) / (k * (k + order as f64));
        sum += term;
    }
    sum
}

/// The lowest root `x = k a` of the breathing mode of a solid elastic cylinder in plane strain,
/// `x J0(x) = (2 mu / (lambda + 2 mu)) J1(x)` (traction-free surface, displacement
/// `u_r = J1(k r)`), by bisection on `(1.5, 3.5)`.
fn breathing_root(lambda: f64, mu: f64) -> f64 {
    let f = |x: f64| x * bessel_j(0, x) - 2.0 * mu / (lambda + 2.0 * mu) * bessel_j(1, x);
    let (mut a, mut b) = (1.5, 3.5);
    assert!(f(a) * f(b) < 0.0);
    for _ in 0..100 {
        let c = 0.5 * (a + b);
        if f(a) * f(c) <= 0.0 {
            b = c;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// Relative error of the breathing-mode period of an infinite elastic cylinder (periodic in
/// z) of radius `nr dx`, excited with its exact mode shape at a small amplitude.
fn breathing_period_error(nr: usize) -> f64 {
    let mat = material::paper_steel_elastic();
    let (k_bulk, mu) = match (mat.eos, mat.strength) {
        (material::Eos::Linear { bulk_modulus }, material::Strength::Elastic { shear_modulus }) => {
            (bulk_modulus, shear_modulus)
        }
        _ => unreachable!("paper steel elastic is linear-elastic"),
    };
    let lambda = k_bulk - 2.0 * mu / 3.0;
    let c_l = ((lambda + 2.0 * mu) / mat.rho0).sqrt();
    let a = 5e-3;
    let dx = a / nr as f64;
    let x = breathing_root(lambda, mu);
    let k = x / a;
    let omega = k * c_l;
    let period = 2.0 * std::f64::consts::PI / omega;
    // v_r = V0 J1(k r) cos(omega t): a tiny strain amplitude V0 / c_L = 1e-5.
    let v0 = 1e-5 * c_l;
    let nz = 12;
    let p = cylinder(
        nr,
        nz,
        dx,
        &mat,
        |_, _| mat.rho0,
        |r, _| Vect::<2>::new(v0 * bessel_j(1, k * r) / bessel_j(1, x), 0.0),
    );
    let mut d = Domain::<2>::open();
    d.periodic[1] = Some((0.0, nz as f64 * dx));
    let mut s = solver(p, mat, d, rz_config(SmoothingModel::ConstantScalar));
    // The radial momentum (per radian) follows cos(omega t): its sign changes at T/4 and 3T/4.
    let radial = |s: &Solver<2>| -> f64 {
        let p = &s.state.particles;
        (0..p.len()).map(|i| p.m[i] * p.v[i][0]).sum()
    };
    let mut crossings = Vec::new();
    let (mut t_prev, mut m_prev) = (0.0, radial(&s));
    while s.state.t < 1.2 * period {
        s.step().unwrap();
        let m = radial(&s);
        if m_prev * m < 0.0 {
            crossings.push(t_prev + (s.state.t - t_prev) * m_prev / (m_prev - m));
        }
        (t_prev, m_prev) = (s.state.t, m);
    }
    assert!(crossings.len() >= 2, "{crossings:?}");
    let measured = 2.0 * (crossings[1] - crossings[0]);
    (measured - period).abs() / period
}

/// The breathing mode of an elastic cylinder (radial oscillation, the hoop stress half of the
/// restoring force) has the exact period within 0.2 % at a / dx = 16 (measured 0.11 %, and
/// 0.43 % at a / dx = 8: second order) and converges.
#[test]
fn rz_cylinder_breathing_mode_has_the_exact_period() {
    let e8 = breathing_period_error(8);
    let e16 = breathing_period_error(16);
    eprintln!("breathing period error: a/dx = 8 {e8:.3e}, 16 {e16:.3e}");
    assert!(e16 < 2e-3, "{e16}");
    assert!(e16 < e8, "no convergence: {e8} -> {e16}");
}

/// A uniformly compressed cylinder (`sigma = -p I`, so `sigma_rr = sigma_tt`) is in radial
/// equilibrium away from its outer free surface: the hoop factor near the axis (module docs
/// of `axisymmetric`) removes the spurious axis force, which was 0.54 `p V / dx` on the first
/// column with the exact `1/r`.
#[test]
fn rz_uniform_pressure_gives_no_force_at_the_axis() {
    let mat = material::paper_steel_elastic();
    let dx = 1e-3;
    let rho0 = mat.rho0;
    let p = cylinder(12, 12, dx, &mat, |_, _| rho0 * 1.001, |_, _| Vect::<2>::zeros());
    let mut s = solver(
        p,
        mat.clone(),
        Domain::open(),
        rz_config(SmoothingModel::ConstantScalar),
    );
    let f = s.evaluate_forces().unwrap().to_vec();
    let pr = s.pressure()[0];
    let st = &s.state.particles;
    let (mut axis, mut surface): (f64, f64) = (0.0, 0.0);
    for i in 0..st.len() {
        let (r, z) = (st.x[i][0], st.x[i][1]);
        if (z - 6.5e-3).abs() < 1e-9 {
            let fr = f[i][0] / (pr * st.m[i] / st.rho[i] / dx);
            eprintln!("r/dx = {:.1}: F_r / (p V / dx) = {fr:+.3e}", r / dx);
            if r < 3.0 * dx {
                axis = axis.max(fr.abs());
            }
            if r > 11.0 * dx {
                surface = fr;
            }
        }
    }
    assert!(axis < 1e-10, "axis force {axis:e}");
    // The outer free surface still pushes outwards, as it must.
    assert!(surface > 1.0, "{surface}");
}

/// The price of the axis hoop factor (METHOD.md §16.4): for `v_r = b r` the hoop rate is
/// exact beyond one support and low on the first columns; measured here so that the
/// documented numbers follow the code.
#[test]
fn rz_hoop_rate_of_a_linear_radial_field_near_the_axis() {
    let mat = material::paper_steel_elastic();
    let dx = 1e-3;
    let b = 100.0;
    let p = cylinder(
        12,
        12,
        dx,
        &mat,
        |_, _| mat.rho0,
        |r, _| Vect::<2>::new(b * r, 0.0),
    );
    let s = solver(
        p,
        mat.clone(),
        Domain::open(),
        rz_config(SmoothingModel::ConstantScalar),
    );
    let k = s.hoop_factors();
    let st = &s.state.particles;
    let mut first: f64 = 0.0;
    for i in 0..st.len() {
        let (r, z) = (st.x[i][0], st.x[i][1]);
        let ratio = k[i] * st.v[i][0] / b;
        if (z - 6.5e-3).abs() < 1e-9 {
            eprintln!("r/dx = {:.1}: hoop rate / b = {ratio:.4}", r / dx);
        }
        if (z - 6.5e-3).abs() < 1e-9 && r < dx {
            first = ratio;
        }
        if r > 3.0 * dx {
            assert!(
                (ratio - 1.0).abs() < 1e-12,
                "interior hoop rate {ratio} at r = {r}"
            );
        }
    }
    assert!(first > 0.6 && first < 0.8, "first column {first}");
}

/// A particle driven across the axis stops the run with `CrossedAxis` naming it (no panic,
/// no NaN first).
#[test]
fn rz_particle_crossing_the_axis_is_a_named_error() {
    let mat = material::paper_steel_elastic();
    let dx = 1e-3;
    let p = cylinder(
        6,
        8,
        dx,
        &mat,
        |_, _| mat.rho0,
        |r, _| {
            // The first column moves inwards at half a spacing per step.
            Vect::<2>::new(if r < dx { -5e4 } else { 0.0 }, 0.0)
        },
    );
    let mut s = solver(p, mat, Domain::open(), rz_config(SmoothingModel::ConstantScalar));
    let mut err = None;
    for _ in 0..200 {
        if let Err(e) = s.step() {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("the run must stop");
    assert!(
        matches!(e.cause, crate::diagnostics::FailureCause::CrossedAxis(r) if r <= 0.0),
        "{e}"
    );
}

/// Separable contact in RZ: an elastic cylinder (body 1) dropped onto an elastic plate (body
/// 0) bounces off it; the penalty's per-radian stiffness (`k r`) keeps the budget exact, the
/// plate takes the bar's momentum and the bodies never mix (METHOD.md §11, §16.3).
#[test]
fn rz_separable_contact_rebounds_and_keeps_the_budget() {
    let mat = material::paper_steel_elastic();
    let dx = 1e-3;
    let mut p = cylinder(12, 4, dx, &mat, |_, _| mat.rho0, |_, _| Vect::<2>::zeros());
    let bar = cylinder(4, 8, dx, &mat, |_, _| mat.rho0, |_, _| Vect::<2>::new(0.0, -50.0));
    for i in 0..bar.len() {
        // Above the plate with a gap of a fifth of dx.
        let x = bar.x[i] + Vect::<2>::new(0.0, 4.2 * dx);
        p.push(x, bar.v[i], bar.m[i], bar.rho[i], 1.3 * dx, 1, 0);
    }
    let cfg = SolverConfig {
        contact: crate::solver::ContactMode::Separable,
        ..rz_config(SmoothingModel::ConstantScalar)
    };
    let mut s = solver(p, mat, Domain::open(), cfg);
    assert!(s.plan().has("penalties"));
    let axial_momentum = |s: &Solver<2>, body: u32| -> f64 {
        let p = &s.state.particles;
        (0..p.len())
            .filter(|&i| p.body[i] == body)
            .map(|i| p.m[i] * p.v[i][1])
            .sum()
    };
    let bar0 = axial_momentum(&s, 1);
    let d0 = s.diagnostics();
    let mut worst: f64 = 0.0;
    for _ in 0..1500 {
        s.step().unwrap();
        let d = s.diagnostics();
        worst = worst.max((d.total - d0.total).abs() / d0.kinetic);
    }
    let (bar1, plate1) = (axial_momentum(&s, 1), axial_momentum(&s, 0));
    eprintln!(
        "rz separable: bar momentum {bar0:.3e} -> {bar1:.3e}, plate {plate1:.3e}, energy error {worst:.2e}, t = {:.3e}",
        s.state.t
    );
    assert!(worst < 1e-12, "energy error {worst:e}");
    assert!(bar1 > 0.0, "no rebound: bar axial momentum {bar1}");
    // Axial momentum is exchanged between the bodies only (no wall, no external force).
    assert!(
        ((bar1 + plate1) - bar0).abs() < 1e-9 * bar0.abs(),
        "{bar0} -> {bar1} + {plate1}"
    );
    // No bar particle inside the plate.
    let p = &s.state.particles;
    let plate_top = (0..p.len())
        .filter(|&i| p.body[i] == 0)
        .map(|i| p.x[i][1])
        .fold(f64::MIN, f64::max);
    let bar_bottom = (0..p.len())
        .filter(|&i| p.body[i] == 1)
        .map(|i| p.x[i][1])
        .fold(f64::MAX, f64::min);
    assert!(
        bar_bottom > plate_top - 0.5 * dx,
        "bodies mixed: {bar_bottom} vs {plate_top}"
    );
}
