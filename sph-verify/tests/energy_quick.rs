//! Quick tier of the `energy` check (energy and momentum conservation of the variational
//! scheme), with its headline metrics as an insta snapshot.
//!
//! The snapshot is machine-stable: round-off-sized errors only as "below the target"
//! booleans, observed orders to one decimal, truncation-sized errors (the explicit drift, the
//! angular momentum of `none`) as an order of magnitude, counts as integers.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::energy::{Energy, ANGULAR_TOL, ENERGY_TOL, IDENTITY_TOL, MOMENTUM_TOL};

/// Decimal exponent: `floor(log10 x)`.
fn exponent(x: f64) -> Value {
    json!(x.log10().floor() as i64)
}

#[test]
fn energy_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&Energy, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    // The targets.
    assert!(m("energy_identity_err_max") <= IDENTITY_TOL);
    assert!(m("solver_identity_err_max") <= IDENTITY_TOL);
    assert!(m("energy_drift_max") <= ENERGY_TOL);
    assert!(m("momentum_err_max") <= MOMENTUM_TOL);
    assert!(m("angular_momentum_err_max") <= ANGULAR_TOL);
    assert!(m("compatible_drift_err_max") <= ENERGY_TOL);
    assert!(
        m("impact_eps_p_max_min") > 0.0,
        "plasticity must run in every impact"
    );
    assert_eq!(m("runs_failed"), 0.0);
    assert_eq!(m("drift_runs_failed"), 0.0);
    let p = m("explicit_drift_order");
    assert!(p >= 0.8, "explicit drift order {p}");
    // The explicit update drifts far above round-off.
    assert!(m("explicit_drift_err_finest") > 1e3 * m("compatible_drift_err_max"));
    for name in ["identity", "runs", "drift"] {
        assert!(r.tables.iter().any(|t| t.name == name), "table {name}");
    }
    for name in ["energy_err_vs_dt", "energy_err_vs_wall", "energy_err_history"] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for (k, tol) in [
        ("energy_identity_err_max", IDENTITY_TOL),
        ("solver_identity_err_max", IDENTITY_TOL),
        ("energy_drift_max", ENERGY_TOL),
        ("compatible_drift_err_max", ENERGY_TOL),
        ("momentum_err_max", MOMENTUM_TOL),
        ("angular_momentum_err_max", ANGULAR_TOL),
    ] {
        snap.insert(format!("{k}_below_{tol:e}"), json!(m(k) <= tol));
    }
    for v in ["fpm", "gradient_only", "none"] {
        for (k, tol) in [
            ("energy_identity_err_max", IDENTITY_TOL),
            ("energy_drift_max", ENERGY_TOL),
            ("momentum_err_max", MOMENTUM_TOL),
            ("angular_momentum_err_max", ANGULAR_TOL),
        ] {
            let key = format!("{v}_{k}");
            snap.insert(format!("{key}_below_{tol:e}"), json!(m(&key) <= tol));
        }
        for what in ["runs_failed", "runs_unstable"] {
            let key = format!("{v}_{what}");
            snap.insert(key.clone(), json!(m(&key) as u64));
        }
    }
    // Stability is a target for the paper's operator; at this tier no run is unstable, so the
    // stable windows are whole runs.
    assert_eq!(m("fpm_runs_unstable"), 0.0);
    assert_eq!(m("runs_stopped_after_unstable"), 0.0);
    assert!(m("energy_drift_max_whole_runs") <= ENERGY_TOL);
    assert!(m("energy_err_held_max") <= ENERGY_TOL);
    snap.insert(
        "none_angular_momentum_err_max_exponent".into(),
        exponent(m("none_angular_momentum_err_max")),
    );
    snap.insert("explicit_drift_order".into(), common::round(p, 1));
    snap.insert(
        "explicit_drift_err_coarsest_exponent".into(),
        exponent(m("explicit_drift_err_coarsest")),
    );
    snap.insert(
        "impact_plasticity_ran".into(),
        json!(m("impact_eps_p_max_min") > 0.0),
    );
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    snap.insert("identity_states".into(), json!(m("identity_states") as u64));
    insta::assert_json_snapshot!("energy_quick_metrics", snap);
}
