//! Quick tier of the `stability` check, with its headline metrics as an insta snapshot.
//!
//! The snapshot rounds the metrics so that it is stable across machines: Courant numbers (on
//! the bisection's grid of ~0.03) to two decimals, survival flags and counts exactly,
//! penetration distances, clumping fractions and aspect ratios to two significant digits,
//! wave-speed errors (truncation errors of a few per cent) to two significant digits. Energy
//! errors are at round-off level and only bounded.

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::stability::Stability;

fn two_digits(x: f64) -> Value {
    json!(format!("{x:.1e}"))
}

fn two_decimals(x: f64) -> Value {
    json!((x * 100.0).round() / 100.0 + 0.0)
}

#[test]
fn stability_quick_passes_and_matches_snapshot() {
    let t = std::time::Instant::now();
    let r = run_in_temp_dir(&Stability, Tier::Quick).expect("the check runs");
    eprintln!("wall {:.1} s\n{}", t.elapsed().as_secs_f64(), r.markdown);
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("bad_inputs_panicked"), 0.0);
    assert!(m("bad_inputs_tried") >= 100.0);
    assert_eq!(m("blowups_undetected"), 0.0, "{}", r.verdict);
    assert!(m("blowups_tried") >= 10.0);
    assert_eq!(m("restart_bit_identical"), 1.0, "{}", r.verdict);
    assert!(
        m("max_stable_cfl_fpm_tensor") >= 0.3,
        "fpm/tensor stable cfl {} below the default 0.3",
        m("max_stable_cfl_fpm_tensor")
    );
    assert!(
        m("max_stable_cfl_fpm_tensor_plastic") >= 0.3,
        "fpm/tensor elastic-plastic stable cfl {} below the default 0.3",
        m("max_stable_cfl_fpm_tensor_plastic")
    );
    // Every table row of a failed run is marked failed, never a NaN.
    for t in &r.tables {
        let (csv, _) = t.to_csv();
        assert!(
            !csv.to_ascii_lowercase().contains("nan,"),
            "NaN in table {}",
            t.name
        );
    }
    for k in [
        "impact_blocks_aspect",
        "impact_disk_aspect",
        "impact_blocks_density",
        "impact_disk_density",
        "bar_final",
        "rings_final",
    ] {
        assert!(r.plots.iter().any(|p| p.name == k), "plot {k} missing");
    }

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    for (k, &v) in &r.metrics {
        let value = if k.starts_with("max_stable_cfl") {
            two_decimals(v)
        } else if k.contains("survived")
            || k.contains("_stable_")
            || k.contains("fragments")
            || k.starts_with("bad_inputs")
            || k.starts_with("blowups")
            || k == "restart_bit_identical"
            || k.starts_with("degenerate")
            || k.starts_with("impact_runs")
        {
            json!(v)
        } else if k.contains("limiter_count") {
            // Counts of particle-steps: exact in principle, but sensitive to the last step;
            // keep three digits.
            json!(format!("{v:.2e}"))
        } else {
            two_digits(v)
        };
        snap.insert(k.clone(), value);
    }
    insta::assert_json_snapshot!("stability_quick_metrics", snap);
}
