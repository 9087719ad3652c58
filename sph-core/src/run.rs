//! From a scene to a solver, and a run driver that stops at the scene's output times.

use crate::contact::Wall;
use crate::diagnostics::{Diagnostics, SimulationError};
use crate::linalg::Vect;
use crate::scene::{InitialState, Scene, SceneError};
use crate::solver::{Solver, SolverConfig, State};

/// The solver configuration a scene declares.
pub fn solver_config(scene: &Scene) -> SolverConfig {
    SolverConfig {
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

/// Advance `solver` through `schedule` (sorted output times), calling `on_output` at `t = 0`
/// and at each output time, and `on_step` after every step. On failure, the diagnostics so
/// far are returned with the error.
pub fn run_schedule<const D: usize>(
    solver: &mut Solver<D>,
    schedule: &[f64],
    mut on_output: impl FnMut(&Solver<D>, usize),
    mut on_step: impl FnMut(&Solver<D>),
) -> (Vec<Diagnostics>, Option<SimulationError>) {
    let mut out = vec![solver.diagnostics()];
    on_output(solver, 0);
    for (k, &t) in schedule.iter().enumerate() {
        if let Err(e) = solver.advance_to(t, &mut on_step) {
            return (out, Some(e));
        }
        out.push(solver.diagnostics());
        on_output(solver, k + 1);
    }
    (out, None)
}
