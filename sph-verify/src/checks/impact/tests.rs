use super::*;

#[test]
fn pass_policy_ignores_baseline_failures_only() {
    assert!(pass_policy(21, 0, 0, true, true));
    assert!(
        !pass_policy(21, 1, 0, true, true),
        "a tensor/fpm failure fails the check"
    );
    assert!(
        !pass_policy(21, 0, 1, true, true),
        "an energy-budget error fails the check"
    );
    assert!(
        !pass_policy(21, 0, 0, false, true),
        "missing figures fail the check"
    );
    assert!(!pass_policy(0, 0, 0, true, true), "no runs");
    assert!(
        !pass_policy(21, 0, 0, true, false),
        "unconverged tensor geometry fails the check"
    );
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

/// Regression (issue: the verdict had no physical quantity): at the full tier the tensor's
/// geometry must settle within `CONV_TOL` over the last refinement; the scalar's is a
/// finding; a missing level leaves the criterion unmeasured (failed). Synthetic outcomes.
#[test]
fn full_tier_requires_the_tensor_geometry_to_converge() {
    use super::convergence::{criteria, sequences, CONV_TOL};
    use crate::study::{all_required_met, Weight};
    let plan_of = plan;
    let plan = plan_of(Tier::Full);
    let outcome = |job: Job, width: f64| {
        let m = ImpactMetrics {
            crater_depth: 10e-6,
            bar_length: 170e-6,
            mushroom_width: width,
            ..Default::default()
        };
        let fig_t = job.speed.fig_t;
        Outcome {
            job,
            particles: 1,
            samples: vec![Sample {
                t: fig_t,
                m,
                energy_err: 0.0,
                steps: 1,
                wall: 1.0,
                eps_p_max: 0.0,
            }],
            snapshot: None,
            wall: 1.0,
            steps: 1,
            error: None,
        }
    };
    // Mushroom width 100 (1 + 0.5 / N) um: the last change at N = 38 -> 76 (800 m/s) is
    // about 0.65 %, within tolerance; with 1 + 5 / N it is about 6.2 %.
    let runs_with = |c: f64| -> Vec<Outcome> {
        jobs(&plan)
            .into_iter()
            .filter(|j| j.dim == 2 && j.is_main())
            .map(|j| {
                let w = 100e-6 * (1.0 + c / j.n as f64);
                outcome(j, w)
            })
            .collect()
    };
    let runs = runs_with(0.5);
    let crit = criteria(Tier::Full, &sequences(&plan, &runs));
    assert_eq!(crit.len(), 12, "3 metrics x 2 smoothings x 2 speeds");
    assert!(all_required_met(&crit));
    let tensor_width = crit
        .iter()
        .find(|c| c.name == "v800_tensor_mushroom_width_last_change")
        .expect("criterion");
    assert_eq!(tensor_width.weight, Weight::Required);
    let want = (0.5 / 38.0 - 0.5 / 76.0) / (1.0 + 0.5 / 76.0);
    assert!((tensor_width.value.unwrap() - want).abs() < 1e-12);
    assert!(want < CONV_TOL);

    let runs = runs_with(5.0);
    let crit = criteria(Tier::Full, &sequences(&plan, &runs));
    assert!(!all_required_met(&crit), "an unconverged tensor width fails");
    // The verdict: at the full tier it fails and names the criteria; at the standard tier
    // (its own plan) the same kind of numbers are findings and the verdict a passed smoke test.
    let verdict_of = |tier: Tier, runs: &[Outcome]| {
        let crit = criteria(tier, &sequences(&plan_of(tier), runs));
        let mut rep = CheckReport::new("impact", tier);
        rep.plot("fig3_v800", "<svg/>");
        rep.plot("fig2_v200", "<svg/>");
        report::pass_and_verdict(&mut rep, tier, runs, &report::Tally::of(runs), (0, 0), &crit);
        rep
    };
    let rep = verdict_of(Tier::Full, &runs);
    assert!(!rep.pass && !rep.smoke, "{}", rep.verdict);
    assert!(
        rep.verdict.contains("v800_tensor_mushroom_width_last_change") && rep.verdict.contains("above 2 %"),
        "{}",
        rep.verdict
    );
    let standard = plan_of(Tier::Standard);
    let std_runs: Vec<Outcome> = jobs(&standard)
        .into_iter()
        .filter(|j| j.dim == 2 && j.is_main())
        .map(|j| {
            let w = 100e-6 * (1.0 + 5.0 / j.n as f64);
            outcome(j, w)
        })
        .collect();
    let crit = criteria(Tier::Standard, &sequences(&standard, &std_runs));
    assert!(!crit.is_empty() && crit.iter().all(|c| c.weight == Weight::Finding));
    let rep = verdict_of(Tier::Standard, &std_runs);
    assert!(rep.pass && rep.smoke, "{}", rep.verdict);
    // A missing finest tensor level: unmeasured, so the required criterion fails.
    let mut runs = runs_with(0.5);
    runs.retain(|r| !(r.job.n == 76 && r.job.smoothing == SmoothingKind::Tensor));
    let crit = criteria(Tier::Full, &sequences(&plan, &runs));
    assert!(!all_required_met(&crit));
}
