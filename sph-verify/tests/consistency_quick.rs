//! Quick tier of the `consistency` check (C1 consistency of the corrected gradients), with its
//! headline metrics as an insta snapshot.
//!
//! The snapshot rounds the metrics so that it is stable across machines: round-off-sized
//! errors as an order of magnitude (`{:.0e}`), truncation errors to two significant digits,
//! observed orders to one decimal.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::consistency::Consistency;

fn magnitude(x: f64) -> Value {
    json!(format!("{x:.0e}"))
}

fn two_digits(x: f64) -> Value {
    json!(format!("{x:.1e}"))
}

#[test]
fn consistency_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&Consistency, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert!(m("fpm_linear_grad_err_max") <= 1e-10);
    assert!(m("fpm_linear_value_err_max") <= 1e-10);
    assert_eq!(m("fallbacks_fpm"), 0.0);
    assert!(r.tables.iter().any(|t| t.name == "results"));
    assert!(!r.plots.is_empty());

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for k in [
        "fpm_linear_grad_err_max",
        "fpm_linear_value_err_max",
        "gradient_only_linear_grad_err_max",
    ] {
        snap.insert(k.into(), magnitude(m(k)));
    }
    for k in [
        "gradient_only_linear_value_err_max",
        "none_linear_grad_err_max_surface",
        "none_linear_grad_err_max_interior",
    ] {
        snap.insert(k.into(), two_digits(m(k)));
    }
    for v in ["fpm", "gradient_only", "none"] {
        for k in [
            "smooth_order_interior",
            "smooth_order_surface",
            "smooth_order_jittered0.15_interior",
        ] {
            let key = format!("{v}_{k}");
            snap.insert(key.clone(), common::round(m(&key), 1));
        }
        for k in ["smooth_grad_err_interior", "smooth_grad_err_surface"] {
            let key = format!("{v}_{k}");
            snap.insert(key.clone(), two_digits(m(&key)));
        }
        let key = format!("fallbacks_{v}");
        snap.insert(key.clone(), json!(m(&key) as u64));
    }
    insta::assert_json_snapshot!("consistency_quick_metrics", snap);
}
