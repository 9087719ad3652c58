//! The variational elastic-plastic step (paper eq. 12-16, METHOD.md §6) and its time
//! integrator (METHOD.md §7), assembled from the physics packages a scene declares
//! ([`packages`]).
//!
//! **Integrator (kick-drift-kick with a compatible energy update).** With forces
//! `F = -L^T(V sigma)` built at the current positions and stresses, each half kick
//! `v -> v' = v + (dt/2) F / m` is paired with `m_i (u_i' - u_i) = (dt/2) S_i : L_i(v_bar)`,
//! `S_i = V_i sigma_i`, `v_bar = (v + v')/2`, and by the adjoint identity
//! `sum m (v'^2 - v^2)/2 = (dt/2) sum v_bar . F = -sum m (u' - u)`: kinetic plus internal
//! energy is conserved to round-off, whatever the time step. The drift moves positions with
//! `v^{n+1/2}`; density (`drho/dt = -rho tr L`, integrated exactly for a constant `L` over the
//! step), and the packages' states (deviatoric stress, smoothing) advance with `L(v^{n+1/2})`.
//! The `Explicit` energy update (`u += dt S^n : L(v^{n+1/2}) / m` once per step, with the
//! stress at the start of the step) is kept only to show the difference: its energy error is
//! first order in dt (measured by the `energy` check: order 1.00), because the kicks use the
//! mean of the forces at both ends of the step while it books the start-of-step stress.
//!
//! The integrator owns what every scene has: the operator and its kernels, the time step
//! (computed once per step: the packages vote, the smallest wins), the kicks, the drift of
//! positions and densities, the Morton re-sort (the state's field registry and each package
//! follow it), the guards and the diagnostics.

pub mod axisymmetric;
pub mod checkpoint;
mod config;
pub mod fields;
pub mod packages;
pub mod rows;

pub use config::{ContactMode, EnergyUpdate, Geometry, IsolatedParticles, SolverConfig, Viscosity};

use nalgebra::Matrix3;
use rayon::prelude::*;

use crate::contact::Wall;
use crate::diagnostics::{cross3, pad3, Diagnostics, FailureCause, SimulationError};
use crate::domain::Domain;
use crate::kernel::{CubicSpline, TensorKernel};
use crate::linalg::{self, Mat, Vect};
use crate::material::{Material, PlasticState};
use crate::neighbours::{NeighbourList, VerletLists};
use crate::operator::CorrectedOperator;
use crate::particles::Particles;
use crate::smoothing::{self, SmoothingModel};
use fields::{FieldId, FieldRegistry};
use packages::{Ctx, Plan, Rate};

/// The evolving state: particles, specific internal energy, and the per-particle fields the
/// packages register (deviatoric stress, plastic state, prescribed velocities, ...).
#[derive(Debug, Default)]
pub struct State<const D: usize> {
    /// Positions, velocities, masses, densities, smoothing tensors, ids.
    pub particles: Particles<D>,
    /// Specific internal energy (J/kg).
    pub u: Vec<f64>,
    /// Fields registered by the packages (permuted, resized and copied with the state).
    pub fields: FieldRegistry,
    /// Time.
    pub t: f64,
    /// Steps taken.
    pub step: u64,
    /// Work done on the system by prescribed particles and walls.
    pub boundary_work: f64,
}

// By hand, so that `clone_from` (the last good state, every `last_good_every` steps) reuses
// the allocations instead of cloning afresh as a derived impl would.
impl<const D: usize> Clone for State<D> {
    fn clone(&self) -> Self {
        Self {
            particles: self.particles.clone(),
            u: self.u.clone(),
            fields: self.fields.clone(),
            t: self.t,
            step: self.step,
            boundary_work: self.boundary_work,
        }
    }

    fn clone_from(&mut self, src: &Self) {
        self.particles.clone_from(&src.particles);
        self.u.clone_from(&src.u);
        self.fields.clone_from(&src.fields);
        self.t = src.t;
        self.step = src.step;
        self.boundary_work = src.boundary_work;
    }
}

impl<const D: usize> State<D> {
    /// A state at rest in stress with zero internal energy; `prescribed` gives each
    /// particle's prescribed velocity (`None`: free; `Some(0)`: fixed), stored only if some
    /// particle has one.
    pub fn new(particles: Particles<D>, prescribed: Vec<Option<Vect<D>>>) -> Self {
        let n = particles.len();
        let mut fields = FieldRegistry::default();
        if prescribed.len() == n {
            packages::prescribed::Prescribed::store(&mut fields, prescribed);
        }
        Self {
            particles,
            u: vec![0.0; n],
            fields,
            t: 0.0,
            step: 0,
            boundary_work: 0.0,
        }
    }

    /// The deviatoric stress (3x3 in every dimension), if some material has strength.
    pub fn deviatoric_stress(&self) -> Option<&[Matrix3<f64>]> {
        self.fields
            .values::<Matrix3<f64>>(packages::strength::DEVIATORIC_STRESS)
            .map(|v| &v[..])
    }

    /// The plastic internal variables, if some material is plastic.
    pub fn plastic_state(&self) -> Option<&[PlasticState]> {
        self.fields
            .values::<PlasticState>(packages::strength::PLASTIC_STATE)
            .map(|v| &v[..])
    }

    /// Equivalent plastic strain of particle `i` (0 without plasticity).
    pub fn eps_p(&self, i: usize) -> f64 {
        self.plastic_state().map_or(0.0, |p| p[i].eps_p)
    }

    /// The prescribed velocities (`None`: free), if some particle has one.
    pub fn prescribed(&self) -> Option<&[Option<Vect<D>>]> {
        self.fields
            .values::<Option<Vect<D>>>(packages::prescribed::PRESCRIBED_VELOCITY)
            .map(|v| &v[..])
    }

    fn permute(&mut self, perm: &[usize]) {
        self.particles.permute(perm);
        crate::sfc::apply_permutation(&mut self.u, perm);
        self.fields.permute(perm);
    }
}

/// Kernels, metrics, search radii and `h_min` of every particle. Built every step when the
/// smoothing evolves; built once and only permuted when it is constant.
#[derive(Default)]
struct KernelCache<const D: usize> {
    kernels: Vec<TensorKernel<D>>,
    metric: Vec<Mat<D>>,
    radius: Vec<f64>,
    hmin: Vec<f64>,
    /// The smoothing tensors never change (constant scalar smoothing).
    fixed: bool,
    built: bool,
    /// How many times the kernels were built (a constant-smoothing run builds them once).
    builds: u64,
}

impl<const D: usize> KernelCache<D> {
    fn permute(&mut self, perm: &[usize]) {
        use crate::sfc::apply_permutation as ap;
        if self.built {
            ap(&mut self.kernels, perm);
            ap(&mut self.metric, perm);
            ap(&mut self.radius, perm);
            ap(&mut self.hmin, perm);
        }
    }
}

/// The solver: state, configuration, plan of packages, and the integrator's work arrays.
pub struct Solver<const D: usize> {
    /// Current state.
    pub state: State<D>,
    /// Configuration.
    pub config: SolverConfig,
    /// Material table (indexed by `particles.material`).
    pub materials: Vec<Material>,
    /// Domain (periodic axes).
    pub domain: Domain<D>,
    plan: Plan<D>,
    op: CorrectedOperator<D>,
    kc: KernelCache<D>,
    vol: Vec<f64>,
    /// Pressure-like part of the stress of the last force evaluation (EOS plus viscosity).
    p_total: Vec<f64>,
    /// `S_i = V_i sigma_i` of the last force evaluation.
    sv: Vec<Mat<D>>,
    force: Vec<Vect<D>>,
    l_cur: Vec<Mat<D>>,
    l_half: Vec<Mat<D>>,
    l_tmp: Vec<Mat<D>>,
    /// Hoop rates `v_r / r` beside `l_cur`, `l_half`, `l_tmp` (RZ only; empty otherwise).
    h_cur: Vec<f64>,
    h_half: Vec<f64>,
    h_tmp: Vec<f64>,
    /// `V_i sigma_tt,i` of the last force evaluation (RZ only).
    sv_hoop: Vec<f64>,
    /// The internal energy the last force evaluation saw (the step evaluates the forces of
    /// `x^{n+1}` between the two halves of the energy update, so a restart needs it).
    u_forces: Vec<f64>,
    /// Hoop factors `k_i` (`1/r_i` away from the axis) at the current positions (RZ only),
    /// and scratch arrays for them.
    hoop_k: Vec<f64>,
    hoop_scratch: (Vec<Mat<D>>, Vec<Vect<D>>),
    /// `v^{n+1/2}`, kept over the second half kick.
    v_half: Vec<Vect<D>>,
    had_neighbours: Vec<bool>,
    prescribed: Option<FieldId<Option<Vect<D>>>>,
    /// Face particles of a sliding wall: its normal and whether they are held yet.
    face: Option<FieldId<packages::sliding::Face<D>>>,
    dt0: Option<f64>,
    /// Last time step.
    pub dt_last: f64,
    /// Particle-steps with a correction fallback.
    pub fallbacks_total: u64,
    /// Times a particle lost all its neighbours and flew on (`IsolatedParticles::Ballistic`).
    pub isolated_events: u64,
    last_good: Option<State<D>>,
    keep_last_good: bool,
    /// `K0 + |U0| + 1e-9 sum m c_L0^2`: the energy scale of the growth guard without the
    /// boundary work (`SolverConfig::energy_growth_limit`).
    energy_scale0: f64,
    /// Floor of the specific internal energy per material (`SolverConfig::u_floor_fraction`).
    u_floor: Vec<f64>,
    /// Unfiltered gather lists (separable contact only).
    full_nl: Option<NeighbourList>,
    /// Candidate lists reused over steps (see `SolverConfig::neighbour_skin`).
    pub verlet: VerletLists<D>,
    /// The particles this rank owns in a decomposed run (METHOD.md §17; empty: all). The
    /// others are halo: stepped like the rest, but not voted, guarded or counted.
    owned: Vec<bool>,
}

/// Split borrow of the solver fields a package hook reads.
macro_rules! ctx {
    ($s:expr) => {
        Ctx {
            materials: &$s.materials,
            domain: &$s.domain,
            config: &$s.config,
            hmin: &$s.kc.hmin,
            vol: &$s.vol,
            op: &$s.op,
            owned: &$s.owned,
        }
    };
}

impl<const D: usize> Solver<D> {
    /// Set up a run: sort the particles along the Morton curve, build the plan of packages
    /// the materials and configuration declare (each registers its fields), build the
    /// operator and the first forces.
    pub fn new(
        mut state: State<D>,
        materials: Vec<Material>,
        domain: Domain<D>,
        config: SolverConfig,
    ) -> Result<Self, SimulationError> {
        let n = state.particles.len();
        if config.geometry == Geometry::Axisymmetric {
            axisymmetric_preconditions(&state, &domain)?;
        }
        let perm = crate::sfc::morton_order(&state.particles.x);
        state.permute(&perm);
        let mut plan = Plan::from_config(&config, &materials, &state, &[]);
        for p in &mut plan.packages {
            p.register(&mut state, &materials, &domain);
        }
        let prescribed = packages::prescribed::Prescribed::field(&state);
        let skin = config.neighbour_skin;
        let fixed = matches!(config.smoothing, SmoothingModel::ConstantScalar);
        let mut solver = Self {
            state,
            op: CorrectedOperator {
                config: config.operator,
                ..Default::default()
            },
            config,
            materials,
            domain,
            plan,
            kc: KernelCache {
                fixed,
                ..Default::default()
            },
            vol: vec![0.0; n],
            p_total: vec![0.0; n],
            sv: vec![Mat::<D>::zeros(); n],
            force: vec![Vect::<D>::zeros(); n],
            l_cur: vec![Mat::<D>::zeros(); n],
            l_half: vec![Mat::<D>::zeros(); n],
            l_tmp: vec![Mat::<D>::zeros(); n],
            h_cur: Vec::new(),
            h_half: Vec::new(),
            h_tmp: Vec::new(),
            sv_hoop: Vec::new(),
            u_forces: Vec::new(),
            hoop_k: Vec::new(),
            hoop_scratch: (Vec::new(), Vec::new()),
            v_half: Vec::new(),
            had_neighbours: vec![],
            prescribed,
            face: None,
            dt0: None,
            dt_last: 0.0,
            fallbacks_total: 0,
            isolated_events: 0,
            last_good: None,
            keep_last_good: true,
            energy_scale0: 0.0,
            u_floor: Vec::new(),
            full_nl: None,
            verlet: VerletLists::new(skin),
            owned: Vec::new(),
        };
        if solver.plan.has("penalties") && solver.separable() {
            solver.full_nl = Some(NeighbourList::default());
        }
        solver.rebuild_operator();
        solver.had_neighbours = (0..n).map(|i| solver.op.nl.count(i) > 1).collect();
        // The isolated guard of `check_state` watches only particles that had neighbours:
        // one alone from the start would never be caught (METHOD.md §12.1).
        if solver.config.isolated != IsolatedParticles::Ballistic {
            let count = solver.had_neighbours.iter().filter(|&&h| !h).count();
            if let Some(i) = solver.had_neighbours.iter().position(|&h| !h) {
                return Err(fail(
                    &solver.state,
                    i,
                    FailureCause::IsolatedAtStart { count, total: n },
                ));
            }
        }
        solver.init_energy_guard();
        let v = std::mem::take(&mut solver.state.particles.v);
        solver.op.velocity_gradient(&v, &mut solver.l_cur);
        solver.state.particles.v = v;
        solver.update_hoop_cur();
        let (l0, h0) = (solver.l_cur.clone(), solver.h_cur.clone());
        solver.compute_forces(&l0, &h0)?;
        Ok(solver)
    }

    /// The growth guard's energy scale and the internal-energy floors, from the initial
    /// state and the materials' reference sound speeds (`SolverConfig::energy_growth_limit`,
    /// `SolverConfig::u_floor_fraction`).
    fn init_energy_guard(&mut self) {
        let c0sq: Vec<f64> = self
            .materials
            .iter()
            .map(|m| m.longitudinal_sound_speed(m.rho0, 0.0).powi(2))
            .map(|c| if c.is_finite() { c } else { 0.0 })
            .collect();
        let f = self.config.u_floor_fraction;
        self.u_floor = c0sq
            .iter()
            .map(|c| if f.is_finite() { -f * c } else { f64::NEG_INFINITY })
            .collect();
        let p = &self.state.particles;
        let (mut k, mut u, mut mc2) = (0.0, 0.0, 0.0);
        for i in 0..p.len() {
            k += 0.5 * p.m[i] * p.v[i].norm_squared();
            u += p.m[i] * self.state.u[i];
            mc2 += p.m[i] * c0sq.get(p.material[i] as usize).copied().unwrap_or(0.0);
        }
        self.energy_scale0 = k + u.abs() + 1e-9 * mc2;
    }

    fn separable(&self) -> bool {
        let p = &self.state.particles;
        self.config.contact == ContactMode::Separable && p.body.iter().any(|&b| b != p.body[0])
    }

    /// Add rigid frictionless walls (normals are normalised) and recompute the forces.
    pub fn with_walls(mut self, walls: Vec<Wall<D>>) -> Result<Self, SimulationError> {
        if walls.is_empty() {
            return Ok(self);
        }
        let contact = self.full_nl.is_some();
        let mut all = self.walls().to_vec();
        all.extend(walls);
        let axi = self.config.geometry == Geometry::Axisymmetric;
        let sliding = packages::sliding::Sliding::mark(&mut self.state, &all, axi);
        let pen = packages::penalty::Penalties::new(contact, all, self.config.contact_penalty);
        match self.plan.packages.iter().position(|p| p.name() == "penalties") {
            Some(k) => self.plan.packages[k] = Box::new(pen),
            None => self.plan.packages.push(Box::new(pen)),
        }
        if let Some(sl) = sliding {
            self.face = packages::sliding::Sliding::field(&self.state);
            match self.plan.packages.iter().position(|p| p.name() == "sliding") {
                Some(k) => self.plan.packages[k] = Box::new(sl),
                None => self.plan.packages.push(Box::new(sl)),
            }
        }
        if contact {
            let full = self.full_nl.take();
            let ctx = ctx!(self);
            for p in &mut self.plan.packages {
                p.neighbours_updated(&self.state, &ctx, full.as_ref());
            }
            self.full_nl = full;
        }
        let (l, h) = (self.l_cur.clone(), self.h_cur.clone());
        self.compute_forces(&l, &h)?;
        Ok(self)
    }

    /// The rigid walls.
    pub fn walls(&self) -> &[Wall<D>] {
        self.plan
            .packages
            .iter()
            .find(|p| p.name() == "penalties")
            .map_or(&[], |p| p.walls())
    }

    /// Do not keep copies of the state for the failure report.
    pub fn discard_last_good(&mut self) {
        self.keep_last_good = false;
        self.last_good = None;
    }

    /// The last copy of the state kept for the failure report (see
    /// `SolverConfig::last_good_every`): a state that passed every guard, at most
    /// `last_good_every` steps before the current one; its `step` and `t` say which.
    pub fn last_good(&self) -> Option<&State<D>> {
        self.last_good.as_ref()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.state.particles.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The plan: the packages this run calls, in order.
    pub fn plan(&self) -> &Plan<D> {
        &self.plan
    }

    /// How many times the per-particle kernels were built (once for constant smoothing).
    pub fn kernel_builds(&self) -> u64 {
        self.kc.builds
    }

    /// Advance one package's own state by `dt` with the current velocity gradient, outside
    /// a step (for stage benchmarks); false if the plan has no package of that name.
    pub fn advance_package(&mut self, name: &str, dt: f64) -> bool {
        let Some(k) = self.plan.packages.iter().position(|p| p.name() == name) else {
            return false;
        };
        let ctx = ctx!(self);
        let rate = rate_of(&self.l_cur, &self.h_cur);
        self.plan.packages[k].advance(&mut self.state, &ctx, &rate, dt);
        true
    }

    /// `name: summary` of each package of the plan, in call order.
    pub fn plan_description(&self) -> Vec<String> {
        self.plan.describe()
    }

    /// Rebuild kernels (unless constant), neighbour lists and the corrected operator at the
    /// current state.
    fn rebuild_operator(&mut self) {
        let k = CubicSpline;
        let p = &self.state.particles;
        let n = p.len();
        self.vol.resize(n, 0.0);
        self.vol
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = p.m[i] / p.rho[i]);
        let kc = &mut self.kc;
        if !(kc.fixed && kc.built && kc.kernels.len() == n) {
            kc.kernels.resize(n, TensorKernel::new(&k, &Mat::<D>::identity()));
            kc.metric.resize(n, Mat::<D>::zeros());
            kc.radius.resize(n, 0.0);
            kc.hmin.resize(n, 0.0);
            kc.kernels
                .par_iter_mut()
                .zip(kc.metric.par_iter_mut())
                .zip(kc.radius.par_iter_mut())
                .zip(kc.hmin.par_iter_mut())
                .enumerate()
                .for_each(|(i, (((kern, met), rad), hmin))| {
                    *kern = TensorKernel::new(&k, &p.g[i]);
                    *met = kern.metric;
                    // One eigen-solve per particle and step: the search radius
                    // (`smoothing::search_radius`) and `h_min` (`smoothing::h_min`) from it.
                    let e = smoothing::metric_eigenvalues(&p.g[i]);
                    *rad = 2.0 / e[0].sqrt();
                    *hmin = 1.0 / e[D - 1].sqrt();
                });
            kc.built = true;
            kc.builds += 1;
        }
        if let Some(full) = &mut self.full_nl {
            // The full lists only feed the per-body lists and the contact pairs: no transpose.
            self.verlet
                .update(&p.x, &self.kc.metric, &self.kc.radius, &self.domain, full, false);
            crate::contact::same_body_lists(full, &p.body, &mut self.op.nl);
        } else {
            self.verlet.update(
                &p.x,
                &self.kc.metric,
                &self.kc.radius,
                &self.domain,
                &mut self.op.nl,
                true,
            );
        }
        self.op
            .rebuild(&p.x, &self.vol, &self.kc.kernels, &k, &self.domain);
        self.fallbacks_total += if self.owned.is_empty() {
            self.op.fallbacks.total() as u64
        } else {
            let fell =
                |(a, o): (&crate::operator::Applied, &bool)| *o && *a != crate::operator::Applied::Requested;
            self.op
                .applied
                .iter()
                .zip(&self.owned)
                .filter(|&x| fell(x))
                .count() as u64
        };
        if self.config.geometry == Geometry::Axisymmetric {
            let reach = self.kc.radius.iter().copied().fold(0.0, f64::max);
            let (s, f) = &mut self.hoop_scratch;
            axisymmetric::hoop_factors(&self.op, &p.x, &self.vol, reach, &mut self.hoop_k, s, f);
        }
        let ctx = ctx!(self);
        for pkg in &mut self.plan.packages {
            pkg.neighbours_updated(&self.state, &ctx, self.full_nl.as_ref());
        }
    }

    /// Pressure (EOS and viscosity packages), `S = V sigma` with `sigma = -p_total I + s`,
    /// the variational forces `F = -L^T(S)` (eq. 16, [`variational_forces`]) and the
    /// packages' extra forces, at the current state; `l` (and in RZ the hoop rates `h`) is
    /// the strain rate the viscosity sees. In RZ the hoop stress adds its adjoint force
    /// ([`axisymmetric::add_hoop_forces`]).
    fn compute_forces(&mut self, l: &[Mat<D>], h: &[f64]) -> Result<(), SimulationError> {
        let ctx = ctx!(self);
        let rate = rate_of(l, h);
        for pkg in &mut self.plan.packages {
            if let Err((i, cause)) = pkg.pressure(&self.state, &ctx, &rate, &mut self.p_total) {
                return Err(fail(&self.state, i, cause));
            }
        }
        let st = &self.state;
        let p = &st.particles;
        let dev = self.plan.packages.iter().find_map(|pkg| pkg.deviatoric(st));
        let pt = &self.p_total;
        self.sv.par_iter_mut().enumerate().for_each(|(i, sv)| {
            let vol = p.m[i] / p.rho[i];
            let mut sigma = Mat::<D>::identity() * (-pt[i]);
            if let Some(s) = dev {
                sigma += linalg::block::<D>(&s[i]);
            }
            *sv = sigma * vol;
        });
        variational_forces(&self.op, &self.sv, &mut self.force);
        if self.config.geometry == Geometry::Axisymmetric {
            // sigma_tt = -p_total + s_tt.
            self.sv_hoop.resize(p.len(), 0.0);
            self.sv_hoop.par_iter_mut().enumerate().for_each(|(i, svh)| {
                let s_tt = dev.map_or(0.0, |s| s[i][(2, 2)]);
                *svh = (s_tt - pt[i]) * p.m[i] / p.rho[i];
            });
            axisymmetric::add_hoop_forces(&self.hoop_k, &self.sv_hoop, &mut self.force);
        }
        for pkg in &mut self.plan.packages {
            pkg.add_forces(&self.state, &ctx, &mut self.force);
        }
        Ok(())
    }

    /// Recompute the forces at the current state (positions, stresses, the velocity
    /// gradient of the current velocities) and return them; the state is not advanced.
    pub fn evaluate_forces(&mut self) -> Result<&[Vect<D>], SimulationError> {
        self.rebuild_operator();
        let v = std::mem::take(&mut self.state.particles.v);
        self.op.velocity_gradient(&v, &mut self.l_cur);
        self.state.particles.v = v;
        self.update_hoop_cur();
        let (l, h) = (self.l_cur.clone(), self.h_cur.clone());
        self.compute_forces(&l, &h)?;
        Ok(&self.force)
    }

    /// The time step: fixed, or the smallest of the packages' votes (the EOS package's CFL
    /// condition `cfl min_i h_min,i / (c_i + |v_i|)`).
    pub fn time_step(&self) -> f64 {
        if let Some(dt) = self.config.fixed_dt {
            return dt;
        }
        let ctx = ctx!(self);
        self.plan
            .packages
            .iter()
            .map(|p| p.time_step(&self.state, &ctx))
            .fold(f64::INFINITY, f64::min)
    }

    /// A half kick `v += (dt/2) F/m` for free particles (prescribed ones keep their
    /// velocity; the face particles of a sliding wall take the force of
    /// [`packages::sliding::acting_force`]); returns the boundary work: that of the external
    /// (penalty) forces and of a sliding wall's reaction `R` on free particles,
    /// `(dt/2) v_bar . (F_ext + R)` with `v_bar = v + (dt/4) (F + R)/m` the kick's mean
    /// velocity, and that of the prescribed particles, `-(dt/2) sum_prescribed v . (F - F_ext)`.
    /// The reaction on a held particle is normal to its velocity and does no work.
    fn half_kick(&mut self, dt: f64) -> f64 {
        // The sliding faces' forces (few particles; this also updates their held flags).
        let mut face = self.face.map(|id| std::mem::take(self.state.fields.get_mut(id)));
        let w = self.half_kick_with(dt, face.as_deref_mut());
        if let (Some(id), Some(f)) = (self.face, face) {
            *self.state.fields.get_mut(id) = f;
        }
        w
    }

    fn half_kick_with(&mut self, dt: f64, face: Option<&mut [packages::sliding::Face<D>]>) -> f64 {
        let f_ext = self.plan.packages.iter().find_map(|p| p.external_force());
        let pres = self.prescribed.map(|id| &self.state.fields.get(id)[..]);
        let free = |i: usize| pres.is_none_or(|pr| pr[i].is_none());
        let axi = self.config.geometry == Geometry::Axisymmetric;
        // (particle, applied force, the wall normal it is held along)
        let mut acting: Vec<(usize, Vect<D>, Option<Vect<D>>)> = Vec::new();
        if let Some(face) = face {
            for (i, f) in face.iter_mut().enumerate() {
                if f.is_some() && free(i) {
                    let l = packages::penalty::spacing_of(&self.state, i, axi);
                    let p = &self.state.particles;
                    let a =
                        packages::sliding::acting_force(f, &p.x[i], l, p.m[i], &p.v[i], self.force[i], dt);
                    if a != self.force[i] {
                        acting.push((i, a, f.filter(|h| h.held).map(|h| h.normal)));
                    }
                }
            }
        }
        let p = &mut self.state.particles;
        let force = &self.force;
        let mut w_ext = 0.0;
        if let Some(fe) = f_ext {
            for i in 0..p.len() {
                if free(i) && fe[i] != Vect::<D>::zeros() {
                    let vbar = p.v[i] + force[i] * (0.25 * dt / p.m[i]);
                    w_ext += 0.5 * dt * vbar.dot(&fe[i]);
                }
            }
        }
        // A face particle's reaction `a - F`: its work over the kick's mean velocity, and its
        // own f_ext term (booked above with the force alone) taken at that velocity too.
        for &(i, a, _) in &acting {
            let fe = f_ext.map_or_else(Vect::<D>::zeros, |f| f[i]);
            let vbar = p.v[i] + a * (0.25 * dt / p.m[i]);
            let old = p.v[i] + force[i] * (0.25 * dt / p.m[i]);
            w_ext += 0.5 * dt * (vbar.dot(&(a - force[i] + fe)) - old.dot(&fe));
        }
        let va: Vec<Vect<D>> = acting.iter().map(|&(i, _, _)| p.v[i]).collect();
        p.v.par_iter_mut().zip(&p.m).enumerate().for_each(|(i, (v, m))| {
            if free(i) {
                *v += force[i] * (0.5 * dt / m);
            }
        });
        for (&(i, a, held), v0) in acting.iter().zip(&va) {
            p.v[i] = v0 + a * (0.5 * dt / p.m[i]);
            if let Some(n) = held {
                // The stopping force leaves round-off along n; a held particle has none.
                p.v[i] = packages::sliding::tangential(p.v[i], &n);
            }
        }
        match pres {
            Some(pr) => {
                let mut w = w_ext;
                for i in 0..p.len() {
                    if pr[i].is_some() {
                        let fe = f_ext
                            .and_then(|f| f.get(i))
                            .copied()
                            .unwrap_or_else(Vect::<D>::zeros);
                        w -= 0.5 * dt * p.v[i].dot(&(force[i] - fe));
                    }
                }
                w
            }
            None => w_ext,
        }
    }

    /// Per-particle power of the packages' stored-energy forces at the current velocities.
    fn kick_power(&mut self, after: bool) {
        let v = &self.state.particles.v;
        for p in &mut self.plan.packages {
            p.kick_power(v, after);
        }
    }

    /// The packages' heating of one half kick.
    fn heat(&mut self, dt: f64, explicit: bool) {
        let st = &mut self.state;
        for p in &self.plan.packages {
            p.heat(dt, explicit, &st.particles.m, &mut st.u);
        }
    }

    /// Compatible energy update of one half kick: `u += (dt/2) S : (L_a + L_b)/2 / m`, plus
    /// in RZ the hoop share `(dt/2) V sigma_tt (h_a + h_b)/2 / m`.
    fn energy_half(&mut self, dt: f64, la: &[Mat<D>], lb: &[Mat<D>], ha: &[f64], hb: &[f64]) {
        let sv = &self.sv;
        let m = &self.state.particles.m;
        if ha.is_empty() {
            self.state.u.par_iter_mut().enumerate().for_each(|(i, u)| {
                *u += 0.25 * dt * sv[i].dot(&(la[i] + lb[i])) / m[i];
            });
        } else {
            let svh = &self.sv_hoop;
            self.state.u.par_iter_mut().enumerate().for_each(|(i, u)| {
                let w = 0.25 * dt * sv[i].dot(&(la[i] + lb[i]))
                    + axisymmetric::hoop_half_kick_work(dt, svh[i], ha[i], hb[i]);
                *u += w / m[i];
            });
        }
    }

    /// The hoop rates of the current velocities at the current positions (RZ only).
    fn update_hoop_cur(&mut self) {
        if self.config.geometry == Geometry::Axisymmetric {
            let p = &self.state.particles;
            axisymmetric::hoop_rates(&self.hoop_k, &p.v, &mut self.h_cur);
        }
    }

    /// One step of kick-drift-kick with the time step of [`Solver::time_step`]. On failure
    /// the state is left as it was detected; [`Solver::last_good`] holds an earlier state.
    pub fn step(&mut self) -> Result<f64, SimulationError> {
        let dt = self.time_step();
        self.step_dt(dt)
    }

    /// One step of length `dt` (guards: the step limit, finite, positive, not collapsed; at
    /// the first step, a fixed `dt` within the stable step).
    fn step_dt(&mut self, dt: f64) -> Result<f64, SimulationError> {
        self.step_dt_with(dt, &crate::decomp::SelfComm)
    }

    /// [`Solver::step_dt`] on one rank of a decomposed run: the Morton re-sort orders the
    /// particles on the bounding box of every rank's owned particles (METHOD.md §17).
    pub(crate) fn step_dt_with(
        &mut self,
        dt: f64,
        comm: &dyn crate::decomp::Comm,
    ) -> Result<f64, SimulationError> {
        if let Some(max) = self.config.max_steps {
            if self.state.step >= max {
                return Err(fail(&self.state, usize::MAX, FailureCause::StepLimit(max)));
            }
        }
        if !dt.is_finite() || dt <= 0.0 {
            return Err(fail(
                &self.state,
                usize::MAX,
                FailureCause::NonFinite("time step"),
            ));
        }
        if self.dt0.is_none() {
            self.check_fixed_dt()?;
        }
        let dt0 = *self.dt0.get_or_insert(dt);
        if dt < self.config.dt_floor_fraction * dt0 {
            return Err(fail(
                &self.state,
                usize::MAX,
                FailureCause::TimeStepCollapse { dt, dt0 },
            ));
        }
        let every = self.config.last_good_every;
        if self.keep_last_good && every > 0 && self.state.step.is_multiple_of(every) {
            match &mut self.last_good {
                Some(s) => s.clone_from(&self.state),
                None => self.last_good = Some(self.state.clone()),
            }
        }
        let compatible = self.config.energy_update == EnergyUpdate::Compatible;

        // First half kick, with forces at x^n.
        if compatible {
            self.kick_power(false);
        }
        let w1 = self.half_kick(dt);
        let v = std::mem::take(&mut self.state.particles.v);
        let mut l_half = std::mem::take(&mut self.l_half);
        self.op.velocity_gradient(&v, &mut l_half);
        self.state.particles.v = v;
        let axi = self.config.geometry == Geometry::Axisymmetric;
        let mut h_half = std::mem::take(&mut self.h_half);
        if axi {
            axisymmetric::hoop_rates(&self.hoop_k, &self.state.particles.v, &mut h_half);
        }
        if compatible {
            let l_cur = std::mem::take(&mut self.l_cur);
            let h_cur = std::mem::take(&mut self.h_cur);
            self.energy_half(dt, &l_cur, &l_half, &h_cur, &h_half);
            self.l_cur = l_cur;
            self.h_cur = h_cur;
            self.kick_power(true);
            self.heat(dt, false);
        } else {
            self.kick_power(true);
            self.heat(dt, true);
            // Explicit: u += dt S^n : L^{n+1/2} / m (plus the hoop power in RZ).
            let sv = &self.sv;
            let svh = &self.sv_hoop;
            let m = &self.state.particles.m;
            let (lh, hh) = (&l_half, &h_half);
            self.state.u.par_iter_mut().enumerate().for_each(|(i, u)| {
                let hoop = if axi { svh[i] * hh[i] } else { 0.0 };
                *u += dt * (sv[i].dot(&lh[i]) + hoop) / m[i];
            });
        }

        // Drift and the packages' updates with the rate of v^{n+1/2}.
        self.drift(dt, &l_half, &h_half);
        {
            let ctx = ctx!(self);
            let rate = rate_of(&l_half, &h_half);
            for pkg in &mut self.plan.packages {
                pkg.advance(&mut self.state, &ctx, &rate, dt);
            }
        }
        self.state.step += 1;
        self.state.t += dt;
        if self.config.resort_every > 0 && self.state.step.is_multiple_of(self.config.resort_every) {
            let perm = self.morton_order(comm);
            self.resort(&perm);
            crate::sfc::apply_permutation(&mut l_half, &perm);
            if axi {
                crate::sfc::apply_permutation(&mut h_half, &perm);
            }
        }
        self.rebuild_operator();
        self.u_forces.clone_from(&self.state.u);
        self.compute_forces(&l_half, &h_half)?;

        // Second half kick, with forces at x^{n+1}; L(v^{n+1/2}) and L(v^{n+1}) at x^{n+1}
        // in one pass over the pairs.
        self.v_half.clone_from(&self.state.particles.v);
        if compatible {
            self.kick_power(false);
        }
        let w2 = self.half_kick(dt);
        let v = std::mem::take(&mut self.state.particles.v);
        let mut la = std::mem::take(&mut self.l_tmp);
        let mut l_cur = std::mem::take(&mut self.l_cur);
        self.op.velocity_gradient2(&self.v_half, &v, &mut la, &mut l_cur);
        self.state.particles.v = v;
        let mut ha = std::mem::take(&mut self.h_tmp);
        if axi {
            axisymmetric::hoop_rates(&self.hoop_k, &self.v_half, &mut ha);
            axisymmetric::hoop_rates(&self.hoop_k, &self.state.particles.v, &mut self.h_cur);
        }
        if compatible {
            let h_cur = std::mem::take(&mut self.h_cur);
            self.energy_half(dt, &la, &l_cur, &ha, &h_cur);
            self.h_cur = h_cur;
            self.kick_power(true);
            self.heat(dt, false);
        }
        self.state.boundary_work += w1 + w2;
        self.l_cur = l_cur;
        self.l_tmp = la;
        self.l_half = l_half;
        self.h_tmp = ha;
        self.h_half = h_half;
        self.dt_last = dt;
        self.check_state()?;
        self.check_energy()?;
        if self.config.isolated == IsolatedParticles::Ballistic {
            // Count each loss once; a particle that meets others again is watched again.
            for i in 0..self.len() {
                let has = self.op.nl.count(i) > 1;
                if self.had_neighbours[i] && !has && self.owns(i) {
                    self.isolated_events += 1;
                }
                self.had_neighbours[i] = has;
            }
        }
        Ok(dt)
    }

    /// True if this rank owns particle `i` (always, outside a decomposed run).
    fn owns(&self, i: usize) -> bool {
        self.owned.is_empty() || self.owned[i]
    }

    /// The Morton order of the particles, quantised on the bounding box of the owned
    /// particles of every rank (`comm`), so that each rank orders its particles as the
    /// undecomposed run orders them all.
    fn morton_order(&self, comm: &dyn crate::decomp::Comm) -> Vec<usize> {
        let x = &self.state.particles.x;
        let mut lo = Vect::<D>::repeat(f64::INFINITY);
        let mut hi = Vect::<D>::repeat(f64::NEG_INFINITY);
        for (i, p) in x.iter().enumerate() {
            if self.owns(i) {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
        }
        let (lo, hi) = crate::decomp::all_bounds(comm, lo, hi);
        crate::sfc::morton_order_in(x, &lo, &hi)
    }

    /// Re-sort along the Morton curve: the state (with every registered field), the
    /// integrator's per-particle arrays and each package follow the permutation.
    fn resort(&mut self, perm: &[usize]) {
        self.state.permute(perm);
        if !self.owned.is_empty() {
            crate::sfc::apply_permutation(&mut self.owned, perm);
        }
        self.verlet.invalidate();
        crate::sfc::apply_permutation(&mut self.had_neighbours, perm);
        self.kc.permute(perm);
        let mut inv = vec![0usize; perm.len()];
        for (k, &old) in perm.iter().enumerate() {
            inv[old] = k;
        }
        for p in &mut self.plan.packages {
            p.permute(perm, &inv);
        }
    }

    /// Positions by `dt v^{n+1/2}`; density by `L^{n+1/2}` (and in RZ the hoop rate `h`).
    fn drift(&mut self, dt: f64, l: &[Mat<D>], h: &[f64]) {
        let domain = self.domain;
        let p = &mut self.state.particles;
        p.x.par_iter_mut().zip(&p.v).for_each(|(x, v)| {
            *x += v * dt;
            domain.wrap(x);
        });
        // Continuity: rho' = rho exp(-div(v) dt), exact for a constant rate over the step.
        let rate = rate_of(l, h);
        p.rho
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, r)| *r *= (-rate.divergence(i) * dt).exp());
    }

    /// A fixed `dt` against the stable step, the CFL step with `cfl = 1` (the packages'
    /// vote divided by the configured Courant number): above it the run would blow up,
    /// below `stall_fraction` of it the run would stall (METHOD.md §12.1).
    fn check_fixed_dt(&self) -> Result<(), SimulationError> {
        let Some(dt) = self.config.fixed_dt else {
            return Ok(());
        };
        let ctx = ctx!(self);
        let vote = self
            .plan
            .packages
            .iter()
            .map(|p| p.time_step(&self.state, &ctx))
            .fold(f64::INFINITY, f64::min);
        let stable = vote / self.config.cfl;
        if !(stable.is_finite() && stable > 0.0) {
            return Ok(());
        }
        let ratio = dt / stable;
        let cause = if ratio > 1.0 {
            FailureCause::FixedDtAboveStable { dt, stable, ratio }
        } else if ratio < self.config.stall_fraction {
            FailureCause::FixedDtStalls {
                dt,
                stable,
                ratio,
                fraction: self.config.stall_fraction,
            }
        } else {
            return Ok(());
        };
        Err(fail(&self.state, usize::MAX, cause))
    }

    /// The energy-growth guard (METHOD.md §12.1): kinetic or `|internal|` energy beyond
    /// `energy_growth_limit` times `energy_scale0 + |W|`. One pass of two sums per step;
    /// the particle named is the one with the largest share of that energy.
    fn check_energy(&self) -> Result<(), SimulationError> {
        let limit = self.config.energy_growth_limit;
        // A rank of a decomposed run sees part of the energy: the run checks the sums of all
        // ranks (`decomp::Decomposed::step_towards`).
        if limit.is_nan() || limit == f64::INFINITY || !self.owned.is_empty() {
            return Ok(());
        }
        let p = &self.state.particles;
        let u = &self.state.u;
        let kin = |i: usize| 0.5 * p.m[i] * p.v[i].norm_squared();
        let int = |i: usize| p.m[i] * u[i];
        let int_abs = |i: usize| int(i).abs();
        let (k, e) = (0..p.len())
            .into_par_iter()
            .filter(|&i| self.owns(i))
            .map(|i| (kin(i), int(i)))
            .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        let scale = self.energy_scale0 + self.state.boundary_work.abs();
        let bound = limit * scale;
        let (which, energy, share): (_, _, &dyn Fn(usize) -> f64) = if k > bound {
            ("kinetic", k, &kin)
        } else if e.abs() > bound {
            ("internal", e.abs(), &int_abs)
        } else {
            return Ok(());
        };
        let i = (0..p.len())
            .filter(|&i| self.owns(i))
            .max_by(|&a, &b| share(a).total_cmp(&share(b)))
            .unwrap_or(usize::MAX);
        let cause = FailureCause::EnergyGrowth {
            which,
            energy,
            limit,
            scale,
        };
        Err(fail(&self.state, i, cause))
    }

    /// Guards (METHOD.md §12.1): non-finite values, non-positive density, internal energy
    /// below its floor, lost neighbours.
    fn check_state(&self) -> Result<(), SimulationError> {
        let p = &self.state.particles;
        let st = &self.state;
        let s = st.deviatoric_stress();
        let axi = self.config.geometry == Geometry::Axisymmetric;
        let bad = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if !self.owns(i) {
                    return None;
                }
                if !p.x[i].iter().all(|v| v.is_finite()) {
                    return Some((i, FailureCause::NonFinite("position")));
                }
                if axi && p.x[i][0] <= 0.0 {
                    return Some((i, FailureCause::CrossedAxis(p.x[i][0])));
                }
                // A neighbour lies within `radius` (strictly), so its nearest image is itself
                // while `radius <= L / 2` (METHOD.md §4).
                for (axis, iv) in self.domain.periodic.iter().enumerate() {
                    let Some((lo, hi)) = *iv else { continue };
                    let length = hi - lo;
                    let radius = self.kc.radius.get(i).copied().unwrap_or(0.0);
                    if radius > 0.5 * length {
                        return Some((i, FailureCause::SupportExceedsPeriod { radius, axis, length }));
                    }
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
                let floor = self.u_floor.get(p.material[i] as usize).copied();
                if let Some(floor) = floor.filter(|&f| st.u[i] < f) {
                    return Some((i, FailureCause::InternalEnergyFloor { u: st.u[i], floor }));
                }
                if let Some(s) = s {
                    if !s[i].iter().all(|v| v.is_finite()) {
                        return Some((i, FailureCause::NonFinite("stress")));
                    }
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
            Some((i, c)) => Err(fail(st, i, c)),
            None => Ok(()),
        }
    }

    /// Advance to time `t_end` (the last step is shortened to land on it), calling
    /// `on_step` after every step. The time step is computed once per step.
    pub fn advance_to(&mut self, t_end: f64, mut on_step: impl FnMut(&Self)) -> Result<(), SimulationError> {
        while !self.reached(t_end) {
            self.step_towards(t_end)?;
            on_step(self);
        }
        Ok(())
    }

    /// True once the state's time is at `t_end` (to a relative 1e-12).
    pub fn reached(&self, t_end: f64) -> bool {
        self.state.t >= t_end * (1.0 - 1e-12)
    }

    /// One step of [`Solver::advance_to`]: the time step, shortened to land on `t_end`
    /// (two nearly equal steps rather than a sliver at the end). Returns the step taken.
    pub fn step_towards(&mut self, t_end: f64) -> Result<f64, SimulationError> {
        let dt = self.step_to(t_end, self.time_step())?;
        self.step_dt(dt)
    }

    /// The step of [`Solver::step_towards`] for the time step `dt` (the stall guard and
    /// the shortening that lands on `t_end`).
    pub(crate) fn step_to(&self, t_end: f64, mut dt: f64) -> Result<f64, SimulationError> {
        let remaining = t_end - self.state.t;
        // Absolute stall guard: the collapse guard of `step_dt` is relative to the first
        // step, which may itself be tiny (a huge initial velocity).
        if dt.is_finite() && dt > 0.0 && remaining / dt > self.config.stall_steps {
            let cause = FailureCause::TimeStepStall {
                dt,
                remaining,
                steps: remaining / dt,
                limit: self.config.stall_steps,
            };
            return Err(fail(&self.state, usize::MAX, cause));
        }
        if dt > remaining {
            dt = remaining;
        } else if dt > 0.5 * remaining && dt < remaining {
            dt = 0.5 * remaining;
        }
        Ok(dt)
    }

    /// Kinetic and internal energy of the owned particles (in index order) and the
    /// owned particle with the largest kinetic and the largest `|internal|` share: what a
    /// decomposed run's energy guard sums over ranks.
    pub(crate) fn owned_energies(&self) -> ((f64, f64), (f64, u32), (f64, u32)) {
        let p = &self.state.particles;
        let u = &self.state.u;
        let (mut k, mut e) = (0.0, 0.0);
        let (mut kmax, mut emax) = ((f64::NEG_INFINITY, u32::MAX), (f64::NEG_INFINITY, u32::MAX));
        for i in (0..p.len()).filter(|&i| self.owns(i)) {
            let ki = 0.5 * p.m[i] * p.v[i].norm_squared();
            let ei = p.m[i] * u[i];
            k += ki;
            e += ei;
            if ki > kmax.0 {
                kmax = (ki, p.id[i]);
            }
            if ei.abs() > emax.0 {
                emax = (ei.abs(), p.id[i]);
            }
        }
        ((k, e), kmax, emax)
    }

    /// The energy-growth guard's bound, `energy_growth_limit (energy_scale0 + |W|)`, and the
    /// limit (infinite or NaN: no guard).
    pub(crate) fn energy_bound(&self) -> (f64, f64, f64) {
        let limit = self.config.energy_growth_limit;
        let scale = self.energy_scale0 + self.state.boundary_work.abs();
        (limit * scale, limit, scale)
    }

    /// The largest search radius (support extent) of the owned particles, as of the last
    /// operator rebuild: what a decomposed run sizes its halo from.
    pub(crate) fn search_radius_max(&self) -> f64 {
        (0..self.len())
            .filter(|&i| self.owns(i))
            .map(|i| self.kc.radius[i])
            .fold(0.0, f64::max)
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
            isolated_events: self.isolated_events,
            boundary_work: self.state.boundary_work,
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
        }
        for pkg in &self.plan.packages {
            pkg.diagnostics(&self.state, &mut d);
        }
        d.neighbours_mean = if n > 0 { nsum as f64 / n as f64 } else { 0.0 };
        d.total = d.kinetic + d.internal - d.boundary_work;
        d
    }

    /// The neighbour lists at the current positions.
    pub fn neighbours(&self) -> &NeighbourList {
        &self.op.nl
    }

    /// The corrected operator at the current positions.
    pub fn operator(&self) -> &CorrectedOperator<D> {
        &self.op
    }

    /// Forces at the current positions and stresses (of the last force evaluation).
    pub fn forces(&self) -> &[Vect<D>] {
        &self.force
    }

    /// `L(v)` at the current positions and velocities.
    pub fn velocity_gradient(&self) -> &[Mat<D>] {
        &self.l_cur
    }

    /// EOS pressure of the last force evaluation.
    pub fn pressure(&self) -> &[f64] {
        self.plan
            .get("eos")
            .and_then(|p| p.scalar_output("pressure"))
            .unwrap_or(&[])
    }

    /// Viscous pressure of the last force evaluation, if the plan has viscosity.
    pub fn viscous_pressure(&self) -> Option<&[f64]> {
        self.plan
            .get("viscosity")
            .and_then(|p| p.scalar_output("viscous_pressure"))
    }

    /// The hoop factors `k_i` of the axisymmetric geometry at the current positions (the
    /// hoop rate is `k_i v_r,i`; `k_i = 1/r_i` beyond one support of the axis, see
    /// [`axisymmetric`]); empty in Cartesian runs.
    pub fn hoop_factors(&self) -> &[f64] {
        &self.hoop_k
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

/// The strain rate of in-plane gradients `l` and hoop rates `h` (empty: Cartesian).
fn rate_of<'a, const D: usize>(l: &'a [Mat<D>], h: &'a [f64]) -> Rate<'a, D> {
    Rate {
        l,
        hoop: (!h.is_empty()).then_some(h),
    }
}

/// What the axisymmetric geometry needs of a state and domain: `D = 2`, every particle at
/// `r > 0`, no periodic radial axis.
fn axisymmetric_preconditions<const D: usize>(
    state: &State<D>,
    domain: &Domain<D>,
) -> Result<(), SimulationError> {
    let bad = |i: usize, what: &str| {
        Err(fail(
            state,
            i,
            FailureCause::Setup(format!("axisymmetric geometry: {what}")),
        ))
    };
    if D != 2 {
        return bad(usize::MAX, &format!("needs 2 coordinates (r, z), got {D}"));
    }
    if domain.periodic[0].is_some() {
        return bad(usize::MAX, "the radial axis cannot be periodic");
    }
    if let Some(i) = state
        .particles
        .x
        .iter()
        .position(|x| x[0].is_nan() || x[0] <= 0.0)
    {
        return bad(
            i,
            &format!(
                "particle at r = {:e}; every particle needs r > 0",
                state.particles.x[i][0]
            ),
        );
    }
    Ok(())
}

/// The variational forces, eq. 16: `F = -L^T(S)` with `S_i = V_i sigma_i`, the exact adjoint
/// of the velocity-gradient operator `L` (METHOD.md §6.2), so that `sum_i v_i . F_i =
/// -sum_i S_i : L_i(v)` for every velocity field.
pub fn variational_forces<const D: usize>(
    op: &CorrectedOperator<D>,
    sv: &[Mat<D>],
    force: &mut Vec<Vect<D>>,
) {
    force.resize(sv.len(), Vect::<D>::zeros());
    op.apply_transpose(sv, force);
    force.par_iter_mut().for_each(|f| *f = -*f);
}

fn fail<const D: usize>(state: &State<D>, i: usize, cause: FailureCause) -> SimulationError {
    SimulationError {
        step: state.step,
        time: state.t,
        particle: if i == usize::MAX {
            u32::MAX
        } else {
            state.particles.id[i]
        },
        cause,
    }
}

#[cfg(test)]
mod tests;
