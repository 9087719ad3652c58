//! Quick tier of the `plate_impact_1d` check (symmetric steel plate impact in uniaxial strain
//! against the exact elastic-plastic solution), with its headline metrics as an insta
//! snapshot.
//!
//! The snapshot rounds so that it is stable across machines: relative errors to two
//! significant digits (`{:.1e}`), round-off-sized diagnostics as an order of magnitude
//! bucket, plateau widths and resolutions as integers. Wall times are not snapshotted.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::plate_impact_1d::{PlateImpact1d, ENERGY_TOL, PLATEAU_TOL, SPEED_TOL};

fn two_digits(x: f64) -> Value {
    json!(format!("{x:.1e}"))
}

/// Round-off diagnostics: only whether they are below a bound (their digits are noise).
fn below(x: f64, bound: f64) -> Value {
    json!(format!("< {bound:e}: {}", x < bound))
}

#[test]
fn plate_impact_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&PlateImpact1d, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    // The headline (paper steel, linear EOS, 800 m/s) wave speeds, and every case's speeds
    // and final plateau, within the tolerances.
    assert!(m("precursor_speed_rel_err") <= SPEED_TOL);
    assert!(m("plastic_wave_speed_rel_err") <= SPEED_TOL);
    assert!(m("energy_rel_err_max") <= ENERGY_TOL);
    for case in ["v200_linear", "v800_linear", "v200_mg", "v800_mg"] {
        for q in ["precursor_speed_rel_err", "plastic_wave_speed_rel_err"] {
            assert!(m(&format!("{case}_{q}")) <= SPEED_TOL, "{case} {q}");
        }
        assert!(
            m(&format!("{case}_final_stress_rel_err")) <= PLATEAU_TOL,
            "{case}"
        );
    }
    assert!(r.tables.iter().any(|t| t.name == "results"));
    assert!(r.tables.iter().any(|t| t.name == "exact"));
    assert!(r.plots.iter().any(|p| p.name == "profile_v800_linear"));
    assert!(r.plots.iter().any(|p| p.name == "profile_v200_linear"));
    assert!(r.plots.iter().any(|p| p.name == "error_vs_dx_v800_linear"));
    assert!(
        r.markdown.contains("Hugoniot elastic limit"),
        "derivation included"
    );

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for k in [
        "precursor_speed_rel_err",
        "plastic_wave_speed_rel_err",
        "plateau_stress_rel_err",
        "plateau_density_rel_err",
        "plateau_velocity_rel_err",
    ] {
        snap.insert(k.into(), two_digits(m(k)));
    }
    for case in ["v200_linear", "v800_linear", "v200_mg", "v800_mg"] {
        for q in [
            "precursor_speed_rel_err",
            "plastic_wave_speed_rel_err",
            "plateau_stress_rel_err",
            "plateau_density_rel_err",
            "plateau_velocity_rel_err",
            "hel_stress_rel_err",
            "final_stress_rel_err",
            "odd_even_velocity",
        ] {
            let key = format!("{case}_{q}");
            snap.insert(key.clone(), two_digits(m(&key)));
        }
        for q in ["hel_width_dx", "particles_per_plate"] {
            let key = format!("{case}_{q}");
            snap.insert(key.clone(), json!(m(&key).round() as i64));
        }
    }
    snap.insert("energy_rel_err_max".into(), below(m("energy_rel_err_max"), 1e-12));
    snap.insert(
        "momentum_rel_err_max".into(),
        below(m("momentum_rel_err_max"), 1e-12),
    );
    snap.insert(
        "symmetry_rel_err_max".into(),
        below(m("symmetry_rel_err_max"), 1e-9),
    );
    insta::assert_json_snapshot!("plate_impact_quick_metrics", snap);
}
