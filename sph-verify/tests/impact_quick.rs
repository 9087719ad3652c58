//! Quick tier of the `impact` check (the paper's cylinder-on-substrate impacts, scalar against
//! tensor smoothing), with its headline metrics as an insta snapshot.
//!
//! The quick tier runs 2D at 800 m/s (dx = 7.6 um) and 200 m/s (dx = 15.2 um) and a coarse 3D
//! pair at 800 m/s (dx = 15.2 um).
//!
//! Machine-stable rounding: fractions to 2 decimals, counts as integers, lengths to 1 um,
//! the other ratios to 1 decimal; energy errors only as "below the tolerance".

mod common;

use std::collections::BTreeMap;

use serde_json::{json, Value};
use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::impact::{Impact, ENERGY_TOL};

#[test]
fn impact_quick_passes_and_matches_snapshot() {
    let r = run_in_temp_dir(&Impact, Tier::Quick).expect("the check runs");
    assert!(r.pass, "{}", r.verdict);
    let m = |k: &str| common::metric(&r, k);
    assert_eq!(m("runs_failed"), 0.0);
    assert_eq!(m("runs_failed_method"), 0.0);
    assert_eq!(m("figures_written"), 1.0);
    assert!(m("energy_err_max") < ENERGY_TOL);
    for name in ["metrics_timeseries", "runs"] {
        assert!(r.tables.iter().any(|t| t.name == name), "table {name}");
    }
    for name in [
        "fig3_v800",
        "fig2_v200",
        "hourglass_v800",
        "wall_vs_dx",
        "smoothness_vs_dx",
        "crater_depth_um_vs_wall",
    ] {
        assert!(r.plots.iter().any(|p| p.name == name), "plot {name}");
    }

    let mut snap: BTreeMap<String, Value> = BTreeMap::new();
    snap.insert("pass".into(), json!(r.pass));
    snap.insert("runs_total".into(), json!(m("runs_total") as u64));
    // 2D at both speeds, and the coarse 3D pair at 800 m/s.
    for speed in ["v800", "v200", "v800_3d"] {
        for sm in ["scalar", "tensor"] {
            let k = |name: &str| format!("{speed}_{sm}_{name}");
            for name in ["mixing_fraction", "clustering_fraction"] {
                snap.insert(k(name), common::round(m(&k(name)), 2));
            }
            for name in ["fragments", "debris_particles", "undersupported"] {
                snap.insert(k(name), json!(m(&k(name)) as u64));
            }
            for name in ["crater_depth_um", "bar_length_um", "mushroom_width_um"] {
                snap.insert(k(name), common::round(m(&k(name)), 0));
            }
            for name in ["smoothness", "aspect_max"] {
                snap.insert(k(name), common::round(m(&k(name)), 1));
            }
            snap.insert(k("symmetry_rms_below_1e-6"), json!(m(&k("symmetry_rms")) < 1e-6));
            snap.insert(k("energy_err_below_tol"), json!(m(&k("energy_err")) < ENERGY_TOL));
        }
    }
    insta::assert_json_snapshot!("impact_quick_metrics", snap);
}
