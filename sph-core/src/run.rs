//! From a scene to a solver, and a run driver that stops at the scene's output times.

use crate::contact::Wall;
use crate::diagnostics::{Diagnostics, SimulationError};
use crate::linalg::Vect;
use crate::scene::{InitialState, Scene, SceneError};
use crate::solver::{Solver, SolverConfig, State};

/// The solver configuration a scene declares.
pub fn solver_config(scene: &Scene) -> SolverConfig {
    SolverConfig {
        geometry: scene.geometry,
        smoothing: scene.smoothing_model(),
        operator: scene.operator_config(),
        cfl: scene.time.cfl,
        fixed_dt: scene.time.dt,
        energy_update: scene.time.energy_update,
        viscosity: scene.viscosity,
        contact: scene.contact,
        hourglass: scene.hourglass,
        neighbour_skin: scene.discretisation.neighbour_skin,
        isolated: scene.time.isolated,
        ..Default::default()
    }
}

/// Why a scene could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The run went unstable (the last good state is kept by the solver).
    #[error("{0}")]
    Simulation(#[from] SimulationError),
}

/// Build the particles and the solver of a `D`-dimensional scene.
pub fn build_solver<const D: usize>(
    scene: &Scene,
    config: SolverConfig,
) -> Result<(Solver<D>, InitialState<D>), RunError> {
    let init = scene.build::<D>()?;
    let state = State::new(init.particles.clone(), init.prescribed.clone());
    let walls: Vec<Wall<D>> = scene
        .walls
        .iter()
        .map(|w| Wall {
            point: Vect::<D>::from_fn(|k, _| w.point[k]),
            normal: Vect::<D>::from_fn(|k, _| w.normal[k]),
        })
        .collect();
    let mut solver = Solver::new(state, init.materials.clone(), init.domain, config)?;
    if !walls.is_empty() {
        solver = solver.with_walls(walls)?;
    }
    Ok((solver, init))
}

/// Why [`run_schedule`] stopped before the end of its schedule.
#[derive(Debug)]
pub enum Stopped {
    /// The run went unstable (the last good state is kept by the solver).
    Failed(SimulationError),
    /// `stop` asked for it (for example on SIGINT); the last step taken is complete.
    Interrupted,
}

/// Advance `solver` through `schedule` (sorted output times), calling `on_output` with the
/// output index and the diagnostics at `t = 0` and at each output time, and `on_step` after
/// every step. `stop` is asked before every step; when it returns true the run stops there,
/// between two complete steps. On failure or interruption, the diagnostics so far are
/// returned with the reason.
pub fn run_schedule<const D: usize>(
    solver: &mut Solver<D>,
    schedule: &[f64],
    mut on_output: impl FnMut(&Solver<D>, usize, &Diagnostics),
    mut on_step: impl FnMut(&Solver<D>),
    stop: impl Fn() -> bool,
) -> (Vec<Diagnostics>, Option<Stopped>) {
    let mut out = vec![solver.diagnostics()];
    on_output(solver, 0, &out[0]);
    for (k, &t) in schedule.iter().enumerate() {
        match advance_to_unless(solver, t, &mut on_step, &stop) {
            Ok(true) => {}
            Ok(false) => return (out, Some(Stopped::Interrupted)),
            Err(e) => return (out, Some(Stopped::Failed(e))),
        }
        let d = solver.diagnostics();
        on_output(solver, k + 1, &d);
        out.push(d);
    }
    (out, None)
}

/// [`Solver::advance_to`] with `stop` asked before every step: `Ok(false)` if it stopped the
/// run before `t_end`. Both take their steps with [`Solver::step_towards`]; the test
/// `run_schedule_is_bit_identical_to_advance_to` guards that they stay the same.
fn advance_to_unless<const D: usize>(
    solver: &mut Solver<D>,
    t_end: f64,
    on_step: &mut impl FnMut(&Solver<D>),
    stop: &impl Fn() -> bool,
) -> Result<bool, SimulationError> {
    while !solver.reached(t_end) {
        if stop() {
            return Ok(false);
        }
        solver.step_towards(t_end)?;
        on_step(solver);
    }
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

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
output_times = [10e-9, 25e-9, 40e-9]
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

    fn solver() -> (Scene, Solver<1>) {
        let scene = Scene::from_toml_str(PLATES, "plates.toml").unwrap();
        let (s, _) = build_solver::<1>(&scene, solver_config(&scene)).unwrap();
        (scene, s)
    }

    fn bits(s: &Solver<1>) -> Vec<u64> {
        let st = &s.state;
        let mut b: Vec<u64> = st.particles.x.iter().map(|x| x[0].to_bits()).collect();
        b.extend(st.particles.v.iter().map(|v| v[0].to_bits()));
        b.extend(st.u.iter().map(|u| u.to_bits()));
        b.extend(st.particles.rho.iter().map(|r| r.to_bits()));
        b.push(st.t.to_bits());
        b.push(st.step);
        b
    }

    /// The driver steps exactly as `Solver::advance_to` does (it mirrors its loop to be able
    /// to stop between steps): same number of steps, bit-identical state at every output.
    #[test]
    fn run_schedule_is_bit_identical_to_advance_to() {
        let (scene, mut a) = solver();
        let (_, mut b) = solver();
        let schedule = scene.output_schedule();
        let mut at_outputs = Vec::new();
        let mut steps = 0u64;
        let (diags, stopped) = run_schedule(
            &mut a,
            &schedule,
            |s, k, d| {
                assert_eq!(d.t.to_bits(), s.state.t.to_bits());
                at_outputs.push((k, bits(s)));
            },
            |_| steps += 1,
            || false,
        );
        assert!(stopped.is_none());
        assert_eq!(diags.len(), schedule.len() + 1);
        assert_eq!(at_outputs[0], (0, bits(&b)));
        for (k, &t) in schedule.iter().enumerate() {
            b.advance_to(t, |_| {}).unwrap();
            assert_eq!(at_outputs[k + 1], (k + 1, bits(&b)), "output {}", k + 1);
        }
        assert_eq!(steps, b.state.step);
        assert!(steps > 10);
    }

    /// `stop` is honoured between steps: the run ends after exactly the steps taken before
    /// it said stop, with the outputs reached so far.
    #[test]
    fn run_schedule_stops_between_steps_when_asked() {
        let (scene, mut a) = solver();
        let taken = Cell::new(0u64);
        let (diags, stopped) = run_schedule(
            &mut a,
            &scene.output_schedule(),
            |_, _, _| {},
            |_| taken.set(taken.get() + 1),
            || taken.get() >= 7,
        );
        assert!(matches!(stopped, Some(Stopped::Interrupted)));
        assert_eq!(a.state.step, 7);
        assert!(a.state.t < 10e-9, "stopped before the first output");
        assert_eq!(diags.len(), 1);
    }
}
