use super::*;

#[test]
fn pass_policy_ignores_baseline_failures_only() {
    assert!(pass_policy(21, 0, 0, true));
    assert!(
        !pass_policy(21, 1, 0, true),
        "a tensor/fpm failure fails the check"
    );
    assert!(
        !pass_policy(21, 0, 1, true),
        "an energy-budget error fails the check"
    );
    assert!(!pass_policy(21, 0, 0, false), "missing figures fail the check");
    assert!(!pass_policy(0, 0, 0, true), "no runs");
}

#[test]
fn method_and_baseline_roles() {
    let mut j = jobs(&plan(Tier::Standard))
        .into_iter()
        .find(|j| j.dim == 3)
        .expect("a 3D job at the standard tier");
    j.smoothing = SmoothingKind::Tensor;
    j.correction = Correction::Fpm;
    assert!(j.is_method());
    j.correction = Correction::None;
    assert!(!j.is_method());
    j.correction = Correction::Fpm;
    j.smoothing = SmoothingKind::ConstantScalar;
    assert!(!j.is_method());
}

/// A run that fails before the figure time still gets a figure panel: its last good state,
/// titled with its time and the failure, never "no data" (issue: the Fig. 3 comparison
/// showed "no data" for a run that failed 2 ns before the figure time).
#[test]
fn failed_run_panel_shows_its_last_good_state() {
    let job = Job {
        speed: speed_800(),
        dim: 2,
        half_width: None,
        n: 1,
        preset: "paper-steel",
        smoothing: SmoothingKind::ConstantScalar,
        correction: Correction::Fpm,
        // Absurdly stiff hourglass control: the run blows up within a few steps.
        hourglass: Some(1e6),
    };
    let r = run_job(&job);
    let e = r.error.as_ref().expect("the run should fail");
    let snap = r.snapshot.as_ref().expect("a last-good snapshot");
    assert!(snap.last_good && !snap.xy.is_empty());
    assert!(snap.t < e.time.unwrap() && snap.t < job.speed.fig_t);
    assert!(snap.pressure.iter().all(|p| p.is_nan()), "pressure is not kept");
    let svg = pair_figure("t", &job.speed, 76.0, (Some(&r), None), ("a", "b")).unwrap();
    assert!(svg.contains("last good state"));
    // Only the two panels of the missing run b are empty.
    assert_eq!(svg.matches("no data").count(), 2);
}

/// A tiny 3D run (N = 2, dx = 38 um) goes through the whole 3D path: scene from the 3D
/// case file, square plate, metrics at every output, a mid-plane-slice snapshot.
#[test]
fn tiny_3d_run_completes_with_slice() {
    let job = Job {
        speed: speed_800(),
        dim: 3,
        half_width: Some(0.152e-3),
        n: 2,
        preset: "paper-steel",
        smoothing: SmoothingKind::Tensor,
        correction: Correction::Fpm,
        hourglass: None,
    };
    let r = run_job(&job);
    assert!(r.error.is_none(), "{:?}", r.error);
    assert_eq!(r.samples.len(), 1 + job.speed.outputs.len());
    let last = r.samples.last().unwrap();
    assert!(last.energy_err < ENERGY_TOL, "{}", last.energy_err);
    assert!(last.m.crater_depth > 0.0 && last.m.bar_length > 0.0);
    let snap = r.snapshot.as_ref().expect("snapshot at 0.03 us");
    // N even: the slice is the layer at y = dx/2, one of two columns of the bar's 2 x 2
    // cross-section; fewer particles than the whole set.
    assert!(!snap.xy.is_empty() && snap.xy.len() < r.particles);
}
