//! `sph-verify`: the verification harness of `sph-core`: canonical checks (each a
//! [`check::Check`] registered in [`checks::registry`]), atomic reports with CSV tables, SVG
//! plots and `metrics.json`, and the `sph-verify` CLI (`list`, `run`, `scene`).

pub mod box_scene;
pub mod check;
pub mod checks;
pub mod exact;
pub mod format;
pub mod impact_metrics;
pub mod parallel;
pub mod plot;
pub mod progress;
pub mod report;
pub mod scene_cmd;
pub mod study;
