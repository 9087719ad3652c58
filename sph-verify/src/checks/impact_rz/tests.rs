use super::*;

fn row(crater_um: f64, length_um: f64, width_um: f64) -> Row {
    Row {
        m: ImpactMetrics {
            crater_depth: crater_um * 1e-6,
            bar_length: length_um * 1e-6,
            mushroom_width: width_um * 1e-6,
            fragments: 1,
            ..Default::default()
        },
        energy_err: 1e-15,
        wall: 1.0,
        steps: 100,
        ..Default::default()
    }
}

/// Scalar runs at both speeds (the tensor's are findings and left out).
fn scalar_runs(levels: &[(usize, f64, f64, f64)]) -> (Plan, Vec<(Job, Row)>) {
    let ns: Vec<usize> = levels.iter().map(|l| l.0).collect();
    let plan = Plan {
        levels: vec![
            (800, SmoothingKind::ConstantScalar, ns.clone()),
            (200, SmoothingKind::ConstantScalar, ns),
        ],
        judge: true,
    };
    let runs = [800, 200]
        .iter()
        .flat_map(|&v| {
            levels.iter().map(move |&(n, c, l, w)| {
                (
                    Job {
                        v,
                        smoothing: SmoothingKind::ConstantScalar,
                        n,
                    },
                    row(c, l, w),
                )
            })
        })
        .collect();
    (plan, runs)
}

#[test]
fn converged_scalar_geometry_passes_and_reports_the_order() {
    // Each metric converging at second order; the last change is below 2 %.
    let (plan, runs) = scalar_runs(&[
        (8, 12.0 + 0.8, 170.0 - 8.0, 100.0 + 8.0),
        (16, 12.0 + 0.2, 170.0 - 2.0, 100.0 + 2.0),
        (32, 12.0 + 0.05, 170.0 - 0.5, 100.0 + 0.5),
    ]);
    let seqs = sequences(&plan, &runs);
    let c = criteria(&plan, &runs, &seqs);
    assert!(all_required_met(&c), "{c:?}");
    let crater = seqs[0].refinements[0].unwrap();
    assert!((crater.order.unwrap() - 2.0).abs() < 1e-9);
    assert!((crater.extrapolated.unwrap() * 1e6 - 12.0).abs() < 1e-9);
}

#[test]
fn a_crater_still_changing_by_more_than_the_tolerance_fails() {
    // Crater 12.4 -> 12.1 um: 2.5 % over the last halving.
    let (plan, runs) = scalar_runs(&[
        (8, 13.6, 170.0, 100.0),
        (16, 12.4, 170.0, 100.0),
        (32, 12.1, 170.0, 100.0),
    ]);
    let seqs = sequences(&plan, &runs);
    let c = criteria(&plan, &runs, &seqs);
    assert!(!all_required_met(&c));
    let bad: Vec<&str> = c.iter().filter(|c| !c.met()).map(|c| c.name.as_str()).collect();
    assert_eq!(
        bad,
        [
            "v800_scalar_crater_depth_last_change",
            "v200_scalar_crater_depth_last_change"
        ]
    );
}

#[test]
fn a_failed_run_fails_completion_and_leaves_its_sequence_unmeasured() {
    let (plan, mut runs) = scalar_runs(&[(8, 12.0, 170.0, 100.0), (16, 12.0, 170.0, 100.0)]);
    runs[1].1.error = Some("solver: lost all neighbours".into());
    let seqs = sequences(&plan, &runs);
    assert!(seqs[0].refinements.iter().all(Option::is_none));
    let c = criteria(&plan, &runs, &seqs);
    assert!(!all_required_met(&c));
    let failed = c.iter().find(|c| c.name == "impact_rz_runs_failed").unwrap();
    assert_eq!(failed.value, Some(1.0));
}

#[test]
fn energy_above_round_off_fails_even_the_smoke_test() {
    let (mut plan, mut runs) = scalar_runs(&[(4, 12.0, 170.0, 100.0)]);
    plan.judge = false;
    let rep = report(Tier::Quick, &plan, &runs);
    assert!(rep.pass, "{}", rep.verdict);
    assert!(rep.verdict.starts_with("smoke test"), "{}", rep.verdict);
    runs[0].1.energy_err = 10.0 * ENERGY_TOL;
    let rep = report(Tier::Quick, &plan, &runs);
    assert!(!rep.pass);
    assert!(
        rep.verdict.contains("impact_rz_energy_err_max"),
        "{}",
        rep.verdict
    );
}

#[test]
fn scalar_breakdown_at_800_supports_the_claim_only_if_the_tensor_completes() {
    let job = |s, n| Job {
        v: 800,
        smoothing: s,
        n,
    };
    let mut runs = vec![
        (job(SmoothingKind::ConstantScalar, 8), row(12.0, 170.0, 100.0)),
        (job(SmoothingKind::Tensor, 8), row(12.0, 170.0, 100.0)),
    ];
    let verdict = |runs: &[(Job, Row)]| claims(runs)[0][4].clone();
    assert_eq!(verdict(&runs), "no (neither breaks down)");
    runs[0].1.error = Some("solver: lost all neighbours".into());
    assert_eq!(verdict(&runs), "yes");
    runs[1].1.m.debris_particles = 3;
    assert_eq!(verdict(&runs), "no (the tensor breaks down too)");
}

#[test]
fn scenes_put_the_bar_radius_on_whole_spacings_and_continue_the_lattice_into_the_plate() {
    for (v, s) in [
        (800, SmoothingKind::ConstantScalar),
        (800, SmoothingKind::Tensor),
        (200, SmoothingKind::ConstantScalar),
        (200, SmoothingKind::Tensor),
    ] {
        let job = Job {
            v,
            smoothing: s,
            n: 8,
        };
        let scene = scene_of(&job).expect("the case file builds");
        assert_eq!(scene.discretisation.smoothing, s);
        let dx = job.dx();
        let Shape::Box { min, max } = &scene.bodies[1].shapes[0] else {
            panic!("plate is a box")
        };
        let cols = max[0] / dx;
        assert!((cols - cols.round()).abs() < 1e-9, "{cols}");
        assert_eq!(min[0], 0.0);
        let rows = -min[1] / dx;
        assert!((rows - (PLATE_THICKNESS / dx).round()).abs() < 1e-9);
        let end = if v == 800 { 0.05e-6 } else { FIG_T_200 };
        assert!((scene.time.end - end).abs() < 1e-15);
    }
    // A smoothing without an RZ case file is a clear error, not a panic.
    let e = scene_of(&Job {
        v: 800,
        smoothing: SmoothingKind::DensityScaled,
        n: 4,
    })
    .unwrap_err();
    assert!(e.contains("no RZ case"), "{e}");
}
