use super::*;

/// A free-flying 1D steel bar, 40 ns.
const WALL: &str = r#"
[scene]
name = "wall"
dimension = 1
[discretisation]
dx = 10e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 40e-9
[[materials]]
name = "steel"
preset = "steel-mie-gruneisen"
[[bodies]]
name = "bar"
material = "steel"
velocity = [100.0]
shapes = [ { type = "box", min = [-0.2e-3], max = [0.0] } ]
"#;

/// `--max-wall` stops the run between steps like an interrupt, but as a failure naming
/// the limit: the results so far go to `<scene>.failed/`, never to `<scene>/`, with a
/// checkpoint to continue from.
#[test]
fn max_wall_stops_the_run_and_writes_it_as_failed() {
    let dir = crate::check::unique_temp_dir("max-wall").unwrap();
    let scene = dir.join("wall.toml");
    fs::write(&scene, WALL).unwrap();
    let out = dir.join("out");
    let never = AtomicBool::new(false);
    let err = run_scene(&scene, &out, false, &never, Some(0.0)).unwrap_err();
    assert!(err.contains("--max-wall 0 s"), "{err}");
    assert!(!out.join("wall").exists());
    let metrics = fs::read_to_string(out.join("wall.failed/metrics.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&metrics).unwrap();
    assert_eq!(m["completed"], false);
    assert_eq!(m["interrupted"], false);
    assert_eq!(m["wall_limit_reached"], true);
    assert_eq!(m["steps"], 0);
    let c = Checkpoint::<1>::read(&out.join("wall.failed/checkpoint.bin"), Some(scene_hash(WALL))).unwrap();
    assert_eq!(c.step(), 0);
    // Without a limit the same scene completes.
    run_scene(&scene, &out, false, &never, None).unwrap();
    assert!(out.join("wall/metrics.json").exists());
    let _ = fs::remove_dir_all(&dir);
}

/// A run stopped by `--max-wall` before its first step and continued with `--restart` from
/// the checkpoint it wrote ends with the same `timeseries.csv`, byte for byte, as the
/// uninterrupted run (a checkpoint at step 0 restores the forces of `Solver::new`).
#[test]
fn restart_after_max_wall_reproduces_the_uninterrupted_run() {
    let dir = crate::check::unique_temp_dir("max-wall-restart").unwrap();
    let scene = dir.join("plates.toml");
    let text = PLATES.replace("[output]\ncheckpoint_every = 12e-9\n", "");
    fs::write(&scene, &text).unwrap();
    let never = AtomicBool::new(false);
    let (a, b) = (dir.join("a"), dir.join("b"));
    run_scene(&scene, &a, false, &never, None).unwrap();
    run_scene(&scene, &b, false, &never, Some(0.0)).unwrap_err();
    let ck = b.join("plates.failed/checkpoint.bin");
    run_scene_from(&scene, &b, false, &never, None, Some(&ck)).unwrap();
    let read = |d: &Path| fs::read_to_string(d.join("plates/timeseries.csv")).unwrap();
    assert_eq!(read(&b), read(&a));
    let _ = fs::remove_dir_all(&dir);
}

const PLATES: &str = r#"
[scene]
name = "plates"
dimension = 1
[discretisation]
dx = 10e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 40e-9
output_every = 5e-9
[viscosity]
linear = 0.5
quadratic = 1.0
[[materials]]
name = "steel"
preset = "paper-steel"
[[bodies]]
name = "left"
material = "steel"
velocity = [300.0]
shapes = [ { type = "box", min = [-0.2e-3], max = [0.0] } ]
[[bodies]]
name = "right"
material = "steel"
velocity = [-300.0]
shapes = [ { type = "box", min = [0.0], max = [0.2e-3] } ]
[[probes]]
name = "mid-left"
point = [-0.1e-3]
[[profiles]]
name = "across"
from = [-0.2e-3]
to = [0.2e-3]
points = 11
[output]
checkpoint_every = 12e-9
"#;

/// A run continued with `--restart` from the checkpoint of a completed run's folder
/// writes the same `timeseries.csv`, byte for byte, as the uninterrupted run; a
/// checkpoint refused for another scene file fails before any compute, naming the file.
#[test]
fn restart_from_checkpoint_reproduces_the_time_series() {
    let dir = crate::check::unique_temp_dir("restart-cli").unwrap();
    let scene = dir.join("plates.toml");
    fs::write(&scene, PLATES).unwrap();
    let no = AtomicBool::new(false);
    let (a, b) = (dir.join("a"), dir.join("b"));
    fs::create_dir_all(&a).unwrap();
    fs::create_dir_all(&b).unwrap();
    run_scene(&scene, &a, false, &no, None).unwrap();
    let ck = a.join("plates/checkpoint.bin");
    let c = Checkpoint::<1>::read(&ck, Some(scene_hash(PLATES))).unwrap();
    assert!(
        c.time() >= 36e-9 && c.time() < 40e-9,
        "latest checkpoint at {}",
        c.time()
    );
    run_scene_from(&scene, &b, false, &no, None, Some(&ck)).unwrap();
    let read = |d: &Path| fs::read_to_string(d.join("plates/timeseries.csv")).unwrap();
    assert_eq!(read(&b), read(&a));
    assert_eq!(
        read(&a).lines().count(),
        1 + 9,
        "header and outputs at 0, 5, ..., 40 ns"
    );
    // The measurement series continue across the restart too.
    for f in ["bodies.csv", "probes.csv", "profiles.csv"] {
        let read = |d: &Path| fs::read_to_string(d.join("plates").join(f)).unwrap();
        assert_eq!(read(&b), read(&a), "{f}");
    }
    let bodies = fs::read_to_string(a.join("plates/bodies.csv")).unwrap();
    assert_eq!(bodies.lines().count(), 1 + 2 * 9, "two bodies at 9 outputs");
    let probes = fs::read_to_string(a.join("plates/probes.csv")).unwrap();
    assert_eq!(probes.lines().count(), 1 + 9);
    let profiles = fs::read_to_string(a.join("plates/profiles.csv")).unwrap();
    assert_eq!(profiles.lines().count(), 1 + 11 * 9, "11 samples at 9 outputs");
    assert!(probes.lines().nth(1).unwrap().starts_with("0e0,mid-left,"));
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(b.join("plates/metrics.json")).unwrap()).unwrap();
    assert_eq!(m["completed"], true);
    assert_eq!(m["restarted_from"], ck.display().to_string());
    assert_eq!(m["probes"][0]["name"], "mid-left");
    // Both plates are 0.2 mm long: 20 particle centres 10 um apart, 0.19 mm end to end at t = 0.
    let len = m["measures"]["left"]["final"]["length"].as_f64().unwrap();
    assert!(len > 0.15e-3 && len < 0.25e-3, "left plate length {len}");

    // A series beside the checkpoint with other columns (another version) is refused, not mixed.
    let bodies_path = a.join("plates/bodies.csv");
    fs::write(&bodies_path, bodies.replacen("face_radius_equivalent,", "", 1)).unwrap();
    let e = run_scene_from(&scene, &b, false, &no, None, Some(&ck)).unwrap_err();
    assert!(e.contains("bodies.csv") && e.contains("other columns"), "{e}");
    fs::write(&bodies_path, &bodies).unwrap();

    let other = dir.join("other.toml");
    fs::write(&other, PLATES.replace("300.0", "200.0")).unwrap();
    let e = run_scene_from(&other, &b, false, &no, None, Some(&ck)).unwrap_err();
    assert!(e.contains("checkpoint.bin") && e.contains("scene hash"), "{e}");
    fs::remove_dir_all(&dir).unwrap();
}

/// A free elastic block with the velocity field `field` (component 1), 2 ns.
fn block(field: &str, stabilised: bool) -> String {
    format!(
        r#"
[scene]
name = "block"
dimension = 2
[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "constant-scalar"
correction = "fpm"
[time]
end = 2e-9
output_times = [1e-9, 2e-9]
{}
[[materials]]
name = "steel"
preset = "paper-steel-elastic"
[[bodies]]
name = "block"
material = "steel"
velocity_field = {{ type = "expression", component = 1, expression = "{field}" }}
shapes = [ {{ type = "box", min = [-8e-6, -8e-6], max = [8e-6, 8e-6] }} ]
"#,
        if stabilised {
            "[stabilisation]\nhourglass = 0.1"
        } else {
            ""
        }
    )
}

/// The run output watches a scene with strength and no stabilisation for particle-scale
/// noise: an odd-even velocity pattern is reported (metrics.json gives the time of the
/// warning and the largest ratio), a smooth mode is not, and a stabilised scene is not watched.
#[test]
fn particle_scale_noise_is_warned_without_stabilisation() {
    let dir = crate::check::unique_temp_dir("noise-warning").unwrap();
    let never = AtomicBool::new(false);
    let run = |text: String, tag: &str| {
        let scene = dir.join(format!("{tag}.toml"));
        fs::write(&scene, text).unwrap();
        let out = dir.join(tag);
        run_scene(&scene, &out, false, &never, None).unwrap();
        let m = fs::read_to_string(out.join("block/metrics.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&m).unwrap()
    };
    let odd = "sin(PI * x / 1e-6) * sin(PI * y / 1e-6)";
    let m = run(block(odd, false), "odd");
    assert!(m["velocity_noise_warning_time"].as_f64().is_some(), "{m}");
    assert!(
        m["velocity_noise_ratio_max"].as_f64().unwrap() > NOISE_WARN_RATIO,
        "{m}"
    );
    let m = run(block("0.1 * cos(PI * x / 16e-6)", false), "smooth");
    assert!(m["velocity_noise_warning_time"].is_null(), "{m}");
    assert!(
        m["velocity_noise_ratio_max"].as_f64().unwrap() < NOISE_WARN_RATIO,
        "{m}"
    );
    let m = run(block(odd, true), "stabilised");
    assert!(m["velocity_noise_ratio_max"].is_null(), "{m}");
    let _ = fs::remove_dir_all(&dir);
}

/// Regression (a 1.4 dx thick body was scaled by about 40 % without a word): a body whose
/// lattice misses its shape's volume by more than 5 % is warned about, naming the body, the
/// miss and what was done with the masses; a well-resolved body is not.
#[test]
fn under_resolved_body_volume_is_warned() {
    let scene_of = |radius: f64, masses: &str| {
        let text = format!(
            r#"
[scene]
name = "disk"
dimension = 2
[discretisation]
dx = 1e-3
lattice = "square"
h_over_dx = 1.3
smoothing = "constant-scalar"
correction = "fpm"
[time]
end = 1e-9
[[materials]]
name = "steel"
preset = "steel-mie-gruneisen"
[[bodies]]
name = "blob"
material = "steel"
masses = "{masses}"
shapes = [ {{ type = "disk", centre = [0.0, 0.0], radius = {radius} }} ]
"#
        );
        Scene::from_toml_str(&text, "disk.toml").expect("scene")
    };
    let warnings = |s: &Scene| {
        let (_, init) = build_solver::<2>(s, solver_config(s)).expect("build");
        volume_warnings(&s.name, s.discretisation.dx, &s.body_volumes(&init))
    };
    // A disk 2.2 dx across: the lattice misses the circle by far more than 5 %.
    let w = warnings(&scene_of(1.1e-3, "nominal"));
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("body `blob`") && w[0].contains("masses are scaled by"),
        "{}",
        w[0]
    );
    let w = warnings(&scene_of(1.1e-3, "lattice"));
    assert!(w.len() == 1 && w[0].contains("keeps lattice masses"), "{w:?}");
    // 40 dx across: within 5 %.
    assert!(warnings(&scene_of(20e-3, "nominal")).is_empty());
}
