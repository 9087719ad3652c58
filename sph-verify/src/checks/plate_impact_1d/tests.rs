use super::tables::order;
use super::*;

#[test]
fn exact_materials_are_the_solver_materials() {
    let lin = exact_material(&EosCase::Linear.material()).unwrap();
    let mg = exact_material(&EosCase::MieGruneisen.material()).unwrap();
    let p = PlateMaterial::paper_steel();
    assert_eq!(lin.rho0, p.rho0);
    assert_eq!(lin.shear_modulus, p.shear_modulus);
    assert_eq!(lin.yield_stress, p.yield_stress);
    match (lin.eos, p.eos) {
        (ExactEos::Linear { k: a }, ExactEos::Linear { k: b }) => {
            assert!((a - b).abs() <= 1e-14 * b, "{a} vs {b}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(mg, PlateMaterial::mie_gruneisen_steel(YIELD_STRESS));
    let jc = Material {
        strength: Strength::LinearHardening {
            shear_modulus: 1.0,
            yield_stress: 1.0,
            hardening_modulus: 1.0,
        },
        ..material::paper_steel()
    };
    assert!(exact_material(&jc).is_err());
}

#[test]
fn every_case_is_two_wave_and_measured_before_the_rear_surface() {
    for c in cases() {
        let e = Exact::of(&c).unwrap();
        let [t1, t2] = e.times();
        assert!(t1 < t2);
        // The precursor is inside the plate at t2 with a fifth of the plate to spare.
        let x_pre = e.precursor().xi * t2;
        let x_rear = PLATE_THICKNESS - 0.5 * c.speed * t2;
        assert!(x_rear - x_pre > 0.19 * PLATE_THICKNESS, "{}", c.key());
        let ((a, b), (f0, f1)) = e.windows(t2);
        assert!(e.plastic().xi * t2 < a && a < b && b < x_pre);
        assert!(0.0 < f0 && f0 < f1 && f1 < e.plastic().xi * t2);
    }
}

#[test]
fn crossings_and_plateaus_of_a_synthetic_profile() {
    // Two steps: 10 up to x = 0.3, 4 up to x = 0.7, 0 beyond.
    let x: Vec<f64> = (0..100).map(|k| (k as f64 + 0.5) * 0.01).collect();
    let stress: Vec<f64> = x
        .iter()
        .map(|&x| {
            if x < 0.3 {
                10.0
            } else if x < 0.7 {
                4.0
            } else {
                0.0
            }
        })
        .collect();
    let prof = Profile {
        rho: vec![1.0; 100],
        u: vec![2.0; 100],
        sxx: vec![0.0; 100],
        x,
        stress,
    };
    let pre = prof.leading_crossing(2.0).unwrap();
    assert!((pre - 0.7).abs() < 0.01, "{pre}");
    let pl = prof.crossing_outward_from(0.15, 7.0).unwrap();
    assert!((pl - 0.3).abs() < 0.01, "{pl}");
    let p = prof.plateau(0.35, 0.65).unwrap();
    assert_eq!((p.stress, p.count), (4.0, 30));
    assert!(prof.crossing_outward_from(0.5, 7.0).is_none());
    assert!(prof.plateau(2.0, 3.0).is_none());
}

#[test]
fn observed_order_of_a_power_law() {
    let o = order(Some(4e-2), Some(1e-2), 2.0, 1.0).unwrap();
    assert!((o - 2.0).abs() < 1e-12);
    assert!(order(Some(0.0), Some(1e-2), 2.0, 1.0).is_none());
    assert!(order(None, Some(1e-2), 2.0, 1.0).is_none());
}
