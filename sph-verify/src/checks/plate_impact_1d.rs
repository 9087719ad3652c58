//! Check `plate_impact_1d`: symmetric elastic-plastic plate impact in uniaxial strain against
//! the exact solution of [`crate::exact`] (METHOD.md §15.5; materials of METHOD.md §8.6).
//!
//! **Setup.** sph-core with `D = 1` is uniaxial strain: the deviatoric stress is the full 3x3
//! tensor, so `s_yy = s_zz = -s_xx/2` are tracked and the von Mises yield is reached at
//! `|s_xx| = 2Y/3`, exactly as in the exact solution. Two plates of thickness
//! [`PLATE_THICKNESS`] touch at `x = 0`; the left one moves at `+V/2`, the right one at `-V/2`
//! (centre-of-mass frame: the interface stays at rest). `N` particles per plate on a regular
//! lattice (`dx = Lp / N`, particles at `(k + 1/2) dx`), mass `rho0 dx`, constant scalar
//! smoothing `h = 1.3 dx`, `fpm` correction, bulk artificial viscosity [`VISCOSITY`],
//! compatible energy update, CFL 0.3. Materials: the paper's steel (linear EOS,
//! `K = 466.7 GPa`, `G = 70 GPa`, `Y = 1.2 GPa`) and the Mie-Grueneisen steel of METHOD.md
//! §8.6 with its yield replaced by 1.2 GPa; the exact solution's material is built from the solver's
//! [`Material`] by [`exact_material`], so both use the same numbers.
//!
//! **Measurement.** At `t1 = 0.4 Lp / U_pre` and `t2 = 0.8 Lp / U_pre` (`U_pre` the exact
//! precursor speed; the precursor reaches the free rear surface at `Lp / U_pre`), on the right
//! plate: the longitudinal stress `P_x = p - s_xx` (without the viscous pressure, which is zero
//! on the plateaus), the density and the particle velocity in the frame of the undisturbed
//! plate, `u = V/2 + v_x`. Wave positions are where `P_x` crosses the midpoint between the
//! exact states ahead and behind (precursor: `P_HEL / 2`, found scanning inward from the rear;
//! plastic wave: `(P_HEL + P_final) / 2`, found scanning outward from the middle of the final
//! plateau), linearly interpolated between particles. Speeds are
//! `(x(t2) - x(t1)) / (t2 - t1) + V/2` (relative to the undisturbed plate, as the exact `U`),
//! which removes the start-up offset. Plateaus are means over the middle half of each exact
//! plateau at `t2`: HEL `[x_pl + w/4, x_pre - w/4]` with `w = x_pre - x_pl`, final
//! `[x_pl/4, 3 x_pl/4]`. Errors are relative to the jump from rest (density: to the
//! compression `rho - rho0`).
//!
//! **Acceptance** (finest resolution of the tier, every case): wave speeds within
//! [`SPEED_TOL`], final plateau within [`PLATEAU_TOL`], HEL plateau within [`PLATEAU_TOL`]
//! where it is at least [`HEL_MIN_WIDTH_DX`] particle spacings wide (narrower, it is all
//! shock structure and only reported), energy conserved to [`ENERGY_TOL`].

mod markdown;
mod measure;
mod plan;
mod plots;
mod report;
mod runs;
mod tables;

use std::time::Instant;

use sph_core::material::{self, Eos, Material, Strength};
use sph_core::solver::Viscosity;
use sph_core::SmoothingModel;

use crate::check::{Check, CheckContext, CheckError, CheckReport};
use crate::exact::{ExactEos, PlateImpactSolution, PlateMaterial};
use crate::report::fmt_num;

use plan::plan;
use report::build_report;
use runs::run_all;

/// The check.
pub struct PlateImpact1d;

/// Thickness of each plate (m).
pub const PLATE_THICKNESS: f64 = 1e-3;

/// Smoothing length in particle spacings.
pub const ETA: f64 = 1.3;

/// Courant number.
pub const CFL: f64 = 0.3;

/// Yield stress of both materials (Pa): the METHOD.md §13 reading of the paper's 1.2 MPa.
pub const YIELD_STRESS: f64 = 1.2e9;

/// Impact speeds `V` (relative speed of the plates, m/s): the paper's.
pub const SPEEDS: [f64; 2] = [200.0, 800.0];

/// Bulk artificial viscosity of the baseline runs (see the report for why the linear
/// coefficient is below the usual 0.5-1).
pub const VISCOSITY: Viscosity = Viscosity {
    linear: 0.2,
    quadratic: 1.0,
};

/// First and second measurement time, as fractions of the precursor's arrival time at the
/// free rear surface, `Lp / U_pre`.
pub const T_FRACTIONS: [f64; 2] = [0.4, 0.8];

/// Acceptance: wave speeds at the finest resolution of the tier (relative).
pub const SPEED_TOL: f64 = 0.03;

/// Acceptance: plateau stress, compression and particle velocity at the finest resolution
/// (relative to the jump from rest).
pub const PLATEAU_TOL: f64 = 0.03;

/// The HEL plateau is judged only where its exact width at `t2` is at least this many
/// particle spacings (narrower, the smeared fronts of the two waves overlap on it).
pub const HEL_MIN_WIDTH_DX: f64 = 50.0;

/// Acceptance: total energy (kinetic + internal) over a run, relative to the initial kinetic
/// energy (the compatible update conserves it to round-off).
pub const ENERGY_TOL: f64 = 1e-9;

/// The equation of state of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum EosCase {
    /// The paper's steel, linear EOS `K = 466.7 GPa`.
    Linear,
    /// Mie-Grueneisen steel (Steinberg values) with `Y = 1.2 GPa`.
    MieGruneisen,
}

impl EosCase {
    /// Both, paper-literal first.
    pub const ALL: [EosCase; 2] = [EosCase::Linear, EosCase::MieGruneisen];

    /// Name in metrics and file names.
    pub fn name(self) -> &'static str {
        match self {
            EosCase::Linear => "linear",
            EosCase::MieGruneisen => "mg",
        }
    }

    /// Human description.
    pub fn label(self) -> &'static str {
        match self {
            EosCase::Linear => "paper steel, linear EOS (K = 466.7 GPa)",
            EosCase::MieGruneisen => "Mie-Grueneisen steel (Y = 1.2 GPa)",
        }
    }

    /// The solver's material.
    pub fn material(self) -> Material {
        match self {
            EosCase::Linear => material::paper_steel(),
            EosCase::MieGruneisen => {
                let mut m = material::steel_mie_gruneisen();
                let g = m.strength.shear_modulus();
                m.strength = Strength::PerfectPlastic {
                    shear_modulus: g,
                    yield_stress: YIELD_STRESS,
                };
                m.name = "steel-mie-gruneisen-y1.2gpa".to_owned();
                m
            }
        }
    }
}

/// The exact solution's material with the same numbers as the solver's `m` (perfect
/// plasticity or elasticity, linear or Mie-Grueneisen EOS).
pub fn exact_material(m: &Material) -> Result<PlateMaterial, String> {
    let eos = match m.eos {
        Eos::Linear { bulk_modulus } => ExactEos::Linear { k: bulk_modulus },
        Eos::MieGruneisen { c0, s, gamma0 } => ExactEos::MieGruneisen { c0, s, gamma0 },
    };
    let (shear_modulus, yield_stress) = match m.strength {
        Strength::PerfectPlastic {
            shear_modulus,
            yield_stress,
        } => (shear_modulus, yield_stress),
        Strength::Elastic { shear_modulus } => (shear_modulus, f64::INFINITY),
        other => {
            return Err(format!(
                "material `{}`: the exact solution has perfect plasticity only, not {other:?}",
                m.name
            ))
        }
    };
    Ok(PlateMaterial {
        rho0: m.rho0,
        eos,
        shear_modulus,
        yield_stress,
    })
}

/// The numerical method of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variant {
    /// Smoothing model.
    pub smoothing: SmoothingModel,
    /// Bulk viscosity.
    pub viscosity: Option<Viscosity>,
    /// Smoothing length in particle spacings.
    pub eta: f64,
    /// Hourglass control coefficient (`None`: off).
    pub hourglass: Option<f64>,
}

impl Variant {
    /// The baseline: constant scalar smoothing, `h = 1.3 dx`, [`VISCOSITY`].
    pub const BASELINE: Variant = Variant {
        smoothing: SmoothingModel::ConstantScalar,
        viscosity: Some(VISCOSITY),
        eta: ETA,
        hourglass: None,
    };

    /// A short name.
    pub fn name(&self) -> String {
        let s = match self.smoothing {
            SmoothingModel::ConstantScalar => "scalar",
            SmoothingModel::DensityScaled { .. } => "density-scaled",
            SmoothingModel::Tensor => "tensor",
            SmoothingModel::TensorLimited(_) => "tensor-limited",
        };
        let q = match self.viscosity {
            None => "no viscosity".to_owned(),
            Some(v) => format!("q {}/{}", fmt_num(v.linear), fmt_num(v.quadratic)),
        };
        let hg = match self.hourglass {
            Some(a) => format!(", hourglass {}", fmt_num(a)),
            None => String::new(),
        };
        let base = if *self == Self::BASELINE {
            " (baseline)"
        } else {
            ""
        };
        format!("{s}, h = {} dx, {q}{hg}{base}", fmt_num(self.eta))
    }
}

/// An impact case: speed and material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Case {
    /// Impact speed `V` (m/s).
    pub speed: f64,
    /// Material.
    pub eos: EosCase,
}

impl Case {
    /// Metric prefix, e.g. `v800_linear`.
    pub fn key(&self) -> String {
        format!("v{}_{}", self.speed.round() as i64, self.eos.name())
    }

    fn label(&self) -> String {
        format!("V = {} m/s, {}", fmt_num(self.speed), self.eos.label())
    }
}

/// The headline case: the paper's steel (linear EOS) at 800 m/s.
pub const HEADLINE: Case = Case {
    speed: 800.0,
    eos: EosCase::Linear,
};

/// All cases: both EOS, both speeds.
pub fn cases() -> Vec<Case> {
    let mut v = Vec::new();
    for eos in EosCase::ALL {
        for speed in SPEEDS {
            v.push(Case { speed, eos });
        }
    }
    v
}

/// One run.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Job {
    case: Case,
    /// Index of the case in [`cases`].
    ci: usize,
    /// Particles per plate.
    n: usize,
    variant: Variant,
}

/// Plateau means.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Plateau {
    stress: f64,
    density: f64,
    velocity: f64,
    /// Deviatoric stress `s_xx` (Pa).
    sxx: f64,
    /// Particles in the window.
    count: usize,
}

/// The right plate at one time, sorted by position.
#[derive(Clone, Debug, Default)]
struct Profile {
    x: Vec<f64>,
    /// `P_x = p - s_xx` (Pa).
    stress: Vec<f64>,
    rho: Vec<f64>,
    /// Particle velocity in the frame of the undisturbed plate, `V/2 + v_x`.
    u: Vec<f64>,
    /// Deviatoric stress `s_xx` (Pa).
    sxx: Vec<f64>,
}

/// The signed relative errors of one run (`None`: could not be measured).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Errors {
    precursor_speed: Option<f64>,
    plastic_speed: Option<f64>,
    hel_stress: Option<f64>,
    final_stress: Option<f64>,
    hel_density: Option<f64>,
    final_density: Option<f64>,
    hel_velocity: Option<f64>,
    final_velocity: Option<f64>,
}
/// The outcome of one run.
#[derive(Clone, Debug)]
struct Outcome {
    job: Job,
    dx: f64,
    particles: usize,
    steps: u64,
    wall_seconds: f64,
    /// Measured wave positions at `t1`, `t2` (precursor, plastic).
    pre_x: [Option<f64>; 2],
    pl_x: [Option<f64>; 2],
    /// Measured speeds (relative to the undisturbed plate).
    pre_speed: Option<f64>,
    pl_speed: Option<f64>,
    hel: Option<Plateau>,
    fin: Option<Plateau>,
    err: Errors,
    /// Exact width of the HEL plateau at `t2`, in particle spacings.
    hel_width_dx: f64,
    /// `|E(t2) - E(0)| / E_kin(0)`.
    energy_err: f64,
    /// `|sum m v| / sum m |v0|` at `t2`.
    momentum_err: f64,
    /// Largest `|P_x(x) - P_x(-x)|` over mirror particles at `t2`, over the final stress.
    symmetry_err: f64,
    /// Odd-even velocity pattern behind the plastic wave at `t2`: the largest
    /// `|u_k - (u_(k-1) + u_(k+1))/2|` over `[0, 3 x_pl/4]`, over `V/2`.
    odd_even_velocity: f64,
    fallbacks_total: u64,
    /// Right plate at `t2`.
    profile: Profile,
    error: Option<String>,
}

impl Outcome {
    fn hel_judged(&self) -> bool {
        self.hel_width_dx >= HEL_MIN_WIDTH_DX
    }
}

/// The exact solution of a case and the solver's material.
struct Exact {
    sol: PlateImpactSolution,
    mat: Material,
}
/// Resolutions and variants of a tier.
struct Plan {
    /// Particles per plate, coarsest first, per case (same order as [`cases`]).
    resolutions: Vec<Vec<usize>>,
    /// Resolution of the method variants (run for the headline case).
    variant_n: usize,
    /// Method variants besides the baseline.
    variants: Vec<Variant>,
}

impl Plan {
    fn finest(&self, ci: usize) -> usize {
        self.resolutions[ci].last().copied().unwrap_or(0)
    }
}
impl Check for PlateImpact1d {
    fn name(&self) -> &'static str {
        "plate_impact_1d"
    }

    fn description(&self) -> &'static str {
        "symmetric steel plate impact (200, 800 m/s; linear and Mie-Grueneisen EOS) in uniaxial \
         strain against the exact elastic-plastic solution: precursor and plastic-wave speeds, \
         HEL and final plateaus, against resolution and run time"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let cases = cases();
        let plan = plan(ctx.tier, &cases);
        let exacts = cases.iter().map(Exact::of).collect::<Result<Vec<_>, _>>()?;
        let mut jobs = Vec::new();
        for (ci, c) in cases.iter().enumerate() {
            for &n in &plan.resolutions[ci] {
                jobs.push(Job {
                    case: *c,
                    ci,
                    n,
                    variant: Variant::BASELINE,
                });
            }
        }
        let hi = cases.iter().position(|c| *c == HEADLINE).unwrap_or(0);
        for v in &plan.variants {
            jobs.push(Job {
                case: HEADLINE,
                ci: hi,
                n: plan.variant_n,
                variant: *v,
            });
        }
        let start = Instant::now();
        let runs = run_all(&jobs, &exacts, ctx.progress);
        let elapsed = start.elapsed().as_secs_f64();
        if runs.len() != jobs.len() {
            return Err(CheckError::Other(format!(
                "{} of {} runs returned no result",
                jobs.len() - runs.len(),
                jobs.len()
            )));
        }
        build_report(ctx.tier, &plan, &cases, &exacts, &runs, elapsed)
    }
}
#[cfg(test)]
mod tests;
