//! `sph-verify scene FILE.toml [--out DIR]`: run a user scene from a TOML file.
//!
//! Writes `DIR/<scene>/timeseries.csv` (diagnostics at `t = 0` and at every output time,
//! appended and flushed at each one, so a run stopped early keeps its series so far),
//! `DIR/<scene>/metrics.json` (final diagnostics, the largest relative energy error, run time,
//! and whether the run completed or was interrupted) and, when the scene asks for it,
//! ParaView frames (`frame_NNNNN.vtu` and `series.pvd`, rewritten after every frame) under
//! the scene's `[output] directory` (in the same `<scene>/` folder when both directories are
//! the same, as by default).
//!
//! Nothing completed is lost (see [`place`]): both folders are checked before any compute,
//! filled under fresh hidden names and moved into place at the end, as `<scene>/` when the
//! run completed and as `<scene>.failed/` beside it when it did not. A run that goes unstable
//! also writes `last_good_state.csv` (the last copy of the state the solver kept, at most
//! `SolverConfig::last_good_every` steps before the failure; `metrics.json` gives its step and
//! time as `last_good_step` and `last_good_time`) and marks
//! `completed: false` with the error; one stopped by `interrupt` (SIGINT/SIGTERM in the CLI)
//! finishes its current step and marks `completed: false, interrupted: true`. Both make the
//! command fail.

pub mod place;

use std::cell::{Cell, RefCell};
use std::fmt::Write as _;
use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use sph_core::diagnostics::Diagnostics;
use sph_core::diagnostics::EnergyNorm;
use sph_core::output::{write_vtu_file, FrameOptions, InitialPositions};
use sph_core::run::{build_solver, run_schedule, solver_config, Stopped};
use sph_core::scene::Scene;
use sph_core::solver::{Solver, State};

use place::Staging;

/// Run the scene described by the TOML file `path`, writing its output under `out_dir`;
/// `progress` says whether progress is shown (see [`crate::progress::RunProgress`]). The run
/// stops between two steps once `interrupt` is set, or once it has run `max_wall` seconds
/// (`--max-wall`; a failed run, written to `<scene>.failed/`), and keeps what it computed so
/// far.
pub fn run_scene(
    path: &Path,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
) -> Result<(), String> {
    let scene = Scene::from_file(path).map_err(|e| e.to_string())?;
    if let Some(w) = max_wall {
        if !(w.is_finite() && w >= 0.0) {
            return Err(format!(
                "--max-wall: must be a finite number of seconds >= 0, got {w}"
            ));
        }
    }
    match scene.dimension {
        1 => run_dim::<1>(&scene, out_dir, progress, interrupt, max_wall),
        2 => run_dim::<2>(&scene, out_dir, progress, interrupt, max_wall),
        3 => run_dim::<3>(&scene, out_dir, progress, interrupt, max_wall),
        d => Err(format!(
            "{}: field `scene.dimension`: {d} is not 1, 2 or 3",
            scene.source
        )),
    }
}

/// The diagnostics columns of `timeseries.csv`.
pub const TIMESERIES_HEADER: &str = "t,step,dt,kinetic,internal,boundary_work,total,energy_rel_err,\
momentum_x,momentum_y,momentum_z,angular_x,angular_y,angular_z,rho_min,rho_max,neighbours_min,\
neighbours_mean,neighbours_max,fallbacks,fallbacks_total,limited_total,v_max,aspect_max,eps_p_max,\
penalty_energy,hourglass_energy";

/// Relative energy error of `d` against the initial diagnostics `d0`, relative to the
/// initial kinetic plus internal energy (or 1 J if both are zero).
pub fn energy_rel_err(d: &Diagnostics, d0: &Diagnostics) -> f64 {
    EnergyNorm::InitialKineticInternal.rel_err(d, d0)
}

fn csv_row(d: &Diagnostics, d0: &Diagnostics) -> String {
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x:e}")
        } else {
            "failed".to_owned()
        }
    };
    let mut s = String::new();
    let vals = [
        d.t,
        d.step as f64,
        d.dt,
        d.kinetic,
        d.internal,
        d.boundary_work,
        d.total,
        energy_rel_err(d, d0),
        d.momentum[0],
        d.momentum[1],
        d.momentum[2],
        d.angular_momentum[0],
        d.angular_momentum[1],
        d.angular_momentum[2],
        d.rho_min,
        d.rho_max,
        d.neighbours_min as f64,
        d.neighbours_mean,
        d.neighbours_max as f64,
        d.fallbacks as f64,
        d.fallbacks_total as f64,
        d.limited_total as f64,
        d.v_max,
        d.aspect_max,
        d.eps_p_max,
        d.penalty_energy,
        d.hourglass_energy,
    ];
    for (k, v) in vals.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        s.push_str(&f(*v));
    }
    s
}

fn last_good_csv<const D: usize>(st: &State<D>) -> String {
    const DEV: [(usize, usize, &str); 6] = [
        (0, 0, "xx"),
        (1, 1, "yy"),
        (2, 2, "zz"),
        (0, 1, "xy"),
        (0, 2, "xz"),
        (1, 2, "yz"),
    ];
    let p = &st.particles;
    let dev = st.deviatoric_stress();
    let plastic = st.plastic_state();
    let mut s = String::from("id,body,material");
    for k in 0..D {
        let _ = write!(s, ",x{k}");
    }
    for k in 0..D {
        let _ = write!(s, ",v{k}");
    }
    s.push_str(",mass,density,internal_energy");
    if dev.is_some() {
        for (_, _, c) in DEV {
            let _ = write!(s, ",s_{c}");
        }
    }
    if plastic.is_some() {
        s.push_str(",eps_p,temperature");
    }
    s.push('\n');
    for i in 0..p.len() {
        let _ = write!(s, "{},{},{}", p.id[i], p.body[i], p.material[i]);
        for k in 0..D {
            let _ = write!(s, ",{:e}", p.x[i][k]);
        }
        for k in 0..D {
            let _ = write!(s, ",{:e}", p.v[i][k]);
        }
        let _ = write!(s, ",{:e},{:e},{:e}", p.m[i], p.rho[i], st.u[i]);
        if let Some(d) = dev {
            for (a, b, _) in DEV {
                let _ = write!(s, ",{:e}", d[i][(a, b)]);
            }
        }
        if let Some(pl) = plastic {
            let _ = write!(s, ",{:e},{:e}", pl[i].eps_p, pl[i].temperature);
        }
        s.push('\n');
    }
    s
}

/// `timeseries.csv`, one row per output, flushed as it is written.
struct TimeSeries {
    file: BufWriter<fs::File>,
}

impl TimeSeries {
    fn create(path: &Path) -> std::io::Result<Self> {
        let mut file = BufWriter::new(fs::File::create(path)?);
        writeln!(file, "{TIMESERIES_HEADER}")?;
        Ok(Self { file })
    }

    fn row(&mut self, d: &Diagnostics, d0: &Diagnostics) -> std::io::Result<()> {
        writeln!(self.file, "{}", csv_row(d, d0))?;
        self.file.flush()
    }
}

/// The plan the scene in `path` declares: the packages its solver calls, in order, and the
/// per-particle fields they register (`sph-verify scene FILE --plan`). Builds the particles
/// and the solver, but takes no step.
pub fn plan_text(path: &Path) -> Result<String, String> {
    let scene = Scene::from_file(path).map_err(|e| e.to_string())?;
    match scene.dimension {
        1 => plan_dim::<1>(&scene),
        2 => plan_dim::<2>(&scene),
        3 => plan_dim::<3>(&scene),
        d => Err(format!(
            "{}: field `scene.dimension`: {d} is not 1, 2 or 3",
            scene.source
        )),
    }
}

fn plan_dim<const D: usize>(scene: &Scene) -> Result<String, String> {
    let (solver, _) = build_solver::<D>(scene, solver_config(scene)).map_err(|e| e.to_string())?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scene {} ({}D, {} particles): the step calls, in order,",
        scene.name,
        D,
        solver.len()
    );
    for line in solver.plan_description() {
        let _ = writeln!(s, "  {line}");
    }
    let _ = writeln!(
        s,
        "registered per-particle fields (besides x, v, m, rho, g, ids and u):"
    );
    let fields = solver.state.fields.describe();
    if fields.is_empty() {
        let _ = writeln!(s, "  (none)");
    }
    for f in fields {
        let _ = writeln!(s, "  {} ({} bytes, package {})", f.name, f.bytes, f.owner);
    }
    Ok(s)
}

fn run_dim<const D: usize>(
    scene: &Scene,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
) -> Result<(), String> {
    let start = Instant::now();
    // Asked between steps, like `interrupt`; remembered so the stop is reported as the limit.
    let wall_hit = Cell::new(false);
    let over_wall = || {
        let hit = max_wall.is_some_and(|w| start.elapsed().as_secs_f64() >= w);
        if hit {
            wall_hit.set(true);
        }
        hit
    };
    // Every folder is checked (and its staging folder made) before any compute.
    let results = Staging::create(out_dir, &scene.name, "--out")?;
    let frames = if !scene.output.vtk {
        None
    } else if results.same_parent(&scene.output.directory) {
        Some(None)
    } else {
        match Staging::create(&scene.output.directory, &scene.name, "[output] directory") {
            Ok(s) => Some(Some(s)),
            Err(e) => {
                results.discard();
                return Err(format!("{}: {e}", scene.source));
            }
        }
    };
    let frame_dir: Option<PathBuf> = frames
        .as_ref()
        .map(|f| f.as_ref().map_or_else(|| results.dir.clone(), |s| s.dir.clone()));
    let discard = |results: Staging, frames: Option<Option<Staging>>| {
        results.discard();
        if let Some(Some(f)) = frames {
            f.discard();
        }
    };
    let mut series = match TimeSeries::create(&results.dir.join("timeseries.csv")) {
        Ok(s) => s,
        Err(e) => {
            let e = format!(
                "cannot write {}: {e}",
                results.dir.join("timeseries.csv").display()
            );
            discard(results, frames);
            return Err(e);
        }
    };
    let mut solver = match build_solver::<D>(scene, solver_config(scene)) {
        Ok((s, _)) => s,
        Err(e) => {
            discard(results, frames);
            return Err(e.to_string());
        }
    };

    let mut schedule = scene.output_schedule();
    let end = scene.time.end;
    if schedule.last().is_none_or(|&t| t < end * (1.0 - 1e-12)) {
        schedule.push(end);
    }
    let mut bar = crate::progress::RunProgress::new(&scene.name, end, progress);
    let mut pvd: Vec<(f64, String)> = Vec::new();
    // The first output error stops the run (the rest would not be written either).
    let io_error: RefCell<Option<String>> = RefCell::new(None);
    let io_failed = Cell::new(false);
    let mut d0: Option<Diagnostics> = None;
    let mut initial: Option<InitialPositions> = None;
    let (diags, stopped) = run_schedule(
        &mut solver,
        &schedule,
        |s: &Solver<D>, k, d: &Diagnostics| {
            let d0 = d0.get_or_insert_with(|| d.clone());
            let fail = |e: String| {
                io_failed.set(true);
                io_error.borrow_mut().get_or_insert(e);
            };
            if let Err(e) = series.row(d, d0) {
                fail(format!("cannot write timeseries.csv: {e}"));
            }
            if let Some(dir) = &frame_dir {
                let name = format!("frame_{k:05}.vtu");
                // The first output is the state at t = 0: the reference of `displacement`.
                let initial = initial.get_or_insert_with(|| InitialPositions::of(&s.state));
                let opts = FrameOptions {
                    format: scene.output.vtk_format,
                    every_particle: scene.output.vtk_every_particle,
                    initial: Some(initial),
                };
                if let Err(e) = write_vtu_file(&dir.join(&name), s, &opts) {
                    fail(format!("cannot write {}: {e}", dir.join(&name).display()));
                }
                pvd.push((s.state.t, name));
                if let Err(e) = sph_core::output::write_pvd(&dir.join("series.pvd"), &pvd) {
                    fail(format!("cannot write {}: {e}", dir.join("series.pvd").display()));
                }
            }
        },
        |s: &Solver<D>| bar.update(s.state.step, s.state.t, s.dt_last),
        || interrupt.load(Ordering::Relaxed) || io_failed.get() || over_wall(),
    );
    bar.finish();
    drop(series);
    let io_error = io_error.into_inner();
    let stopped_by_wall = matches!(stopped, Some(Stopped::Interrupted))
        && io_error.is_none()
        && wall_hit.get()
        && !interrupt.load(Ordering::Relaxed);
    let interrupted = matches!(stopped, Some(Stopped::Interrupted)) && io_error.is_none() && !stopped_by_wall;
    let err: Option<String> = match &stopped {
        Some(Stopped::Failed(e)) => Some(e.to_string()),
        Some(Stopped::Interrupted) if stopped_by_wall => Some(format!(
            "wall-clock limit --max-wall {} s reached at step {}, t = {:.6e} s (of end time {:.6e} s)",
            max_wall.unwrap_or_default(),
            solver.state.step,
            solver.state.t,
            end
        )),
        Some(Stopped::Interrupted) if interrupted => Some(format!(
            "interrupted at step {}, t = {:.6e} s",
            solver.state.step, solver.state.t
        )),
        _ => io_error.clone(),
    };
    let wall = start.elapsed().as_secs_f64();
    let d0 = &diags[0];
    let last = diags.last().expect("t = 0 is always recorded");
    let emax = diags.iter().map(|d| energy_rel_err(d, d0)).fold(0.0, f64::max);
    let completed = err.is_none();
    let json = serde_json::json!({
        "scene": scene.name,
        "source": scene.source,
        "dimension": D,
        "particles": solver.len(),
        "steps": solver.state.step,
        "time": solver.state.t,
        "wall_seconds": wall,
        "completed": completed,
        "interrupted": interrupted,
        "wall_limit_reached": stopped_by_wall,
        "error": err,
        "energy_rel_err_max": if emax.is_finite() { serde_json::json!(emax) } else { serde_json::Value::Null },
        "plan": solver.plan_description(),
        "last_good_step": solver.last_good().map(|g| g.step),
        "last_good_time": solver.last_good().map(|g| g.t),
        "final": if last.total.is_finite() { serde_json::to_value(last).unwrap_or_default() } else { serde_json::Value::Null },
    });
    let mut files: Vec<(&str, String)> = vec![(
        "metrics.json",
        serde_json::to_string_pretty(&json).unwrap_or_default(),
    )];
    let mut wrote_last_good = false;
    if matches!(stopped, Some(Stopped::Failed(_))) {
        if let Some(good) = solver.last_good() {
            files.push(("last_good_state.csv", last_good_csv(good)));
            wrote_last_good = true;
        }
    }
    for (f, text) in &files {
        if let Err(e) = fs::write(results.dir.join(f), text) {
            // The run's folder stays under its hidden name rather than be published without
            // its metrics; say where it is.
            return Err(format!(
                "cannot write {}: {e} (the run's other files are in {})",
                results.dir.join(f).display(),
                results.dir.display()
            ));
        }
    }
    if let Some(Some(f)) = frames {
        f.publish(completed)?;
    }
    let dest = results.publish(completed)?;
    match err {
        None => {
            eprintln!(
                "{}: {} particles, {} steps, {:.2} s, largest relative energy error {:.2e}; results in {}",
                scene.name,
                solver.len(),
                solver.state.step,
                wall,
                emax,
                dest.display()
            );
            Ok(())
        }
        Some(e) if interrupted => Err(format!(
            "{}: {e}; the results so far are in {}",
            scene.name,
            dest.display()
        )),
        Some(e) => Err(format!(
            "{}: run stopped: {e}; the results so far{} are in {}",
            scene.name,
            if wrote_last_good {
                " and the last good state"
            } else {
                ""
            },
            dest.display()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--max-wall` stops the run between steps like an interrupt, but as a failure naming
    /// the limit: the results so far go to `<scene>.failed/`, never to `<scene>/`.
    #[test]
    fn max_wall_stops_the_run_and_writes_it_as_failed() {
        let dir = crate::check::unique_temp_dir("max-wall").unwrap();
        let scene = dir.join("wall.toml");
        let text = r#"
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
        fs::write(&scene, text).unwrap();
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
        // Without a limit the same scene completes.
        run_scene(&scene, &out, false, &never, None).unwrap();
        assert!(out.join("wall/metrics.json").exists());
        let _ = fs::remove_dir_all(&dir);
    }
}
