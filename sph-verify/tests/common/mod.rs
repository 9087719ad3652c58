//! Helpers shared by the quick-tier snapshot tests (`mod common;` in each test file; a test
//! crate that uses only some of them would warn about the rest, hence the `allow`).
#![allow(dead_code)]

use serde_json::{json, Value};
use sph_verify::check::CheckReport;

/// The headline metric `k` of a report; panics naming the metrics it has, so a renamed or
/// missing metric fails the test with its cause.
pub fn metric(r: &CheckReport, k: &str) -> f64 {
    *r.metrics
        .get(k)
        .unwrap_or_else(|| panic!("metric `{k}` missing; have {:?}", r.metrics.keys()))
}

/// `x` rounded to `decimals` as a JSON number, for machine-stable snapshots (`+ 0.0` turns a
/// rounded -0.0 into 0.0).
pub fn round(x: f64, decimals: i32) -> Value {
    let s = 10f64.powi(decimals);
    json!((x * s).round() / s + 0.0)
}
