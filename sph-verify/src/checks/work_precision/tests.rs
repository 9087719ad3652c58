use super::*;

#[test]
fn pareto_front_keeps_only_the_undominated_points_by_cost() {
    // (cost, error): 1 dominates 3 (cheaper and better); 0, 1, 2 trade cost for error.
    let pts = [(1.0, 0.5), (2.0, 0.1), (4.0, 0.05), (3.0, 0.2), (5.0, 0.05)];
    assert_eq!(pareto_front(&pts), vec![0, 1, 2]);
    assert!(pareto_front(&[]).is_empty());
}

#[test]
fn error_at_budget_interpolates_log_log_and_refuses_unaffordable_budgets() {
    // e = c^-1 between (1, 1) and (100, 0.01): at c = 10, e = 0.1 exactly in log-log.
    let pts = [(100.0, 0.01), (1.0, 1.0)];
    assert!((error_at(&pts, 10.0).unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(error_at(&pts, 0.5), None);
    // Beyond the finest run: its error (a finer run could only do better).
    assert_eq!(error_at(&pts, 1e4), Some(0.01));
    // A zero error is interpolated linearly: half-way in log cost, half the error.
    let z = [(1.0, 0.2), (100.0, 0.0)];
    assert!((error_at(&z, 10.0).unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(error_at(&z, 100.0), Some(0.0));
}

#[test]
fn every_setting_of_the_study_has_its_own_name_and_valid_scene() {
    let names: Vec<String> = settings().iter().map(Config::name).collect();
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "{names:?}");
    assert_eq!(Config::BASELINE.name(), "scalar");
    assert!(names.contains(&"limited_16".to_string()));
    assert!(names.contains(&"scalar_cfl90".to_string()));
    assert!(names.contains(&"scalar_h105".to_string()));
    assert!(names.contains(&"limited_4_hg".to_string()));
    for c in settings() {
        for problem in [Problem::Taylor, Problem::Impact800] {
            let s = scene_of(&Job {
                problem,
                config: c,
                n: 4,
            })
            .expect("the scene validates");
            assert_eq!(s.discretisation.smoothing, c.smoothing);
            assert_eq!(s.time.cfl, c.cfl);
            assert_eq!(s.discretisation.h_over_dx, c.h_over_dx);
            assert_eq!(s.hourglass.is_some(), c.stabilised);
        }
    }
}

#[test]
fn the_impact_reference_is_the_baselines_extrapolation_and_errors_are_the_worst_quantity() {
    // Baseline ladder converging at order 1 to (20, 100, 200): Richardson gives the limit.
    let mk = |n: usize, e: f64| {
        (
            Job {
                problem: Problem::Impact800,
                config: Config::BASELINE,
                n,
            },
            Row {
                values: vec![20.0 * (1.0 + e), 100.0 * (1.0 - e), 200.0],
                ..Default::default()
            },
        )
    };
    let runs = vec![mk(4, 0.08), mk(8, 0.04), mk(16, 0.02)];
    let r = reference(Problem::Impact800, &runs).expect("a reference");
    let refv = r.values;
    assert!(r.how.starts_with("the baseline's Richardson"));
    // The third quantity's reference is the finest run, which leaves the study's points.
    assert_eq!(r.reference_level, Some(16));
    assert!((refv[0] - 20.0).abs() < 1e-9 && (refv[1] - 100.0).abs() < 1e-9);
    // The constant third quantity has no order: its finest level is the reference.
    assert_eq!(refv[2], 200.0);
    let e = run_error(&runs[2].1, &refv).unwrap();
    assert!((e - 0.02).abs() < 1e-12);
    // A failed baseline run leaves the problem without a reference.
    let mut bad = runs.clone();
    bad[1].1.error = Some("solver: blew up".into());
    assert!(reference(Problem::Impact800, &bad).is_none());
}
