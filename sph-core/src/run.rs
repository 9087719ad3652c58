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
        hourglass_reset_strain: scene.hourglass_reset_strain,
        neighbour_skin: scene.discretisation.neighbour_skin,
        isolated: scene.time.isolated,
        max_steps: scene.time.max_steps,
        energy_growth_limit: scene.time.energy_growth_limit,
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
    build_solver_with(scene, config, |_| {})
}

/// [`build_solver`] with `edit` applied to the scene's initial state before the solver is
/// made: for an initial field no scene key expresses (a check's analytic velocity field),
/// while the particles, their masses, smoothing and ids still come from the scene. Returns
/// the edited state.
pub fn build_solver_with<const D: usize>(
    scene: &Scene,
    config: SolverConfig,
    edit: impl FnOnce(&mut InitialState<D>),
) -> Result<(Solver<D>, InitialState<D>), RunError> {
    let mut init = scene.build::<D>()?;
    edit(&mut init);
    let state = State::new(init.particles.clone(), init.prescribed.clone());
    let walls: Vec<Wall<D>> = scene
        .walls
        .iter()
        .map(|w| Wall {
            point: Vect::<D>::from_fn(|k, _| w.point[k]),
            normal: Vect::<D>::from_fn(|k, _| w.normal[k]),
            sliding: w.sliding,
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
    use crate::diagnostics::FailureCause;
    use crate::solver::IsolatedParticles;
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

    /// The plates scene with `from` replaced by `to`.
    fn plates_with(from: &str, to: &str) -> Scene {
        assert!(PLATES.contains(from), "{from}");
        Scene::from_toml_str(&PLATES.replace(from, to), "plates.toml").unwrap()
    }

    /// Run `scene` (with `config`) through its schedule; the error it stopped with, if any.
    fn run_to_end(scene: &Scene, config: SolverConfig) -> (Solver<1>, Option<SimulationError>) {
        let (mut s, _) = build_solver::<1>(scene, config).unwrap();
        let (_, stopped) = run_schedule(&mut s, &scene.output_schedule(), |_, _, _| {}, |_| {}, || false);
        match stopped {
            None => (s, None),
            Some(Stopped::Failed(e)) => (s, Some(e)),
            Some(Stopped::Interrupted) => panic!("not interrupted"),
        }
    }

    /// Elastic plates (a linear EOS: no compression limit) meeting at +-1 m/s, at a Courant
    /// number of 8 (the solver accepts it; scenes do not): the run blows up within a few
    /// steps. Returns the scene and the configuration with the two growth guards as given.
    fn unstable(growth: f64, floor: f64) -> (Scene, SolverConfig) {
        let text = PLATES
            .replace("steel-mie-gruneisen", "paper-steel-elastic")
            .replace("[100.0]", "[1.0]")
            .replace("[-100.0]", "[-1.0]");
        let scene = Scene::from_toml_str(&text, "plates.toml").unwrap();
        let config = SolverConfig {
            cfl: 8.0,
            // Particles flying apart is part of the blow-up, not what is tested here.
            isolated: IsolatedParticles::Ballistic,
            energy_growth_limit: growth,
            u_floor_fraction: floor,
            ..solver_config(&scene)
        };
        (scene, config)
    }

    /// The energy-growth guard is what catches a blow-up the compatible update hides: it
    /// stops the run naming the energy, the multiple and a particle, at a step where the same
    /// run without it has its energies grown beyond the multiple and its budget closed.
    #[test]
    fn energy_growth_guard_stops_a_blow_up_the_budget_hides() {
        let inf = f64::INFINITY;
        let (scene, config) = unstable(1e3, inf);
        let (_, err) = run_to_end(&scene, config);
        let err = err.expect("the growth guard stops the run");
        assert!(
            matches!(err.cause, FailureCause::EnergyGrowth { limit, .. } if limit == 1e3),
            "{err}"
        );
        assert_ne!(err.particle, u32::MAX, "{err}");
        assert!(err.to_string().contains("blowing up"), "{err}");
        // The same steps without the guard: nothing else objects, the budget is closed.
        let (scene, config) = unstable(inf, inf);
        let (mut s, _) = build_solver::<1>(&scene, config).unwrap();
        let d0 = s.diagnostics();
        while s.state.step < err.step {
            s.step_towards(scene.time.end).unwrap();
        }
        let d = s.diagnostics();
        let e0 = d0.kinetic + d0.internal.abs();
        assert!(
            d.kinetic.max(d.internal.abs()) > 1e3 * e0,
            "{} vs {e0}",
            d.kinetic
        );
        let closure = (d.total - d0.total).abs() / (d.kinetic + d.internal.abs());
        assert!(closure < 1e-9, "budget error {closure:e}");
    }

    /// The same blow-up stopped by the floor of the specific internal energy alone.
    #[test]
    fn internal_energy_floor_stops_a_blow_up() {
        let (scene, config) = unstable(f64::INFINITY, 0.1);
        let (_, err) = run_to_end(&scene, config);
        let err = err.expect("the floor stops the run");
        assert!(
            matches!(err.cause, FailureCause::InternalEnergyFloor { u, floor } if u < floor && floor < 0.0),
            "{err}"
        );
        assert_ne!(err.particle, u32::MAX, "{err}");
    }

    /// A stable run never trips the growth guards (they are on by default).
    #[test]
    fn growth_guards_leave_a_stable_run_alone() {
        let (scene, _) = solver();
        let (s, err) = run_to_end(&scene, solver_config(&scene));
        assert!(err.is_none(), "{err:?}");
        assert!(s.reached(scene.time.end));
    }

    /// A fixed `dt` above the stable step (the CFL step with cfl = 1) stops the first step,
    /// with the ratio; one far below it stops it as a stall.
    #[test]
    fn fixed_dt_outside_the_stable_step_is_rejected_with_the_ratio() {
        let (scene, s) = solver();
        let stable = s.time_step() / scene.time.cfl;
        for (factor, above) in [(10.0, true), (1e-7, false)] {
            let scene = plates_with("[time]\n", &format!("[time]\ndt = {:e}\n", factor * stable));
            let (s, err) = run_to_end(&scene, solver_config(&scene));
            let err = err.expect("rejected");
            assert_eq!((err.step, s.state.step), (0, 0), "{err}");
            match err.cause {
                FailureCause::FixedDtAboveStable { ratio, .. } if above => {
                    assert!((ratio / factor - 1.0).abs() < 1e-6, "{err}")
                }
                FailureCause::FixedDtStalls { ratio, .. } if !above => {
                    assert!((ratio / factor - 1.0).abs() < 1e-6, "{err}")
                }
                _ => panic!("{err}"),
            }
        }
        // Just below the stable step: accepted.
        let scene = plates_with("[time]\n", &format!("[time]\ndt = {:e}\n", 0.5 * stable));
        let (_, err) = run_to_end(&scene, solver_config(&scene));
        assert!(err.is_none(), "{err:?}");
    }

    /// `[time] max_steps` stops the run after that many steps, before the end time.
    #[test]
    fn max_steps_stops_the_run_before_the_end_time() {
        let scene = plates_with("[time]\n", "[time]\nmax_steps = 5\n");
        assert_eq!(solver_config(&scene).max_steps, Some(5));
        let (s, err) = run_to_end(&scene, solver_config(&scene));
        let err = err.expect("stopped");
        assert_eq!(err.cause, FailureCause::StepLimit(5), "{err}");
        assert_eq!((err.step, s.state.step), (5, 5));
        assert!(err.to_string().contains("max_steps = 5"), "{err}");
        // A limit the run does not reach changes nothing.
        let (a, _) = run_to_end(
            &scene,
            SolverConfig {
                max_steps: Some(100_000),
                ..solver_config(&scene)
            },
        );
        let (b, _) = run_to_end(
            &scene,
            SolverConfig {
                max_steps: None,
                ..solver_config(&scene)
            },
        );
        assert_eq!(bits(&a), bits(&b));
    }

    /// `velocity = [1e30]` makes the very first step tiny (the collapse guard, relative to
    /// the first step, cannot see it): the absolute stall guard stops the run at once.
    #[test]
    fn huge_velocity_errors_within_a_second_instead_of_hanging() {
        let t = std::time::Instant::now();
        let scene = plates_with("velocity = [100.0]", "velocity = [1e30]");
        let (s, err) = run_to_end(&scene, solver_config(&scene));
        let err = err.expect("stopped");
        assert!(
            matches!(err.cause, FailureCause::TimeStepStall { steps, .. } if steps > 1e9),
            "{err}"
        );
        assert_eq!(s.state.step, 0);
        assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
    }

    /// Particles with no neighbour at step 0 are rejected by `Solver::new` (the isolated
    /// guard only watches particles that once had neighbours), unless they may fly.
    #[test]
    fn particles_isolated_at_step_0_are_rejected_unless_ballistic() {
        let (scene, _) = solver();
        let init = scene.build::<1>().unwrap();
        let mut particles = init.particles.clone();
        // A tenth of the smoothing length: h_over_dx = 0.13.
        for g in &mut particles.g {
            *g *= 100.0;
        }
        let new = |isolated| {
            let state = State::new(particles.clone(), init.prescribed.clone());
            let config = SolverConfig {
                isolated,
                ..solver_config(&scene)
            };
            Solver::new(state, init.materials.clone(), init.domain, config)
        };
        let err = new(IsolatedParticles::Stop).err().expect("rejected");
        let n = particles.len();
        assert_eq!(
            err.cause,
            FailureCause::IsolatedAtStart { count: n, total: n },
            "{err}"
        );
        assert!(particles.id.contains(&err.particle), "{err}");
        assert!(new(IsolatedParticles::Ballistic).is_ok());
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
