//! Quick tier of the `wave_speed` check (elastic wave speeds), with its headline metrics as an
//! insta snapshot.
//!
//! The snapshot rounds the metrics so that it is stable across machines: the dispersion errors
//! (truncation errors, 1e-3 and above) to two significant digits, observed orders to one
//! decimal. Quantities at round-off or nonlinearity level (deviation from the linearised
//! discrete model, tensor against scalar smoothing, energy change) are only bounded, not
//! snapshotted.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::wave_speed::WaveSpeed;

fn two_digits(x: f64) -> Value {
    json!(format!("{x:.1e}"))
}

fn one_decimal(x: f64) -> Value {
    // `+ 0.0` turns a rounded -0.0 into 0.0.
    json!((x * 10.0).round() / 10.0 + 0.0)
}

#[test]
fn wave_speed_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&WaveSpeed, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert!(m("discrete_model_max_rel_dev") < 1e-6);
    assert!(m("tensor_vs_constant_max_rel_diff") < 1e-6);
    assert!(m("fpm_vs_gradient_only_lattice_max_rel_diff") < 1e-6);
    assert!(m("energy_rel_change_max") < 1e-12);
    assert_eq!(m("fallbacks_total"), 0.0);
    assert!(r.tables.iter().any(|t| t.name == "results"));
    assert!(r.plots.iter().any(|p| p.name == "error_vs_ppw_1d"));
    assert!(r.plots.iter().any(|p| p.name == "error_vs_wall_1d"));

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for k in [
        "cL_rel_err_finest",
        "strip2d_cL_rel_err_finest",
        "copper_cL_rel_err_finest",
        "gradient_only_cL_rel_err_finest",
        "none_cL_rel_err_finest",
    ] {
        snap.insert(k.into(), two_digits(m(k)));
    }
    for k in [
        "cL_observed_order",
        "strip2d_cL_observed_order",
        "copper_cL_observed_order",
        "gradient_only_cL_observed_order",
        "none_cL_observed_order",
    ] {
        snap.insert(k.into(), one_decimal(m(k)));
    }
    insta::assert_json_snapshot!("wave_speed_quick_metrics", snap);
}
