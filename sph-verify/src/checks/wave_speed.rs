//! Check `wave_speed`: elastic wave speeds (METHOD.md §15.3).
//!
//! **What is measured.** The phase speed `c = omega / k` of one long-wavelength standing
//! longitudinal mode in a domain periodic along the wave, from the mode's oscillation in time:
//!
//! * *uniaxial strain*: a 1D line, a 2D strip and a 3D strip (periodic also in the lateral
//!   directions, `STRIP_WIDTH` particles wide, so that the lateral strain is exactly zero),
//!   against `c_L = sqrt((K + 4G/3) / rho)`;
//! * *slender bar*: a 3D bar of square section `b x b` with free lateral surfaces, periodic
//!   along its axis, wavelength `lambda = SLENDERNESS b`, against the bar speed
//!   `c_0 = sqrt(E / rho)` with Rayleigh's lateral-inertia correction in Love's form
//!   `c = c_0 / sqrt(1 + nu^2 k^2 r_g^2)`, `r_g^2 = J / A = b^2 / 6` (square section), i.e.
//!   `c / c_0 ≈ 1 - nu^2 pi^2 b^2 / (3 lambda^2)` (for a round bar of radius `a`,
//!   `r_g^2 = a^2 / 2` gives the familiar `1 - nu^2 pi^2 (a / lambda)^2`). The next term of
//!   the Pochhammer-Chree expansion is `O((k r_g)^4)`, below 1e-4 here.
//!
//! **How dispersion is handled.** Every run has exactly one wavelength in the periodic
//! domain, excited as a standing mode `v_x = V0 sin(k x)` (in the bar with the Poisson
//! lateral velocity of the same mode, `v_y = -nu (y - y_c) dv_x/dx`, likewise `z`, so that
//! the higher branches are barely excited), from a stress-free state. The mode amplitude
//! `a(t) = sum m v_x sin(k X) / sum m sin^2(k X)` (reference positions `X`) is fitted over
//! one period by `alpha cos(omega t) + beta sin(omega t)` (least squares, `omega` by a scan
//! of ±50 % around the exact value and golden-section refinement). The measured
//! `c = omega / k` is compared with the dispersion-free continuum value, so the error is the
//! scheme's dispersion error at `k dx = 2 pi / ppw` (spatial and temporal); the resolution
//! sequence shows its order. A pulse-arrival measurement would mix the speeds of all
//! wavelengths in the pulse and depend on the arrival criterion; a single mode has one exact
//! speed. On a periodic lattice `sin(k x)` is an eigenvector of the linearised discrete
//! system (translation invariance), so the fit is exact up to the amplitude nonlinearity
//! (strain `STRAIN`).
//!
//! **The linearised discrete model.** For the line and the strips the check also predicts
//! the speed of the *discrete* scheme: with `k_eff = sum_j V_j g_ij,x sin(k x_j) / cos(k x_i)`
//! from the corrected operator itself (built on the initial lattice), the semi-discrete
//! frequency is `Omega = c_L k_eff` (force = adjoint of the gradient, `F = -G^T (V sigma)`)
//! and kick-drift-kick with a fixed step gives `cos(omega dt) = 1 - (Omega dt)^2 / 2`. The
//! measured speed must agree with this prediction to `DISCRETE_TOL`: it verifies the whole
//! step (operator, adjoint force, stress update, integrator) independently of the resolution.
//!
//! Fixed time step `dt = CFL h / c_L` (`h = ETA dx`), so `dt` scales with `dx`;
//! compatible energy update; linear EOS; elastic strength; no viscosity.

mod fit;
mod plan;
mod plots;
mod report;
mod runs;
mod study;
mod tables;

use std::collections::BTreeMap;
use std::f64::consts::PI;

use sph_core::material::{self, Eos, Material, Strength};
use sph_core::operator::Correction;
use sph_core::SmoothingModel;

use crate::check::{Check, CheckContext, CheckError, CheckReport};
use crate::progress;

use plan::plan;
use report::build_report;
use runs::run;

/// The check.
pub struct WaveSpeed;

/// Smoothing length in lattice spacings (`h = 1.3 dx`, as in the consistency check).
pub const ETA: f64 = 1.3;
/// Courant number of the fixed time step `dt = CFL h / c_L`.
pub const CFL: f64 = 0.2;
/// Strain amplitude of the mode (linear regime).
pub const STRAIN: f64 = 1e-6;
/// Wavelength (m); the domain length along the wave.
pub const WAVELENGTH: f64 = 0.1;
/// Lateral particle count of the periodic strips (the periodic width must exceed the support
/// diameter `4h = 5.2 dx` so that each neighbour has one image).
pub const STRIP_WIDTH: usize = 6;
/// `lambda / b` of the bar.
pub const SLENDERNESS: usize = 10;
/// Length of each run in periods of the exact mode.
pub const PERIODS: f64 = 1.0;
/// `c_L` tolerance: `min(CL_TOL_CAP, CL_TOL_FACTOR (k h)^2 / 6)` at the finest resolution.
pub const CL_TOL_CAP: f64 = 0.01;
/// Safety factor on the a-priori second-order phase error `(k h)^2 / 6`.
pub const CL_TOL_FACTOR: f64 = 4.0;
/// `c_0` (bar) tolerance at the finest resolution.
pub const C0_TOL: f64 = 0.03;
/// Smallest acceptable observed order of the headline `c_L` series.
pub const MIN_ORDER: f64 = 1.5;
/// Largest acceptable relative deviation of the measured speed from the linearised discrete
/// model (line and strips).
pub const DISCRETE_TOL: f64 = 1e-4;
/// Largest acceptable relative change of the total energy over a run.
pub const ENERGY_TOL: f64 = 1e-9;

/// The geometry of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Geometry {
    /// 1D line (uniaxial strain).
    Line,
    /// 2D strip periodic in both directions (plane and uniaxial strain).
    Strip2,
    /// 3D strip periodic in all directions (uniaxial strain).
    Strip3,
    /// 3D bar with free lateral surfaces, periodic along its axis (uniaxial stress).
    Bar,
}

impl Geometry {
    fn name(self) -> &'static str {
        match self {
            Geometry::Line => "uniaxial-1d",
            Geometry::Strip2 => "uniaxial-strip-2d",
            Geometry::Strip3 => "uniaxial-strip-3d",
            Geometry::Bar => "bar-3d",
        }
    }

    fn dim(self) -> usize {
        match self {
            Geometry::Line => 1,
            Geometry::Strip2 => 2,
            Geometry::Strip3 | Geometry::Bar => 3,
        }
    }

    fn is_bar(self) -> bool {
        self == Geometry::Bar
    }
}

/// The materials of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Solid {
    /// The paper's steel, elastic (`E = 200 GPa`, `G = 70 GPa`, `K = 466.7 GPa`).
    PaperSteel,
    /// Copper of the Taylor benchmark, elastic (`E = 117 GPa`, `nu = 0.35`).
    Copper,
}

impl Solid {
    fn material(self) -> Material {
        match self {
            Solid::PaperSteel => material::paper_steel_elastic(),
            Solid::Copper => {
                let mut m = material::copper_taylor();
                m.name = "copper-elastic".to_owned();
                m.strength = Strength::Elastic {
                    shear_modulus: m.strength.shear_modulus(),
                };
                m
            }
        }
    }

    fn name(self) -> &'static str {
        match self {
            Solid::PaperSteel => "paper-steel-elastic",
            Solid::Copper => "copper-elastic",
        }
    }
}

/// Elastic constants of a material with a linear EOS and elastic strength.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Elastic {
    rho: f64,
    k: f64,
    g: f64,
    e: f64,
    nu: f64,
}

impl Elastic {
    fn of(m: &Material) -> Self {
        let k = match m.eos {
            Eos::Linear { bulk_modulus } => bulk_modulus,
            other => other.reference_bulk_modulus(m.rho0),
        };
        let g = m.strength.shear_modulus();
        Elastic {
            rho: m.rho0,
            k,
            g,
            e: 9.0 * k * g / (3.0 * k + g),
            nu: (3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g)),
        }
    }

    /// Longitudinal (uniaxial-strain) speed `sqrt((K + 4G/3) / rho)`.
    fn c_l(&self) -> f64 {
        ((self.k + 4.0 * self.g / 3.0) / self.rho).sqrt()
    }

    /// Bar speed `sqrt(E / rho)`.
    fn c_0(&self) -> f64 {
        (self.e / self.rho).sqrt()
    }

    /// Love / Rayleigh bar speed of a square section `b x b` at wavelength `lambda`.
    fn c_bar(&self, b: f64, lambda: f64) -> f64 {
        let k = 2.0 * PI / lambda;
        let rg2 = b * b / 6.0;
        self.c_0() / (1.0 + self.nu * self.nu * k * k * rg2).sqrt()
    }
}

/// The smoothing models of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
enum Smooth {
    Tensor,
    ConstantScalar,
    DensityScaled,
}

impl Smooth {
    fn model(self) -> SmoothingModel {
        match self {
            Smooth::Tensor => SmoothingModel::Tensor,
            Smooth::ConstantScalar => SmoothingModel::ConstantScalar,
            Smooth::DensityScaled => SmoothingModel::DensityScaled { eta: ETA },
        }
    }

    fn name(self) -> &'static str {
        match self {
            Smooth::Tensor => "tensor",
            Smooth::ConstantScalar => "constant-scalar",
            Smooth::DensityScaled => "density-scaled",
        }
    }
}

/// One run of the study.
#[derive(Clone, Copy, Debug)]
struct Job {
    geom: Geometry,
    solid: Solid,
    corr: Correction,
    smooth: Smooth,
    /// Particles per wavelength (line, strips) or across the section (bar).
    res: usize,
}

impl Job {
    /// Particles per wavelength along the wave.
    fn ppw(&self) -> usize {
        if self.geom.is_bar() {
            self.res * SLENDERNESS
        } else {
            self.res
        }
    }

    /// Particles across each lateral direction.
    fn across(&self) -> usize {
        match self.geom {
            Geometry::Line => 1,
            Geometry::Strip2 | Geometry::Strip3 => STRIP_WIDTH,
            Geometry::Bar => self.res,
        }
    }
}

/// Key of a convergence series: (geometry, material, correction name, smoothing).
type SeriesKey = (Geometry, Solid, &'static str, Smooth);

fn key(j: &Job) -> SeriesKey {
    (j.geom, j.solid, j.corr.name(), j.smooth)
}

/// The result of one run.
#[derive(Clone, Debug)]
struct Outcome {
    job: Job,
    particles: usize,
    steps: usize,
    dt: f64,
    /// Exact speed (`c_L`, or the corrected bar speed).
    c_exact: f64,
    /// Uncorrected reference (`c_L`, or `c_0` for the bar).
    c_reference: f64,
    /// Measured speed, or why it could not be measured.
    c_measured: Result<f64, String>,
    /// Speed of the linearised discrete scheme (line and strips).
    c_discrete: Option<f64>,
    /// Long-wave limit of the semi-discrete `c / c_L` (line and strips).
    long_wave: Option<f64>,
    /// rms residual of the sinusoid fit relative to the rms amplitude.
    fit_residual: f64,
    /// `|E_end - E_0| / E_0` of kinetic plus internal energy.
    energy_change: f64,
    /// Particle-steps with a correction fallback.
    fallbacks: u64,
    mean_neighbours: f64,
    wall_seconds: f64,
}

impl Outcome {
    /// `|c - c_exact| / c_exact`.
    fn rel_err(&self) -> Option<f64> {
        self.c_measured
            .as_ref()
            .ok()
            .map(|c| (c - self.c_exact).abs() / self.c_exact)
    }

    fn signed_rel_err(&self) -> Option<f64> {
        self.c_measured
            .as_ref()
            .ok()
            .map(|c| (c - self.c_exact) / self.c_exact)
    }

    fn discrete_dev(&self) -> Option<f64> {
        match (&self.c_measured, self.c_discrete) {
            (Ok(c), Some(d)) => Some((c - d).abs() / d),
            _ => None,
        }
    }
}
// ---------------------------------------------------------------------------------------------
// Study
// ---------------------------------------------------------------------------------------------

struct Study {
    runs: Vec<Outcome>,
    /// Run indices of each series, by increasing resolution.
    series: BTreeMap<SeriesKey, Vec<usize>>,
}
fn series_label(k: &SeriesKey) -> String {
    format!("{} {} {} {}", k.0.name(), k.1.name(), k.2, k.3.name())
}
/// A criterion of the verdict.
struct Criterion {
    what: String,
    measured: String,
    required: String,
    ok: bool,
}
impl Check for WaveSpeed {
    fn name(&self) -> &'static str {
        "wave_speed"
    }

    fn description(&self) -> &'static str {
        "Elastic wave speeds: standing longitudinal mode in uniaxial strain (1D, periodic 2D/3D \
         strips) against c_L and in a slender free bar against c_0 with the Rayleigh \
         correction; error against resolution and run time, observed order"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let jobs = plan(ctx.tier);
        // Sequential, so that each run's wall time is not disturbed by the others (the
        // solver is parallel inside).
        let pb = progress::bar(jobs.len() as u64, "wave_speed", ctx.progress);
        let mut runs = Vec::with_capacity(jobs.len());
        for job in &jobs {
            runs.push(run(job));
            pb.inc(1);
        }
        pb.finish_and_clear();
        build_report(ctx.tier, Study::new(runs))
    }
}
#[cfg(test)]
mod tests {
    use super::fit::fit_frequency;
    use super::study::cl_tolerance;
    use super::*;

    #[test]
    fn fit_recovers_a_sampled_sinusoid() {
        let dt = 1e-3;
        let w = 7.3;
        let a: Vec<f64> = (0..900)
            .map(|n| 0.7 * (w * dt * n as f64).cos() - 0.2 * (w * dt * n as f64).sin())
            .collect();
        let (wf, res) = fit_frequency(dt, &a, 8.0).unwrap();
        assert!((wf / w - 1.0).abs() < 1e-8, "{wf}");
        assert!(res < 1e-8, "{res}");
        assert!(fit_frequency(dt, &a, 20.0).is_err());
    }

    #[test]
    fn exact_speeds_of_the_materials() {
        let el = Elastic::of(&Solid::PaperSteel.material());
        assert!((el.k / 466.667e9 - 1.0).abs() < 1e-5);
        assert!((el.c_l() - 8435.4).abs() < 0.5, "{}", el.c_l());
        assert!((el.e / 200e9 - 1.0).abs() < 1e-12);
        assert!((el.nu - 3.0 / 7.0).abs() < 1e-12);
        let cu = Elastic::of(&Solid::Copper.material());
        assert!((cu.e / 117e9 - 1.0).abs() < 1e-12 && (cu.nu - 0.35).abs() < 1e-12);
        // Love's form against the expansion 1 - nu^2 pi^2 b^2 / (3 lambda^2) for a square bar.
        let (b, lambda) = (1.0, 40.0);
        let r = el.c_bar(b, lambda) / el.c_0();
        let expansion = 1.0 - el.nu * el.nu * PI * PI * b * b / (3.0 * lambda * lambda);
        assert!((r - expansion).abs() < 1e-6, "{r} {expansion}");
    }

    #[test]
    fn tolerance_follows_the_resolution() {
        assert_eq!(cl_tolerance(64), CL_TOL_CAP);
        let t = cl_tolerance(256);
        assert!(t < 1e-3 && t > 5e-4, "{t}");
    }
}
