//! Physics packages: each piece of physics a scene can declare owns its per-particle fields
//! (registered in the state's [`FieldRegistry`](super::fields::FieldRegistry)), contributes to
//! the stress, the forces, the heating, the time-step vote and the diagnostics, and advances
//! its own state in the drift. The [`Plan`] lists the packages a scene declares, and the
//! integrator ([`Solver::step`](super::Solver::step)) calls them at fixed points of the
//! kick-drift-kick step (METHOD.md §7, §14), a handful of virtual calls per step; each package's
//! loops are monomorphised over the dimension `D`.
//!
//! The packages, in the order the plan calls them:
//!
//! | package | owns | hooks |
//! | --- | --- | --- |
//! | [`eos::Eos`] | `pressure` (work array) | pressure, CFL time-step vote |
//! | [`viscosity::BulkViscosity`] | `viscous_pressure` (work array) | pressure (adds `q`) |
//! | [`strength::StrengthModel`] | `deviatoric_stress`, `plastic_state` (state) | deviatoric stress, drift update |
//! | [`smoothing::SmoothingEvolution`] | (evolves the particles' `g`) | drift update |
//! | [`hourglass::Hourglass`] | reference pair data | forces, power, heating |
//! | [`penalty::Penalties`] | contact pairs, wall list, external force | forces, boundary work |
//! | [`prescribed::Prescribed`] | `prescribed_velocity` (state) | kick mask, boundary work |
//! | [`sliding::Sliding`] | `sliding_face` (state) | kick force of a sliding wall's face |

pub mod eos;
pub mod hourglass;
pub mod penalty;
pub mod prescribed;
pub mod sliding;
pub mod smoothing;
pub mod strength;
pub mod viscosity;

use nalgebra::Matrix3;

use super::{SolverConfig, State};
use crate::diagnostics::{Diagnostics, FailureCause};
use crate::domain::Domain;
use crate::linalg::{Mat, Vect};
use crate::material::Material;
use crate::neighbours::NeighbourList;
use crate::operator::CorrectedOperator;

/// What a package sees of the solver in a hook: the run's constants and the operator data of
/// the last rebuild.
pub struct Ctx<'a, const D: usize> {
    /// Material table (indexed by `particles.material`).
    pub materials: &'a [Material],
    /// Domain (periodic axes).
    pub domain: &'a Domain<D>,
    /// Run configuration.
    pub config: &'a SolverConfig,
    /// `h_min` of each particle's smoothing tensor as of the last operator rebuild.
    pub hmin: &'a [f64],
    /// `V_i = m_i / rho_i` as of the last operator rebuild.
    pub vol: &'a [f64],
    /// The corrected operator at the current positions.
    pub op: &'a CorrectedOperator<D>,
    /// Which particles this rank owns (a decomposed run, METHOD.md §17); empty: all. Time-step
    /// votes and counters take owned particles only, so halo particles are not counted twice.
    pub owned: &'a [bool],
}

impl<const D: usize> Ctx<'_, D> {
    /// True if this rank owns particle `i` (see [`Ctx::owned`]).
    pub fn owns(&self, i: usize) -> bool {
        self.owned.is_empty() || self.owned[i]
    }

    /// True in the axisymmetric geometry (masses and volumes per radian).
    pub fn axisymmetric(&self) -> bool {
        self.config.geometry == super::Geometry::Axisymmetric
    }
}

/// The strain rate a package sees: the in-plane velocity gradient `l` and, in the
/// axisymmetric geometry, the hoop rate `v_r / r` (METHOD.md §16.2).
#[derive(Clone, Copy)]
pub struct Rate<'a, const D: usize> {
    /// In-plane velocity gradient `L_i` per particle.
    pub l: &'a [Mat<D>],
    /// Hoop strain rate `v_r,i / r_i` per particle (`None`: Cartesian).
    pub hoop: Option<&'a [f64]>,
}

impl<'a, const D: usize> Rate<'a, D> {
    /// A Cartesian rate (no hoop component).
    pub fn cartesian(l: &'a [Mat<D>]) -> Self {
        Self { l, hoop: None }
    }

    /// The 3x3 velocity gradient of particle `i`: `L_i` embedded, with the hoop rate in the
    /// `(2, 2)` entry in the axisymmetric geometry (zero out-of-plane rows otherwise).
    #[inline]
    pub fn full(&self, i: usize) -> Matrix3<f64> {
        let mut m = crate::linalg::embed3(&self.l[i]);
        if let Some(h) = self.hoop {
            m[(2, 2)] = h[i];
        }
        m
    }

    /// The velocity divergence of particle `i`: `tr L_i`, plus `v_r / r` in the axisymmetric
    /// geometry.
    #[inline]
    pub fn divergence(&self, i: usize) -> f64 {
        self.l[i].trace() + self.hoop.map_or(0.0, |h| h[i])
    }
}

/// A failure found by a package: the particle (`usize::MAX` for none) and the cause.
pub type PackageFailure = (usize, FailureCause);

/// One piece of physics (see the module docs). Every hook has a do-nothing default, so a
/// package implements only the ones it takes part in.
pub trait Package<const D: usize>: Send + Sync {
    /// Short name (`eos`, `strength`, ...), as printed by `sph-verify scene FILE --plan`.
    fn name(&self) -> &'static str;

    /// One line saying what this instance does (its parameters).
    fn summary(&self) -> String;

    /// Register the fields this package owns in the state (called once, before the first
    /// force evaluation).
    fn register(&mut self, _state: &mut State<D>, _materials: &[Material], _domain: &Domain<D>) {}

    /// Isotropic part of the stress: `p_total` holds the pressure-like scalar the stress
    /// `sigma = -p_total I + s` is built from; the EOS sets it, viscosity adds to it.
    /// `rate` is the strain rate the viscosity sees.
    fn pressure(
        &mut self,
        _state: &State<D>,
        _ctx: &Ctx<'_, D>,
        _rate: &Rate<'_, D>,
        _p_total: &mut [f64],
    ) -> Result<(), PackageFailure> {
        Ok(())
    }

    /// The deviatoric stress this package adds to `sigma` (3x3 in every dimension).
    fn deviatoric<'s>(&self, _state: &'s State<D>) -> Option<&'s [Matrix3<f64>]> {
        None
    }

    /// Called after each neighbour update with the unfiltered lists when bodies are
    /// separable (contact needs the pairs of different bodies), `None` otherwise.
    fn neighbours_updated(&mut self, _state: &State<D>, _ctx: &Ctx<'_, D>, _full: Option<&NeighbourList>) {}

    /// Add forces beyond the variational `-L^T(V sigma)` (hourglass control, penalties).
    fn add_forces(&mut self, _state: &State<D>, _ctx: &Ctx<'_, D>, _force: &mut [Vect<D>]) {}

    /// Force from outside the continuum (walls, contact) whose work the integrator books as
    /// boundary work, if this package applies one.
    fn external_force(&self) -> Option<&[Vect<D>]> {
        None
    }

    /// Per-particle power of a stored-energy force at the velocities `v` before
    /// (`after = false`) and after a half kick; the package keeps both for [`Package::heat`].
    fn kick_power(&mut self, _v: &[Vect<D>], _after: bool) {}

    /// Book the heating of one half kick into the specific internal energy `u`:
    /// compatible `m du = (dt/2) (P(v) + P(v'))/2`, explicit `m du = dt P(v')`.
    fn heat(&self, _dt: f64, _explicit: bool, _m: &[f64], _u: &mut [f64]) {}

    /// Advance the package's own state in the drift with the strain rate of `v^{n+1/2}` over
    /// `dt` (densities are already at `n+1`).
    fn advance(&mut self, _state: &mut State<D>, _ctx: &Ctx<'_, D>, _rate: &Rate<'_, D>, _dt: f64) {}

    /// Apply a re-sort (`new[k] = old[perm[k]]`, `inv[perm[k]] = k`) to data the package
    /// holds outside the field registry.
    fn permute(&mut self, _perm: &[usize], _inv: &[usize]) {}

    /// Time-step vote (the integrator takes the smallest).
    fn time_step(&self, _state: &State<D>, _ctx: &Ctx<'_, D>) -> f64 {
        f64::INFINITY
    }

    /// Fill this package's entries of the diagnostics.
    fn diagnostics(&self, _state: &State<D>, _d: &mut Diagnostics) {}

    /// The rigid walls this package holds.
    fn walls(&self) -> &[crate::contact::Wall<D>] {
        &[]
    }

    /// Package-internal data the next step depends on and that the field registry does not
    /// hold, encoded for a checkpoint (`solver/checkpoint.rs`); empty if there is none.
    /// Work arrays the next force evaluation recomputes need not be saved.
    fn save_state(&self) -> Result<Vec<u8>, String> {
        Ok(Vec::new())
    }

    /// Restore what [`Package::save_state`] wrote into this package of a solver built for the
    /// same scene; `state` is already restored (rebuild derived data from it here).
    fn load_state(
        &mut self,
        _state: &State<D>,
        _materials: &[Material],
        _bytes: &[u8],
    ) -> Result<(), String> {
        Ok(())
    }

    /// Last pressure-like values this package computed, by name (`pressure`, `viscous_pressure`).
    fn scalar_output(&self, _name: &str) -> Option<&[f64]> {
        None
    }
}

/// The packages a scene declares, in the order the integrator calls them.
pub struct Plan<const D: usize> {
    /// The packages.
    pub packages: Vec<Box<dyn Package<D>>>,
}

impl<const D: usize> Plan<D> {
    /// The plan a configuration and material table declare: the EOS always; viscosity if
    /// declared; strength if some material has shear strength; smoothing evolution unless
    /// the smoothing is constant; hourglass control if declared; penalties if bodies are
    /// separable (and there are several) or walls are given; prescribed particles if any.
    pub fn from_config(
        config: &SolverConfig,
        materials: &[Material],
        state: &State<D>,
        walls: &[crate::contact::Wall<D>],
    ) -> Self {
        let mut packages: Vec<Box<dyn Package<D>>> = vec![Box::new(eos::Eos::default())];
        if let Some(v) = config.viscosity {
            packages.push(Box::new(viscosity::BulkViscosity::new(v)));
        }
        if materials
            .iter()
            .any(|m| !matches!(m.strength, crate::material::Strength::None))
        {
            packages.push(Box::new(strength::StrengthModel::default()));
        }
        if let Some(s) = smoothing::SmoothingEvolution::new(config.smoothing) {
            packages.push(Box::new(s));
        }
        if let Some(alpha) = config.hourglass {
            packages.push(Box::new(hourglass::Hourglass::new(
                alpha,
                config.hourglass_reset_strain,
                config.geometry == super::Geometry::Axisymmetric,
            )));
        }
        let p = &state.particles;
        let multi_body = p.body.iter().any(|&b| b != p.body[0]);
        let contact = multi_body && config.contact == super::ContactMode::Separable;
        if contact || !walls.is_empty() {
            packages.push(Box::new(penalty::Penalties::new(
                contact,
                walls.to_vec(),
                config.contact_penalty,
            )));
        }
        if let Some(id) = prescribed::Prescribed::field(state) {
            packages.push(Box::new(prescribed::Prescribed::new(id)));
        }
        Self { packages }
    }

    /// True if a package of that name is in the plan.
    pub fn has(&self, name: &str) -> bool {
        self.packages.iter().any(|p| p.name() == name)
    }

    /// The packages' names, in call order.
    pub fn names(&self) -> Vec<&'static str> {
        self.packages.iter().map(|p| p.name()).collect()
    }

    /// The package named `name`, if in the plan.
    pub fn get(&self, name: &str) -> Option<&dyn Package<D>> {
        self.packages
            .iter()
            .find(|p| p.name() == name)
            .map(|p| p.as_ref())
    }

    /// `name: summary` per package, in call order.
    pub fn describe(&self) -> Vec<String> {
        self.packages
            .iter()
            .map(|p| format!("{}: {}", p.name(), p.summary()))
            .collect()
    }
}
