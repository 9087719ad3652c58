//! Quick tier of the `taylor_anvil` check (copper Taylor bar on a rigid wall, 3D). The quick
//! tier is a smoke test at R0/dx = 2: the check passes when every tensor run completed and
//! every energy-budget error is below the tolerance (the validation targets are only required
//! at Standard and Full); this test also requires the scalar run to complete, which the check
//! itself counts as a finding when it does not.
//!
//! Snapshot rounding (machine-stable): lengths and radii to 0.1 mm, relative errors to 2
//! decimals, energy errors only as "below the tolerance".

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::taylor_anvil::{TaylorAnvil, ENERGY_TOL};

#[test]
fn taylor_anvil_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&TaylorAnvil, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert!(m("energy_err_max") < ENERGY_TOL);
    for name in ["runs", "history"] {
        assert!(r.tables.iter().any(|t| t.name == name), "table {name}");
    }
    for name in [
        "length_vs_dx",
        "radius_vs_dx",
        "length_vs_wall",
        "radius_vs_wall",
        "final_shape",
    ] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    snap.insert("finest_r0_over_dx".into(), json!(m("finest_r0_over_dx") as u64));
    for v in ["scalar", "tensor"] {
        let k = |name: &str| format!("{v}_{name}");
        for name in [
            "final_length_mm",
            "final_radius_mm",
            "final_radius_half_slab_mm",
            "final_radius_max_mm",
            "final_radius_centres_mm",
        ] {
            snap.insert(k(name), common::round(m(&k(name)), 1));
        }
        for name in ["length_rel_err", "radius_rel_err"] {
            snap.insert(k(name), common::round(m(&k(name)), 2));
        }
        snap.insert(k("energy_err_below_tol"), json!(m(&k("energy_err")) < ENERGY_TOL));
    }
    insta::assert_json_snapshot!("taylor_anvil_quick_metrics", snap);
}
