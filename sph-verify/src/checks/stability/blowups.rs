//! Part 5 of the `stability` check: deliberately unstable scenes, each run as a user's
//! `sph-verify scene` runs it (`Scene::from_toml_str`, `sph_core::run::build_solver` with the
//! scene's `solver_config`, `run_schedule` through the output times to the end), must end with
//! an error (rejected at validation or stopped by a solver guard) instead of completing.
//!
//! The set (in 1D and 2D): a fixed `dt` 10x and 2x the stable step (the CFL step at cfl = 1,
//! measured on the same scene), a fixed `dt` 1e-7x it (a stall), `h_over_dx` 0.1 and 1000,
//! `velocity` 1e30 and -1e30 m/s, and a single particle with no neighbour at step 0. A run
//! that completes, panics or takes longer than [`WALL_BOUND_S`] counts as undetected.

use std::panic::{self, AssertUnwindSafe};
use std::time::Instant;

use sph_core::run::{build_solver, run_schedule, solver_config, Stopped};
use sph_core::scene::Scene;

/// Wall time (s) after which a run is stopped and counted as undetected (each scene holds at
/// most ~100 particles; a detected blow-up stops in milliseconds).
pub const WALL_BOUND_S: f64 = 10.0;

/// Two steel plates meeting at +-100 m/s, 40 particles (1D).
const PLATES_1D: &str = r#"[scene]
name = "blowup-plates"
dimension = 1

[discretisation]
dx = 10e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 40e-9
output_every = 10e-9

[viscosity]
linear = 0.5
quadratic = 1.0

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

/// A steel block at 100 m/s onto a rigid wall, 100 particles (2D).
const BLOCK_2D: &str = r#"[scene]
name = "blowup-block"
dimension = 2

[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 4e-9
output_every = 1e-9

[[walls]]
point = [0.0, -5e-6]
normal = [0.0, 1.0]

[[materials]]
name = "steel"
preset = "paper-steel"

[[bodies]]
name = "block"
material = "steel"
velocity = [0.0, -100.0]
shapes = [ { type = "box", min = [-5e-6, -5e-6], max = [5e-6, 5e-6] } ]
"#;

/// How an unstable scene ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Ending {
    /// Rejected by the parser or validation (the message).
    Rejected(String),
    /// Built, then stopped by a solver guard (the message; `Solver::new`'s checks included).
    Stopped(String),
    /// Ran to its end time: the blow-up went undetected.
    Completed,
    /// Panicked: not a clear error.
    Panicked,
    /// Still running at [`WALL_BOUND_S`]: it would hang a user's run.
    Hung,
}

impl Ending {
    /// Whether the blow-up was caught with an error.
    pub fn detected(&self) -> bool {
        matches!(self, Ending::Rejected(_) | Ending::Stopped(_))
    }

    /// One line for the report's table.
    pub fn text(&self) -> String {
        match self {
            Ending::Rejected(e) => format!("rejected: {e}"),
            Ending::Stopped(e) => format!("stopped: {e}"),
            Ending::Completed => "COMPLETED (undetected)".into(),
            Ending::Panicked => "PANICKED".into(),
            Ending::Hung => format!("HUNG (over {WALL_BOUND_S} s)"),
        }
    }
}

/// One unstable scene and how it ended.
pub struct Blowup {
    /// Dimension of the scene.
    pub dim: usize,
    /// What was made unstable.
    pub what: String,
    /// How it ended.
    pub ending: Ending,
    /// Steps taken (0 if it did not build).
    pub steps: u64,
    /// Wall time (s).
    pub wall: f64,
}

/// Run `text` as `sph-verify scene` does, without writing files.
fn run_text<const D: usize>(text: &str, source: &str) -> (Ending, u64) {
    let scene = match Scene::from_toml_str(text, source) {
        Ok(s) => s,
        Err(e) => return (Ending::Rejected(e.to_string()), 0),
    };
    let mut solver = match build_solver::<D>(&scene, solver_config(&scene)) {
        Ok((s, _)) => s,
        Err(e) => return (Ending::Stopped(e.to_string()), 0),
    };
    let mut schedule = scene.output_schedule();
    if schedule
        .last()
        .is_none_or(|&t| t < scene.time.end * (1.0 - 1e-12))
    {
        schedule.push(scene.time.end);
    }
    let t0 = Instant::now();
    let hung = std::cell::Cell::new(false);
    let (_, stopped) = run_schedule(
        &mut solver,
        &schedule,
        |_, _, _| {},
        |_| {},
        || {
            let over = t0.elapsed().as_secs_f64() > WALL_BOUND_S;
            hung.set(over);
            over
        },
    );
    let ending = match stopped {
        None => Ending::Completed,
        Some(Stopped::Failed(e)) => Ending::Stopped(e.to_string()),
        Some(Stopped::Interrupted) if hung.get() => Ending::Hung,
        Some(Stopped::Interrupted) => unreachable!("only the wall bound stops the run"),
    };
    (ending, solver.state.step)
}

/// `run_text` under `catch_unwind`, timed.
fn run_one(dim: usize, what: String, text: &str) -> Blowup {
    let source = format!("blowup-{dim}d.toml");
    let t0 = Instant::now();
    let r = panic::catch_unwind(AssertUnwindSafe(|| match dim {
        1 => run_text::<1>(text, &source),
        _ => run_text::<2>(text, &source),
    }));
    let (ending, steps) = r.unwrap_or((Ending::Panicked, 0));
    Blowup {
        dim,
        what,
        ending,
        steps,
        wall: t0.elapsed().as_secs_f64(),
    }
}

/// The stable step of `base` (its first CFL step at cfl = 1), to scale the fixed steps by.
fn stable_step<const D: usize>(base: &str) -> f64 {
    let scene = Scene::from_toml_str(base, "base.toml").expect("the base scene is valid");
    let (s, _) = build_solver::<D>(&scene, solver_config(&scene)).expect("the base scene builds");
    s.time_step() / scene.time.cfl
}

/// `base` with `from` replaced by `to` (which must occur).
fn with(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "{from}");
    base.replace(from, to)
}

/// The unstable variants of `base` (velocities `v_left` of the first body): (what, text).
fn variants(base: &str, stable: f64, v_first: &str, speed_of: fn(&str) -> String) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for f in [10.0, 2.0, 1e-7] {
        out.push((
            format!("fixed dt = {f:e} x the stable step"),
            with(base, "[time]\n", &format!("[time]\ndt = {:e}\n", f * stable)),
        ));
    }
    for h in ["0.1", "1000.0"] {
        out.push((
            format!("h_over_dx = {h}"),
            with(base, "h_over_dx = 1.3", &format!("h_over_dx = {h}")),
        ));
    }
    for v in ["1e30", "-1e30"] {
        out.push((
            format!("velocity {v} m/s"),
            with(base, v_first, &format!("velocity = {}", speed_of(v))),
        ));
    }
    out
}

/// Run every unstable scene, one after the other.
pub fn run_blowups() -> Vec<Blowup> {
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let mut out = Vec::new();
    let s1 = stable_step::<1>(PLATES_1D);
    let mut v1 = variants(PLATES_1D, s1, "velocity = [100.0]", |v| format!("[{v}]"));
    // A third body of one particle, far from the others: no neighbour at step 0.
    v1.push((
        "one particle with no neighbour at step 0".into(),
        format!(
            "{PLATES_1D}\n[[bodies]]\nname = \"lone\"\nmaterial = \"steel\"\n\
             shapes = [ {{ type = \"box\", min = [1e-3], max = [1.01e-3] }} ]\n"
        ),
    ));
    for (what, text) in v1 {
        out.push(run_one(1, what, &text));
    }
    let s2 = stable_step::<2>(BLOCK_2D);
    let mut v2 = variants(BLOCK_2D, s2, "velocity = [0.0, -100.0]", |v| {
        format!("[0.0, {v}]")
    });
    v2.push((
        "one particle with no neighbour at step 0".into(),
        format!(
            "{BLOCK_2D}\n[[bodies]]\nname = \"lone\"\nmaterial = \"steel\"\n\
             shapes = [ {{ type = \"box\", min = [50e-6, 50e-6], max = [51e-6, 51e-6] }} ]\n"
        ),
    ));
    for (what, text) in v2 {
        out.push(run_one(2, what, &text));
    }
    panic::set_hook(hook);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stable bases themselves complete (so a detected variant is detected for what was
    /// changed, not for a broken base).
    #[test]
    fn blowup_bases_complete_and_every_variant_is_detected() {
        assert_eq!(run_text::<1>(PLATES_1D, "p.toml").0, Ending::Completed);
        assert_eq!(run_text::<2>(BLOCK_2D, "b.toml").0, Ending::Completed);
        for b in run_blowups() {
            assert!(b.ending.detected(), "{}D {}: {}", b.dim, b.what, b.ending.text());
        }
    }
}
