use super::*;
use nalgebra::Matrix3;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn frob(a: &Matrix3<f64>) -> f64 {
    a.norm()
}

/// A general symmetric traceless tensor (Pa).
fn sample_deviator() -> Matrix3<f64> {
    deviatoric_part(&Matrix3::new(
        3.0e8, 1.2e8, -0.7e8, //
        1.2e8, -1.0e8, 0.4e8, //
        -0.7e8, 0.4e8, 0.5e8,
    ))
}

/// Skew matrix `[w]x` of the angular velocity `w` (so `L = [w]x` for `v = w x r`).
fn skew(w: [f64; 3]) -> Matrix3<f64> {
    Matrix3::new(
        0.0, -w[2], w[1], //
        w[2], 0.0, -w[0], //
        -w[1], w[0], 0.0,
    )
}

/// Rotation `exp(t [w]x)` (Rodrigues).
fn rotation(w: [f64; 3], t: f64) -> Matrix3<f64> {
    let om = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let k = skew([w[0] / om, w[1] / om, w[2] / om]);
    let th = om * t;
    Matrix3::identity() + k * th.sin() + k * k * (1.0 - th.cos())
}

fn mg_steel() -> Eos {
    Eos::MieGruneisen {
        c0: 4570.0,
        s: 1.49,
        gamma0: 1.93,
    }
}

// ----- EOS ---------------------------------------------------------------------------

#[test]
fn mie_gruneisen_continuous_value_and_slope_at_reference() {
    let eos = mg_steel();
    let (rho0, c0) = (7900.0, 4570.0);
    for &e in &[0.0, 2.0e5] {
        let p0 = eos.pressure(rho0, rho0, e);
        assert!(rel(p0, 1.93 * rho0 * e) < 1e-15 || (e == 0.0 && p0 == 0.0));
        for &delta in &[1e-6, 1e-7] {
            let rp = rho0 * (1.0 + delta);
            let rm = rho0 * (1.0 - delta);
            let pp = eos.pressure(rho0, rp, e);
            let pm = eos.pressure(rho0, rm, e);
            // Value: both branches tend to p0 (difference O(delta) from the slope only).
            let k = rho0 * c0 * c0;
            assert!(((pp - p0) - k * delta).abs() <= 5.0 * k * delta * delta + 1e-6 * k * delta);
            assert!(((p0 - pm) - k * delta).abs() <= 5.0 * k * delta * delta + 1e-6 * k * delta);
            // Slope: analytic one-sided derivatives both tend to c0^2.
            let (sp, _) = eos.pressure_derivatives(rho0, rp, e).unwrap();
            let (sm, _) = eos.pressure_derivatives(rho0, rm, e).unwrap();
            assert!(rel(sp, c0 * c0) < 10.0 * delta, "{sp}");
            assert!(rel(sm, c0 * c0) < 1e-14, "{sm}");
            // One-sided finite-difference slopes agree with c0^2 to O(delta).
            let fdp = (pp - p0) / (rp - rho0);
            let fdm = (p0 - pm) / (rho0 - rm);
            assert!(rel(fdp, c0 * c0) < 5.0 * delta + 1e-8, "{fdp}");
            assert!(rel(fdm, c0 * c0) < 1e-8, "{fdm}");
        }
    }
}

#[test]
fn mie_gruneisen_derivatives_match_finite_differences() {
    let eos = mg_steel();
    let rho0 = 7900.0;
    for &(mu, e) in &[(0.3, 1.0e5), (1.5, 3.0e6), (-0.2, 5.0e4)] {
        let rho = rho0 * (1.0 + mu);
        let (dpdrho, dpde) = eos.pressure_derivatives(rho0, rho, e).unwrap();
        let h = rho * 1e-6;
        let fd = (eos.pressure(rho0, rho + h, e) - eos.pressure(rho0, rho - h, e)) / (2.0 * h);
        assert!(rel(dpdrho, fd) < 1e-7, "mu {mu}: {dpdrho} vs {fd}");
        let he = 1.0;
        let fde = (eos.pressure(rho0, rho, e + he) - eos.pressure(rho0, rho, e - he)) / (2.0 * he);
        assert!(rel(dpde, fde) < 1e-6);
        assert_eq!(dpde, 1.93 * rho0);
    }
}

#[test]
fn mie_gruneisen_compression_limit_is_an_error() {
    let eos = mg_steel();
    let rho0 = 7900.0;
    let mu_lim = eos.compression_limit().unwrap();
    assert!(rel(mu_lim, 1.0 / 0.49) < 1e-15);
    let ok = eos.try_pressure(rho0, rho0 * (1.0 + 0.99 * mu_lim), 0.0);
    assert!(ok.unwrap().is_finite());
    for &f in &[1.0, 1.01, 3.0] {
        let err = eos
            .try_pressure(rho0, rho0 * (1.0 + f * mu_lim), 0.0)
            .unwrap_err();
        assert!(err.to_string().contains("compression limit"));
        assert!(eos.pressure(rho0, rho0 * (1.0 + f * mu_lim), 0.0).is_infinite());
        assert!(eos
            .bulk_sound_speed_sq(rho0, rho0 * (1.0 + f * mu_lim), 0.0)
            .is_infinite());
    }
    // s <= 1: no limit.
    let soft = Eos::MieGruneisen {
        c0: 1000.0,
        s: 0.9,
        gamma0: 1.0,
    };
    assert_eq!(soft.compression_limit(), None);
    assert!(soft.try_pressure(1000.0, 1.0e4, 0.0).is_ok());
}

#[test]
fn bulk_sound_speed_at_reference() {
    let rho0 = 7900.0;
    let c2 = mg_steel().bulk_sound_speed_sq(rho0, rho0, 0.0);
    assert!(rel(c2, 4570.0 * 4570.0) < 1e-15, "{c2}");
    assert!(rel(mg_steel().reference_bulk_modulus(rho0), rho0 * 4570.0 * 4570.0) < 1e-15);

    let lin = Eos::Linear {
        bulk_modulus: 466.0e9,
    };
    let c2 = lin.bulk_sound_speed_sq(7870.0, 7870.0, 0.0);
    assert!(rel(c2.sqrt(), (466.0e9_f64 / 7870.0).sqrt()) < 1e-15);
    // Linear: K / rho0 at any state.
    assert!(rel(lin.bulk_sound_speed_sq(7870.0, 9000.0, 1e6), 466.0e9 / 7870.0) < 1e-15);
    assert_eq!(lin.pressure(7870.0, 7870.0 * 1.01, 5e5), 466.0e9 * (1.01 - 1.0));
}

#[test]
fn bulk_sound_speed_is_floored_in_strong_expansion() {
    let eos = mg_steel();
    let rho0 = 7900.0;
    let floor = SOUND_SPEED_SQ_FLOOR_FRACTION * 4570.0 * 4570.0;
    // rho = 0.2 rho0: p = -0.8 rho0 c0^2 and c^2 = c0^2 + p gamma0 rho0 / rho^2 < 0.
    let c2 = eos.bulk_sound_speed_sq(rho0, 0.2 * rho0, 0.0);
    assert!(rel(c2, floor) < 1e-15, "{c2} vs {floor}");
    // Mild states are not affected by the floor.
    let c2 = eos.bulk_sound_speed_sq(rho0, 1.1 * rho0, 1e5);
    assert!(c2 > 4570.0 * 4570.0);
}

// ----- Elastic path and objectivity ---------------------------------------------------

#[test]
fn uniaxial_strain_elastic_path() {
    let g = 70e9;
    let strength = Strength::Elastic { shear_modulus: g };
    let mut s = Matrix3::zeros();
    let mut state = strength.initial_state();
    // 1D uniaxial compression: L = diag(eps_dot, 0, 0) (3x3 embedding).
    let eps_dot = -1.0e3;
    let dt = 1.0e-9;
    let steps = 100;
    let l = Matrix3::new(eps_dot, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..steps {
        let u = strength.update_deviatoric(&mut s, &mut state, &l, dt, 7870.0);
        assert_eq!(u, PlasticUpdate::default());
    }
    let strain = eps_dot * dt * steps as f64; // -1e-4 (compressive)
    let compressive = -strain;
    // s_xx = -(4/3) G |strain| in compression, s_yy = s_zz = (2/3) G |strain|.
    assert!(
        rel(s[(0, 0)], -(4.0 / 3.0) * g * compressive) < 1e-12,
        "{}",
        s[(0, 0)]
    );
    assert!(rel(s[(1, 1)], (2.0 / 3.0) * g * compressive) < 1e-12);
    assert!(rel(s[(2, 2)], (2.0 / 3.0) * g * compressive) < 1e-12);
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        assert_eq!(s[(i, j)], 0.0);
        assert_eq!(s[(j, i)], 0.0);
    }
    assert_eq!(state, Strength::Elastic { shear_modulus: g }.initial_state());
}

#[test]
fn jaumann_rigid_rotation_per_step_norm_identity() {
    // For s symmetric, <s, W s - s W> = 0, so one forward-Euler step of a pure rotation
    // changes |s|^2 by exactly dt^2 |W s - s W|^2: the first-order (objective) part is exact.
    let strength = Strength::Elastic { shear_modulus: 80e9 };
    let w = [3.0e3, -1.0e3, 2.0e3];
    let l = skew(w);
    let dt = 1.0e-8;
    let mut s = sample_deviator();
    let mut state = strength.initial_state();
    for _ in 0..100 {
        let before = s.norm_squared();
        let comm = l * s - s * l;
        let predicted = dt * dt * comm.norm_squared();
        strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
        let growth = s.norm_squared() - before;
        // Round-off of |s|^2 is ~1e-16 |s|^2; predicted growth is ~1e-9 |s|^2.
        assert!(
            (growth - predicted).abs() <= 1e-14 * before,
            "{growth} vs {predicted}"
        );
    }
}

#[test]
fn jaumann_rigid_rotation_small_dt_preserves_invariants_to_1e12() {
    // Bound: each step rotates exactly up to a remainder of norm <= 2 (|w| dt)^2 |s|
    // (second-order term of exp), so after N steps |s_N - R s_0 R^T| <= 2 N (|w| dt)^2 |s_0|
    // (times 1 + O(|w| dt)), and every invariant drifts by at most that relative amount
    // (times its Lipschitz constant). With |w| dt = 1e-8 and N = 2000: 4e-13.
    let strength = Strength::Elastic { shear_modulus: 80e9 };
    let w = [6.0, -2.0, 3.0]; // |w| = 7 rad/s
    let om = 7.0;
    let dt = 1e-8 / om;
    let n = 2000;
    let l = skew(w);
    let s0 = sample_deviator();
    let mut s = s0;
    let mut state = strength.initial_state();
    for _ in 0..n {
        strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
    }
    let bound = 2.0 * n as f64 * (om * dt).powi(2);
    assert!(bound < 1e-12);
    let exact = rotation(w, n as f64 * dt) * s0 * rotation(w, n as f64 * dt).transpose();
    // Round-off allowance: ~1e-16 per step, accumulated.
    let allowance = 1e-12;
    assert!(frob(&(s - exact)) / frob(&s0) <= bound + allowance);
    assert!(rel(von_mises_stress(&s), von_mises_stress(&s0)) <= bound + allowance);
    assert!(rel(s.determinant(), s0.determinant()) <= 3.0 * bound + allowance);
    assert!(s.trace().abs() <= 1e-15 * frob(&s0));
    // It did rotate: the change is far above the tolerance.
    assert!(frob(&(s - s0)) / frob(&s0) > 1e-6);
}

#[test]
fn jaumann_rigid_rotation_finite_angle_drift_is_first_order_in_dt() {
    // One radian of rotation. |s| grows by exactly dt^2 |Ws - sW|^2 <= 4 (|w| dt)^2 |s|^2 per
    // step, so J2_N / J2_0 - 1 lies in [0, (1 + 4 (|w| dt)^2)^(N/2) - 1] ~ 2 N (|w| dt)^2 =
    // 2 theta |w| dt, and halving dt halves the drift.
    let strength = Strength::Elastic { shear_modulus: 80e9 };
    let w = [0.0, 0.0, 1.0e4];
    let om = 1.0e4;
    let theta = 1.0;
    let l = skew(w);
    let s0 = sample_deviator();
    let mut drifts = Vec::new();
    let mut errors = Vec::new();
    for &n in &[2000usize, 4000, 8000] {
        let dt = theta / (om * n as f64);
        let mut s = s0;
        let mut state = strength.initial_state();
        for _ in 0..n {
            strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
            assert!(s.trace().abs() <= 1e-14 * frob(&s0));
        }
        let drift = von_mises_stress(&s) / von_mises_stress(&s0) - 1.0;
        let bound = (1.0 + 4.0 * (om * dt).powi(2)).powf(n as f64 / 2.0) - 1.0;
        assert!(drift >= 0.0 && drift <= bound, "drift {drift} bound {bound}");
        let r = rotation(w, theta / om);
        let err = frob(&(s - r * s0 * r.transpose())) / frob(&s0);
        assert!(err <= 2.2 * n as f64 * (om * dt).powi(2), "{err}");
        drifts.push(drift);
        errors.push(err);
    }
    for k in 0..2 {
        let ratio = drifts[k] / drifts[k + 1];
        assert!((ratio - 2.0).abs() < 0.05, "drift ratio {ratio}");
        let ratio = errors[k] / errors[k + 1];
        assert!((ratio - 2.0).abs() < 0.05, "error ratio {ratio}");
    }
}

#[test]
fn none_strength_keeps_zero_deviator() {
    let strength = Strength::None;
    let mut s = sample_deviator();
    let mut st = strength.initial_state();
    let l = Matrix3::new(1.0, 2.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0);
    let u = strength.update_deviatoric(&mut s, &mut st, &l, 1e-6, 1000.0);
    assert_eq!(s, Matrix3::zeros());
    assert!(!u.yielded);
    assert_eq!(strength.shear_modulus(), 0.0);
    assert!(!strength.has_plasticity());
}

// ----- Return mapping -------------------------------------------------------------------

fn uniaxial(eps_dot: f64) -> Matrix3<f64> {
    Matrix3::new(eps_dot, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
}

#[test]
fn perfect_plastic_radial_return_lands_on_yield_surface() {
    let (g, y, rho) = (77e9, 0.34e9, 7900.0);
    let strength = Strength::PerfectPlastic {
        shear_modulus: g,
        yield_stress: y,
    };
    // Below yield: purely elastic, no return.
    let mut s = Matrix3::zeros();
    let mut st = strength.initial_state();
    let dt = 1e-6;
    let u = strength.update_deviatoric(&mut s, &mut st, &uniaxial(-0.25 * y / g / dt), dt, rho);
    assert!(!u.yielded && u.d_eps_p == 0.0 && st.eps_p == 0.0);
    assert!(rel(von_mises_stress(&s), 0.5 * y) < 1e-12);

    // One step to a uniaxial strain of -Y/G from zero: trial J2 = 2G |eps| = 2Y.
    let mut s = Matrix3::zeros();
    let mut st = strength.initial_state();
    let l = uniaxial(-y / g / dt);
    let mut trial = s;
    elastic_deviatoric_update(&mut trial, &l, dt, g);
    assert!(rel(von_mises_stress(&trial), 2.0 * y) < 1e-12);
    let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
    assert!(u.yielded);
    assert!(rel(von_mises_stress(&s), y) < 1e-12, "{}", von_mises_stress(&s));
    let expected = y / (3.0 * g); // (J2* - Y) / (3G)
    assert!(rel(u.d_eps_p, expected) < 1e-12);
    assert_eq!(st.eps_p, u.d_eps_p);
    assert!(rel(u.plastic_work_per_mass, y * expected / rho) < 1e-12);
    // Radial: same direction as the trial stress.
    assert!(frob(&(s - trial * 0.5)) <= 1e-12 * frob(&s));
    // Temperature is not tracked by this model.
    assert_eq!(st.temperature, DEFAULT_TEMPERATURE);
}

#[test]
fn linear_hardening_yield_grows_by_h_times_plastic_increment() {
    let (e, nu) = (117e9, 0.35);
    let (_, g) = from_young_poisson(e, nu).unwrap();
    let (y0, h, rho) = (400e6, 100e6, 8930.0);
    let strength = Strength::LinearHardening {
        shear_modulus: g,
        yield_stress: y0,
        hardening_modulus: h,
    };
    let mut s = Matrix3::zeros();
    let mut st = strength.initial_state();
    let dt = 1e-6;
    let l = uniaxial(-1.5 * y0 / g / dt); // trial J2 = 3 Y0 after the first step
    let mut y_prev = strength.yield_stress(&st);
    assert_eq!(y_prev, y0);
    for step in 0..4 {
        let mut trial = s;
        elastic_deviatoric_update(&mut trial, &l, dt, g);
        let j2_trial = von_mises_stress(&trial);
        let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
        assert!(u.yielded, "step {step}");
        let expected = (j2_trial - y_prev) / (3.0 * g + h);
        assert!(rel(u.d_eps_p, expected) < 1e-12);
        let y_now = strength.yield_stress(&st);
        assert!(rel(y_now - y_prev, h * u.d_eps_p) < 1e-9, "step {step}");
        assert!(rel(y_now, y0 + h * st.eps_p) < 1e-15);
        assert!(rel(von_mises_stress(&s), y_now) < 1e-12);
        assert!(rel(u.plastic_work_per_mass, y_now * u.d_eps_p / rho) < 1e-12);
        y_prev = y_now;
    }
    assert!(y_prev > y0);
}

fn jc_4340() -> Strength {
    // 4340 steel (Johnson & Cook 1985).
    Strength::JohnsonCook {
        shear_modulus: 77.5e9,
        a: 792e6,
        b: 510e6,
        n: 0.26,
        c: 0.014,
        eps_dot0: 1.0,
        m: 1.03,
        t_room: 293.0,
        t_melt: 1793.0,
        heat_capacity: 477.0,
        taylor_quinney: 0.9,
    }
}

#[test]
fn johnson_cook_consistency_and_heating() {
    let strength = jc_4340();
    strength.validate().unwrap();
    let g = strength.shear_modulus();
    let (beta, cp, rho) = (0.9, 477.0, 7830.0);
    // (initial eps_p, initial T, trial J2 / current yield, dt) covering eps_p = 0 (infinite
    // hardening slope), warm material, rates near and far above eps_dot0.
    let cases = [
        (0.0, 293.0, 2.0, 1e-8),
        (0.05, 293.0, 1.001, 1e-8),
        (0.3, 900.0, 3.0, 1e-7),
        (0.1, 250.0, 1.5, 1e-9),
        (0.02, 500.0, 1.2, 1.0), // slow: rate straddles eps_dot0
        (0.02, 500.0, 1.0 + 1e-9, 1e-3),
    ];
    for &(eps0, t0, factor, dt) in &cases {
        let mut st = PlasticState {
            eps_p: eps0,
            temperature: t0,
        };
        let y_static = strength.yield_stress(&st);
        // Trial J2 = 2G |strain| in uniaxial strain from s = 0.
        let strain = factor * y_static / (2.0 * g);
        let l = uniaxial(-strain / dt);
        let mut s = Matrix3::zeros();
        let mut trial = s;
        elastic_deviatoric_update(&mut trial, &l, dt, g);
        let j2_trial = von_mises_stress(&trial);
        let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
        assert!(u.yielded);
        let d = u.d_eps_p;
        assert!(d > 0.0);
        let y_final = strength.flow_stress(eps0 + d, d / dt, t0);
        let residual = (j2_trial - 3.0 * g * d - y_final) / y_final;
        assert!(
            residual.abs() < 1e-10,
            "case {eps0} {t0} {factor}: residual {residual}"
        );
        assert!(rel(von_mises_stress(&s), y_final) < 1e-12);
        assert!(rel(st.eps_p, eps0 + d) < 1e-15);
        assert!(rel(u.plastic_work_per_mass, y_final * d / rho) < 1e-12);
        let dtemp = beta * y_final * d / (rho * cp);
        // T is stored in absolute kelvin: compare the rise up to the rounding of T itself.
        let rise = st.temperature - t0;
        assert!(
            (rise - dtemp).abs() <= 1e-12 * dtemp + 4.0 * f64::EPSILON * st.temperature,
            "{rise} vs {dtemp}"
        );
        assert!(dtemp > 0.0);
        // Rate hardening raises the flow stress above the static one at high rates.
        if d / dt > 1.0 {
            assert!(y_final > strength.flow_stress(eps0 + d, 0.0, t0));
        }
    }
}

#[test]
fn johnson_cook_melted_material_carries_no_shear() {
    let strength = jc_4340();
    let mut st = PlasticState {
        eps_p: 0.1,
        temperature: 2000.0,
    };
    assert_eq!(strength.yield_stress(&st), 0.0);
    let mut s = Matrix3::zeros();
    let u = strength.update_deviatoric(&mut s, &mut st, &uniaxial(-1e3), 1e-8, 7830.0);
    assert!(u.yielded);
    assert!(frob(&s) <= 1e-20);
    assert_eq!(u.plastic_work_per_mass, 0.0);
    // T below room: T* clamped to 0, no thermal softening.
    let cold = strength.flow_stress(0.0, 0.0, 100.0);
    assert!(rel(cold, 792e6) < 1e-15);
    // Rate below eps_dot0: factor 1.
    assert_eq!(strength.flow_stress(0.0, 0.5, 293.0), 792e6);
}

#[test]
fn tracelessness_and_symmetry_preserved() {
    // A deterministic sequence of general (non-symmetric, non-solenoidal) velocity
    // gradients.
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let models = [
        Strength::Elastic { shear_modulus: 70e9 },
        Strength::PerfectPlastic {
            shear_modulus: 70e9,
            yield_stress: 1.2e9,
        },
        copper_taylor().strength,
        jc_4340(),
    ];
    for model in models {
        let mut s = Matrix3::zeros();
        let mut st = model.initial_state();
        let mut yielded = 0;
        for _ in 0..3000 {
            let mut l = Matrix3::zeros();
            for i in 0..3 {
                for j in 0..3 {
                    l[(i, j)] = 1.0e4 * next();
                }
            }
            let dt = 1e-7;
            let before = st;
            let u = model.update_deviatoric(&mut s, &mut st, &l, dt, 7900.0);
            yielded += u.yielded as usize;
            assert!(s.trace().abs() <= 1e-14 * frob(&s).max(1.0));
            for i in 0..3 {
                for j in 0..3 {
                    assert_eq!(s[(i, j)], s[(j, i)]);
                }
            }
            if model.has_plasticity() {
                // Never outside the flow stress the step used (Johnson-Cook: at the step's
                // plastic rate and starting temperature).
                let y = model.flow_stress(st.eps_p, u.d_eps_p / dt, before.temperature);
                assert!(von_mises_stress(&s) <= y * (1.0 + 1e-12));
                assert!(st.eps_p >= before.eps_p);
            }
        }
        if model.has_plasticity() {
            assert!(yielded > 0, "{model:?} never yielded");
        }
    }
}

// ----- Validation ------------------------------------------------------------------------

#[test]
fn validation_errors_name_the_field() {
    let mut m = paper_steel();
    m.rho0 = 0.0;
    let err = m.validate().unwrap_err();
    assert_eq!(err.field, "rho0");
    assert!(err.to_string().starts_with("field `rho0`: "), "{err}");

    let mut m = paper_steel();
    m.rho0 = f64::NAN;
    assert_eq!(m.validate().unwrap_err().field, "rho0");

    let mut m = copper_taylor();
    m.strength = Strength::LinearHardening {
        shear_modulus: 40e9,
        yield_stress: 400e6,
        hardening_modulus: -1.0,
    };
    assert_eq!(m.validate().unwrap_err().field, "strength.hardening_modulus");

    let mut m = paper_steel();
    m.strength = Strength::PerfectPlastic {
        shear_modulus: 70e9,
        yield_stress: f64::INFINITY,
    };
    assert_eq!(m.validate().unwrap_err().field, "strength.yield_stress");

    let mut m = paper_steel();
    m.eos = Eos::Linear { bulk_modulus: -1.0 };
    assert_eq!(m.validate().unwrap_err().field, "eos.bulk_modulus");

    let mut m = steel_mie_gruneisen();
    m.eos = Eos::MieGruneisen {
        c0: 0.0,
        s: 1.49,
        gamma0: 1.93,
    };
    assert_eq!(m.validate().unwrap_err().field, "eos.c0");

    let mut m = paper_steel_elastic();
    m.strength = Strength::Elastic { shear_modulus: 0.0 };
    assert_eq!(m.validate().unwrap_err().field, "strength.shear_modulus");

    let jc_with = |f: &dyn Fn(&mut Strength)| {
        let mut s = jc_4340();
        f(&mut s);
        let m = Material {
            name: "jc".into(),
            rho0: 7830.0,
            eos: Eos::Linear { bulk_modulus: 160e9 },
            strength: s,
        };
        m.validate().unwrap_err()
    };
    let err = jc_with(&|s| {
        if let Strength::JohnsonCook { t_melt, .. } = s {
            *t_melt = 293.0;
        }
    });
    assert_eq!(err.field, "strength.t_melt");
    let err = jc_with(&|s| {
        if let Strength::JohnsonCook { heat_capacity, .. } = s {
            *heat_capacity = 0.0;
        }
    });
    assert_eq!(err.field, "strength.heat_capacity");
    let err = jc_with(&|s| {
        if let Strength::JohnsonCook { taylor_quinney, .. } = s {
            *taylor_quinney = 1.1;
        }
    });
    assert_eq!(err.field, "strength.taylor_quinney");
    assert!(err.to_string().contains("[0, 1]"));

    let mut m = paper_steel();
    m.name = " ".into();
    assert_eq!(m.validate().unwrap_err().field, "name");
}

#[test]
fn young_poisson_conversion() {
    let (k, g) = from_young_poisson(200e9, 0.3).unwrap();
    assert!(rel(k, 200e9 / 1.2) < 1e-15);
    assert!(rel(g, 200e9 / 2.6) < 1e-15);
    assert_eq!(from_young_poisson(200e9, 0.5).unwrap_err().field, "poisson_ratio");
    assert_eq!(
        from_young_poisson(200e9, -1.0).unwrap_err().field,
        "poisson_ratio"
    );
    assert_eq!(from_young_poisson(0.0, 0.3).unwrap_err().field, "youngs_modulus");
    assert_eq!(
        from_young_poisson(f64::NAN, 0.3).unwrap_err().field,
        "youngs_modulus"
    );
    let k = bulk_from_young_shear(200e9, 70e9).unwrap();
    assert!(rel(k, 200e9 * 70e9 / (3.0 * 10e9)) < 1e-15);
    assert!(bulk_from_young_shear(210e9, 70e9).is_err());
    // Round trip: K from (E, G) equals K from (E, nu).
    let (k2, g2) = from_young_poisson(200e9, 200e9 / (2.0 * 70e9) - 1.0).unwrap();
    assert!(rel(k2, k) < 1e-12 && rel(g2, 70e9) < 1e-15);
}

// ----- Presets, sound speed, serde ----------------------------------------------------

#[test]
fn presets_are_valid_and_named() {
    for &name in preset_names() {
        let m = preset(name).unwrap_or_else(|| panic!("{name}"));
        assert_eq!(m.name, name);
        m.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = m.longitudinal_sound_speed(m.rho0, 0.0);
        assert!(c.is_finite() && c > 1000.0, "{name}: {c}");
    }
    assert!(preset("unobtainium").is_none());

    let ps = paper_steel();
    assert!(rel(ps.eos.reference_bulk_modulus(ps.rho0), 466.666_666_666_666_7e9) < 1e-12);
    assert_eq!(ps.strength.shear_modulus(), 70e9);
    assert_eq!(
        paper_steel_printed_yield().strength,
        Strength::PerfectPlastic {
            shear_modulus: 70e9,
            yield_stress: 1.2e6
        }
    );
    assert!(!paper_steel_elastic().strength.has_plasticity());
    assert!(ps.strength.has_plasticity());
    let cu = copper_taylor();
    assert!(rel(cu.eos.reference_bulk_modulus(cu.rho0), 130e9) < 1e-12);
    assert!(rel(cu.strength.shear_modulus(), 117e9 / 2.7) < 1e-12);
    let mg = steel_mie_gruneisen();
    assert!(rel(mg.eos.reference_bulk_modulus(mg.rho0), 7900.0 * 4570.0 * 4570.0) < 1e-15);
}

#[test]
fn longitudinal_sound_speed_formula() {
    let ps = paper_steel();
    let k = ps.eos.reference_bulk_modulus(ps.rho0);
    let expected = ((k + 4.0 / 3.0 * 70e9) / 7870.0).sqrt();
    assert!(rel(ps.longitudinal_sound_speed(7870.0, 0.0), expected) < 1e-15);
    // About 8.4 km/s for the paper's moduli.
    assert!((ps.longitudinal_sound_speed(7870.0, 0.0) - 8435.0).abs() < 5.0);
    let mut fluid = steel_mie_gruneisen();
    fluid.strength = Strength::None;
    assert!(rel(fluid.longitudinal_sound_speed(7900.0, 0.0), 4570.0) < 1e-15);
    let mg = steel_mie_gruneisen();
    let cl = ((7900.0 * 4570.0f64.powi(2) + 4.0 / 3.0 * 77e9) / 7900.0).sqrt();
    assert!(rel(mg.longitudinal_sound_speed(7900.0, 0.0), cl) < 1e-15);
}

#[test]
fn serde_toml_round_trip_and_tags() {
    let text = r#"
name = "steel"
rho0 = 7900.0

[eos]
type = "mie-gruneisen"
c0 = 4570.0
s = 1.49
gamma0 = 1.93

[strength]
type = "perfect-plastic"
shear_modulus = 77e9
yield_stress = 0.34e9
"#;
    let m: Material = toml::from_str(text).unwrap();
    let mut expected = steel_mie_gruneisen();
    expected.name = "steel".into();
    assert_eq!(m, expected);

    let fluid: Material = toml::from_str(
        "name = \"w\"\nrho0 = 1000.0\n[eos]\ntype = \"linear\"\nbulk_modulus = 2.2e9\n[strength]\ntype = \"none\"\n",
    )
    .unwrap();
    assert_eq!(fluid.strength, Strength::None);

    // Typos are rejected.
    let typo = text.replace("yield_stress", "yeild_stress");
    assert!(toml::from_str::<Material>(&typo).is_err());

    for &name in preset_names() {
        let m = preset(name).unwrap();
        let s = toml::to_string(&m).unwrap();
        let back: Material = toml::from_str(&s).unwrap();
        assert_eq!(back, m, "{s}");
    }
    let jc = Material {
        name: "jc".into(),
        rho0: 7830.0,
        eos: Eos::Linear { bulk_modulus: 160e9 },
        strength: jc_4340(),
    };
    let s = toml::to_string(&jc).unwrap();
    assert!(s.contains("type = \"johnson-cook\""), "{s}");
    assert_eq!(toml::from_str::<Material>(&s).unwrap(), jc);
    let s = toml::to_string(&copper_taylor()).unwrap();
    assert!(s.contains("type = \"linear-hardening\""), "{s}");
}
