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
    /// Times the hourglass control's reference was renewed (`reset_strain`, METHOD.md §10.4).
    pub hourglass_resets: u64,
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
    /// The failure of another rank of a decomposed run (METHOD.md §17), as that rank said it.
    #[error("on rank {rank}: {message}")]
    OnRank {
        /// The rank that failed.
        rank: usize,
        /// Its cause, as text.
        message: String,
    },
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
    /// A particle's support grew past half a periodic length: the minimum-image search would
    /// miss the far image of a neighbour (METHOD.md §4; scene validation checks it only at
    /// the start, so evolving smoothing is checked every step).
    #[error(
        "support radius {radius:.6e} m exceeds half the periodic length {length:.6e} m of axis \
         {axis}: a neighbour could lie nearer through its other image"
    )]
    SupportExceedsPeriod {
        /// The particle's search radius (longest semi-axis of its support).
        radius: f64,
        /// The periodic axis (0 = x).
        axis: usize,
        /// Its periodic length.
        length: f64,
    },
    /// A particle of an axisymmetric run reached or crossed the axis (`r <= 0`).
    #[error("crossed the axis of symmetry (r = {0:.6e})")]
    CrossedAxis(f64),
    /// The state or configuration cannot be run (found when the solver is set up).
    #[error("setup: {0}")]
    Setup(String),
    /// The kinetic or `|internal|` energy grew beyond `SolverConfig::energy_growth_limit`
    /// times the energy scale: the solution is blowing up, whatever the budget says.
    #[error(
        "{which} energy {energy:.3e} J exceeds {limit:.0e} x the energy scale {scale:.3e} J \
         (initial kinetic + |internal| + |boundary work|): the solution is blowing up (the \
         energy budget can still close); the particle named holds the largest share"
    )]
    EnergyGrowth {
        /// `"kinetic"` or `"internal"`.
        which: &'static str,
        /// That energy now.
        energy: f64,
        /// The multiple allowed.
        limit: f64,
        /// The energy scale.
        scale: f64,
    },
    /// A specific internal energy below the floor (`SolverConfig::u_floor_fraction`).
    #[error(
        "specific internal energy {u:.3e} J/kg below the floor {floor:.3e} J/kg \
         (-u_floor_fraction c_L0^2 of its material): an unphysical state"
    )]
    InternalEnergyFloor {
        /// The particle's specific internal energy.
        u: f64,
        /// The floor of its material.
        floor: f64,
    },
    /// A fixed time step above the stable step (the CFL step with `cfl = 1`).
    #[error(
        "fixed time step {dt:.3e} s is {ratio:.3} x the stable step {stable:.3e} s (the CFL \
         step with cfl = 1): the run would blow up; use a smaller `dt` or the CFL condition"
    )]
    FixedDtAboveStable {
        /// The fixed step.
        dt: f64,
        /// The stable step.
        stable: f64,
        /// `dt / stable`.
        ratio: f64,
    },
    /// A fixed time step so far below the stable step that the run would stall.
    #[error(
        "fixed time step {dt:.3e} s is {ratio:.3e} x the stable step {stable:.3e} s (below \
         the stall fraction {fraction:.0e}): the run would stall"
    )]
    FixedDtStalls {
        /// The fixed step.
        dt: f64,
        /// The stable step.
        stable: f64,
        /// `dt / stable`.
        ratio: f64,
        /// `SolverConfig::stall_fraction`.
        fraction: f64,
    },
    /// The time step would need too many steps to reach the next target time.
    #[error(
        "time step {dt:.3e} s would need {steps:.3e} steps for the remaining {remaining:.3e} s \
         (limit {limit:.0e}): the run stalls"
    )]
    TimeStepStall {
        /// The time step.
        dt: f64,
        /// Time left to the target.
        remaining: f64,
        /// `remaining / dt`.
        steps: f64,
        /// `SolverConfig::stall_steps`.
        limit: f64,
    },
    /// `SolverConfig::max_steps` steps were taken before the end time.
    #[error("step limit reached: max_steps = {0} steps taken before the end time")]
    StepLimit(u64),
    /// Particles have no neighbour but themselves before the first step (the support is too
    /// small for the spacing); the particle named is the first of them.
    #[error(
        "has no neighbours at step 0 ({count} of {total} particles isolated): h_over_dx is too \
         small for the particle spacing (or set time.isolated = \"ballistic\" to let isolated \
         particles fly)"
    )]
    IsolatedAtStart {
        /// Isolated particles.
        count: usize,
        /// All particles.
        total: usize,
    },
}

/// How an energy-budget error `|E - E_0|` (`E = kinetic + internal - boundary work`,
/// [`Diagnostics::total`]) is made relative: the one place each normalisation is defined, so
/// that every check and report names the one it uses (METHOD.md §7.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnergyNorm {
    /// `|E - E_0| / K_0`, the initial kinetic energy (runs that start with zero internal
    /// energy: impacts, Taylor bar, plate impact, stability cases).
    InitialKinetic,
    /// `|E - E_0| / (K_0 + |U_0|)`, initial kinetic plus the magnitude of the initial internal
    /// energy (any scene: `sph-verify scene`, the energy check's reference).
    InitialKineticInternal,
    /// `|E - E_0| / |E_0|`, the initial total (the wave-speed runs, whose total is their
    /// kinetic energy).
    InitialTotal,
}

impl EnergyNorm {
    /// The scale `|E - E_0|` is divided by (never below the smallest positive `f64`, so an
    /// at-rest start gives a finite number instead of 0/0).
    pub fn scale(self, d0: &Diagnostics) -> f64 {
        let s = match self {
            Self::InitialKinetic => d0.kinetic,
            Self::InitialKineticInternal => d0.kinetic + d0.internal.abs(),
            Self::InitialTotal => d0.total.abs(),
        };
        s.max(f64::MIN_POSITIVE)
    }

    /// The relative energy error of `d` against the initial diagnostics `d0`.
    pub fn rel_err(self, d: &Diagnostics, d0: &Diagnostics) -> f64 {
        (d.total - d0.total).abs() / self.scale(d0)
    }

    /// The normalisation in words, for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Self::InitialKinetic => "over the initial kinetic energy",
            Self::InitialKineticInternal => "over the initial kinetic plus |internal| energy",
            Self::InitialTotal => "over the initial total energy",
        }
    }

    /// The formula, for reports.
    pub fn formula(self) -> &'static str {
        match self {
            Self::InitialKinetic => "|E - E0| / K0",
            Self::InitialKineticInternal => "|E - E0| / (K0 + |U0|)",
            Self::InitialTotal => "|E - E0| / |E0|",
        }
    }
}

#[cfg(test)]
mod energy_norm_tests {
    use super::*;

    #[test]
    fn energy_norms_divide_by_their_stated_scale() {
        let d0 = Diagnostics {
            kinetic: 4.0,
            internal: -1.0,
            total: 3.0,
            ..Default::default()
        };
        let d = Diagnostics {
            total: 3.5,
            ..Default::default()
        };
        assert_eq!(EnergyNorm::InitialKinetic.rel_err(&d, &d0), 0.5 / 4.0);
        assert_eq!(EnergyNorm::InitialKineticInternal.rel_err(&d, &d0), 0.5 / 5.0);
        assert_eq!(EnergyNorm::InitialTotal.rel_err(&d, &d0), 0.5 / 3.0);
        let rest = Diagnostics::default();
        assert!(EnergyNorm::InitialKinetic.rel_err(&d, &rest).is_finite());
    }
}
