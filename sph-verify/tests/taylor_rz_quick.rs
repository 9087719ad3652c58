//! Quick tier of the `taylor_rz` check (Taylor bar in RZ): a smoke test at R0/dx = 4 and 8
//! (the validation is judged at Standard and Full): every run completes and conserves energy to
//! round-off. Snapshot rounding: lengths and radii to 0.1 mm.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::taylor_rz::{TaylorRz, ENERGY_TOL};

#[test]
fn taylor_rz_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&TaylorRz, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    assert!(r.verdict.starts_with("smoke test"), "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert!(m("rz_energy_drift_max") < ENERGY_TOL);
    assert!(r.tables.iter().any(|t| t.name == "runs"));
    for name in [
        "length_vs_resolution",
        "radius_vs_resolution",
        "length_err_vs_wall",
        "radius_err_vs_wall",
    ] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    for q in ["length", "radius"] {
        let k = format!("taylor_rz_constant_scalar_{q}_finest_mm");
        snap.insert(k.clone(), common::round(m(&k), 1));
    }
    insta::assert_json_snapshot!("taylor_rz_quick_metrics", snap);
}
