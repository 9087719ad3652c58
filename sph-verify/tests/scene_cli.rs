//! `sph-verify scene` run as a user runs it (the binary, in a fresh working directory):
//! ParaView frames survive the default folders, no result is lost to a rerun, a failed run
//! or an interrupt, and an interrupted run keeps its time series and says so.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use sph_verify::check::unique_temp_dir;

/// Two steel plates meeting at +-100 m/s in 1D (a small `cases/plate-impact-1d.toml`):
/// 40 particles, a fraction of a second. `EXTRA` is replaced by extra `[output]`/`[time]` text.
const PLATES: &str = r#"
[scene]
name = "plates"
dimension = 1
[discretisation]
dx = DX
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 40e-9
output_times = OUTPUTS
[output]
vtk = true
EXTRA
[viscosity]
linear = 0.5
quadratic = 1.0
[contact]
mode = "continuum"
[[materials]]
name = "steel"
preset = "steel-mie-gruneisen"
[[bodies]]
name = "left"
material = "steel"
velocity = [100.0]
shapes = [ { type = "box", min = [-0.2e-3], max = [0.0] } ]
[[bodies]]
name = "right"
material = "steel"
velocity = [-100.0]
shapes = [ { type = "box", min = [0.0], max = [0.2e-3] } ]
"#;

fn plates(dx: &str, outputs: &str, extra: &str) -> String {
    PLATES
        .replace("DX", dx)
        .replace("OUTPUTS", outputs)
        .replace("EXTRA", extra)
}

/// A 2D elastic block (as `cases/elastic-vibration-2d.toml`, 1600 particles) with an end
/// time far beyond what a test waits for, output every 1 ns: a run to interrupt.
const LONG_BLOCK: &str = r#"
[scene]
name = "plates"
dimension = 2
[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 1e-5
cfl = 0.3
output_every = 1e-9
[output]
vtk = true
[[materials]]
name = "steel"
preset = "paper-steel-elastic"
[[bodies]]
name = "block"
material = "steel"
velocity = [0.0, 0.0]
velocity_field = { type = "sine", amplitude = 1.0, wavelength = 80e-6, direction = 0, component = 0 }
shapes = [ { type = "box", min = [-20e-6, -20e-6], max = [20e-6, 20e-6] } ]
"#;

fn cli(cwd: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sph-verify"));
    c.current_dir(cwd).stdin(Stdio::null());
    c
}

fn run(cwd: &Path, args: &[&str]) -> Output {
    cli(cwd).args(args).output().expect("sph-verify runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(path: &Path) -> Value {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The `file="..."` entries of a `.pvd`.
fn pvd_files(pvd: &Path) -> Vec<String> {
    let text = fs::read_to_string(pvd).unwrap_or_else(|e| panic!("{}: {e}", pvd.display()));
    assert!(text.contains("<VTKFile type=\"Collection\""), "{text}");
    text.split("file=\"")
        .skip(1)
        .map(|r| r[..r.find('"').unwrap()].to_owned())
        .collect()
}

/// Read a `.vtu` at header level: an unstructured grid of `n` points, complete to its last tag
/// (the appended binary block read as lossy text).
fn check_vtu(path: &Path, n: u64) {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.starts_with("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\""));
    assert!(
        text.contains(&format!("<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">")),
        "{}",
        path.display()
    );
    assert!(text.contains("Name=\"velocity\"") && text.trim_end().ends_with("</VTKFile>"));
}

/// The frames listed by `dir/series.pvd`: every one exists and reads, and the folder holds
/// no other frame (nothing stale of an earlier run).
fn check_frames(dir: &Path, n_points: u64) -> Vec<String> {
    let listed = pvd_files(&dir.join("series.pvd"));
    for f in &listed {
        check_vtu(&dir.join(f), n_points);
    }
    let mut on_disk: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".vtu"))
        .collect();
    on_disk.sort();
    assert_eq!(on_disk, listed, "frames in {}", dir.display());
    listed
}

fn hidden(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// Issue 18, item 1: with `--out` and `[output] directory` both at their default `runs`,
/// the frames were deleted by the final move of the results into place. They must all be
/// there, listed by the `.pvd`, next to the time series; a rerun with fewer frames and
/// another resolution leaves only its own frames.
#[test]
fn vtk_frames_survive_the_default_folders_and_reruns() {
    let cwd = unique_temp_dir("scene-cli-default").unwrap();
    fs::write(
        cwd.join("s.toml"),
        plates("10e-6", "[10e-9, 20e-9, 30e-9, 40e-9]", ""),
    )
    .unwrap();
    let o = run(&cwd, &["scene", "s.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = cwd.join("runs/plates");
    let m = json(&dir.join("metrics.json"));
    assert_eq!(m["completed"], true);
    assert_eq!(m["interrupted"], false);
    let n = m["particles"].as_u64().unwrap();
    assert_eq!(n, 40);
    let frames = check_frames(&dir, n);
    assert_eq!(frames.len(), 5, "t = 0 and four outputs");
    let ts = fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    assert_eq!(ts.lines().count(), 1 + 5);

    fs::write(cwd.join("s.toml"), plates("20e-6", "[20e-9]", "")).unwrap();
    let o = run(&cwd, &["scene", "s.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let frames = check_frames(&dir, 20);
    assert_eq!(frames, ["frame_00000.vtu", "frame_00001.vtu", "frame_00002.vtu"]);
    assert!(
        hidden(&cwd.join("runs")).is_empty(),
        "{:?}",
        hidden(&cwd.join("runs"))
    );
    fs::remove_dir_all(&cwd).unwrap();
}

/// Frames in their own `[output] directory`, results under `--out`: both published.
#[test]
fn vtk_frames_in_their_own_directory() {
    let cwd = unique_temp_dir("scene-cli-vtkdir").unwrap();
    fs::write(
        cwd.join("s.toml"),
        plates("20e-6", "[20e-9]", "directory = \"frames\""),
    )
    .unwrap();
    let o = run(&cwd, &["scene", "s.toml", "--out", "results"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&cwd.join("results/plates/metrics.json"))["completed"], true);
    assert!(!cwd.join("results/plates/series.pvd").exists());
    assert_eq!(check_frames(&cwd.join("frames/plates"), 20).len(), 3);
    fs::remove_dir_all(&cwd).unwrap();
}

/// `--out` that cannot be a folder is refused before any compute, naming the path.
#[test]
fn out_that_is_a_file_is_refused_before_the_run() {
    let cwd = unique_temp_dir("scene-cli-outfile").unwrap();
    fs::write(cwd.join("s.toml"), plates("20e-6", "[20e-9]", "")).unwrap();
    fs::write(cwd.join("taken"), "a file").unwrap();
    let o = run(&cwd, &["scene", "s.toml", "--out", "taken"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("--out folder taken: exists and is not a directory"),
        "{e}"
    );
    assert!(!e.contains("steps"), "ran before checking: {e}");
    assert_eq!(fs::read_to_string(cwd.join("taken")).unwrap(), "a file");
    fs::remove_dir_all(&cwd).unwrap();
}

/// A run that fails at run time writes `<name>.failed/` (series so far, last good state,
/// `completed: false`) and leaves the completed result of the same scene untouched.
#[test]
fn failed_run_never_replaces_a_completed_result() {
    let cwd = unique_temp_dir("scene-cli-failed").unwrap();
    fs::write(cwd.join("s.toml"), plates("20e-6", "[20e-9]", "")).unwrap();
    assert!(run(&cwd, &["scene", "s.toml"]).status.success());
    let good = fs::read_to_string(cwd.join("runs/plates/metrics.json")).unwrap();
    let good_frames = check_frames(&cwd.join("runs/plates"), 20);

    fs::write(cwd.join("s.toml"), failing_plates()).unwrap();
    let o = run(&cwd, &["scene", "s.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("runs/plates.failed"), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(cwd.join("runs/plates/metrics.json")).unwrap(),
        good
    );
    assert_eq!(check_frames(&cwd.join("runs/plates"), 20), good_frames);
    let failed = cwd.join("runs/plates.failed");
    let m = json(&failed.join("metrics.json"));
    assert_eq!(m["completed"], false);
    assert_eq!(m["interrupted"], false);
    assert!(m["error"].as_str().unwrap().contains("step"), "{m}");
    assert!(failed.join("last_good_state.csv").is_file());
    assert!(
        fs::read_to_string(failed.join("timeseries.csv"))
            .unwrap()
            .lines()
            .count()
            >= 2
    );
    check_frames(&failed, 20);
    assert!(
        hidden(&cwd.join("runs")).is_empty(),
        "{:?}",
        hidden(&cwd.join("runs"))
    );
    fs::remove_dir_all(&cwd).unwrap();
}

/// The small plates at +-100 km/s: compressed past the Mie-Grueneisen limit within the first
/// nanosecond, before the first output.
fn failing_plates() -> String {
    plates("20e-6", "[20e-9]", "")
        .replace("[100.0]", "[1e5]")
        .replace("[-100.0]", "[-1e5]")
}

/// Start the long block with `signal` sent once its time series (streamed, in the hidden
/// folder of the run) holds `rows` rows, after at least `min_wait`; returns the output and
/// the rows read before the signal.
fn interrupt_long_run(cwd: &Path, signal: &str, rows: usize, min_wait: Duration) -> (Output, usize) {
    fs::write(cwd.join("long.toml"), LONG_BLOCK).unwrap();
    let child = cli(cwd)
        .args(["scene", "long.toml"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let staged: PathBuf = cwd.join(format!("runs/.tmp-plates-{}/timeseries.csv", child.id()));
    let start = Instant::now();
    let seen = loop {
        let n = fs::read_to_string(&staged).map_or(0, |t| t.lines().count().saturating_sub(1));
        if n >= rows && start.elapsed() >= min_wait {
            break n;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args([signal, &pid])
        .status()
        .unwrap()
        .success());
    let out = child.wait_with_output().unwrap();
    (out, seen)
}

/// Issue 18, item 3: SIGINT finishes the current step and writes the series so far (it
/// was streamed while running) with `metrics.json` marked interrupted, into
/// `<name>.failed/`, leaving the completed result in place; exit code 130.
#[test]
fn sigint_keeps_the_series_so_far_and_the_completed_result() {
    let cwd = unique_temp_dir("scene-cli-sigint").unwrap();
    fs::write(cwd.join("s.toml"), plates("20e-6", "[20e-9]", "")).unwrap();
    assert!(run(&cwd, &["scene", "s.toml"]).status.success());
    let good = fs::read_to_string(cwd.join("runs/plates/metrics.json")).unwrap();

    let (o, seen) = interrupt_long_run(&cwd, "-INT", 3, Duration::ZERO);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted at step"), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(cwd.join("runs/plates/metrics.json")).unwrap(),
        good
    );
    let failed = cwd.join("runs/plates.failed");
    let m = json(&failed.join("metrics.json"));
    assert_eq!(m["completed"], false);
    assert_eq!(m["interrupted"], true);
    let steps = m["steps"].as_u64().unwrap();
    assert!(steps > 0 && m["time"].as_f64().unwrap() < 1e-5, "{m}");
    let ts = fs::read_to_string(failed.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = ts.lines().skip(1).collect();
    assert!(
        rows.len() >= seen,
        "{} rows, {seen} seen while running",
        rows.len()
    );
    assert!(rows
        .iter()
        .all(|r| r.split(',').count() == 27 && !r.contains("failed")));
    let frames = check_frames(&failed, 1600);
    assert_eq!(frames.len(), rows.len(), "one frame per row");
    assert!(!failed.join("last_good_state.csv").exists(), "not a failure");
    assert!(
        hidden(&cwd.join("runs")).is_empty(),
        "{:?}",
        hidden(&cwd.join("runs"))
    );
    fs::remove_dir_all(&cwd).unwrap();
}

/// SIGTERM does the same; stderr not being a terminal, progress comes as plain log lines
/// (step, t, dt, ETA) every few seconds.
#[test]
fn sigterm_is_an_interrupt_and_progress_is_logged_without_a_terminal() {
    let cwd = unique_temp_dir("scene-cli-sigterm").unwrap();
    let (o, _) = interrupt_long_run(&cwd, "-TERM", 1, Duration::from_secs(7));
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let m = json(&cwd.join("runs/plates.failed/metrics.json"));
    assert_eq!(m["interrupted"], true);
    assert!(!cwd.join("runs/plates").exists());
    let e = stderr(&o);
    let log = e
        .lines()
        .find(|l| l.starts_with("plates: step "))
        .unwrap_or_else(|| panic!("no progress line in: {e}"));
    assert!(
        log.contains(", t = ") && log.contains(", dt = ") && log.contains("eta"),
        "{log}"
    );
    fs::remove_dir_all(&cwd).unwrap();
}
