//! Part 6 of the `stability` check: checkpoint and restart. A small plastic impact (a steel bar
//! onto a steel plate at 800 m/s, 124 particles, tensor smoothing, FPM, bulk viscosity) is run
//! to its end time; the same run is checkpointed at the first step past half the end time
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

/// The outcome of the comparison at one thread count.
pub struct RestartRun {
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

/// Every bit of the state and of the diagnostics the next steps could differ in.
fn bits(s: &Solver<2>) -> Result<Vec<u64>, String> {
    let st = &s.state;
    let p = &st.particles;
    let mut b: Vec<u64> = Vec::new();
    for i in 0..p.len() {
        b.extend(
            p.x[i]
                .iter()
                .chain(p.v[i].iter())
                .chain(p.g[i].iter())
                .map(|v| v.to_bits()),
        );
        b.extend([p.rho[i].to_bits(), st.u[i].to_bits(), p.id[i] as u64]);
    }
    for r in st.fields.to_records()? {
        b.extend(r.bytes.iter().map(|&x| x as u64));
    }
    let d = s.diagnostics();
    b.extend(
        [
            st.t,
            st.boundary_work,
            d.total,
            d.hourglass_energy,
            d.penalty_energy,
            d.eps_p_max,
        ]
        .map(f64::to_bits),
    );
    b.extend([st.step, d.fallbacks_total, d.limited_total, d.isolated_events]);
    Ok(b)
}

fn solver(scene: &Scene) -> Result<Solver<2>, String> {
    build_solver::<2>(scene, solver_config(scene))
        .map(|(s, _)| s)
        .map_err(|e| e.to_string())
}

fn compare(threads: usize) -> Result<RestartRun, String> {
    let scene = Scene::from_toml_str(IMPACT, "restart.toml").map_err(|e| e.to_string())?;
    let hash = scene_hash(IMPACT);
    let end = scene.time.end;
    let mut a = solver(&scene)?;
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
    let c = Checkpoint::<2>::from_bytes(&bytes, Some(hash)).map_err(|e| e.to_string())?;
    let mut b = solver(&scene)?;
    b.restore(&c).map_err(|e| e.to_string())?;
    b.advance_to(end, |_| {}).map_err(|e| e.to_string())?;
    let (ba, bb) = (bits(&a)?, bits(&b)?);
    let differing = if ba.len() == bb.len() {
        ba.iter().zip(&bb).filter(|(x, y)| x != y).count()
    } else {
        ba.len().max(bb.len())
    };
    Ok(RestartRun {
        threads,
        steps: a.state.step,
        checkpoint_step: at,
        checkpoint_bytes: bytes.len(),
        words: ba.len(),
        differing,
        error: None,
    })
}

/// The comparison with 1 and 2 threads.
pub fn run_restart() -> Vec<RestartRun> {
    [1, 2]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
            let r = match pool {
                Ok(pool) => pool.install(|| compare(threads)),
                Err(e) => Err(e.to_string()),
            };
            r.unwrap_or_else(|e| RestartRun {
                threads,
                steps: 0,
                checkpoint_step: 0,
                checkpoint_bytes: 0,
                words: 0,
                differing: 0,
                error: Some(e),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The restart comparison can fail: a checkpoint restored into a solver that then takes
    /// one step less differs from the uninterrupted run.
    #[test]
    fn restart_comparison_sees_a_differing_state() {
        let scene = Scene::from_toml_str(IMPACT, "restart.toml").unwrap();
        let mut a = solver(&scene).unwrap();
        for _ in 0..3 {
            a.step().unwrap();
        }
        let c = a.checkpoint().unwrap();
        let mut b = solver(&scene).unwrap();
        b.restore(&c).unwrap();
        assert_eq!(bits(&a).unwrap(), bits(&b).unwrap());
        b.step().unwrap();
        assert_ne!(bits(&a).unwrap(), bits(&b).unwrap());
    }

    /// The check's comparison holds, with a checkpoint strictly inside the run.
    #[test]
    fn restart_is_bit_identical_in_the_check() {
        for r in run_restart() {
            assert!(
                r.identical(),
                "{} thread(s): {:?}, {} differing",
                r.threads,
                r.error,
                r.differing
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
