//! Conserved quantities and state ranges at output times, and the numerical-failure guards.

use serde::Serialize;

use crate::linalg::Vect;

/// Diagnostics of one state (METHOD.md §7.6, §12).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Diagnostics {
    /// Time (s).
    pub t: f64,
    /// Step number.
    pub step: u64,
    /// Time step used for the last step (s).
    pub dt: f64,
    /// Kinetic energy `sum m v^2 / 2` (J, or J/m in 2D, J/m^2 in 1D).
    pub kinetic: f64,
    /// Internal energy `sum m u`.
    pub internal: f64,
    /// Work done on the system by prescribed particles and walls since the start.
    pub boundary_work: f64,
    /// `kinetic + internal - boundary_work`: conserved by the compatible scheme.
    pub total: f64,
    /// Potential energy stored in contact and wall penalties (part of the boundary work).
    pub penalty_energy: f64,
    /// Energy stored in the hourglass control (part of the internal energy).
    pub hourglass_energy: f64,
    /// Linear momentum `sum m v` (padded to 3 components).
    pub momentum: [f64; 3],
    /// Angular momentum `sum m x x v` about the origin (3 components; 2D: only z).
    pub angular_momentum: [f64; 3],
    /// Density range.
    pub rho_min: f64,
    /// Density range.
    pub rho_max: f64,
    /// Smallest neighbour count (self included).
    pub neighbours_min: usize,
    /// Largest neighbour count (self included).
    pub neighbours_max: usize,
    /// Mean neighbour count.
    pub neighbours_mean: f64,
    /// Particles whose correction fell back in the last operator build.
    pub fallbacks: usize,
    /// Particle-steps in which the correction fell back, summed over the run.
    pub fallbacks_total: u64,
    /// Particle-steps in which the anisotropy limiter acted, summed over the run.
    pub limited_total: u64,
    /// Particles whose support holds only themselves.
    pub isolated: usize,
    /// Times a particle lost all its neighbours and flew on ballistically
    /// (`IsolatedParticles::Ballistic`), summed over the run.
    pub isolated_events: u64,
    /// Largest `|v|`.
    pub v_max: f64,
    /// Largest kernel aspect ratio.
    pub aspect_max: f64,
    /// Largest equivalent plastic strain.
    pub eps_p_max: f64,
}

/// Pad a `D`-vector to 3 components.
pub fn pad3<const D: usize>(v: &Vect<D>) -> [f64; 3] {
    let mut o = [0.0; 3];
    for k in 0..D {
        o[k] = v[k];
    }
    o
}

/// `x x v` for 3-padded vectors.
pub fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Why a run stopped (METHOD.md §12.1): names the step, the time, the particle and the cause.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("step {step}, t = {time:.6e} s, particle {particle}: {cause}")]
pub struct SimulationError {
    /// Step at which the failure was detected.
    pub step: u64,
    /// Time at which it was detected.
    pub time: f64,
    /// Original id of the particle (or `u32::MAX` if not particle-specific).
    pub particle: u32,
    /// What went wrong.
    pub cause: FailureCause,
}

/// The kinds of numerical failure that stop a run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FailureCause {
    /// A position, velocity, density, energy or stress is NaN or infinite.
    #[error("non-finite {0}")]
    NonFinite(&'static str),
    /// Density at or below zero.
    #[error("non-positive density {0:.6e}")]
    NonPositiveDensity(f64),
    /// A particle that had neighbours has none left but itself.
    #[error("lost all neighbours")]
    LostNeighbours,
    /// The time step fell below the floor (fraction of the first step).
    #[error("time step collapsed to {dt:.3e} s (first step {dt0:.3e} s)")]
    TimeStepCollapse {
        /// This step.
        dt: f64,
        /// The first step.
        dt0: f64,
    },
    /// The equation of state could not be evaluated.
    #[error("equation of state: {0}")]
    Eos(String),
}
