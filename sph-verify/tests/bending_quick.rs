//! Quick tier of the `bending` check (cantilever plate): a smoke test at 4 particles through
//! the thickness, with and without stabilisation (the period is judged at Standard and Full):
//! both runs complete, conserve energy to round-off and swing back through zero. Snapshot
//! rounding: periods to 0.1 ms (the coarse plate swings about 35 % slower than the theory).

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::bending::{Bending, ENERGY_TOL};

#[test]
fn bending_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&Bending, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    assert!(r.smoke, "the quick tier is a smoke test");
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert_eq!(m("bending_runs_without_period"), 0.0);
    assert!(m("bending_energy_drift_max") < ENERGY_TOL);
    // The reference follows from the case's material: 2.219 ms.
    assert!((m("period_thin_plate_ms") - 2.219).abs() < 1e-3);
    let runs = r.tables.iter().find(|t| t.name == "runs").expect("runs table");
    let (csv, _) = runs.to_csv();
    for name in ["period_err_vs_resolution", "period_err_vs_wall", "tip_deflection"] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let period: f64 = cells[5].parse().expect("a measured period");
        snap.insert(
            format!("{}_n{}_period_ms", cells[0], cells[1]),
            common::round(period, 1),
        );
    }
    insta::assert_json_snapshot!("bending_quick_metrics", snap);
}
