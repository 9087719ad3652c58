//! Quick tier of the `work_precision` check: a smoke test with one coarse run per setting
//! (the rankings need the ladders of Standard and Full): every run completes, conserves
//! energy to round-off, and the report has its tables and plots. Snapshot: the errors of the
//! deterministic runs rounded to 0.1 % (CPU times are machine-dependent and left out), and
//! the steps ratio of tensor to scalar to 0.1.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::work_precision::{WorkPrecision, ENERGY_TOL};

#[test]
fn work_precision_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&WorkPrecision, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    assert!(r.smoke, "the quick tier is a smoke test");
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert!(m("work_precision_energy_drift_max") < ENERGY_TOL);
    assert!(r.tables.iter().any(|t| t.name == "runs"));
    for p in ["taylor_rz", "impact800_rz"] {
        for s in ["models", "axes"] {
            let name = format!("{p}_err_vs_cpu_{s}");
            assert!(r.plots.iter().any(|x| x.name == name), "plot {name}");
        }
        assert!(m(&format!("{p}_pareto_points")) >= 1.0);
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    for (k, v) in &r.metrics {
        if k.ends_with("_err_finest") {
            snap.insert(format!("{k}_pct"), common::round(100.0 * v, 1));
        }
        if k.contains("_tensor_over_scalar_steps_") {
            snap.insert(k.clone(), common::round(*v, 1));
        }
    }
    insta::assert_json_snapshot!("work_precision_quick_metrics", snap);
}
