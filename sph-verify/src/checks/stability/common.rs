//! Shared pieces of the stability map: the method variants, the scenes of its runs, a run driver that
//! tracks the extreme values of a run, and a job runner (one single-threaded rayon pool per
//! worker, so the small runs of the map use both cores without oversubscribing them).

use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::material::{Eos, Material, Strength};
use sph_core::operator::{Correction, OperatorConfig};
use sph_core::run::{build_solver_with, solver_config};
use sph_core::scene::{InitialState, Scene};
use sph_core::solver::{Solver, SolverConfig};
use sph_core::{smoothing, Particles, SmoothingModel, Vect};

use crate::box_scene::{BoxBody, BoxScene};
use crate::check::Cell;
use crate::report::fmt_num;

/// Smoothing length in lattice spacings (as the impact checks use it).
pub const ETA: f64 = 1.3;

/// Metric-name key of a correction.
pub fn corr_key(c: Correction) -> &'static str {
    match c {
        Correction::Fpm => "fpm",
        Correction::GradientOnly => "gradient_only",
        Correction::None => "none",
    }
}

/// Metric-name key of a smoothing model.
pub fn smooth_key(s: SmoothingModel) -> &'static str {
    match s {
        SmoothingModel::ConstantScalar => "scalar",
        SmoothingModel::Tensor => "tensor",
        SmoothingModel::TensorLimited(_) => "tensor_limited",
        SmoothingModel::DensityScaled { .. } => "density_scaled",
    }
}

/// The correction x smoothing variants of the map: (fpm, gradient-only, none) x (scalar,
/// tensor).
pub fn all_variants() -> Vec<(Correction, SmoothingModel)> {
    let mut v = Vec::new();
    for c in Correction::ALL {
        for s in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
            v.push((c, s));
        }
    }
    v
}

/// A solver configuration of one variant (compatible energy update, no viscosity, no
/// hourglass control unless set by the caller).
pub fn config(c: Correction, s: SmoothingModel, cfl: f64) -> SolverConfig {
    SolverConfig {
        cfl,
        smoothing: s,
        operator: OperatorConfig {
            correction: c,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// A linear-EOS elastic material from Young's modulus and Poisson's ratio:
/// `K = E / (3 (1 - 2 nu))`, `G = E / (2 (1 + nu))`.
pub fn elastic_material(name: &str, rho0: f64, e: f64, nu: f64) -> Material {
    let k = e / (3.0 * (1.0 - 2.0 * nu));
    let g = e / (2.0 * (1.0 + nu));
    Material {
        name: name.to_owned(),
        rho0,
        eos: Eos::Linear { bulk_modulus: k },
        strength: Strength::Elastic { shear_modulus: g },
    }
}

/// The scene of `bodies` (2D, spacing `dx`, `h = ETA dx`, each body anchored at its lower
/// corner, `materials` by index), with the run's defaults: fpm, compatible update, no
/// viscosity (change fields and validate again, or pass them to [`build_variant`]).
pub fn scene(name: &str, dx: f64, materials: Vec<Material>, bodies: Vec<BoxBody>) -> Result<Scene, String> {
    BoxScene {
        name: name.to_owned(),
        dim: 2,
        dx,
        h_over_dx: ETA,
        origin: None,
        materials,
        bodies,
    }
    .scene()
}

/// The solver of `scene` with one variant of the map: the correction `c` on the scene, the
/// smoothing model `s` and the Courant number `cfl` on its configuration (the map's sweeps go
/// beyond the `cfl <= 1` of scene files, and a tensor-limited model carries its limiter), and
/// `edit` applied to the initial state (velocity fields, prescribed particles). Returns the
/// solver (its last good state discarded: the map's runs do not restart) and the state it
/// started from.
pub fn build_variant(
    scene: &mut Scene,
    c: Correction,
    s: SmoothingModel,
    cfl: f64,
    edit: impl FnOnce(&mut InitialState<2>),
) -> Result<(Solver<2>, InitialState<2>), String> {
    build_variant_with(scene, c, s, cfl, |_| {}, edit)
}

/// [`build_variant`] with `tweak` applied to the configuration (a setting no scene key has).
pub fn build_variant_with(
    scene: &mut Scene,
    c: Correction,
    s: SmoothingModel,
    cfl: f64,
    tweak: impl FnOnce(&mut SolverConfig),
    edit: impl FnOnce(&mut InitialState<2>),
) -> Result<(Solver<2>, InitialState<2>), String> {
    scene.discretisation.correction = c;
    scene.validate().map_err(|e| e.to_string())?;
    let mut config = SolverConfig {
        cfl,
        smoothing: s,
        ..solver_config(scene)
    };
    tweak(&mut config);
    let (mut solver, init) = build_solver_with::<2>(scene, config, edit).map_err(|e| e.to_string())?;
    solver.discard_last_good();
    Ok((solver, init))
}

/// Set the velocity of every particle of body `body` to `v(x)`.
pub fn set_velocity(init: &mut InitialState<2>, body: u32, v: impl Fn(&Vect<2>) -> Vect<2>) {
    let p = &mut init.particles;
    for i in 0..p.len() {
        if p.body[i] == body {
            p.v[i] = v(&p.x[i]);
        }
    }
}

/// What one run reached: its end and the extreme values seen after every step.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    /// `None`: reached the end time; otherwise the guard's message (step, time, particle,
    /// cause) or the check's own bound that stopped it.
    pub error: Option<String>,
    /// Steps taken.
    pub steps: u64,
    /// Time reached (s).
    pub t: f64,
    /// First time step (s).
    pub dt_first: f64,
    /// Smallest time step (s).
    pub dt_min: f64,
    /// Largest `|E(t) - E(0)| / KE(0)` of the energy budget (kinetic + internal - boundary
    /// work).
    pub energy_err: f64,
    /// Largest `rho / rho0`.
    pub rho_ratio_max: f64,
    /// Smallest `rho / rho0`.
    pub rho_ratio_min: f64,
    /// Largest kernel aspect ratio.
    pub aspect_max: f64,
    /// Particle-steps in which the limiter acted.
    pub limited: u64,
    /// Particle-steps with a correction fallback.
    pub fallbacks: u64,
    /// Largest equivalent plastic strain.
    pub eps_p_max: f64,
    /// Wall time (s).
    pub wall: f64,
}

impl RunStats {
    /// True if the run reached its end time.
    pub fn survived(&self) -> bool {
        self.error.is_none()
    }

    /// "yes" or "no".
    pub fn survived_text(&self) -> &'static str {
        if self.survived() {
            "yes"
        } else {
            "**no**"
        }
    }

    /// The run's end as a table cell: "reached t_end" or the failure message.
    pub fn outcome(&self) -> String {
        match &self.error {
            None => "reached t_end".to_owned(),
            Some(e) => e.clone(),
        }
    }

    /// A value that is only meaningful for a run that survived: the number, or a failed cell
    /// carrying the guard message.
    pub fn if_survived(&self, x: f64) -> Cell {
        match &self.error {
            None => Cell::Num(x),
            Some(e) => Cell::Failed(e.clone()),
        }
    }

    /// Markdown text of [`RunStats::if_survived`].
    pub fn md_if_survived(&self, x: f64) -> String {
        match &self.error {
            None => fmt_num(x),
            Some(_) => "failed".to_owned(),
        }
    }
}

/// Step `solver` until `t >= t_end` (or `max_steps`), tracking the extremes after every step;
/// `bound` may stop the run with its own message (e.g. unbounded growth); `each_step` sees the
/// solver after every successful step (for metrics of the caller). Densities are compared with
/// the material's `rho0`.
pub fn drive(
    solver: &mut Solver<2>,
    t_end: f64,
    max_steps: u64,
    mut bound: impl FnMut(&Solver<2>) -> Option<String>,
    mut each_step: impl FnMut(&Solver<2>),
) -> RunStats {
    let start = Instant::now();
    let d0 = solver.diagnostics();
    let mut st = RunStats {
        dt_min: f64::INFINITY,
        rho_ratio_min: f64::INFINITY,
        aspect_max: d0.aspect_max,
        ..Default::default()
    };
    while solver.state.t < t_end * (1.0 - 1e-12) {
        if solver.state.step >= max_steps {
            st.error = Some(format!(
                "step cap {max_steps} reached at t = {:.3e} s before t_end = {:.3e} s",
                solver.state.t, t_end
            ));
            break;
        }
        match solver.step() {
            Ok(dt) => {
                if st.dt_first == 0.0 {
                    st.dt_first = dt;
                }
                st.dt_min = st.dt_min.min(dt);
            }
            Err(e) => {
                st.error = Some(e.to_string());
                break;
            }
        }
        let d = solver.diagnostics();
        st.energy_err = st.energy_err.max(EnergyNorm::InitialKinetic.rel_err(&d, &d0));
        st.aspect_max = st.aspect_max.max(d.aspect_max);
        st.eps_p_max = st.eps_p_max.max(d.eps_p_max);
        let p = &solver.state.particles;
        for i in 0..p.len() {
            let r = p.rho[i] / solver.materials[p.material[i] as usize].rho0;
            st.rho_ratio_max = st.rho_ratio_max.max(r);
            st.rho_ratio_min = st.rho_ratio_min.min(r);
        }
        if let Some(msg) = bound(solver) {
            st.error = Some(format!(
                "step {}, t = {:.6e} s: {msg}",
                solver.state.step, solver.state.t
            ));
            break;
        }
        each_step(solver);
    }
    st.steps = solver.state.step;
    st.t = solver.state.t;
    st.limited = solver.diagnostics().limited_total;
    st.fallbacks = solver.fallbacks_total;
    if !st.dt_min.is_finite() {
        st.dt_min = 0.0;
    }
    if !st.rho_ratio_min.is_finite() {
        st.rho_ratio_min = 0.0;
    }
    st.wall = start.elapsed().as_secs_f64();
    st
}

/// Largest kernel aspect ratio of a particle set.
pub fn aspect_max(p: &Particles<2>) -> f64 {
    p.g.iter().map(smoothing::aspect_ratio).fold(1.0, f64::max)
}

pub use crate::parallel::run_parallel;

/// Boolean as a metric.
pub fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}
