//! Quick tier of the `impact_rz` check (the paper's impacts in RZ): a smoke test at 800 m/s,
//! R0/dx = 4, scalar and tensor (convergence is judged at Standard and Full): both runs
//! complete and conserve energy to round-off. Snapshot rounding: lengths to 1 um.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::impact_rz::{ImpactRz, ENERGY_TOL};

#[test]
fn impact_rz_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&ImpactRz, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    assert!(r.verdict.starts_with("smoke test"), "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert!(m("impact_rz_energy_err_max") < ENERGY_TOL);
    assert!(r.tables.iter().any(|t| t.name == "runs"));
    for name in [
        "crater_depth_vs_n",
        "bar_length_vs_n",
        "mushroom_width_vs_n",
        "wall_vs_n",
        "steps_vs_n",
    ] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    for s in ["scalar", "tensor"] {
        for q in ["crater_depth", "bar_length", "mushroom_width"] {
            let k = format!("v800_{s}_{q}_finest_um");
            snap.insert(k.clone(), common::round(m(&k), 0));
        }
    }
    insta::assert_json_snapshot!("impact_rz_quick_metrics", snap);
}
