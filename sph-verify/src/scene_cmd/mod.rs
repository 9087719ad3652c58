//! `sph-verify scene FILE.toml [--out DIR] [--max-wall SECONDS] [--restart CHECKPOINT]`: run a
//! user scene from a TOML file.
//!
//! Writes `DIR/<scene>/timeseries.csv` (diagnostics at `t = 0` and at every output time,
//! appended and flushed at each one, so a run stopped early keeps its series so far),
//! `bodies.csv` (per body and output: extents, radii, centre-of-mass velocity and the wall or
//! contact force along the impact axis, `sph_core::measure`), `probes.csv` (one row per
//! `[[probes]]` entry and output: the history of the particle nearest its point),
//! `profiles.csv` (per `[[profiles]]` entry and output: Shepard-averaged fields at points along
//! a segment),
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
//! finishes its current step, writes `checkpoint.bin` and marks `completed: false,
//! interrupted: true`; one stopped by `--max-wall` does the same but is marked
//! `interrupted: false, wall_limit_reached: true` with the limit as its error. All make the
//! command fail.
//!
//! Checkpoints (`sph_core::solver::checkpoint`): with `[output] checkpoint_every`, the latest
//! checkpoint is written atomically as `checkpoint.bin` in the run's folder after the first
//! step at or past each multiple of it. `--restart CHECKPOINT` (see [`run_scene_from`])
//! continues such a run to the end time, bit-identically to the uninterrupted run; its
//! `timeseries.csv` starts with the rows of the `timeseries.csv` beside the checkpoint up
//! to the checkpoint's time, so the series reads as one run.

pub mod place;

use std::cell::{Cell, RefCell};
use std::fmt::Write as _;
use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use sph_core::decomp::{Comm, DecompError, Decomposed, SelfComm};
use sph_core::diagnostics::Diagnostics;
use sph_core::diagnostics::EnergyNorm;
use sph_core::measure::{
    bodies_csv_row, body_measures, nearest_particle, probes_csv_header, probes_csv_rows, profile_rows,
    profiles_csv_header, velocity_noise_ratio, BodyAxes, ProbeParticle, BODIES_CSV_HEADER, NOISE_WARN_RATIO,
};
use sph_core::output::{write_vtu_file, FrameOptions, InitialPositions};
use sph_core::run::{build_solver, run_schedule, solver_config, Stopped};
use sph_core::scene::Scene;
use sph_core::solver::checkpoint::{scene_hash, Checkpoint};
use sph_core::solver::{Solver, State};

use place::Staging;

/// Run the scene described by the TOML file `path`, writing its output under `out_dir`;
/// `progress` says whether progress is shown (see [`crate::progress::RunProgress`]). The run
/// stops between two steps once `interrupt` is set, or once it has run `max_wall` seconds
/// (`--max-wall`; a failed run, written to `<scene>.failed/`), and keeps what it computed so
/// far, with a `checkpoint.bin` to continue from ([`run_scene_from`]).
pub fn run_scene(
    path: &Path,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
) -> Result<(), String> {
    run_scene_from(path, out_dir, progress, interrupt, max_wall, None)
}

/// [`run_scene`], continued from the checkpoint file `restart` if given (written by a run of
/// the same scene file: its hash, dimension and particle count are checked).
pub fn run_scene_from(
    path: &Path,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
    restart: Option<&Path>,
) -> Result<(), String> {
    run_scene_on(&SelfComm, path, out_dir, progress, interrupt, max_wall, restart)
}

/// [`run_scene_from`] on the ranks of `comm` (METHOD.md §17; every rank calls it alike): rank
/// 0 writes the results, the others step their parts (`scene_cmd/ranks.rs`). On one rank, the
/// single-process run.
pub fn run_scene_on(
    comm: &dyn Comm,
    path: &Path,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
    restart: Option<&Path>,
) -> Result<(), String> {
    let scene = Scene::from_file(path).map_err(|e| e.to_string())?;
    if let Some(w) = max_wall {
        if !(w.is_finite() && w >= 0.0) {
            return Err(format!(
                "--max-wall: must be a finite number of seconds >= 0, got {w}"
            ));
        }
    }
    let r = Restart {
        hash: scene_hash(&read_scene_text(path)?),
        from: restart,
    };
    if comm.size() > 1 {
        ranks::refuse(&scene, restart.is_some())?;
        if comm.rank() != 0 {
            return match scene.dimension {
                1 => ranks::worker::<1>(comm, &scene, interrupt, max_wall),
                2 => ranks::worker::<2>(comm, &scene, interrupt, max_wall),
                3 => ranks::worker::<3>(comm, &scene, interrupt, max_wall),
                d => Err(format!("field `scene.dimension`: {d} is not 1, 2 or 3")),
            };
        }
    }
    match scene.dimension {
        1 => run_dim::<1>(comm, &scene, out_dir, progress, interrupt, max_wall, &r),
        2 => run_dim::<2>(comm, &scene, out_dir, progress, interrupt, max_wall, &r),
        3 => run_dim::<3>(comm, &scene, out_dir, progress, interrupt, max_wall, &r),
        d => Err(format!(
            "{}: field `scene.dimension`: {d} is not 1, 2 or 3",
            scene.source
        )),
    }
}

/// The text of the scene file `path`, for its hash: read with the same cap as
/// `Scene::from_file` (`sph_core::scene::limits::MAX_SCENE_FILE_BYTES`), so a file that
/// grew since it was parsed is not read whole either.
fn read_scene_text(path: &Path) -> Result<String, String> {
    use std::io::Read;
    let cap = sph_core::scene::limits::MAX_SCENE_FILE_BYTES;
    let err = |e: String| format!("{}: cannot read the scene file: {e}", path.display());
    let mut bytes = Vec::new();
    fs::File::open(path)
        .and_then(|f| f.take(cap + 1).read_to_end(&mut bytes))
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(err(format!("more than {cap} bytes")));
    }
    String::from_utf8(bytes).map_err(|e| err(e.to_string()))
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

/// A CSV series (`timeseries.csv`, `bodies.csv`, `probes.csv`), rows appended and flushed
/// as they are written.
struct TimeSeries {
    file: BufWriter<fs::File>,
    header: String,
}

impl TimeSeries {
    fn create(path: &Path) -> std::io::Result<Self> {
        Self::with_header(path, TIMESERIES_HEADER)
    }

    fn with_header(path: &Path, header: &str) -> std::io::Result<Self> {
        let mut file = BufWriter::new(fs::File::create(path)?);
        writeln!(file, "{header}")?;
        Ok(Self {
            file,
            header: header.to_owned(),
        })
    }

    /// Append the rows of `earlier` (the same series written by the checkpointed run) up to
    /// time `t`. An empty `earlier` (no file) carries nothing; one with another header (written
    /// by another version, or for other probes) is refused rather than mixed in.
    fn carry(&mut self, earlier: &str, t: f64, name: &str) -> Result<(), String> {
        match earlier.lines().next() {
            None => return Ok(()),
            Some(h) if h != self.header => {
                return Err(format!(
                    "{name} beside the checkpoint has other columns than this run writes \
                     (`{h}` against `{}`): written by another version or scene; move it away \
                     to restart without its earlier rows",
                    self.header
                ))
            }
            Some(_) => {}
        }
        rows_up_to(earlier, t)
            .iter()
            .try_for_each(|r| self.raw_row(r))
            .map_err(|e| format!("cannot write {name}: {e}"))
    }

    fn row(&mut self, d: &Diagnostics, d0: &Diagnostics) -> std::io::Result<()> {
        self.raw_row(&csv_row(d, d0))
    }

    fn raw_row(&mut self, row: &str) -> std::io::Result<()> {
        writeln!(self.file, "{row}")?;
        self.file.flush()
    }
}

/// The scene's hash and the checkpoint a run continues from.
struct Restart<'a> {
    hash: u64,
    from: Option<&'a Path>,
}

/// What the CLI keeps in a checkpoint's driver data: the index of the next output, the
/// initial kinetic, internal and total energy (for `energy_rel_err`) and the largest
/// relative energy error so far.
type DriverData = (u64, f64, f64, f64, f64);

/// Driver data as JSON, the floats as their bits (exact round trip).
fn encode_driver(d: &DriverData) -> Vec<u8> {
    serde_json::to_vec(&[d.0, d.1.to_bits(), d.2.to_bits(), d.3.to_bits(), d.4.to_bits()]).unwrap_or_default()
}

fn decode_driver(bytes: &[u8]) -> Result<DriverData, String> {
    let v: [u64; 5] = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
    let f = f64::from_bits;
    Ok((v[0], f(v[1]), f(v[2]), f(v[3]), f(v[4])))
}

/// The summary of `bodies.csv` for metrics.json: per body, the last row's values, the first
/// output time with a non-zero external (wall or contact) force (`contact_time`) and the first
/// output time after that with none (`lift_off_time`, at output resolution), `null` if none.
fn measures_summary(csv: &str) -> serde_json::Value {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(ti), Some(bi), Some(fi)) = (col("t"), col("body"), col("axial_force")) else {
        return serde_json::Value::Null;
    };
    let mut out = serde_json::Map::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let (Some(t), Some(body), Some(f)) = (
            cells.get(ti).and_then(|v| v.parse::<f64>().ok()),
            cells.get(bi),
            cells.get(fi).and_then(|v| v.parse::<f64>().ok()),
        ) else {
            continue;
        };
        let entry = out
            .entry((*body).to_owned())
            .or_insert_with(|| serde_json::json!({"contact_time": null, "lift_off_time": null, "final": {}}));
        if f != 0.0 && entry["contact_time"].is_null() {
            entry["contact_time"] = serde_json::json!(t);
        }
        if f == 0.0 && !entry["contact_time"].is_null() && entry["lift_off_time"].is_null() {
            entry["lift_off_time"] = serde_json::json!(t);
        }
        let mut last = serde_json::Map::new();
        for (k, name) in header.iter().enumerate() {
            if k == bi {
                continue;
            }
            if let Some(v) = cells
                .get(k)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
            {
                last.insert((*name).to_owned(), serde_json::json!(v));
            }
        }
        entry["final"] = serde_json::Value::Object(last);
    }
    serde_json::Value::Object(out)
}

/// The rows of `series` (a `timeseries.csv`) up to time `t`, header excluded.
fn rows_up_to(series: &str, t: f64) -> Vec<String> {
    series
        .lines()
        .skip(1)
        .take_while(|l| {
            l.split(',')
                .next()
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|r| r <= t * (1.0 + 1e-12))
        })
        .map(str::to_owned)
        .collect()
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
    let (solver, init) = build_solver::<D>(scene, solver_config(scene)).map_err(|e| e.to_string())?;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scene {} ({}, {} particles): the step calls, in order,",
        scene.name,
        match scene.geometry {
            sph_core::solver::Geometry::Axisymmetric => {
                "axisymmetric RZ: the hoop rate v_r/r and its adjoint force in every step; masses and energies per radian".to_string()
            }
            sph_core::solver::Geometry::Cartesian => format!("{D}D"),
        },
        solver.len()
    );
    for line in solver.plan_description() {
        let _ = writeln!(s, "  {line}");
    }
    let per = match scene.geometry {
        sph_core::solver::Geometry::Axisymmetric => " per radian",
        sph_core::solver::Geometry::Cartesian => "",
    };
    let _ = writeln!(
        s,
        "bodies: nominal volume (the shapes), lattice (the cells filled) and filled (sum m / \
         rho0){per}; masses scaled to the nominal volume unless the body says masses = \
         \"lattice\" (METHOD.md §14.5):"
    );
    let volumes = scene.body_volumes(&init);
    for b in &volumes {
        let _ = writeln!(
            s,
            "  {}: nominal {}, lattice {:.6e} ({}), filled {:.6e}, mass {:.6e} kg, mass scale {}",
            b.name,
            b.nominal
                .map_or_else(|| "n/a (several shapes)".into(), |v| format!("{v:.6e}")),
            b.lattice,
            b.rel_diff()
                .map_or_else(|| "-".into(), |d| format!("{:+.2} %", 100.0 * d)),
            b.filled,
            b.mass,
            b.mass_scale
        );
    }
    for w in volume_warnings(&scene.name, scene.discretisation.dx, &volumes) {
        let _ = writeln!(s, "  {w}");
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

/// Run one scene in dimension `D` (on this rank's part when `comm` has several ranks):
/// stage the folders, build the solver, restore a checkpoint, step through the output
/// schedule writing the series and frames, then write metrics.json and publish the folders.
fn run_dim<const D: usize>(
    comm: &dyn Comm,
    scene: &Scene,
    out_dir: &Path,
    progress: bool,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
    restart: &Restart<'_>,
) -> Result<(), String> {
    let start = Instant::now();
    // On several ranks: this rank's part, then the word to the others that the run starts
    // (or, dropped early, that it does not).
    let mut decomposed = if comm.size() > 1 {
        Some(ranks::split::<D>(comm, scene)?)
    } else {
        None
    };
    let mut ready = ranks::Ready::new(comm);
    // Asked between steps, like `interrupt`; remembered so the stop is reported as the limit.
    let wall_hit = Cell::new(false);
    let over_wall = || {
        let hit = max_wall.is_some_and(|w| start.elapsed().as_secs_f64() >= w);
        if hit {
            wall_hit.set(true);
        }
        hit
    };
    let Prepared {
        out,
        mut solver,
        meta,
        series,
        initial,
        driver,
        restarted,
    } = prepare::<D>(scene, out_dir, restart)?;
    let dx = scene.discretisation.dx;
    let h0 = scene.h();
    let end = scene.time.end;
    let (schedule, skipped) = remaining_schedule(scene, &solver, restarted.is_some());
    let driver = RefCell::new(driver);
    let every = scene.output.checkpoint_every;
    let mut checkpoints = Checkpoints {
        path: out.results.dir.join("checkpoint.bin"),
        hash: restart.hash,
        every,
        next: every.map(|e| ((solver.state.t / e).floor() + 1.0) * e),
        driver: &driver,
    };
    let mut bar = crate::progress::RunProgress::new(&scene.name, end, progress);
    let io = IoErrors::default();
    let d0: Option<Diagnostics> = restarted.as_ref().map(|_| initial_diagnostics(&driver.borrow()));
    let mut writer = OutputWriter {
        series,
        rows: MeasureRows {
            scene,
            meta: &meta,
            dx,
            h0,
        },
        frame_dir: out.frame_dir.as_deref(),
        initial,
        pvd: Vec::new(),
        d0,
        driver: &driver,
        noise: NoiseWatch::of(scene),
        skipped,
        restarted: restarted.is_some(),
        io: &io,
    };
    let on_output = |s: &Solver<D>, k, d: &Diagnostics| writer.output(s, k, d);
    let on_step = |s: &Solver<D>| {
        bar.update(s.state.step, s.state.t, s.dt_last);
        if let Err(e) = checkpoints.after_step(s) {
            io.fail(e);
        }
    };
    let stop = || interrupt.load(Ordering::Relaxed) || io.failed.get() || over_wall();
    ready.go();
    let run = run_on(
        decomposed.as_mut(),
        &mut solver,
        &schedule,
        (on_output, on_step, stop),
    );
    let (diags, stopped) = match run {
        Ok(r) => r,
        Err(e) => return Err(out.discard(format!("{}: {e}", scene.name))),
    };
    bar.finish();
    let OutputWriter {
        series, d0, noise, ..
    } = writer;
    drop(series);
    // Stopped between two steps (interrupt or --max-wall): the last step is complete, so the
    // run can be continued from it with --restart.
    let stopped_between = matches!(stopped, Some(Stopped::Interrupted)) && io.first.borrow().is_none();
    if stopped_between && decomposed.is_none() {
        if let Err(e) = checkpoints.write(&solver) {
            io.fail(e);
        }
    }
    let ending = Ending::of(
        &stopped,
        stopped_between,
        io.first.into_inner(),
        (wall_hit.get(), interrupt.load(Ordering::Relaxed), max_wall),
        &solver,
        end,
    );
    let wall = start.elapsed().as_secs_f64();
    let d0 = d0.as_ref().unwrap_or(&diags[0]);
    let emax = diags
        .iter()
        .map(|d| energy_rel_err(d, d0))
        .fold(driver.borrow().4, f64::max);
    let summary = RunSummary {
        wall,
        emax,
        last: diags.last().expect("t = 0 is always recorded"),
        restarted,
        ranks: decomposed.as_ref().map(ranks_layout),
    };
    let json = metrics_value(scene, &solver, &ending, &noise, &meta, &out.results.dir, &summary);
    finish(out, scene, &solver, &stopped, ending, json, (wall, emax))
}

/// What a run starts from: its staged folders, the solver (restored from the checkpoint in a
/// restarted run), the [`RunMeta`], the opened series, the reference of `displacement`, the
/// driver data and the checkpoint it continues from.
struct Prepared<const D: usize> {
    out: Outputs,
    solver: Solver<D>,
    meta: RunMeta,
    series: SeriesSet,
    initial: Option<InitialPositions>,
    driver: DriverData,
    restarted: Option<String>,
}

/// The run prepared: folders staged and the series opened before any compute, the solver
/// built, a checkpoint restored; on an error the staged folders are removed.
fn prepare<const D: usize>(
    scene: &Scene,
    out_dir: &Path,
    restart: &Restart<'_>,
) -> Result<Prepared<D>, String> {
    let out = Outputs::create(scene, out_dir)?;
    let main = match TimeSeries::create(&out.results.dir.join("timeseries.csv")) {
        Ok(s) => s,
        Err(e) => {
            let e = format!(
                "cannot write {}: {e}",
                out.results.dir.join("timeseries.csv").display()
            );
            return Err(out.discard(e));
        }
    };
    let (mut solver, meta) = match build::<D>(scene) {
        Ok(b) => b,
        Err(e) => return Err(out.discard(e)),
    };
    for w in &meta.warnings {
        eprintln!("{w}");
    }
    let mut series = match open_measures(&out.results.dir, scene, D, meta.probes.is_empty()) {
        Ok((bodies, probes, profiles)) => SeriesSet {
            main,
            bodies,
            probes,
            profiles,
        },
        Err(e) => return Err(out.discard(e)),
    };
    // The reference of `displacement` is the state at t = 0, also in a restarted run.
    let initial: Option<InitialPositions> = out
        .frame_dir
        .as_ref()
        .map(|_| InitialPositions::of(&solver.state));
    // Restart: the checkpoint's state, driver data and the series so far.
    let mut driver: DriverData = (0, 0.0, 0.0, 0.0, 0.0);
    let mut restarted = None;
    if let Some(ck) = restart.from {
        match restore(ck, restart.hash, &mut solver, &mut series) {
            Ok(d) => driver = d,
            Err(e) => return Err(out.discard(e)),
        }
        restarted = Some(ck.display().to_string());
    }

    Ok(Prepared {
        out,
        solver,
        meta,
        series,
        initial,
        driver,
        restarted,
    })
}

/// The schedule run on the whole solver, or on this rank's part with the whole state
/// mirrored into `solver` at an interrupt (for the report of where it stopped).
fn run_on<const D: usize>(
    decomposed: Option<&mut Decomposed<'_, D>>,
    solver: &mut Solver<D>,
    schedule: &[f64],
    (on_output, on_step, stop): (
        impl FnMut(&Solver<D>, usize, &Diagnostics),
        impl FnMut(&Solver<D>),
        impl Fn() -> bool,
    ),
) -> Result<(Vec<Diagnostics>, Option<Stopped>), DecompError> {
    match decomposed {
        None => Ok(run_schedule(solver, schedule, on_output, on_step, stop)),
        Some(d) => sph_core::decomp::run_schedule(d, Some(&mut *solver), schedule, on_output, on_step, stop)
            .and_then(|(diags, stopped)| {
                if matches!(stopped, Some(Stopped::Interrupted)) {
                    d.mirror_into(Some(solver))?;
                }
                Ok((diags, stopped))
            }),
    }
}

/// The initial kinetic, internal and total energy a checkpoint's driver data keeps (the
/// reference of `energy_rel_err` in a restarted run).
fn initial_diagnostics(driver: &DriverData) -> Diagnostics {
    let (_, kinetic, internal, total, _) = *driver;
    Diagnostics {
        kinetic,
        internal,
        total,
        ..Default::default()
    }
}

/// Per rank, its owned and halo particle counts (metrics.json `ranks`).
fn ranks_layout<const D: usize>(d: &Decomposed<'_, D>) -> Vec<serde_json::Value> {
    d.layout()
        .iter()
        .map(|&(owned, held)| serde_json::json!({"owned": owned, "halo": held - owned}))
        .collect::<Vec<_>>()
}

/// A run's checkpoints: `checkpoint.bin` at `path` after the first step at or past each
/// multiple of `every` (`[output] checkpoint_every`), and at a stop between two steps.
struct Checkpoints<'a> {
    path: PathBuf,
    /// The scene's hash, which a restart checks.
    hash: u64,
    every: Option<f64>,
    /// The next multiple of `every`.
    next: Option<f64>,
    driver: &'a RefCell<DriverData>,
}

impl Checkpoints<'_> {
    /// The checkpoint of `s` with the driver data written (replacing the previous one).
    fn write<const D: usize>(&self, s: &Solver<D>) -> Result<(), String> {
        let mut c = s.checkpoint().map_err(|e| e.to_string())?;
        c.scene_hash = self.hash;
        c.driver = encode_driver(&self.driver.borrow());
        c.write(&self.path).map_err(|e| e.to_string())
    }

    /// After a step: the checkpoint written if the step reached the next multiple.
    fn after_step<const D: usize>(&mut self, s: &Solver<D>) -> Result<(), String> {
        if let (Some(every), Some(next)) = (self.every, self.next) {
            if s.state.t >= next * (1.0 - 1e-12) {
                self.next = Some(((s.state.t / every).floor() + 1.0) * every);
                return self.write(s);
            }
        }
        Ok(())
    }
}

/// The run's output errors: the first (it stops the run; the rest would not be written
/// either) and whether there was one, asked between steps.
#[derive(Default)]
struct IoErrors {
    first: RefCell<Option<String>>,
    failed: Cell<bool>,
}

impl IoErrors {
    /// An output error recorded (only the first is kept).
    fn fail(&self, e: String) {
        self.failed.set(true);
        self.first.borrow_mut().get_or_insert(e);
    }
}

/// What writes the outputs: the series, the frames, the noise watch, the initial
/// diagnostics and the driver data the checkpoints keep.
struct OutputWriter<'a> {
    series: SeriesSet,
    rows: MeasureRows<'a>,
    frame_dir: Option<&'a Path>,
    /// The reference of `displacement` (the state at t = 0, also in a restarted run).
    initial: Option<InitialPositions>,
    /// The frames so far (`series.pvd`).
    pvd: Vec<(f64, String)>,
    /// The diagnostics at t = 0 (from the checkpoint in a restarted run).
    d0: Option<Diagnostics>,
    driver: &'a RefCell<DriverData>,
    noise: NoiseWatch,
    /// Outputs the checkpointed run already wrote.
    skipped: usize,
    restarted: bool,
    io: &'a IoErrors,
}

impl OutputWriter<'_> {
    /// Output `k` of the schedule: the noise watch, the driver data, then (except a restarted
    /// run's output 0, the checkpointed state) the series rows and the frame.
    fn output<const D: usize>(&mut self, s: &Solver<D>, k: usize, d: &Diagnostics) {
        self.noise.observe(s, &self.rows.scene.name);
        let d0 = self.d0.get_or_insert_with(|| d.clone());
        {
            let mut dr = self.driver.borrow_mut();
            *dr = (
                (k + self.skipped) as u64 + 1,
                d0.kinetic,
                d0.internal,
                d0.total,
                dr.4.max(energy_rel_err(d, d0)),
            );
        }
        // After a restart, output 0 is the checkpointed state, not an output time.
        if self.restarted && k == 0 {
            return;
        }
        let k = k + self.skipped;
        for e in self.series.write(s, d, d0, &self.rows) {
            self.io.fail(e);
        }
        if let Some(dir) = self.frame_dir {
            let scene = self.rows.scene;
            for e in write_frame(dir, k, s, scene, (&mut self.initial, &mut self.pvd)) {
                self.io.fail(e);
            }
        }
    }
}

/// The staged output folders of a run: the results, and the frames' folder when VTK is on.
struct Outputs {
    results: Staging,
    /// `None`: no frames; `Some(None)`: frames in the results' folder; `Some(Some(_))`: in
    /// their own staged folder.
    frames: Option<Option<Staging>>,
    /// Where the frames go, if VTK is on.
    frame_dir: Option<PathBuf>,
}

impl Outputs {
    /// Every folder checked and its staging folder made (before any compute).
    fn create(scene: &Scene, out_dir: &Path) -> Result<Self, String> {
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
        Ok(Self {
            results,
            frames,
            frame_dir,
        })
    }

    /// The staging folders removed (the run cannot start or go on); returns the error `e`.
    fn discard(self, e: String) -> String {
        self.results.discard();
        if let Some(Some(f)) = self.frames {
            f.discard();
        }
        e
    }
}

/// A body whose lattice misses its shape's volume by more than this fraction is warned about
/// (METHOD.md §14.5): its masses were scaled by that much, or (masses = "lattice") its mass
/// is that far off.
pub const VOLUME_WARN_FRACTION: f64 = 0.05;

/// The warnings on the bodies' geometry: one per body whose lattice volume misses the nominal
/// volume by more than [`VOLUME_WARN_FRACTION`], naming the body, the miss, what was done
/// with the masses and the spacing.
fn volume_warnings(scene: &str, dx: f64, volumes: &[sph_core::scene::BodyVolume]) -> Vec<String> {
    volumes
        .iter()
        .filter_map(|b| {
            let d = b.rel_diff()?;
            (d.abs() > VOLUME_WARN_FRACTION).then(|| {
                let masses = if b.mass_scale != 1.0 {
                    format!(
                        "its particle masses are scaled by {:.4} to the nominal volume",
                        b.mass_scale
                    )
                } else {
                    format!("it keeps lattice masses, so its mass is {:+.1} % off", 100.0 * d)
                };
                format!(
                    "warning: {scene}: body `{}`: the lattice fills {:+.1} % of its nominal volume \
                     at dx = {dx:e} m (above {} %): {masses}; the shape is under-resolved, \
                     refine dx",
                    b.name,
                    100.0 * d,
                    100.0 * VOLUME_WARN_FRACTION
                )
            })
        })
        .collect()
}

/// What the run's outputs name besides the solver: the bodies' volumes (metrics.json), the
/// bodies' axes and names, the probe particles.
struct RunMeta {
    bodies: Vec<serde_json::Value>,
    /// Warnings on the bodies' geometry ([`volume_warnings`]), printed at the start of the
    /// run and kept in metrics.json.
    warnings: Vec<String>,
    axes: BodyAxes,
    body_names: Vec<String>,
    probes: Vec<ProbeParticle>,
}

/// The scene's solver and the run's [`RunMeta`].
fn build<const D: usize>(scene: &Scene) -> Result<(Solver<D>, RunMeta), String> {
    let (s, init) = build_solver::<D>(scene, solver_config(scene)).map_err(|e| e.to_string())?;
    let axes = BodyAxes::of(&init.particles, init.body_names.len(), scene.geometry);
    let probes: Vec<ProbeParticle> = scene
        .probes
        .iter()
        .filter_map(|p| nearest_particle(&init.particles, &p.name, &p.point))
        .collect();
    let body_names = init.body_names.clone();
    let volumes = scene.body_volumes(&init);
    let warnings = volume_warnings(&scene.name, scene.discretisation.dx, &volumes);
    let bodies: Vec<serde_json::Value> = volumes
        .iter()
        .map(|b| {
            serde_json::json!({
                "name": b.name,
                "nominal_volume": b.nominal,
                "lattice_volume": b.lattice,
                "lattice_rel_diff": b.rel_diff(),
                "filled_volume": b.filled,
                "filled_rel_diff": b.mass_rel_diff(),
                "mass": b.mass,
                "mass_scale": b.mass_scale,
            })
        })
        .collect();
    Ok((
        s,
        RunMeta {
            bodies,
            warnings,
            axes,
            body_names,
            probes,
        },
    ))
}

/// The run's CSV series: `timeseries.csv`, `bodies.csv`, and `probes.csv` / `profiles.csv`
/// when the scene has probes / profiles.
struct SeriesSet {
    main: TimeSeries,
    bodies: TimeSeries,
    probes: Option<TimeSeries>,
    profiles: Option<TimeSeries>,
}

/// The measurement series (sph_core::measure) in `dir`: `bodies.csv` always, `probes.csv`
/// unless `no_probes`, `profiles.csv` when the scene has profiles.
#[allow(clippy::type_complexity)]
fn open_measures(
    dir: &Path,
    scene: &Scene,
    dim: usize,
    no_probes: bool,
) -> Result<(TimeSeries, Option<TimeSeries>, Option<TimeSeries>), String> {
    let open = |name: &str, header: &str| {
        TimeSeries::with_header(&dir.join(name), header)
            .map_err(|e| format!("cannot write {}: {e}", dir.join(name).display()))
    };
    let bodies = open("bodies.csv", BODIES_CSV_HEADER)?;
    let probes = if no_probes {
        None
    } else {
        Some(open("probes.csv", &probes_csv_header(dim))?)
    };
    let profiles = if scene.profiles.is_empty() {
        None
    } else {
        Some(open("profiles.csv", &profiles_csv_header(dim))?)
    };
    Ok((bodies, probes, profiles))
}

/// What the measurement rows need besides the solver: the scene (its profiles), the run's
/// [`RunMeta`], dx and h0.
struct MeasureRows<'a> {
    scene: &'a Scene,
    meta: &'a RunMeta,
    dx: f64,
    h0: f64,
}

impl SeriesSet {
    /// One output's rows in every series; returns the write errors.
    fn write<const D: usize>(
        &mut self,
        s: &Solver<D>,
        d: &Diagnostics,
        d0: &Diagnostics,
        m: &MeasureRows,
    ) -> Vec<String> {
        let mut errors = Vec::new();
        if let Err(e) = self.main.row(d, d0) {
            errors.push(format!("cannot write timeseries.csv: {e}"));
        }
        for b in body_measures(s, &m.meta.axes, m.dx) {
            let name = m.meta.body_names.get(b.body as usize).map_or("?", String::as_str);
            if let Err(e) = self.bodies.raw_row(&bodies_csv_row(s.state.t, name, &b)) {
                errors.push(format!("cannot write bodies.csv: {e}"));
            }
        }
        if let Some(ps) = self.probes.as_mut() {
            for row in probes_csv_rows(s, &m.meta.probes) {
                if let Err(e) = ps.raw_row(&row) {
                    errors.push(format!("cannot write probes.csv: {e}"));
                }
            }
        }
        if let Some(ps) = self.profiles.as_mut() {
            for pr in &m.scene.profiles {
                for row in profile_rows(s, &pr.name, &pr.from, &pr.to, pr.points, m.h0) {
                    if let Err(e) = ps.raw_row(&row) {
                        errors.push(format!("cannot write profiles.csv: {e}"));
                    }
                }
            }
        }
        errors
    }
}

/// The checkpoint's state restored into `solver`, and the series so far (from beside the
/// checkpoint) carried into `series`; returns the checkpoint's driver data.
fn restore<const D: usize>(
    ck: &Path,
    hash: u64,
    solver: &mut Solver<D>,
    series: &mut SeriesSet,
) -> Result<DriverData, String> {
    let c = Checkpoint::<D>::read(ck, Some(hash))
        .and_then(|c| solver.restore(&c).map(|()| c))
        .map_err(|e| format!("{}: {e}", ck.display()))?;
    let driver = decode_driver(&c.driver)
        .map_err(|e| format!("{}: not a checkpoint of `sph-verify scene` ({e})", ck.display()))?;
    let beside = fs::read_to_string(ck.with_file_name("timeseries.csv")).unwrap_or_default();
    series.main.carry(&beside, c.time(), "timeseries.csv")?;
    // The measurement series so far, from beside the checkpoint too.
    for (name, out) in [
        ("bodies.csv", Some(&mut series.bodies)),
        ("probes.csv", series.probes.as_mut()),
        ("profiles.csv", series.profiles.as_mut()),
    ] {
        let Some(out) = out else { continue };
        let text = fs::read_to_string(ck.with_file_name(name)).unwrap_or_default();
        out.carry(&text, c.time(), name)?;
    }
    Ok(driver)
}

/// The output times still to come (the scene's schedule and its end time), without those a
/// restarted run already wrote; and how many those were (frames keep their numbers).
fn remaining_schedule<const D: usize>(
    scene: &Scene,
    solver: &Solver<D>,
    restarted: bool,
) -> (Vec<f64>, usize) {
    let mut schedule = scene.output_schedule();
    let end = scene.time.end;
    if schedule.last().is_none_or(|&t| t < end * (1.0 - 1e-12)) {
        schedule.push(end);
    }
    let skipped = if restarted {
        schedule.iter().take_while(|&&t| solver.reached(t)).count()
    } else {
        0
    };
    schedule.drain(..skipped);
    (schedule, skipped)
}

/// Frame `k` (`frame_NNNNN.vtu`) in `dir` and the updated `series.pvd`; returns the write
/// errors. `initial` is the reference of `displacement`, `pvd` the frames so far.
fn write_frame<const D: usize>(
    dir: &Path,
    k: usize,
    s: &Solver<D>,
    scene: &Scene,
    (initial, pvd): (&mut Option<InitialPositions>, &mut Vec<(f64, String)>),
) -> Vec<String> {
    let mut errors = Vec::new();
    let name = format!("frame_{k:05}.vtu");
    // The first output is the state at t = 0: the reference of `displacement`.
    let initial = initial.get_or_insert_with(|| InitialPositions::of(&s.state));
    let opts = FrameOptions {
        format: scene.output.vtk_format,
        every_particle: scene.output.vtk_every_particle,
        initial: Some(initial),
    };
    if let Err(e) = write_vtu_file(&dir.join(&name), s, &opts) {
        errors.push(format!("cannot write {}: {e}", dir.join(&name).display()));
    }
    pvd.push((s.state.t, name));
    if let Err(e) = sph_core::output::write_pvd(&dir.join("series.pvd"), pvd) {
        errors.push(format!("cannot write {}: {e}", dir.join("series.pvd").display()));
    }
    errors
}

/// The particle-scale noise watch: a scene with strength and no stabilisation is watched
/// (the corrected gradient's zero-energy modes, METHOD.md §10.3), warned once, kept in metrics.
struct NoiseWatch {
    on: bool,
    max: Cell<Option<f64>>,
    warned: Cell<Option<f64>>,
}

impl NoiseWatch {
    /// The watch of `scene`: on if it has strength and no stabilisation.
    fn of(scene: &Scene) -> Self {
        let on = scene.hourglass.is_none()
            && scene
                .materials
                .iter()
                .any(|m| m.material.strength.shear_modulus() > 0.0);
        Self {
            on,
            max: Cell::new(None),
            warned: Cell::new(None),
        }
    }

    /// The noise ratio of an output recorded, with a warning the first time it is too large.
    fn observe<const D: usize>(&self, s: &Solver<D>, scene_name: &str) {
        if !self.on || s.state.step == 0 {
            return;
        }
        let Some(r) = velocity_noise_ratio(s) else {
            return;
        };
        self.max.set(Some(self.max.get().map_or(r, |m: f64| m.max(r))));
        if r > NOISE_WARN_RATIO && self.warned.get().is_none() {
            self.warned.set(Some(s.state.t));
            eprintln!(
                "warning: {}: particle-scale velocity noise at step {}, t = {:.6e} s: \
                     ratio {r:.2} of the motion (warning above {NOISE_WARN_RATIO}); the \
                     scene has strength and no stabilisation: consider \
                     [stabilisation] hourglass (METHOD.md §10.3)",
                scene_name, s.state.step, s.state.t
            );
        }
    }
}

/// How the run ended: the error (none if it completed), and whether an interrupt or the
/// wall-clock limit stopped it between two steps.
struct Ending {
    err: Option<String>,
    interrupted: bool,
    by_wall: bool,
}

impl Ending {
    /// The ending of a run that `stopped` so (`between`: between two steps with no output
    /// error), with its first output error, `(wall limit hit, interrupt seen, --max-wall)`,
    /// and the solver's last state.
    fn of<const D: usize>(
        stopped: &Option<Stopped>,
        between: bool,
        io_error: Option<String>,
        (wall_hit, interrupt, max_wall): (bool, bool, Option<f64>),
        solver: &Solver<D>,
        end: f64,
    ) -> Self {
        let by_wall = between && io_error.is_none() && wall_hit && !interrupt;
        let interrupted = between && io_error.is_none() && !by_wall;
        let err: Option<String> = match stopped {
            Some(Stopped::Failed(e)) => Some(e.to_string()),
            Some(Stopped::Interrupted) if by_wall => Some(format!(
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
            _ => io_error,
        };
        Self {
            err,
            interrupted,
            by_wall,
        }
    }
}

/// The run's numbers for metrics.json beyond the solver: wall time, largest energy error,
/// the last diagnostics, the checkpoint it continued from, the ranks' layout.
struct RunSummary<'a> {
    wall: f64,
    emax: f64,
    last: &'a Diagnostics,
    restarted: Option<String>,
    ranks: Option<Vec<serde_json::Value>>,
}

/// The run's metrics.json.
fn metrics_value<const D: usize>(
    scene: &Scene,
    solver: &Solver<D>,
    ending: &Ending,
    noise: &NoiseWatch,
    meta: &RunMeta,
    results_dir: &Path,
    sum: &RunSummary,
) -> serde_json::Value {
    let (emax, last) = (sum.emax, sum.last);
    serde_json::json!({
        "scene": scene.name,
        "source": scene.source,
        "dimension": D,
        "particles": solver.len(),
        "steps": solver.state.step,
        "time": solver.state.t,
        "wall_seconds": sum.wall,
        "completed": ending.err.is_none(),
        "interrupted": ending.interrupted,
        "wall_limit_reached": ending.by_wall,
        "error": ending.err,
        "velocity_noise_ratio_max": noise.max.get().filter(|r| r.is_finite()),
        "velocity_noise_warning_time": noise.warned.get(),
        "energy_rel_err_max": if emax.is_finite() { serde_json::json!(emax) } else { serde_json::Value::Null },
        "plan": solver.plan_description(),
        "geometry": format!("{:?}", scene.geometry).to_lowercase(),
        "bodies": meta.bodies,
        "warnings": meta.warnings,
        "measures": measures_summary(&fs::read_to_string(results_dir.join("bodies.csv")).unwrap_or_default()),
        "probes": meta.probes.iter().map(|p| serde_json::json!({"name": p.name, "id": p.id, "offset": p.offset})).collect::<Vec<_>>(),
        "restarted_from": sum.restarted,
        "ranks": sum.ranks,
        "last_good_step": solver.last_good().map(|g| g.step),
        "last_good_time": solver.last_good().map(|g| g.t),
        "final": if last.total.is_finite() { serde_json::to_value(last).unwrap_or_default() } else { serde_json::Value::Null },
    })
}

/// metrics.json (and a failed run's last good state) written, the folders published, and
/// the run's message: its summary line, or the error saying where the results are.
fn finish<const D: usize>(
    out: Outputs,
    scene: &Scene,
    solver: &Solver<D>,
    stopped: &Option<Stopped>,
    ending: Ending,
    json: serde_json::Value,
    (wall, emax): (f64, f64),
) -> Result<(), String> {
    let completed = ending.err.is_none();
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
        if let Err(e) = fs::write(out.results.dir.join(f), text) {
            // The run's folder stays under its hidden name rather than be published without
            // its metrics; say where it is.
            return Err(format!(
                "cannot write {}: {e} (the run's other files are in {})",
                out.results.dir.join(f).display(),
                out.results.dir.display()
            ));
        }
    }
    if let Some(Some(f)) = out.frames {
        f.publish(completed)?;
    }
    let dest = out.results.publish(completed)?;
    match ending.err {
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
        Some(e) if ending.interrupted => Err(format!(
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

mod ranks;
#[cfg(test)]
mod tests;
