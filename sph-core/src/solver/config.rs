//! Choices made once per run: the solver configuration and its enums.

use serde::{Deserialize, Serialize};

use crate::operator::OperatorConfig;
use crate::smoothing::SmoothingModel;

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

/// What the particle coordinates mean (METHOD.md §16).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Geometry {
    /// Cartesian coordinates in `D` dimensions (1D uniaxial strain, 2D plane strain, 3D).
    #[default]
    Cartesian,
    /// Axisymmetric (`D = 2` only): particles in the meridional half-plane, coordinates
    /// `(r, z)` with `r > 0`; masses and volumes are per radian. The strain rate gains the hoop
    /// component `v_r / r`, and the forces its adjoint (`solver::axisymmetric`). Scene files
    /// may write it `"rz"`.
    #[serde(alias = "rz")]
    Axisymmetric,
}

/// Choices made once per run.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverConfig {
    /// Coordinates: Cartesian, or axisymmetric `(r, z)`.
    pub geometry: Geometry,
    /// Smoothing model.
    pub smoothing: SmoothingModel,
    /// Gradient correction and its conditioning threshold.
    pub operator: OperatorConfig,
    /// Courant number.
    pub cfl: f64,
    /// Fixed time step (convergence studies) instead of the CFL condition. The first step
    /// rejects one above the stable step (the CFL step with `cfl = 1`) or below
    /// `stall_fraction` of it.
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
    /// The run stops when the kinetic energy or `|internal energy|` exceeds this multiple of
    /// the energy scale `K0 + |U0| + |W(t)| + 1e-9 sum m c_L0^2` (initial kinetic and
    /// internal energy, the boundary work so far, and a floor for a body starting at rest:
    /// the elastic energy of a uniform strain of about 4e-5). The compatible update keeps the
    /// budget closed while an unstable solution grows, so only this guard sees it (METHOD.md
    /// §12.1). Default 1e3; `f64::INFINITY` turns it off.
    pub energy_growth_limit: f64,
    /// The run stops when a particle's specific internal energy falls below
    /// `-u_floor_fraction c_L0^2`, with `c_L0` its material's longitudinal sound speed at the
    /// reference state (the scale of the energy of a strain of order one; a consistent state
    /// has `u` near or above 0). Default 0.1; `f64::INFINITY` turns it off.
    pub u_floor_fraction: f64,
    /// Stop with an error instead of taking a step beyond this many (`None`: no limit).
    pub max_steps: Option<u64>,
    /// A fixed `dt` below this fraction of the stable step (the CFL step with `cfl = 1`) is
    /// rejected at the first step: the run would stall. Default 1e-6.
    pub stall_fraction: f64,
    /// The run stops when the time step would need more than this many steps to reach the
    /// next target time of [`crate::solver::Solver::step_towards`] (an absolute guard: the
    /// collapse guard is relative to the first step, which can itself be tiny). Default 1e9.
    pub stall_steps: f64,
    /// Penalty scale `kappa` of separable contact and rigid walls (see `contact`).
    pub contact_penalty: f64,
    /// Hourglass control coefficient `alpha` (see `hourglass`); `None`: off.
    pub hourglass: Option<f64>,
    /// Renew the hourglass control's reference configuration whenever the largest Green
    /// strain `|1/2 (F^T F - I)|` of any particle since the reference exceeds this (METHOD.md
    /// §10.4); `None`: the reference is the initial state for the whole run.
    pub hourglass_reset_strain: Option<f64>,
    /// Neighbour-search skin (`neighbours::VerletLists`): candidates are searched with the
    /// supports enlarged by `1 + neighbour_skin` and filtered every step until a bound on
    /// the motion and the change of the smoothing tensors says they may miss a neighbour.
    /// The gather lists are exactly those of a search every step, so results do not depend
    /// on it; it only trades search work against filtering work. 0: search every step.
    pub neighbour_skin: f64,
    /// Particles that lose all their neighbours: stop, or let them fly on.
    pub isolated: IsolatedParticles,
    /// Keep a copy of the state every this many steps as the last good state written out
    /// when a step fails (0: never). A copy every step doubled the memory traffic of the
    /// cheap stages; every 10 steps costs a tenth of that, and the copy names its step.
    pub last_good_every: u64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            geometry: Geometry::Cartesian,
            smoothing: SmoothingModel::Tensor,
            operator: OperatorConfig::default(),
            cfl: 0.3,
            fixed_dt: None,
            energy_update: EnergyUpdate::Compatible,
            viscosity: None,
            contact: ContactMode::Continuum,
            resort_every: 50,
            dt_floor_fraction: 1e-4,
            energy_growth_limit: 1e3,
            u_floor_fraction: 0.1,
            max_steps: None,
            stall_fraction: 1e-6,
            stall_steps: 1e9,
            contact_penalty: 1.0,
            hourglass: None,
            hourglass_reset_strain: None,
            neighbour_skin: 0.15,
            isolated: IsolatedParticles::Stop,
            last_good_every: 10,
        }
    }
}
