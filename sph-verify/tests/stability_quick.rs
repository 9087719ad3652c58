//! Quick tier of the `stability` check.

use sph_verify::check::{run_in_temp_dir, Tier};
use sph_verify::checks::stability::Stability;

#[test]
fn stability_quick_passes() {
    let t = std::time::Instant::now();
    let r = run_in_temp_dir(&Stability, Tier::Quick).expect("the check runs");
    eprintln!(
        "wall {:.1} s\n{}\n{:#?}",
        t.elapsed().as_secs_f64(),
        r.markdown,
        r.metrics
    );
    assert!(r.pass, "{}", r.verdict);
    assert_eq!(r.metrics["bad_inputs_panicked"], 0.0);
    assert!(r.metrics["bad_inputs_tried"] >= 100.0);
    assert!(
        r.metrics["max_stable_cfl_fpm_tensor"] >= 0.3,
        "fpm/tensor stable cfl {} below the default 0.3",
        r.metrics["max_stable_cfl_fpm_tensor"]
    );
}
