//! Part 6 of the `stability` check: checkpoint and restart. Two small scenes ([`CASES`]: a
//! plastic steel bar onto a steel plate at 800 m/s in 2D with the linear EOS of `paper-steel`,
//! and 1D steel plates meeting at +-300 m/s with the Mie-Grueneisen EOS of
//! `steel-mie-gruneisen`, whose pressure depends on the internal energy) are each run to their
//! end time; the same run is checkpointed at the first step past half the end time
//! (`Solver::checkpoint`, encoded with `Checkpoint::to_bytes`, decoded with the scene's hash
//! checked), restored into a solver freshly built from the scene and run to the end. The two
//! final states must agree in every bit (positions, velocities, smoothing tensors, densities,
//! internal energies, every registered field, time, step and the diagnostics), with 1 and 2
//! threads. The same comparison as `sph-core/src/solver/checkpoint/tests.rs`, here on the
//! public API only.

use sph_core::run::{build_solver, solver_config};
use sph_core::scene::Scene;
use sph_core::solver::checkpoint::{scene_hash, Checkpoint};
use sph_core::solver::Solver;

/// The scene: a bar onto a plate, continuum contact.
const IMPACT: &str = r#"[scene]
name = "restart"
dimension = 2

[discretisation]
dx = 4e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 6e-9
cfl = 0.3

[viscosity]
linear = 0.5
quadratic = 1.0

[[materials]]
name = "steel"
preset = "paper-steel"

[[bodies]]
name = "bar"
material = "steel"
velocity = [0.0, -800.0]
shapes = [ { type = "box", min = [-12e-6, 0.0], max = [12e-6, 40e-6] } ]

[[bodies]]
name = "plate"
material = "steel"
velocity = [0.0, 0.0]
shapes = [ { type = "box", min = [-32e-6, -16e-6], max = [32e-6, 0.0] } ]
"#;

/// Two steel plates meeting at +-300 m/s (1D, 40 particles), with the Mie-Grueneisen EOS of
/// `steel-mie-gruneisen`, whose pressure depends on the internal energy (that of
/// `paper-steel` does not).
const PLATES_MG: &str = r#"[scene]
name = "restart-mg"
dimension = 1

[discretisation]
dx = 10e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 40e-9
cfl = 0.3

[viscosity]
linear = 0.5
quadratic = 1.0

[[materials]]
name = "steel"
preset = "steel-mie-gruneisen"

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
"#;

/// The scenes compared: (what, dimension, text).
pub const CASES: [(&str, usize, &str); 2] = [
    ("2D bar on plate, 800 m/s, paper-steel (linear EOS)", 2, IMPACT),
    ("1D plates, +-300 m/s, steel-mie-gruneisen", 1, PLATES_MG),
];

/// The outcome of the comparison for one scene at one thread count.
pub struct RestartRun {
    /// The scene (see [`CASES`]).
    pub case: &'static str,
    /// Threads used.
    pub threads: usize,
    /// Steps of the uninterrupted run.
    pub steps: u64,
    /// Step at which the checkpoint was taken.
    pub checkpoint_step: u64,
    /// Size of the encoded checkpoint (bytes).
    pub checkpoint_bytes: usize,
    /// Number of 64-bit words compared.
    pub words: usize,
    /// Words that differ (0 when bit-identical).
    pub differing: usize,
    /// Why the comparison could not be made, if it could not.
    pub error: Option<String>,
}

impl RestartRun {
    /// Whether the restarted run is bit-identical to the uninterrupted one.
    pub fn identical(&self) -> bool {
        self.error.is_none() && self.differing == 0 && self.words > 0
    }
}

/// The state fingerprint a restart is judged on (`Solver::state_bits`).
fn bits<const D: usize>(s: &Solver<D>) -> Result<Vec<u64>, String> {
    s.state_bits()
}

fn solver<const D: usize>(scene: &Scene) -> Result<Solver<D>, String> {
    build_solver::<D>(scene, solver_config(scene))
        .map(|(s, _)| s)
        .map_err(|e| e.to_string())
}

fn compare<const D: usize>(case: &'static str, text: &str, threads: usize) -> Result<RestartRun, String> {
    let scene = Scene::from_toml_str(text, "restart.toml").map_err(|e| e.to_string())?;
    let hash = scene_hash(text);
    let end = scene.time.end;
    let mut a = solver::<D>(&scene)?;
    let mut saved: Option<(u64, Vec<u8>)> = None;
    while !a.reached(end) {
        a.step_towards(end).map_err(|e| e.to_string())?;
        if saved.is_none() && a.state.t >= 0.5 * end {
            let mut c = a.checkpoint().map_err(|e| e.to_string())?;
            c.scene_hash = hash;
            saved = Some((a.state.step, c.to_bytes().map_err(|e| e.to_string())?));
        }
    }
    let (at, bytes) = saved.ok_or("the run never reached half its end time")?;
    let c = Checkpoint::<D>::from_bytes(&bytes, Some(hash)).map_err(|e| e.to_string())?;
    let mut b = solver::<D>(&scene)?;
    b.restore(&c).map_err(|e| e.to_string())?;
    b.advance_to(end, |_| {}).map_err(|e| e.to_string())?;
    let (ba, bb) = (bits(&a)?, bits(&b)?);
    let differing = if ba.len() == bb.len() {
        ba.iter().zip(&bb).filter(|(x, y)| x != y).count()
    } else {
        ba.len().max(bb.len())
    };
    Ok(RestartRun {
        case,
        threads,
        steps: a.state.step,
        checkpoint_step: at,
        checkpoint_bytes: bytes.len(),
        words: ba.len(),
        differing,
        error: None,
    })
}

/// The comparison for every scene of [`CASES`] with 1 and 2 threads.
pub fn run_restart() -> Vec<RestartRun> {
    let mut out = Vec::new();
    for (case, dim, text) in CASES {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
            let r = match pool {
                Ok(pool) => pool.install(|| match dim {
                    1 => compare::<1>(case, text, threads),
                    _ => compare::<2>(case, text, threads),
                }),
                Err(e) => Err(e.to_string()),
            };
            out.push(r.unwrap_or_else(|e| RestartRun {
                case,
                threads,
                steps: 0,
                checkpoint_step: 0,
                checkpoint_bytes: 0,
                words: 0,
                differing: 0,
                error: Some(e),
            }));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The comparison can fail: a restored solver agrees with the checkpointed one, and
    /// differs from it once it has taken one more step.
    #[test]
    fn restart_comparison_sees_a_differing_state() {
        let scene = Scene::from_toml_str(IMPACT, "restart.toml").unwrap();
        let mut a = solver::<2>(&scene).unwrap();
        for _ in 0..3 {
            a.step().unwrap();
        }
        let c = a.checkpoint().unwrap();
        let mut b = solver::<2>(&scene).unwrap();
        b.restore(&c).unwrap();
        assert_eq!(bits(&a).unwrap(), bits(&b).unwrap());
        b.step().unwrap();
        assert_ne!(bits(&a).unwrap(), bits(&b).unwrap());
    }

    /// Every scene of the check restarts bit-identically (the Mie-Grueneisen one included,
    /// whose pressure depends on the internal energy), from a checkpoint strictly inside the
    /// run.
    #[test]
    fn restart_is_bit_identical_in_the_check() {
        for r in run_restart() {
            assert!(
                r.identical(),
                "{}, {} thread(s): {:?}, {} of {} words differ",
                r.case,
                r.threads,
                r.error,
                r.differing,
                r.words
            );
            assert!(
                0 < r.checkpoint_step && r.checkpoint_step + 5 < r.steps,
                "{} of {}",
                r.checkpoint_step,
                r.steps
            );
        }
    }
}
