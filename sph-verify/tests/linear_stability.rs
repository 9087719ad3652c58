//! Linear stability of the discrete operator (`sph_core::linear_stability`, the study
//! `sph_verify::checks::linear_stability`): fast checks of the eigen-analysis on small
//! periodic 2D lattices, and the quick tier of the `linear_stability` check with its headline
//! metrics as an insta snapshot.
//!
//! Round-off bound for "no negative eigenvalue": `lambda_min >= -NEGATIVE_TOL lambda_max`
//! with `NEGATIVE_TOL = 1e-10`. The stiffness by central differences carries `≈ 1e-14` relative
//! error without pre-stress (truncation `(delta/h)^2`, `delta = 2^-23 dx`) and the self-adjoint
//! eigen-solver a backward error `≈ n eps ≈ 128 * 2.2e-16 ≈ 3e-14` for the 8x8 lattice, so the
//! measured minimum (`≈ -3e-15`) sits well inside the bound.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_core::linear_stability::*;
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::linear_stability::LinearStability;
use sph_verify::checks::linear_stability::*;

fn fpm_unstressed(n: usize, eta: f64, jittered: bool) -> (Model<2>, Spectrum, Dense) {
    let spec = if jittered {
        LatticeSpec::jittered(n, eta)
    } else {
        LatticeSpec::regular(n, eta)
    };
    let model = Model::new(
        periodic_lattice::<2>(spec),
        Variant::Fpm,
        0.0,
        VolumeModel::Continuity,
    );
    let k = model.stiffness();
    let s = spectrum(&k, &model.mass, 2, false).expect("eigenvalues");
    (model, s, k)
}

#[test]
fn unstressed_fpm_has_no_negative_eigenvalue_beyond_round_off() {
    for eta in [1.2, 1.5] {
        for jittered in [false, true] {
            let (_, s, _) = fpm_unstressed(8, eta, jittered);
            assert!(s.symmetric);
            assert_eq!(
                s.negative(),
                0,
                "h={eta} jittered={jittered}: min ratio {}",
                s.min_ratio()
            );
            assert!(
                s.min_ratio() >= -NEGATIVE_TOL,
                "h={eta} jittered={jittered}: lambda_min / lambda_max = {}",
                s.min_ratio()
            );
            // The bound is loose: the measured minimum is at the 1e-14 level.
            assert!(s.min_ratio() > -1e-13, "{}", s.min_ratio());
        }
    }
}

#[test]
fn unstressed_stiffness_is_symmetric_and_matches_the_analytic_material_stiffness() {
    for eta in [1.2, 1.5] {
        for jittered in [false, true] {
            let (model, s, k) = fpm_unstressed(8, eta, jittered);
            assert!(
                s.asymmetry <= 1e-13,
                "h={eta} jittered={jittered}: asymmetry {}",
                s.asymmetry
            );
            let ka = model.analytic_material_stiffness();
            let d = relative_difference(&k, &ka);
            assert!(d <= 1e-12, "h={eta} jittered={jittered}: FD vs analytic {d}");
        }
    }
    // The stabilised variant too (its hourglass forces are differenced with a large step).
    let model = Model::new(
        periodic_lattice::<2>(LatticeSpec::jittered(8, 1.5)),
        Variant::FpmStabilised,
        0.0,
        VolumeModel::Continuity,
    );
    let s = spectrum(&model.stiffness(), &model.mass, 2, false).unwrap();
    assert!(s.asymmetry <= 1e-12, "stabilised asymmetry {}", s.asymmetry);
}

#[test]
fn long_wave_branches_match_the_continuum_within_one_percent() {
    for eta in [1.2, 1.5] {
        let b = run_bloch(&BlochSpec::new(2, eta, Variant::Fpm, Prestress::Zero)).unwrap();
        let (el, es) = b.long_wave;
        let es = es.unwrap();
        assert!(el.abs() < 0.01, "h={eta}: c_L error {el}");
        assert!(es.abs() < 0.01, "h={eta}: c_S error {es}");
        // A second-order operator: the error grows like (k h)^2 (factor 4 from k dx = 0.1 to
        // about 0.2; the curve's first point is pi/32 = 0.098, the second 0.196).
        let (_, pts) = &b.curves[0];
        let e1 = 1.0 - pts[0].1;
        let e2 = 1.0 - pts[1].1;
        assert!((e2 / e1 - 4.0).abs() < 0.1, "error ratio {}", e2 / e1);
        assert!(b.extent < 0.5 * b.box_n as f64);
    }
}

#[test]
fn periodic_8x8_lattice_has_six_spurious_zero_modes_for_fpm() {
    for eta in [1.2, 1.5] {
        let (_, s, _) = fpm_unstressed(8, eta, false);
        assert_eq!(s.zero(), 8, "h={eta}: ratios {:?}", &s.eigenvalues[..10]);
        assert_eq!(s.zero() - 2, nyquist_spurious(2));
        // Jittered: no exact zero beyond the translations; the perturbed ones stay near zero.
        let (_, sj, _) = fpm_unstressed(8, eta, true);
        assert_eq!(sj.zero(), 2, "h={eta} jittered");
        assert!(sj.ratio(2) < 1e-3, "h={eta} jittered: {}", sj.ratio(2));
    }
    // The hourglass control removes them.
    let model = Model::new(
        periodic_lattice::<2>(LatticeSpec::regular(8, 1.2)),
        Variant::FpmStabilised,
        0.0,
        VolumeModel::Continuity,
    );
    let s = spectrum(&model.stiffness(), &model.mass, 2, false).unwrap();
    assert_eq!(s.zero(), 2);
    assert_eq!(s.negative(), 0);
}

#[test]
fn quick_tier_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&LinearStability, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}\n{:?}", r.verdict, r.warnings);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("negative_eigenvalues_fpm_unstressed"), 0.0);
    assert_eq!(m("spurious_zero_modes_fpm"), 6.0);
    assert_eq!(m("spurious_zero_modes_fpm_stabilised"), 0.0);
    assert!(m("long_wave_cL_rel_err_fpm") < 0.01);
    assert!(r.tables.iter().any(|t| t.name == "linear_stability_spectra"));
    assert!(!r.plots.is_empty());

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for (k, v) in &r.metrics {
        let counted = k.starts_with("negative_eigenvalues")
            || k.starts_with("spurious_zero_modes")
            || k.starts_with("complex_eigenvalues");
        let round_off = k.contains("asymmetry_unstressed")
            || k.starts_with("fd_vs")
            || k.starts_with("bloch_vs")
            || k.starts_with("zero_mode_gradient")
            || k.starts_with("min_eigenvalue_ratio")
            || (k.starts_with("bz_min") && v.abs() < 1e-10);
        let value = if counted {
            json!(*v as i64)
        } else if round_off {
            // Round-off sized: only that it is below 1e-10.
            json!(if v.abs() < 1e-10 { "round-off" } else { "LARGE" })
        } else {
            json!(format!("{v:.1e}"))
        };
        snap.insert(k.clone(), value);
    }
    insta::assert_json_snapshot!("linear_stability_quick_metrics", snap);
}
