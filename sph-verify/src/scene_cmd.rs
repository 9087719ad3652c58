//! `sph-verify scene FILE.toml [--out DIR]`: run a user scene from a TOML file.
//!
//! Writes `DIR/<scene>/timeseries.csv` (diagnostics at `t = 0` and at every output time),
//! `DIR/<scene>/metrics.json` (final diagnostics, the largest relative energy error, run time,
//! and whether the run completed) and, when the scene asks for it, ParaView dumps under the
//! scene's `[output] directory`. The folder is written to a temporary name and renamed into
//! place, so a failed write never replaces a good result. A run that goes unstable still
//! writes its diagnostics up to the failure plus `last_good_state.csv` (the state before the
//! failing step), marks `completed: false` with the error, and the command exits non-zero.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use sph_core::diagnostics::Diagnostics;
use sph_core::run::{build_solver, run_schedule, solver_config};
use sph_core::scene::Scene;
use sph_core::solver::{Solver, State};

/// Run the scene described by the TOML file `path`, writing its output under `out_dir`;
/// `progress` says whether progress bars may be shown (see [`crate::progress::bar`]).
pub fn run_scene(path: &Path, out_dir: &Path, progress: bool) -> Result<(), String> {
    let scene = Scene::from_file(path).map_err(|e| e.to_string())?;
    match scene.dimension {
        1 => run_dim::<1>(&scene, out_dir, progress),
        2 => run_dim::<2>(&scene, out_dir, progress),
        3 => run_dim::<3>(&scene, out_dir, progress),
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
    let scale = (d0.kinetic + d0.internal.abs()).max(f64::MIN_POSITIVE);
    (d.total - d0.total).abs() / scale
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
    let p = &st.particles;
    let mut s = String::from("id,body,material");
    for k in 0..D {
        let _ = write!(s, ",x{k}");
    }
    for k in 0..D {
        let _ = write!(s, ",v{k}");
    }
    s.push_str(",mass,density,internal_energy\n");
    for i in 0..p.len() {
        let _ = write!(s, "{},{},{}", p.id[i], p.body[i], p.material[i]);
        for k in 0..D {
            let _ = write!(s, ",{:e}", p.x[i][k]);
        }
        for k in 0..D {
            let _ = write!(s, ",{:e}", p.v[i][k]);
        }
        let _ = writeln!(s, ",{:e},{:e},{:e}", p.m[i], p.rho[i], st.u[i]);
    }
    s
}

fn run_dim<const D: usize>(scene: &Scene, out_dir: &Path, progress: bool) -> Result<(), String> {
    let start = Instant::now();
    let (mut solver, _init) = build_solver::<D>(scene, solver_config(scene)).map_err(|e| e.to_string())?;
    let mut schedule = scene.output_schedule();
    let end = scene.time.end;
    if schedule.last().is_none_or(|&t| t < end * (1.0 - 1e-12)) {
        schedule.push(end);
    }
    let bar = crate::progress::bar(1000, &scene.name, crate::progress::enabled(progress));
    let vtk_dir = scene.output.directory.join(&scene.name);
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut io_error: Option<String> = None;
    if scene.output.vtk {
        if let Err(e) = fs::create_dir_all(&vtk_dir) {
            return Err(format!("cannot create {}: {e}", vtk_dir.display()));
        }
    }
    let (diags, err) = run_schedule(
        &mut solver,
        &schedule,
        |s: &Solver<D>, k| {
            if scene.output.vtk {
                let name = format!("frame_{k:05}.vtu");
                if let Err(e) = fs::write(vtk_dir.join(&name), sph_core::output::vtu_string(s)) {
                    io_error.get_or_insert(format!("cannot write {name}: {e}"));
                }
                pvd.push((s.state.t, name));
            }
        },
        |s: &Solver<D>| bar.set_position(((s.state.t / end) * 1000.0).min(1000.0) as u64),
    );
    bar.finish_and_clear();
    if scene.output.vtk {
        if let Err(e) = sph_core::output::write_pvd(&vtk_dir.join("series.pvd"), &pvd) {
            io_error.get_or_insert(format!("cannot write series.pvd: {e}"));
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let d0 = &diags[0];
    let mut ts = String::from(TIMESERIES_HEADER);
    ts.push('\n');
    for d in &diags {
        ts.push_str(&csv_row(d, d0));
        ts.push('\n');
    }
    let last = diags.last().expect("t = 0 is always recorded");
    let emax = diags.iter().map(|d| energy_rel_err(d, d0)).fold(0.0, f64::max);
    let json = serde_json::json!({
        "scene": scene.name,
        "source": scene.source,
        "dimension": D,
        "particles": solver.len(),
        "steps": solver.state.step,
        "time": solver.state.t,
        "wall_seconds": wall,
        "completed": err.is_none(),
        "error": err.as_ref().map(|e| e.to_string()),
        "energy_rel_err_max": if emax.is_finite() { serde_json::json!(emax) } else { serde_json::Value::Null },
        "plan": solver.plan_description(),
        "final": if last.total.is_finite() { serde_json::to_value(last).unwrap_or_default() } else { serde_json::Value::Null },
    });
    let mut files: Vec<(&str, String)> = vec![
        ("timeseries.csv", ts),
        (
            "metrics.json",
            serde_json::to_string_pretty(&json).unwrap_or_default(),
        ),
    ];
    if err.is_some() {
        if let Some(good) = solver.last_good() {
            files.push(("last_good_state.csv", last_good_csv(good)));
        }
    }
    write_atomically(&out_dir.join(&scene.name), &files).map_err(|e| format!("cannot write results: {e}"))?;
    if let Some(e) = io_error {
        return Err(e);
    }
    match err {
        None => {
            eprintln!(
                "{}: {} particles, {} steps, {:.2} s, largest relative energy error {:.2e}",
                scene.name,
                solver.len(),
                solver.state.step,
                wall,
                emax
            );
            Ok(())
        }
        Some(e) => Err(format!(
            "{}: run stopped: {e} (last good state written)",
            scene.name
        )),
    }
}

/// Write `files` into a temporary sibling of `dest`, then replace `dest` with it.
fn write_atomically(dest: &Path, files: &[(&str, String)]) -> std::io::Result<()> {
    let parent = dest
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    fs::create_dir_all(&parent)?;
    let name = dest.file_name().and_then(|n| n.to_str()).unwrap_or("scene");
    let tmp = parent.join(format!(".tmp-{name}-{}", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp)?;
    }
    fs::create_dir(&tmp)?;
    for (f, text) in files {
        if let Err(e) = fs::write(tmp.join(f), text) {
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
    }
    if dest.exists() {
        fs::remove_dir_all(dest)?;
    }
    fs::rename(&tmp, dest)
}
