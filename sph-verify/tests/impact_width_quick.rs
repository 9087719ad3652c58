//! Quick tier of the `impact_width` check (substrate-width study of the 200 m/s impact): 2D at
//! dx = 15.2 um, half-widths 0.15 mm doubled to 4.8 mm, scalar and tensor smoothing.
//!
//! What it guards: the round-trip bound the `impact` check uses for its 2D plate (±2.4 mm
//! gives the same crater, bar length and mushroom as an unbounded plate to within 1 %, here
//! at round-off), and the width from which the metrics stop depending on the plate.
//!
//! Machine-stable rounding: lengths to 1 um, the bound's change only as "below 1e-6" (it is
//! at round-off), the sufficient half-width exactly (it is one of the sequence's widths).

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::impact::width::{ImpactWidth, BOUND_TOL};
use sph_verify::checks::impact::ENERGY_TOL;

#[test]
fn impact_width_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&ImpactWidth, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert!(m("energy_err_max") < ENERGY_TOL);
    for name in ["runs", "timeseries"] {
        assert!(r.tables.iter().any(|t| t.name == name), "table {name}");
    }
    for name in ["crater_vs_width", "crater_change_vs_width"] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }
    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    for sm in ["scalar", "tensor"] {
        let k = |name: &str| format!("v200_2d_{sm}_{name}");
        assert!(m(&k("bound_change_max")) <= BOUND_TOL);
        snap.insert(
            k("bound_change_below_1e-6"),
            json!(m(&k("bound_change_max")) < 1e-6),
        );
        snap.insert(
            k("sufficient_half_width_mm"),
            json!(m(&k("sufficient_half_width_mm"))),
        );
        for name in ["crater_depth_um", "bar_length_um", "mushroom_width_um"] {
            snap.insert(
                k(&format!("widest_{name}")),
                common::round(m(&k(&format!("widest_{name}"))), 0),
            );
        }
    }
    insta::assert_json_snapshot!("impact_width_quick_metrics", snap);
}
