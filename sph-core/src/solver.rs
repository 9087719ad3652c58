//! The variational elastic-plastic step (paper eq. 12-16, DESIGN §2) and its time integrator.
//!
//! Stages, assembled from what the scene declares (DESIGN §4): the corrected operator (always),
//! the equation of state (always), the deviatoric update (only if some material has
//! strength), the return mapping (only if some material is plastic: inside the material's
//! `update_deviatoric`), the bulk viscosity (only if declared), the smoothing evolution (only
//! for the scalar-density and tensor models).
//!
//! **Integrator (kick-drift-kick with a compatible energy update).** With forces
//! `F = -L^T(V sigma)` built at the current positions and stresses, each half kick
//! `v -> v' = v + (dt/2) F / m` is paired with `m_i (u_i' - u_i) = (dt/2) S_i : L_i(v_bar)`,
//! `S_i = V_i sigma_i`, `v_bar = (v + v')/2`, and by the adjoint identity
//! `sum m (v'^2 - v^2)/2 = (dt/2) sum v_bar . F = -sum m (u' - u)`: kinetic plus internal
//! energy is conserved to round-off, whatever the time step. The drift moves positions with
//! `v^{n+1/2}`; density (`drho/dt = -rho tr L`, integrated exactly for a constant `L` over the
//! step), deviatoric stress and smoothing advance with `L(v^{n+1/2})`.
//! The `Explicit` energy update (`u += dt S^n : L(v^{n+1/2}) / m` once per step, with the
//! stress at the start of the step) is kept only to show the difference: its energy error is
//! first order in dt (measured by the `energy` check: order 1.00), because the kicks use the
//! mean of the forces at both ends of the step while it books the start-of-step stress.

use nalgebra::Matrix3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::contact::{self, Wall};
use crate::diagnostics::{cross3, pad3, Diagnostics, FailureCause, SimulationError};
use crate::domain::Domain;
use crate::hourglass::HourglassControl;
use crate::kernel::{CubicSpline, TensorKernel};
use crate::linalg::{self, Mat, Vect};
use crate::material::{Material, PlasticState, Strength};
use crate::neighbours::{NeighbourList, VerletLists};
use crate::operator::{CorrectedOperator, OperatorConfig};
use crate::particles::Particles;
use crate::smoothing::{self, SmoothingModel};

/// How the internal energy is advanced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnergyUpdate {
    /// Compatible: exact energy balance per half kick (the default).
    #[default]
    Compatible,
    /// Once per step with the start-of-step stress and the mid-step velocity gradient: a
    /// first-order (O(dt)) energy error, shown for comparison only.
    Explicit,
}

/// Bulk artificial viscosity, added to the particle stress as a viscous pressure
/// `q = rho (c_l c h |tr L| + c_q h^2 (tr L)^2)` in compression (`tr L < 0`), zero otherwise,
/// with `c` the longitudinal sound speed and `h` the smallest principal smoothing length. As
/// part of `sigma` it keeps the adjoint structure, and its heating is in the energy budget.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Viscosity {
    /// Linear coefficient `c_l`.
    pub linear: f64,
    /// Quadratic coefficient `c_q`.
    pub quadratic: f64,
}

/// How bodies interact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactMode {
    /// Particles of all bodies couple as one continuum (the paper's contact condition:
    /// equal normal stress and velocity at the interface). No contact code runs.
    #[default]
    Continuum,
    /// Bodies carry no tension across their interface (rebound possible).
    Separable,
}

/// What the solver does when a particle that had neighbours loses them all (its support
/// holds only itself).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IsolatedParticles {
    /// Stop the run with `FailureCause::LostNeighbours` (the default).
    #[default]
    Stop,
    /// Let it fly on (a documented fallback, counted in `Solver::isolated_events` and
    /// `Diagnostics::isolated`): with only itself in its support its corrected gradient is
    /// zero, so it feels no force, its density, stress and smoothing stay constant, and it
    /// moves ballistically until it meets other particles again. The energy balance is
    /// unaffected (a spalled fragment of one particle keeps its kinetic and internal energy).
    Ballistic,
}

/// Choices made once per run.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverConfig {
    /// Smoothing model.
    pub smoothing: SmoothingModel,
    /// Gradient correction and its conditioning threshold.
    pub operator: OperatorConfig,
    /// Courant number.
    pub cfl: f64,
    /// Fixed time step (convergence studies) instead of the CFL condition.
    pub fixed_dt: Option<f64>,
    /// Energy update.
    pub energy_update: EnergyUpdate,
    /// Bulk viscosity, if any.
    pub viscosity: Option<Viscosity>,
    /// Contact between bodies.
    pub contact: ContactMode,
    /// Re-sort particles along the Morton curve every this many steps (0: only at start).
    pub resort_every: u64,
    /// The run stops if `dt` falls below this fraction of the first step.
    pub dt_floor_fraction: f64,
    /// Penalty scale `kappa` of separable contact and rigid walls (see `contact`).
    pub contact_penalty: f64,
    /// Hourglass control coefficient `alpha` (see `hourglass`); `None`: off.
    pub hourglass: Option<f64>,
    /// Neighbour-search skin (`neighbours::VerletLists`): candidates are searched with the
    /// supports enlarged by `1 + neighbour_skin` and filtered every step until a bound on
    /// the motion and the change of the smoothing tensors says they may miss a neighbour.
    /// The gather lists are exactly those of a search every step, so results do not depend
    /// on it; it only trades search work against filtering work. 0: search every step.
    pub neighbour_skin: f64,
    /// Particles that lose all their neighbours: stop, or let them fly on.
    pub isolated: IsolatedParticles,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            smoothing: SmoothingModel::Tensor,
            operator: OperatorConfig::default(),
            cfl: 0.3,
            fixed_dt: None,
            energy_update: EnergyUpdate::Compatible,
            viscosity: None,
            contact: ContactMode::Continuum,
            resort_every: 50,
            dt_floor_fraction: 1e-4,
            contact_penalty: 1.0,
            hourglass: None,
            neighbour_skin: 0.15,
            isolated: IsolatedParticles::Stop,
        }
    }
}

/// The evolving state: particles plus the fields the physics stages register.
#[derive(Clone, Debug, Default)]
pub struct State<const D: usize> {
    /// Positions, velocities, masses, densities, smoothing tensors, ids.
    pub particles: Particles<D>,
    /// Specific internal energy (J/kg).
    pub u: Vec<f64>,
    /// Deviatoric stress, as a 3x3 tensor in every dimension (out-of-plane components of
    /// plane strain and uniaxial strain are tracked). Empty if no material has strength.
    pub s: Vec<Matrix3<f64>>,
    /// Plastic internal variables. Empty if no material is plastic.
    pub plastic: Vec<PlasticState>,
    /// Prescribed velocity of each particle (`None`: free; `Some(0)`: fixed).
    pub prescribed: Vec<Option<Vect<D>>>,
    /// Time.
    pub t: f64,
    /// Steps taken.
    pub step: u64,
    /// Work done on the system by prescribed particles and walls.
    pub boundary_work: f64,
}

impl<const D: usize> State<D> {
    /// A state at rest in stress with zero internal energy.
    pub fn new(particles: Particles<D>, prescribed: Vec<Option<Vect<D>>>) -> Self {
        let n = particles.len();
        Self {
            particles,
            u: vec![0.0; n],
            s: Vec::new(),
            plastic: Vec::new(),
            prescribed,
            t: 0.0,
            step: 0,
            boundary_work: 0.0,
        }
    }

    fn permute(&mut self, perm: &[usize]) {
        use crate::sfc::apply_permutation as ap;
        self.particles.permute(perm);
        ap(&mut self.u, perm);
        if !self.s.is_empty() {
            ap(&mut self.s, perm);
        }
        if !self.plastic.is_empty() {
            ap(&mut self.plastic, perm);
        }
        ap(&mut self.prescribed, perm);
    }
}

/// Which optional stages run (DESIGN §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Stages {
    /// Some material has shear strength: deviatoric stress is evolved.
    pub strength: bool,
    /// Some material is plastic: return mapping runs.
    pub plasticity: bool,
    /// Bulk viscosity.
    pub viscosity: bool,
    /// Smoothing tensors change in time.
    pub smoothing_evolution: bool,
    /// Some particles have prescribed velocities.
    pub prescribed: bool,
    /// Separable contact between two or more bodies.
    pub contact: bool,
    /// Rigid walls.
    pub walls: bool,
    /// Hourglass control.
    pub hourglass: bool,
}

/// The solver: state, configuration, and the per-step work arrays.
pub struct Solver<const D: usize> {
    /// Current state.
    pub state: State<D>,
    /// Configuration.
    pub config: SolverConfig,
    /// Material table (indexed by `particles.material`).
    pub materials: Vec<Material>,
    /// Domain (periodic axes).
    pub domain: Domain<D>,
    /// Stages that run.
    pub stages: Stages,
    /// The corrected operator at the current positions.
    pub op: CorrectedOperator<D>,
    /// Per-particle kernels at the current positions.
    kernels: Vec<TensorKernel<D>>,
    metric: Vec<Mat<D>>,
    radius: Vec<f64>,
    /// `h_min` of each particle's smoothing tensor as of the last operator rebuild (the
    /// tensors change only in the drift, just before it).
    hmin: Vec<f64>,
    /// Pressure (EOS) of the last force evaluation.
    pub pressure: Vec<f64>,
    /// Viscous pressure of the last force evaluation.
    pub q: Vec<f64>,
    /// `S_i = V_i sigma_i` of the last force evaluation.
    sv: Vec<Mat<D>>,
    /// Forces at the current positions and stresses.
    pub force: Vec<Vect<D>>,
    /// `L(v)` at the current positions and velocities.
    pub l_cur: Vec<Mat<D>>,
    l_half: Vec<Mat<D>>,
    l_tmp: Vec<Mat<D>>,
    /// `v^{n+1/2}`, kept over the second half kick.
    v_half: Vec<Vect<D>>,
    vol: Vec<f64>,
    had_neighbours: Vec<bool>,
    dt0: Option<f64>,
    /// Last time step.
    pub dt_last: f64,
    /// Particle-steps with a correction fallback.
    pub fallbacks_total: u64,
    /// Particle-steps in which the limiter acted.
    pub limited_total: u64,
    /// Times a particle lost all its neighbours and flew on (`IsolatedParticles::Ballistic`).
    pub isolated_events: u64,
    /// The state before the last step (written out when a step fails).
    pub last_good: Option<State<D>>,
    keep_last_good: bool,
    /// Rigid walls.
    pub walls: Vec<Wall<D>>,
    /// Unfiltered gather lists (separable contact only).
    full_nl: NeighbourList,
    /// Candidate lists reused over steps (see `SolverConfig::neighbour_skin`).
    pub verlet: VerletLists<D>,
    contact_pairs: Vec<(u32, u32)>,
    spacing: Vec<f64>,
    stiffness: Vec<f64>,
    f_ext: Vec<Vect<D>>,
    /// Potential energy stored in the contact and wall penalties.
    pub penalty_energy: f64,
    hg: Option<HourglassControl<D>>,
    /// Current index of each hourglass (reference-order) particle.
    hg_cur: Vec<usize>,
    hg_x: Vec<Vect<D>>,
    hg_f: Vec<Vect<D>>,
    hg_pa: Vec<f64>,
    hg_pb: Vec<f64>,
    /// Energy stored in the hourglass control (part of the internal energy).
    pub hourglass_energy: f64,
}

impl<const D: usize> Solver<D> {
    /// Set up a run: sort the particles along the Morton curve, allocate the stages the
    /// materials and configuration need, build the operator and the first forces.
    pub fn new(
        mut state: State<D>,
        materials: Vec<Material>,
        domain: Domain<D>,
        config: SolverConfig,
    ) -> Result<Self, SimulationError> {
        let n = state.particles.len();
        let strength = materials.iter().any(|m| !matches!(m.strength, Strength::None));
        let plasticity = materials.iter().any(|m| m.strength.has_plasticity());
        if strength && state.s.len() != n {
            state.s = vec![Matrix3::zeros(); n];
        }
        if plasticity && state.plastic.len() != n {
            state.plastic = state
                .particles
                .material
                .iter()
                .map(|&m| materials[m as usize].initial_plastic_state())
                .collect();
        }
        if state.prescribed.len() != n {
            state.prescribed = vec![None; n];
        }
        let multi_body = state.particles.body.iter().any(|&b| b != state.particles.body[0]);
        let stages = Stages {
            strength,
            plasticity,
            viscosity: config.viscosity.is_some(),
            smoothing_evolution: !matches!(config.smoothing, SmoothingModel::ConstantScalar),
            prescribed: state.prescribed.iter().any(|p| p.is_some()),
            contact: multi_body && config.contact == ContactMode::Separable,
            walls: false,
            hourglass: config.hourglass.is_some(),
        };
        let perm = crate::sfc::morton_order(&state.particles.x);
        state.permute(&perm);
        let skin = config.neighbour_skin;
        let mut solver = Self {
            state,
            op: CorrectedOperator {
                config: config.operator,
                ..Default::default()
            },
            config,
            materials,
            domain,
            stages,
            kernels: vec![],
            metric: vec![],
            radius: vec![],
            hmin: vec![],
            pressure: vec![0.0; n],
            q: vec![0.0; n],
            sv: vec![Mat::<D>::zeros(); n],
            force: vec![Vect::<D>::zeros(); n],
            l_cur: vec![Mat::<D>::zeros(); n],
            l_half: vec![Mat::<D>::zeros(); n],
            l_tmp: vec![Mat::<D>::zeros(); n],
            v_half: Vec::new(),
            vol: vec![0.0; n],
            had_neighbours: vec![],
            dt0: None,
            dt_last: 0.0,
            fallbacks_total: 0,
            limited_total: 0,
            isolated_events: 0,
            last_good: None,
            keep_last_good: true,
            walls: Vec::new(),
            full_nl: NeighbourList::default(),
            verlet: VerletLists::new(skin),
            contact_pairs: Vec::new(),
            spacing: Vec::new(),
            stiffness: Vec::new(),
            f_ext: Vec::new(),
            penalty_energy: 0.0,
            hg: None,
            hg_cur: Vec::new(),
            hg_x: Vec::new(),
            hg_f: Vec::new(),
            hg_pa: Vec::new(),
            hg_pb: Vec::new(),
            hourglass_energy: 0.0,
        };
        if let Some(alpha) = solver.config.hourglass {
            let p = &solver.state.particles;
            let modulus: Vec<f64> = p
                .material
                .iter()
                .map(|&m| {
                    let mat = &solver.materials[m as usize];
                    let g = mat.strength.shear_modulus();
                    if g > 0.0 {
                        g
                    } else {
                        mat.eos.reference_bulk_modulus(mat.rho0)
                    }
                })
                .collect();
            solver.hg = Some(HourglassControl::new(
                &p.x,
                &p.volumes(),
                &p.g,
                &modulus,
                &domain,
                alpha,
            ));
            solver.hg_cur = (0..n).collect();
            solver.hg_x = vec![Vect::<D>::zeros(); n];
            solver.hg_f = vec![Vect::<D>::zeros(); n];
            solver.hg_pa = vec![0.0; n];
            solver.hg_pb = vec![0.0; n];
        }
        // Prescribed particles move with their prescribed velocity from the start.
        for (v, p) in solver.state.particles.v.iter_mut().zip(&solver.state.prescribed) {
            if let Some(pv) = p {
                *v = *pv;
            }
        }
        solver.rebuild_operator();
        solver.had_neighbours = (0..n).map(|i| solver.op.nl.count(i) > 1).collect();
        let v = std::mem::take(&mut solver.state.particles.v);
        solver.op.velocity_gradient(&v, &mut solver.l_cur);
        solver.state.particles.v = v;
        let l0 = solver.l_cur.clone();
        solver.compute_forces(&l0)?;
        Ok(solver)
    }

    /// Add rigid frictionless walls (normals are normalised) and recompute the forces.
    pub fn with_walls(mut self, walls: Vec<Wall<D>>) -> Result<Self, SimulationError> {
        self.walls = walls
            .into_iter()
            .map(|w| Wall {
                point: w.point,
                normal: w.normal.normalize(),
            })
            .collect();
        self.stages.walls = !self.walls.is_empty();
        let l = self.l_cur.clone();
        self.compute_forces(&l)?;
        Ok(self)
    }

    /// Do not keep a copy of the state before each step (saves a copy per step).
    pub fn discard_last_good(&mut self) {
        self.keep_last_good = false;
        self.last_good = None;
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.state.particles.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rebuild kernels, neighbour lists and the corrected operator at the current state.
    fn rebuild_operator(&mut self) {
        let k = CubicSpline;
        let p = &self.state.particles;
        let n = p.len();
        self.kernels
            .resize(n, TensorKernel::new(&k, &Mat::<D>::identity()));
        self.metric.resize(n, Mat::<D>::zeros());
        self.radius.resize(n, 0.0);
        self.hmin.resize(n, 0.0);
        self.vol.resize(n, 0.0);
        self.kernels
            .par_iter_mut()
            .zip(self.metric.par_iter_mut())
            .zip(self.radius.par_iter_mut())
            .zip(self.hmin.par_iter_mut())
            .zip(self.vol.par_iter_mut())
            .enumerate()
            .for_each(|(i, ((((kern, met), rad), hmin), vol))| {
                *kern = TensorKernel::new(&k, &p.g[i]);
                *met = kern.metric;
                // One eigen-solve per particle and step: the search radius
                // (`smoothing::search_radius`) and `h_min` (`smoothing::h_min`) from it.
                let e = smoothing::metric_eigenvalues(&p.g[i]);
                *rad = 2.0 / e[0].sqrt();
                *hmin = 1.0 / e[D - 1].sqrt();
                *vol = p.m[i] / p.rho[i];
            });
        if self.stages.contact {
            // The full lists only feed the per-body lists and the contact pairs: no transpose.
            self.verlet.update(
                &p.x,
                &self.metric,
                &self.radius,
                &self.domain,
                &mut self.full_nl,
                false,
            );
            contact::same_body_lists(&self.full_nl, &p.body, &mut self.op.nl);
            let spacing: Vec<f64> = self.vol.iter().map(|v| v.powf(1.0 / D as f64)).collect();
            contact::contact_pairs(
                &self.full_nl,
                &p.x,
                &p.body,
                &spacing,
                &self.domain,
                &mut self.contact_pairs,
            );
        } else {
            self.verlet.update(
                &p.x,
                &self.metric,
                &self.radius,
                &self.domain,
                &mut self.op.nl,
                true,
            );
        }
        self.op.rebuild(&p.x, &self.vol, &self.kernels, &k, &self.domain);
        self.fallbacks_total += self.op.fallbacks.total() as u64;
    }

    /// Longitudinal sound speed of particle `i`.
    #[inline]
    fn sound_speed(&self, i: usize) -> f64 {
        let p = &self.state.particles;
        self.materials[p.material[i] as usize].longitudinal_sound_speed(p.rho[i], self.state.u[i])
    }

    /// Pressure, viscous pressure, `S = V sigma` and the variational forces
    /// `F = -L^T(S)` (eq. 16) at the current state; `l` is the velocity gradient the
    /// viscosity sees.
    fn compute_forces(&mut self, l: &[Mat<D>]) -> Result<(), SimulationError> {
        let st = &self.state;
        let p = &st.particles;
        let mats = &self.materials;
        let visc = self.config.viscosity;
        let has_s = self.stages.strength;
        let err: Option<(usize, String)> = self
            .pressure
            .par_iter_mut()
            .zip(self.q.par_iter_mut())
            .zip(self.sv.par_iter_mut())
            .enumerate()
            .map(|(i, ((pr, q), sv))| {
                let mat = &mats[p.material[i] as usize];
                let rho = p.rho[i];
                let pi = match mat.try_pressure(rho, st.u[i]) {
                    Ok(v) => v,
                    Err(e) => return Some((i, e.to_string())),
                };
                *pr = pi;
                *q = match visc {
                    Some(vc) => {
                        let div = l[i].trace();
                        if div < 0.0 {
                            let c = mat.longitudinal_sound_speed(rho, st.u[i]);
                            let h = self.hmin[i];
                            rho * (vc.linear * c * h * (-div) + vc.quadratic * h * h * div * div)
                        } else {
                            0.0
                        }
                    }
                    None => 0.0,
                };
                let vol = p.m[i] / rho;
                let mut sigma = Mat::<D>::identity() * (-(pi + *q));
                if has_s {
                    sigma += linalg::block::<D>(&st.s[i]);
                }
                *sv = sigma * vol;
                None
            })
            .find_first(|e| e.is_some())
            .flatten();
        if let Some((i, msg)) = err {
            return Err(self.fail(i, FailureCause::Eos(msg)));
        }
        self.op.apply_transpose(&self.sv, &mut self.force);
        self.force.par_iter_mut().for_each(|f| *f = -*f);
        if let Some(hg) = &mut self.hg {
            let x = &self.state.particles.x;
            for (h, &c) in self.hg_cur.iter().enumerate() {
                self.hg_x[h] = x[c];
                self.hg_f[h] = Vect::<D>::zeros();
            }
            self.hourglass_energy = hg.add_forces(&self.hg_x, &self.domain, &mut self.hg_f);
            for (h, &c) in self.hg_cur.iter().enumerate() {
                self.force[c] += self.hg_f[h];
            }
        }
        if self.stages.contact || self.stages.walls {
            self.add_penalties();
        }
        Ok(())
    }

    /// Contact and wall penalty forces (see `contact`), kept in `f_ext` for the work
    /// booking and added to `force`.
    fn add_penalties(&mut self) {
        let n = self.len();
        let p = &self.state.particles;
        self.spacing.resize(n, 0.0);
        self.stiffness.resize(n, 0.0);
        for i in 0..n {
            let l = (p.m[i] / p.rho[i]).powf(1.0 / D as f64);
            self.spacing[i] = l;
            let c = self.sound_speed(i);
            self.stiffness[i] = contact::stiffness::<D>(self.config.contact_penalty, p.rho[i], c, l);
        }
        self.f_ext.clear();
        self.f_ext.resize(n, Vect::<D>::zeros());
        let mut e = 0.0;
        if self.stages.contact {
            e += contact::add_pair_penalty(
                &self.contact_pairs,
                &p.x,
                &self.spacing,
                &self.stiffness,
                &self.domain,
                &mut self.f_ext,
            );
        }
        if self.stages.walls {
            e +=
                contact::add_wall_penalty(&self.walls, &p.x, &self.spacing, &self.stiffness, &mut self.f_ext);
        }
        self.penalty_energy = e;
        for (f, fe) in self.force.iter_mut().zip(&self.f_ext) {
            *f += fe;
        }
    }

    fn fail(&self, i: usize, cause: FailureCause) -> SimulationError {
        SimulationError {
            step: self.state.step,
            time: self.state.t,
            particle: if i == usize::MAX {
                u32::MAX
            } else {
                self.state.particles.id[i]
            },
            cause,
        }
    }

    /// The time step: fixed, or `cfl * min_i h_min,i / (c_i + |v_i|)`.
    pub fn time_step(&self) -> f64 {
        if let Some(dt) = self.config.fixed_dt {
            return dt;
        }
        let p = &self.state.particles;
        let m = (0..p.len())
            .into_par_iter()
            .map(|i| self.hmin[i] / (self.sound_speed(i) + p.v[i].norm()))
            .reduce(|| f64::INFINITY, f64::min);
        self.config.cfl * m
    }

    /// A half kick `v += (dt/2) F/m` for free particles (prescribed ones keep their
    /// velocity); returns the work done by the prescribed ones,
    /// `-(dt/2) sum_prescribed v . F`.
    fn half_kick(&mut self, dt: f64) -> f64 {
        let p = &mut self.state.particles;
        let pres = &self.state.prescribed;
        let force = &self.force;
        // Work of the penalty forces on free particles, (dt/2) v_bar . F_ext with
        // v_bar = v + (dt/4) F/m, booked before the kick.
        let mut w_ext = 0.0;
        if self.stages.contact || self.stages.walls {
            for i in 0..p.len() {
                if pres[i].is_none() && self.f_ext[i] != Vect::<D>::zeros() {
                    let vbar = p.v[i] + force[i] * (0.25 * dt / p.m[i]);
                    w_ext += 0.5 * dt * vbar.dot(&self.f_ext[i]);
                }
            }
        }
        p.v.par_iter_mut().zip(&p.m).enumerate().for_each(|(i, (v, m))| {
            if pres[i].is_none() {
                *v += force[i] * (0.5 * dt / m);
            }
        });
        if self.stages.prescribed {
            let mut w = w_ext;
            for i in 0..p.len() {
                if pres[i].is_some() {
                    let fe = self.f_ext.get(i).copied().unwrap_or_else(Vect::<D>::zeros);
                    w -= 0.5 * dt * p.v[i].dot(&(force[i] - fe));
                }
            }
            w
        } else {
            w_ext
        }
    }

    /// Hourglass power of the current velocities per reference-order particle, into `hg_pa`
    /// (`out_b = false`) or `hg_pb`.
    fn hourglass_power(&mut self, out_b: bool) {
        let Some(hg) = &self.hg else { return };
        let v = &self.state.particles.v;
        for (h, &c) in self.hg_cur.iter().enumerate() {
            self.hg_x[h] = v[c];
        }
        let out = if out_b { &mut self.hg_pb } else { &mut self.hg_pa };
        hg.power(&self.hg_x, out);
    }

    /// Book the hourglass heating of one half kick: `m du = (dt/2) (P(v) + P(v'))/2`.
    fn hourglass_heat(&mut self, dt: f64) {
        if self.hg.is_none() {
            return;
        }
        let p = &self.state.particles;
        for (h, &c) in self.hg_cur.iter().enumerate() {
            self.state.u[c] += 0.25 * dt * (self.hg_pa[h] + self.hg_pb[h]) / p.m[c];
        }
    }

    /// Compatible energy update of one half kick: `u += (dt/2) S : (L_a + L_b)/2 / m`.
    fn energy_half(&mut self, dt: f64, la: &[Mat<D>], lb: &[Mat<D>]) {
        let sv = &self.sv;
        let m = &self.state.particles.m;
        self.state.u.par_iter_mut().enumerate().for_each(|(i, u)| {
            *u += 0.25 * dt * sv[i].dot(&(la[i] + lb[i])) / m[i];
        });
    }

    /// One step of kick-drift-kick. On failure the state is left as it was detected and
    /// `last_good` holds the state before the step.
    pub fn step(&mut self) -> Result<f64, SimulationError> {
        let dt = self.time_step();
        if !dt.is_finite() || dt <= 0.0 {
            return Err(self.fail(usize::MAX, FailureCause::NonFinite("time step")));
        }
        let dt0 = *self.dt0.get_or_insert(dt);
        if dt < self.config.dt_floor_fraction * dt0 {
            return Err(self.fail(usize::MAX, FailureCause::TimeStepCollapse { dt, dt0 }));
        }
        if self.keep_last_good {
            match &mut self.last_good {
                Some(s) => s.clone_from(&self.state),
                None => self.last_good = Some(self.state.clone()),
            }
        }
        let compatible = self.config.energy_update == EnergyUpdate::Compatible;

        // First half kick, with forces at x^n.
        if compatible {
            self.hourglass_power(false);
        }
        let w1 = self.half_kick(dt);
        let v = std::mem::take(&mut self.state.particles.v);
        let mut l_half = std::mem::take(&mut self.l_half);
        self.op.velocity_gradient(&v, &mut l_half);
        self.state.particles.v = v;
        if compatible {
            let l_cur = std::mem::take(&mut self.l_cur);
            self.energy_half(dt, &l_cur, &l_half);
            self.l_cur = l_cur;
            self.hourglass_power(true);
            self.hourglass_heat(dt);
        } else {
            if self.hg.is_some() {
                self.hourglass_power(true);
                let p = &self.state.particles;
                for (h, &c) in self.hg_cur.iter().enumerate() {
                    self.state.u[c] += dt * self.hg_pb[h] / p.m[c];
                }
            }
            // Explicit: u += dt S^n : L^{n+1/2} / m.
            let sv = &self.sv;
            let m = &self.state.particles.m;
            let lh = &l_half;
            self.state.u.par_iter_mut().enumerate().for_each(|(i, u)| {
                *u += dt * sv[i].dot(&lh[i]) / m[i];
            });
        }

        // Drift and the material update with L^{n+1/2}.
        self.drift_and_update(dt, &l_half);
        self.state.step += 1;
        self.state.t += dt;
        if self.config.resort_every > 0 && self.state.step.is_multiple_of(self.config.resort_every) {
            let perm = crate::sfc::morton_order(&self.state.particles.x);
            self.state.permute(&perm);
            self.verlet.invalidate();
            crate::sfc::apply_permutation(&mut l_half, &perm);
            crate::sfc::apply_permutation(&mut self.had_neighbours, &perm);
            if !self.f_ext.is_empty() {
                crate::sfc::apply_permutation(&mut self.f_ext, &perm);
            }
            if self.hg.is_some() {
                let mut inv = vec![0usize; perm.len()];
                for (k, &old) in perm.iter().enumerate() {
                    inv[old] = k;
                }
                for c in self.hg_cur.iter_mut() {
                    *c = inv[*c];
                }
            }
        }
        self.rebuild_operator();
        self.compute_forces(&l_half)?;

        // Second half kick, with forces at x^{n+1}; L(v^{n+1/2}) and L(v^{n+1}) at x^{n+1}
        // in one pass over the pairs.
        self.v_half.clone_from(&self.state.particles.v);
        if compatible {
            self.hourglass_power(false);
        }
        let w2 = self.half_kick(dt);
        let v = std::mem::take(&mut self.state.particles.v);
        let mut la = std::mem::take(&mut self.l_tmp);
        let mut l_cur = std::mem::take(&mut self.l_cur);
        self.op.velocity_gradient2(&self.v_half, &v, &mut la, &mut l_cur);
        self.state.particles.v = v;
        if compatible {
            self.energy_half(dt, &la, &l_cur);
            self.hourglass_power(true);
            self.hourglass_heat(dt);
        }
        self.state.boundary_work += w1 + w2;
        self.l_cur = l_cur;
        self.l_tmp = la;
        self.l_half = l_half;
        self.dt_last = dt;
        self.check_state()?;
        if self.config.isolated == IsolatedParticles::Ballistic {
            // Count each loss once; a particle that meets others again is watched again.
            for i in 0..self.len() {
                let has = self.op.nl.count(i) > 1;
                if self.had_neighbours[i] && !has {
                    self.isolated_events += 1;
                }
                self.had_neighbours[i] = has;
            }
        }
        Ok(dt)
    }

    /// Positions by `dt v^{n+1/2}`; density, deviatoric stress, plastic state and smoothing
    /// tensors by `L^{n+1/2}`.
    fn drift_and_update(&mut self, dt: f64, l: &[Mat<D>]) {
        let domain = self.domain;
        let p = &mut self.state.particles;
        p.x.par_iter_mut().zip(&p.v).for_each(|(x, v)| {
            *x += v * dt;
            domain.wrap(x);
        });
        // Continuity: rho' = rho exp(-tr(L) dt), exact for a constant L over the step.
        p.rho
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| *r *= (-l[i].trace() * dt).exp());
        if self.stages.strength {
            let mats = &self.materials;
            let rho = &p.rho;
            let matid = &p.material;
            if self.stages.plasticity {
                self.state
                    .s
                    .par_iter_mut()
                    .zip(self.state.plastic.par_iter_mut())
                    .enumerate()
                    .for_each(|(i, (s, ps))| {
                        let l3 = linalg::embed3(&l[i]);
                        mats[matid[i] as usize]
                            .strength
                            .update_deviatoric(s, ps, &l3, dt, rho[i]);
                    });
            } else {
                self.state.s.par_iter_mut().enumerate().for_each(|(i, s)| {
                    let l3 = linalg::embed3(&l[i]);
                    let mut dummy = PlasticState::default();
                    mats[matid[i] as usize]
                        .strength
                        .update_deviatoric(s, &mut dummy, &l3, dt, rho[i]);
                });
            }
        }
        if self.stages.smoothing_evolution {
            let model = self.config.smoothing;
            let m = &p.m;
            let rho = &p.rho;
            let limited: u64 =
                p.g.par_iter_mut()
                    .enumerate()
                    .map(|(i, g)| model.update(g, &l[i], dt, m[i], rho[i]) as u64)
                    .sum();
            self.limited_total += limited;
        }
    }

    /// Guards (DESIGN §6): non-finite values, non-positive density, lost neighbours.
    fn check_state(&self) -> Result<(), SimulationError> {
        let p = &self.state.particles;
        let st = &self.state;
        let bad = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if !p.x[i].iter().all(|v| v.is_finite()) {
                    return Some((i, FailureCause::NonFinite("position")));
                }
                if !p.v[i].iter().all(|v| v.is_finite()) {
                    return Some((i, FailureCause::NonFinite("velocity")));
                }
                if !p.rho[i].is_finite() {
                    return Some((i, FailureCause::NonFinite("density")));
                }
                if p.rho[i] <= 0.0 {
                    return Some((i, FailureCause::NonPositiveDensity(p.rho[i])));
                }
                if !st.u[i].is_finite() {
                    return Some((i, FailureCause::NonFinite("internal energy")));
                }
                if !st.s.is_empty() && !st.s[i].iter().all(|v| v.is_finite()) {
                    return Some((i, FailureCause::NonFinite("stress")));
                }
                if self.config.isolated == IsolatedParticles::Stop
                    && self.had_neighbours[i]
                    && self.op.nl.count(i) <= 1
                {
                    return Some((i, FailureCause::LostNeighbours));
                }
                None
            })
            .find_first(|e| e.is_some())
            .flatten();
        match bad {
            Some((i, c)) => Err(self.fail(i, c)),
            None => Ok(()),
        }
    }

    /// Advance to time `t_end` (the last step is shortened to land on it), calling
    /// `on_step` after every step.
    pub fn advance_to(&mut self, t_end: f64, mut on_step: impl FnMut(&Self)) -> Result<(), SimulationError> {
        while self.state.t < t_end * (1.0 - 1e-12) {
            let dt = self.time_step();
            let remaining = t_end - self.state.t;
            let saved = self.config.fixed_dt;
            if dt > remaining {
                self.config.fixed_dt = Some(remaining);
            } else if dt > 0.5 * remaining && dt < remaining {
                // Two nearly equal steps rather than a sliver at the end.
                self.config.fixed_dt = Some(0.5 * remaining);
            }
            let r = self.step();
            self.config.fixed_dt = saved;
            r?;
            on_step(self);
        }
        Ok(())
    }

    /// Diagnostics of the current state.
    pub fn diagnostics(&self) -> Diagnostics {
        let p = &self.state.particles;
        let n = p.len();
        let mut d = Diagnostics {
            t: self.state.t,
            step: self.state.step,
            dt: self.dt_last,
            rho_min: f64::INFINITY,
            rho_max: f64::NEG_INFINITY,
            neighbours_min: usize::MAX,
            fallbacks: self.op.fallbacks.total(),
            fallbacks_total: self.fallbacks_total,
            limited_total: self.limited_total,
            isolated_events: self.isolated_events,
            boundary_work: self.state.boundary_work,
            penalty_energy: self.penalty_energy,
            hourglass_energy: self.hourglass_energy,
            ..Default::default()
        };
        let mut nsum = 0usize;
        for i in 0..n {
            let v = p.v[i];
            let m = p.m[i];
            d.kinetic += 0.5 * m * v.norm_squared();
            d.internal += m * self.state.u[i];
            let mv = pad3(&(v * m));
            for k in 0..3 {
                d.momentum[k] += mv[k];
            }
            let am = cross3(pad3(&p.x[i]), mv);
            for k in 0..3 {
                d.angular_momentum[k] += am[k];
            }
            d.rho_min = d.rho_min.min(p.rho[i]);
            d.rho_max = d.rho_max.max(p.rho[i]);
            let c = self.op.nl.count(i);
            d.isolated += (c <= 1) as usize;
            d.neighbours_min = d.neighbours_min.min(c);
            d.neighbours_max = d.neighbours_max.max(c);
            nsum += c;
            d.v_max = d.v_max.max(v.norm());
            d.aspect_max = d.aspect_max.max(smoothing::aspect_ratio(&p.g[i]));
            if !self.state.plastic.is_empty() {
                d.eps_p_max = d.eps_p_max.max(self.state.plastic[i].eps_p);
            }
        }
        d.neighbours_mean = if n > 0 { nsum as f64 / n as f64 } else { 0.0 };
        d.total = d.kinetic + d.internal - d.boundary_work;
        d
    }

    /// The neighbour lists at the current positions.
    pub fn neighbours(&self) -> &NeighbourList {
        &self.op.nl
    }

    /// `S_i = V_i sigma_i` of the last force evaluation.
    pub fn stress_volume(&self) -> &[Mat<D>] {
        &self.sv
    }

    /// Cauchy stress of particle `i` (in-plane block) from the last force evaluation.
    pub fn stress(&self, i: usize) -> Mat<D> {
        self.sv[i] / self.state.particles.volume(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material;
    use crate::operator::Correction;

    /// A free steel block with a smooth, rotating, compressing initial velocity field.
    fn block<const D: usize>(n: usize, mat: Material, config: SolverConfig) -> Solver<D> {
        let dx = 1e-3;
        let mut p = Particles::<D>::new();
        let rho0 = mat.rho0;
        for flat in 0..n.pow(D as u32) {
            let mut x = Vect::<D>::zeros();
            let mut r = flat;
            for k in 0..D {
                x[k] = ((r % n) as f64 + 0.5) * dx;
                r /= n;
            }
            let l = n as f64 * dx;
            let mut v = Vect::<D>::zeros();
            for k in 0..D {
                v[k] = 20.0 * (std::f64::consts::PI * x[(k + 1) % D] / l).sin() + 30.0 * (x[k] / l - 0.5);
            }
            p.push(x, v, rho0 * dx.powi(D as i32), rho0, 1.3 * dx, 0, 0);
        }
        let n = p.len();
        Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), config).unwrap()
    }

    fn energy_run<const D: usize>(
        n: usize,
        mat: Material,
        config: SolverConfig,
        steps: usize,
    ) -> (f64, f64, f64) {
        let mut s = block::<D>(n, mat, config);
        let d0 = s.diagnostics();
        let mut e_err: f64 = 0.0;
        let mut p_err: f64 = 0.0;
        let mut a_err: f64 = 0.0;
        let pscale: f64 = s
            .state
            .particles
            .m
            .iter()
            .zip(&s.state.particles.v)
            .map(|(m, v)| m * v.norm())
            .sum();
        let lscale = pscale * (n as f64 * 1e-3);
        for _ in 0..steps {
            s.step().unwrap();
            let d = s.diagnostics();
            e_err = e_err.max((d.total - d0.total).abs() / d0.kinetic);
            for k in 0..3 {
                p_err = p_err.max((d.momentum[k] - d0.momentum[k]).abs() / pscale);
                a_err = a_err.max((d.angular_momentum[k] - d0.angular_momentum[k]).abs() / lscale);
            }
        }
        (e_err, p_err, a_err)
    }

    #[test]
    fn compatible_update_conserves_energy_and_momenta_to_round_off() {
        for smoothing in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
            let cfg = SolverConfig {
                smoothing,
                ..Default::default()
            };
            let (e, p, a) = energy_run::<2>(12, material::paper_steel_elastic(), cfg.clone(), 100);
            eprintln!("2D {smoothing:?}: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
            assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
            let (e, p, a) = energy_run::<3>(6, material::paper_steel(), cfg, 60);
            eprintln!("3D {smoothing:?}: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
            assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
        }
    }

    #[test]
    fn explicit_update_does_not_conserve_energy_to_round_off() {
        let cfg = SolverConfig {
            energy_update: EnergyUpdate::Explicit,
            operator: OperatorConfig {
                correction: Correction::Fpm,
                ..Default::default()
            },
            ..Default::default()
        };
        let (e, _, _) = energy_run::<2>(10, material::paper_steel_elastic(), cfg, 60);
        assert!(e > 1e-8, "explicit update should not conserve to round-off: {e}");
    }

    /// Two elastic blocks approaching each other, or a block and a wall.
    fn two_blocks(mode: ContactMode, speed: f64, gap_cells: f64) -> Solver<2> {
        let dx = 1e-3;
        let mat = material::paper_steel_elastic();
        let mut p = Particles::<2>::new();
        for b in 0..2u32 {
            for i in 0..8 {
                for j in 0..8 {
                    let x0 = if b == 0 { 0.0 } else { (8.0 + gap_cells) * dx };
                    let x = Vect::<2>::new(x0 + (i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                    let v = Vect::<2>::new(if b == 0 { speed } else { -speed }, 0.0);
                    p.push(x, v, mat.rho0 * dx * dx, mat.rho0, 1.3 * dx, b, 0);
                }
            }
        }
        let n = p.len();
        let cfg = SolverConfig {
            contact: mode,
            smoothing: SmoothingModel::ConstantScalar,
            ..Default::default()
        };
        Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg).unwrap()
    }

    #[test]
    fn separable_bodies_rebound_and_the_budget_closes() {
        let mut s = two_blocks(ContactMode::Separable, 50.0, 0.2);
        assert!(s.stages.contact);
        let d0 = s.diagnostics();
        let mut max_err: f64 = 0.0;
        for _ in 0..1500 {
            s.step().unwrap();
            let d = s.diagnostics();
            max_err = max_err.max((d.total - d0.total).abs() / d0.kinetic);
        }
        // Body 0 moves left again after the collision.
        let p = &s.state.particles;
        let mom0: f64 = (0..p.len())
            .filter(|&i| p.body[i] == 0)
            .map(|i| p.m[i] * p.v[i][0])
            .sum();
        eprintln!("separable: body-0 momentum {mom0:.3e}, budget error {max_err:.2e}");
        assert!(mom0 < 0.0, "no rebound: body-0 momentum {mom0}");
        assert!(max_err < 1e-10, "budget error {max_err}");
        // Continuum coupling sticks: same setup, bodies start in contact.
        let c = two_blocks(ContactMode::Continuum, 50.0, 0.0);
        assert!(!c.stages.contact);
    }

    /// Bit-for-bit comparison of two runs' states.
    fn assert_same_state<const D: usize>(a: &Solver<D>, b: &Solver<D>, what: &str) {
        let (pa, pb) = (&a.state.particles, &b.state.particles);
        assert_eq!(pa.x, pb.x, "{what}: positions");
        assert_eq!(pa.v, pb.v, "{what}: velocities");
        assert_eq!(pa.rho, pb.rho, "{what}: densities");
        assert_eq!(pa.g, pb.g, "{what}: smoothing tensors");
        assert_eq!(a.state.u, b.state.u, "{what}: internal energy");
        assert_eq!(a.state.s, b.state.s, "{what}: deviatoric stress");
        assert_eq!(a.op.nl.j, b.op.nl.j, "{what}: neighbour lists");
    }

    /// `block` plus a rigid spin about the block's centre (edge speed `edge` m/s in the
    /// 0-1 plane), so that displacements keep growing.
    fn spinning_block<const D: usize>(n: usize, mat: Material, config: SolverConfig, edge: f64) -> Solver<D> {
        let mut s = block::<D>(n, mat, config);
        let half = 0.5 * n as f64 * 1e-3;
        let omega = edge / half;
        for (x, v) in s.state.particles.x.iter().zip(s.state.particles.v.iter_mut()) {
            v[0] -= omega * (x[1] - half);
            v[1] += omega * (x[0] - half);
        }
        let v = s.state.particles.v.clone();
        s.op.velocity_gradient(&v, &mut s.l_cur);
        s
    }

    #[test]
    fn neighbour_skin_does_not_change_results() {
        // Without re-sorting, the validity bound alone triggers the searches.
        for (skin, resort_every) in [(0.05, 0), (0.15, 50), (0.4, 0)] {
            let cfg = |skin| SolverConfig {
                smoothing: SmoothingModel::Tensor,
                neighbour_skin: skin,
                resort_every,
                ..Default::default()
            };
            let mut a = spinning_block::<2>(12, material::paper_steel(), cfg(0.0), 50.0);
            let mut b = spinning_block::<2>(12, material::paper_steel(), cfg(skin), 50.0);
            for _ in 0..300 {
                a.step().unwrap();
                b.step().unwrap();
            }
            assert_same_state(&a, &b, "2D");
            let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
            eprintln!("2D skin {skin}: {sr} searches, {ru} reuses");
            assert!(ru > 100 && sr > 1, "2D skin {skin}: {sr} searches, {ru} reuses");
            assert_eq!(a.verlet.reuses, 0);
            let mut a = spinning_block::<3>(6, material::paper_steel(), cfg(0.0), 50.0);
            let mut b = spinning_block::<3>(6, material::paper_steel(), cfg(skin), 50.0);
            for _ in 0..120 {
                a.step().unwrap();
                b.step().unwrap();
            }
            assert_same_state(&a, &b, "3D");
            let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
            eprintln!("3D skin {skin}: {sr} searches, {ru} reuses");
            assert!(ru > 50, "3D skin {skin}: {sr} searches, {ru} reuses");
        }
        // Separable contact filters the full lists by body: same results too.
        let mut a = two_blocks(ContactMode::Separable, 50.0, 0.2);
        let mut b = two_blocks(ContactMode::Separable, 50.0, 0.2);
        a.verlet = VerletLists::new(0.0);
        b.verlet = VerletLists::new(0.15);
        for _ in 0..400 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert_same_state(&a, &b, "separable");
        let (sr, ru) = (b.verlet.searches, b.verlet.reuses);
        assert!(ru > 100, "separable: {sr} searches, {ru} reuses");
    }

    /// A block and one particle just inside the support of its corner particle, moving away
    /// at 200 m/s.
    fn block_with_escapee(isolated: IsolatedParticles) -> Solver<2> {
        let mat = material::paper_steel_elastic();
        let mut p = Particles::<2>::new();
        let dx = 1e-3;
        for i in 0..8 {
            for j in 0..8 {
                let x = Vect::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                p.push(
                    x,
                    Vect::<2>::zeros(),
                    mat.rho0 * dx * dx,
                    mat.rho0,
                    1.3 * dx,
                    0,
                    0,
                );
            }
        }
        // 2.55 mm from the corner particle: inside its support (2h = 2.6 mm) only.
        let x = Vect::<2>::new(7.5e-3 + 1.8e-3, 7.5e-3 + 1.8e-3);
        let v = Vect::<2>::new(200.0, 200.0);
        p.push(x, v, mat.rho0 * dx * dx, mat.rho0, 1.3 * dx, 0, 0);
        let n = p.len();
        // Constant smoothing: a tensor support would stretch after it and keep it attached.
        let cfg = SolverConfig {
            isolated,
            smoothing: SmoothingModel::ConstantScalar,
            ..Default::default()
        };
        Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg).unwrap()
    }

    #[test]
    fn isolated_particles_stop_the_run_or_fly_on_counted() {
        let mut s = block_with_escapee(IsolatedParticles::Stop);
        let err = (0..400)
            .find_map(|_| s.step().err())
            .expect("the escapee must trip the guard");
        assert_eq!(err.cause, FailureCause::LostNeighbours, "{err}");
        let mut s = block_with_escapee(IsolatedParticles::Ballistic);
        let d0 = s.diagnostics();
        for _ in 0..400 {
            s.step().unwrap();
        }
        let d = s.diagnostics();
        assert_eq!(s.isolated_events, 1);
        assert_eq!((d.isolated, d.isolated_events), (1, 1));
        // It flies on at constant velocity and the budget still closes.
        let i = (0..s.len()).find(|&i| s.op.nl.count(i) == 1).unwrap();
        let v = s.state.particles.v[i];
        assert!(v[0] > 100.0 && v[1] > 100.0, "{v:?}");
        let later = {
            s.step().unwrap();
            s.state.particles.v[(0..s.len()).find(|&i| s.op.nl.count(i) == 1).unwrap()]
        };
        assert_eq!(v, later, "no force on an isolated particle");
        let e = (d.total - d0.total).abs() / d0.kinetic;
        assert!(e < 1e-10, "energy error {e}");
    }

    #[test]
    fn rigid_wall_reflects_a_block_and_books_its_work() {
        let dx = 1e-3;
        let mat = material::paper_steel_elastic();
        let mut p = Particles::<2>::new();
        for i in 0..8 {
            for j in 0..8 {
                let x = Vect::<2>::new((i as f64 + 0.5) * dx, (j as f64 + 0.6) * dx);
                p.push(
                    x,
                    Vect::<2>::new(0.0, -30.0),
                    mat.rho0 * dx * dx,
                    mat.rho0,
                    1.3 * dx,
                    0,
                    0,
                );
            }
        }
        let n = p.len();
        let cfg = SolverConfig {
            smoothing: SmoothingModel::Tensor,
            ..Default::default()
        };
        let wall = Wall {
            point: Vect::<2>::zeros(),
            normal: Vect::<2>::new(0.0, 2.0),
        };
        let mut s = Solver::new(State::new(p, vec![None; n]), vec![mat], Domain::open(), cfg)
            .unwrap()
            .with_walls(vec![wall])
            .unwrap();
        let d0 = s.diagnostics();
        let mut max_err: f64 = 0.0;
        let mut min_y = f64::INFINITY;
        for _ in 0..1500 {
            s.step().unwrap();
            let d = s.diagnostics();
            max_err = max_err.max((d.total - d0.total).abs() / d0.kinetic);
            min_y = s.state.particles.x.iter().map(|x| x[1]).fold(min_y, f64::min);
        }
        let d = s.diagnostics();
        eprintln!(
            "wall: vy momentum {:.3e}, min y {min_y:.3e}, budget {max_err:.2e}",
            d.momentum[1]
        );
        assert!(d.momentum[1] > 0.0, "block did not bounce");
        assert!(min_y > -0.5 * dx, "particles went through the wall: {min_y}");
        assert!(max_err < 1e-10);
        // Physical energy (with the penalty's stored energy) is conserved to O(dt^2).
        let phys = d.kinetic + d.internal + d.penalty_energy;
        assert!(
            (phys - d0.kinetic).abs() / d0.kinetic < 0.05,
            "{phys} vs {}",
            d0.kinetic
        );
    }

    #[test]
    fn hourglass_control_keeps_the_budget_exact() {
        for d in [2usize, 3] {
            let cfg = SolverConfig {
                hourglass: Some(0.1),
                ..Default::default()
            };
            let (e, p, a) = if d == 2 {
                energy_run::<2>(10, material::paper_steel(), cfg, 80)
            } else {
                energy_run::<3>(6, material::paper_steel(), cfg, 40)
            };
            eprintln!("hourglass {d}D: energy {e:.2e} momentum {p:.2e} angular {a:.2e}");
            assert!(e < 1e-10 && p < 1e-12 && a < 1e-10, "{e} {p} {a}");
        }
    }
}
