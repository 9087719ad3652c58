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

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::material::{self, Eos, Material, Strength};
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::solver::{EnergyUpdate, Solver, SolverConfig, State};
use sph_core::{Domain, Mat, Particles, SmoothingModel, Vect};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{loglog, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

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
// Frequency fit
// ---------------------------------------------------------------------------------------------

/// Sum of squared residuals of the least-squares fit `a_n ≈ alpha cos(w n dt) + beta sin(w n
/// dt)`.
fn sinusoid_residual(dt: f64, a: &[f64], w: f64) -> f64 {
    let (mut cc, mut cs, mut ss, mut ac, mut as_) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (n, &y) in a.iter().enumerate() {
        let (s, c) = (w * dt * n as f64).sin_cos();
        cc += c * c;
        cs += c * s;
        ss += s * s;
        ac += y * c;
        as_ += y * s;
    }
    let det = cc * ss - cs * cs;
    if det.is_nan() || det <= 0.0 {
        return f64::INFINITY;
    }
    let alpha = (ac * ss - as_ * cs) / det;
    let beta = (as_ * cc - ac * cs) / det;
    a.iter()
        .enumerate()
        .map(|(n, &y)| {
            let (s, c) = (w * dt * n as f64).sin_cos();
            let e = y - alpha * c - beta * s;
            e * e
        })
        .sum()
}

/// The angular frequency of the sinusoid that best fits the samples `a_n = a(n dt)`, searched
/// within ±50 % of `w0`, and the rms residual relative to the rms signal. An error if the
/// best fit is at the edge of the search range.
fn fit_frequency(dt: f64, a: &[f64], w0: f64) -> Result<(f64, f64), String> {
    const N: usize = 1001;
    let (lo, hi) = (0.5 * w0, 1.5 * w0);
    let grid = |i: usize| lo + (hi - lo) * i as f64 / (N - 1) as f64;
    let mut best = (0, f64::INFINITY);
    for i in 0..N {
        let r = sinusoid_residual(dt, a, grid(i));
        if r < best.1 {
            best = (i, r);
        }
    }
    if best.0 == 0 || best.0 == N - 1 {
        return Err(format!(
            "the best-fitting frequency is outside ±50 % of the exact one ({} rad/s)",
            fmt_num(w0)
        ));
    }
    // Golden-section search on the bracket around the best grid point.
    let (mut a0, mut b0) = (grid(best.0 - 1), grid(best.0 + 1));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b0 - g * (b0 - a0);
    let mut x2 = a0 + g * (b0 - a0);
    let mut f1 = sinusoid_residual(dt, a, x1);
    let mut f2 = sinusoid_residual(dt, a, x2);
    for _ in 0..200 {
        if b0 - a0 <= 1e-14 * w0 {
            break;
        }
        if f1 < f2 {
            b0 = x2;
            x2 = x1;
            f2 = f1;
            x1 = b0 - g * (b0 - a0);
            f1 = sinusoid_residual(dt, a, x1);
        } else {
            a0 = x1;
            x1 = x2;
            f1 = f2;
            x2 = a0 + g * (b0 - a0);
            f2 = sinusoid_residual(dt, a, x2);
        }
    }
    let w = 0.5 * (a0 + b0);
    let r = sinusoid_residual(dt, a, w);
    let s2: f64 = a.iter().map(|y| y * y).sum();
    if s2.is_nan() || s2 <= 0.0 || !w.is_finite() {
        return Err("the mode amplitude is zero or not finite".to_owned());
    }
    Ok((w, (r / s2).sqrt()))
}

// ---------------------------------------------------------------------------------------------
// One run
// ---------------------------------------------------------------------------------------------

/// Speed of the linearised discrete scheme for a laterally uniform longitudinal mode on the
/// periodic lattice `x0` (line and strips): `k_eff` from the operator's gradient of
/// `sin(k x)`, `Omega = c k_eff`, `cos(omega dt) = 1 - (Omega dt)^2 / 2`. Also returns the
/// long-wave limit of `k_eff / k` (and so of the semi-discrete `c / c_L`), the moment
/// `sum_j V_j g_ij,x (x_j - x_i)_x` of particle 0: 1 for a linearly consistent gradient.
fn discrete_speed<const D: usize>(
    x0: &[Vect<D>],
    vol: &[f64],
    g0: &[Mat<D>],
    domain: &Domain<D>,
    corr: Correction,
    k: f64,
    c: f64,
    dt: f64,
) -> (Option<f64>, Option<f64>) {
    let op = build_from_tensors(
        x0,
        vol,
        g0,
        domain,
        OperatorConfig {
            correction: corr,
            ..Default::default()
        },
    );
    let f: Vec<f64> = x0.iter().map(|x| (k * x[0]).sin()).collect();
    let mut grad = vec![Vect::<D>::zeros(); x0.len()];
    op.gradient(&f, &mut grad);
    let (mut num, mut den) = (0.0, 0.0);
    for (x, g) in x0.iter().zip(&grad) {
        let cs = (k * x[0]).cos();
        num += g[0] * cs;
        den += cs * cs;
    }
    let k_eff = num / den;
    let omega_semi = c * k_eff;
    let arg = 1.0 - 0.5 * (omega_semi * dt).powi(2);
    let c_disc = (-1.0..=1.0).contains(&arg).then(|| arg.acos() / dt / k);
    let nl = &op.nl;
    let long_wave = (!x0.is_empty()).then(|| {
        (nl.offsets[0]..nl.offsets[1])
            .map(|p| op.gv[p][0] * domain.delta(&x0[0], &x0[nl.j[p] as usize])[0])
            .sum::<f64>()
    });
    (c_disc, long_wave)
}

fn run_job<const D: usize>(job: &Job) -> Outcome {
    let mat = job.solid.material();
    let el = Elastic::of(&mat);
    let ppw = job.ppw();
    let across = job.across();
    let dx = WAVELENGTH / ppw as f64;
    let h = ETA * dx;
    let k = 2.0 * PI / WAVELENGTH;
    let b = across as f64 * dx;
    let c_l = el.c_l();
    let (c_exact, c_reference) = if job.geom.is_bar() {
        (el.c_bar(b, WAVELENGTH), el.c_0())
    } else {
        (c_l, c_l)
    };
    let v0 = STRAIN * c_exact;
    let dt = CFL * h / c_l;
    let period = WAVELENGTH / c_exact;
    let steps = (PERIODS * period / dt).ceil() as usize;

    // Lattice.
    let counts: [usize; 3] = [ppw, across, across];
    let mut domain = Domain::<D>::open();
    domain.periodic[0] = Some((0.0, WAVELENGTH));
    if !job.geom.is_bar() {
        for kk in 1..D {
            domain.periodic[kk] = Some((0.0, counts[kk] as f64 * dx));
        }
    }
    let centre = 0.5 * b;
    let mut p = Particles::<D>::new();
    let total: usize = counts[..D].iter().product();
    let mass = mat.rho0 * dx.powi(D as i32);
    for flat in 0..total {
        let mut x = Vect::<D>::zeros();
        let mut r = flat;
        for kk in 0..D {
            x[kk] = ((r % counts[kk]) as f64 + 0.5) * dx;
            r /= counts[kk];
        }
        let mut v = Vect::<D>::zeros();
        v[0] = v0 * (k * x[0]).sin();
        if job.geom.is_bar() {
            // Poisson lateral velocity of the same mode: v_y = -nu (y - y_c) dv_x/dx.
            let dvx = v0 * k * (k * x[0]).cos();
            for kk in 1..D {
                v[kk] = -el.nu * (x[kk] - centre) * dvx;
            }
        }
        p.push(x, v, mass, mat.rho0, h, 0, 0);
    }
    let n = p.len();
    let x0 = p.x.clone();
    let sin_k: Vec<f64> = x0.iter().map(|x| (k * x[0]).sin()).collect();
    let norm: f64 = sin_k.iter().map(|s| mass * s * s).sum();

    let (c_discrete, long_wave) = if job.geom.is_bar() {
        (None, None)
    } else {
        let vol = vec![dx.powi(D as i32); n];
        discrete_speed::<D>(&x0, &vol, &p.g, &domain, job.corr, k, c_l, dt)
    };

    let config = SolverConfig {
        smoothing: job.smooth.model(),
        operator: OperatorConfig {
            correction: job.corr,
            ..Default::default()
        },
        cfl: CFL,
        fixed_dt: Some(dt),
        energy_update: EnergyUpdate::Compatible,
        viscosity: None,
        resort_every: 0,
        ..Default::default()
    };
    let mut out = Outcome {
        job: *job,
        particles: n,
        steps,
        dt,
        c_exact,
        c_reference,
        c_measured: Err("not run".to_owned()),
        c_discrete,
        long_wave,
        fit_residual: f64::NAN,
        energy_change: f64::NAN,
        fallbacks: 0,
        mean_neighbours: f64::NAN,
        wall_seconds: f64::NAN,
    };
    let amplitude = |s: &Solver<D>| -> f64 {
        let pp = &s.state.particles;
        let mut acc = 0.0;
        for i in 0..pp.len() {
            acc += pp.m[i] * pp.v[i][0] * sin_k[pp.id[i] as usize];
        }
        acc / norm
    };

    let start = Instant::now();
    let state = State::new(p, vec![None; n]);
    let mut solver = match Solver::new(state, vec![mat], domain, config) {
        Ok(s) => s,
        Err(e) => {
            out.c_measured = Err(format!("setup: {e}"));
            return out;
        }
    };
    solver.discard_last_good();
    let d0 = solver.diagnostics();
    out.mean_neighbours = d0.neighbours_mean;
    let mut a = Vec::with_capacity(steps + 1);
    a.push(amplitude(&solver));
    for _ in 0..steps {
        if let Err(e) = solver.step() {
            out.wall_seconds = start.elapsed().as_secs_f64();
            out.c_measured = Err(format!("solver stopped: {e}"));
            return out;
        }
        a.push(amplitude(&solver));
    }
    out.wall_seconds = start.elapsed().as_secs_f64();
    let d1 = solver.diagnostics();
    out.energy_change = EnergyNorm::InitialTotal.rel_err(&d1, &d0);
    out.fallbacks = solver.fallbacks_total;
    match fit_frequency(dt, &a, k * c_exact) {
        Ok((w, res)) => {
            out.c_measured = Ok(w / k);
            out.fit_residual = res;
        }
        Err(e) => out.c_measured = Err(e),
    }
    out
}

fn run(job: &Job) -> Outcome {
    match job.geom.dim() {
        1 => run_job::<1>(job),
        2 => run_job::<2>(job),
        _ => run_job::<3>(job),
    }
}

// ---------------------------------------------------------------------------------------------
// Plan
// ---------------------------------------------------------------------------------------------

fn plan(tier: Tier) -> Vec<Job> {
    use Correction::{Fpm, GradientOnly, None as Plain};
    use Geometry::*;
    use Smooth::*;
    use Solid::*;
    const Q1: &[usize] = &[16, 32, 64];
    const S1: &[usize] = &[16, 32, 64, 128, 256];
    const F1: &[usize] = &[16, 32, 64, 128, 256, 512, 1024];
    // (geometry, material, correction, smoothing, resolutions at quick / standard / full).
    type Row = (Geometry, Solid, Correction, Smooth, [&'static [usize]; 3]);
    let rows: [Row; 21] = [
        (Line, PaperSteel, Fpm, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, Fpm, ConstantScalar, [Q1, S1, F1]),
        (Line, PaperSteel, Fpm, DensityScaled, [Q1, S1, F1]),
        (Line, PaperSteel, GradientOnly, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, GradientOnly, ConstantScalar, [Q1, S1, F1]),
        (Line, PaperSteel, Plain, Tensor, [Q1, S1, F1]),
        (Line, PaperSteel, Plain, ConstantScalar, [Q1, S1, F1]),
        (Line, Copper, Fpm, Tensor, [Q1, S1, F1]),
        (
            Strip2,
            PaperSteel,
            Fpm,
            Tensor,
            [Q1, &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            Fpm,
            ConstantScalar,
            [Q1, &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            GradientOnly,
            Tensor,
            [&[], &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip2,
            PaperSteel,
            Plain,
            Tensor,
            [&[], &[16, 32, 64, 128], &[16, 32, 64, 128, 256]],
        ),
        (
            Strip3,
            PaperSteel,
            Fpm,
            Tensor,
            [&[], &[16, 32, 64], &[16, 32, 64, 128]],
        ),
        (
            Strip3,
            PaperSteel,
            Fpm,
            ConstantScalar,
            [&[], &[16, 32], &[16, 32, 64]],
        ),
        (
            Strip3,
            PaperSteel,
            GradientOnly,
            Tensor,
            [&[], &[16, 32], &[16, 32, 64]],
        ),
        (Strip3, PaperSteel, Plain, Tensor, [&[], &[16, 32], &[16, 32, 64]]),
        (Bar, PaperSteel, Fpm, Tensor, [&[], &[4, 6], &[4, 6, 8, 12]]),
        (Bar, PaperSteel, Fpm, ConstantScalar, [&[], &[4], &[4, 6, 8]]),
        (Bar, PaperSteel, GradientOnly, Tensor, [&[], &[4, 6], &[4, 6, 8]]),
        (Bar, PaperSteel, Plain, Tensor, [&[], &[4], &[4, 6, 8]]),
        (Bar, Copper, Fpm, Tensor, [&[], &[4, 6], &[4, 6, 8]]),
    ];
    let t = match tier {
        Tier::Quick => 0,
        Tier::Standard => 1,
        Tier::Full => 2,
    };
    let mut jobs = Vec::new();
    for (geom, solid, corr, smooth, res) in rows {
        for &r in res[t] {
            jobs.push(Job {
                geom,
                solid,
                corr,
                smooth,
                res: r,
            });
        }
    }
    jobs
}

// ---------------------------------------------------------------------------------------------
// Study
// ---------------------------------------------------------------------------------------------

struct Study {
    runs: Vec<Outcome>,
    /// Run indices of each series, by increasing resolution.
    series: BTreeMap<SeriesKey, Vec<usize>>,
}

impl Study {
    fn new(runs: Vec<Outcome>) -> Self {
        let mut series: BTreeMap<SeriesKey, Vec<usize>> = BTreeMap::new();
        for (i, r) in runs.iter().enumerate() {
            series.entry(key(&r.job)).or_default().push(i);
        }
        for v in series.values_mut() {
            v.sort_by_key(|&i| runs[i].job.res);
        }
        Study { runs, series }
    }

    fn get(&self, k: &SeriesKey) -> &[usize] {
        self.series.get(k).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Observed order between run `b` and the previous (coarser) run `a` of its series.
    fn order_between(&self, a: usize, b: usize) -> Option<f64> {
        let (ra, rb) = (&self.runs[a], &self.runs[b]);
        let (ea, eb) = (ra.rel_err()?, rb.rel_err()?);
        if !(ea > 0.0 && eb > 0.0) {
            return None;
        }
        Some((ea / eb).ln() / (rb.job.ppw() as f64 / ra.job.ppw() as f64).ln())
    }

    /// The finest run of a series and the order between its two finest runs.
    fn finest(&self, k: &SeriesKey) -> Option<(&Outcome, Option<f64>)> {
        let s = self.get(k);
        let last = *s.last()?;
        let order = if s.len() >= 2 {
            self.order_between(s[s.len() - 2], last)
        } else {
            None
        };
        Some((&self.runs[last], order))
    }
}

/// The `c_L` tolerance at `ppw` particles per wavelength.
fn cl_tolerance(ppw: usize) -> f64 {
    let kh = 2.0 * PI * ETA / ppw as f64;
    (CL_TOL_FACTOR * kh * kh / 6.0).min(CL_TOL_CAP)
}

fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), fmt_num)
}

fn opt_cell(x: Option<f64>) -> Cell {
    x.map_or_else(|| Cell::Text(String::new()), Cell::Num)
}

fn series_label(k: &SeriesKey) -> String {
    format!("{} {} {} {}", k.0.name(), k.1.name(), k.2, k.3.name())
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

fn results_table(study: &Study) -> Table {
    let mut t = Table::new(
        "results",
        &[
            "case",
            "dim",
            "material",
            "variant",
            "smoothing",
            "ppw",
            "particles",
            "steps",
            "c_measured",
            "c_exact",
            "rel_err",
            "observed_order",
            "wall_seconds",
            "signed_rel_err",
            "c_reference",
            "c_discrete",
            "rel_dev_from_discrete",
            "across",
            "dt",
            "fit_residual",
            "energy_rel_change",
            "fallbacks",
            "mean_neighbours",
            "long_wave_limit",
        ],
    );
    for idx in study.series.values() {
        for (pos, &i) in idx.iter().enumerate() {
            let r = &study.runs[i];
            let order = if pos == 0 {
                None
            } else {
                study.order_between(idx[pos - 1], i)
            };
            let j = &r.job;
            t.push(vec![
                j.geom.name().into(),
                j.geom.dim().into(),
                j.solid.name().into(),
                j.corr.name().into(),
                j.smooth.name().into(),
                j.ppw().into(),
                r.particles.into(),
                r.steps.into(),
                r.c_measured.clone().into(),
                r.c_exact.into(),
                r.rel_err()
                    .map_or_else(|| Cell::Failed("no measurement".into()), Cell::Num),
                opt_cell(order),
                r.wall_seconds.into(),
                opt_cell(r.signed_rel_err()),
                r.c_reference.into(),
                opt_cell(r.c_discrete),
                opt_cell(r.discrete_dev()),
                j.across().into(),
                r.dt.into(),
                if r.fit_residual.is_finite() {
                    Cell::Num(r.fit_residual)
                } else {
                    Cell::Text(String::new())
                },
                if r.energy_change.is_finite() {
                    Cell::Num(r.energy_change)
                } else {
                    Cell::Text(String::new())
                },
                r.fallbacks.into(),
                if r.mean_neighbours.is_finite() {
                    Cell::Num(r.mean_neighbours)
                } else {
                    Cell::Text(String::new())
                },
                opt_cell(r.long_wave),
            ]);
        }
    }
    t
}

/// Error against particles per wavelength, one curve per series accepted by `pick`, with a
/// slope-2 guide through the first curve's coarsest point.
fn error_plot(study: &Study, title: &str, pick: impl Fn(&SeriesKey) -> bool) -> Result<String, CheckError> {
    let mut series = Vec::new();
    for (k, idx) in &study.series {
        if !pick(k) {
            continue;
        }
        let pts: Vec<(f64, f64)> = idx
            .iter()
            .filter_map(|&i| {
                let r = &study.runs[i];
                r.rel_err().map(|e| (r.job.ppw() as f64, e))
            })
            .collect();
        series.push(Series::new(series_label(k), pts));
    }
    if let Some(first) = series.first() {
        if let (Some(&(x0, y0)), Some(&(x1, _))) = (first.points.first(), first.points.last()) {
            // Offset by a factor 2 below the first curve, so that it stays visible.
            series.push(Series::new(
                "slope -2 (guide)",
                vec![(x0, 0.5 * y0), (x1, 0.5 * y0 * (x0 / x1).powi(2))],
            ));
        }
    }
    Ok(loglog(
        title,
        "particles per wavelength",
        "|c - c_exact| / c_exact",
        &series,
    )?)
}

/// Error against wall seconds, one curve per series accepted by `pick`.
fn work_plot(study: &Study, title: &str, pick: impl Fn(&SeriesKey) -> bool) -> Result<String, CheckError> {
    let series: Vec<Series> = study
        .series
        .iter()
        .filter(|(k, _)| pick(k))
        .map(|(k, idx)| {
            let pts = idx
                .iter()
                .filter_map(|&i| {
                    let r = &study.runs[i];
                    r.rel_err().map(|e| (r.wall_seconds, e))
                })
                .collect();
            Series::new(series_label(k), pts)
        })
        .collect();
    Ok(loglog(
        title,
        "wall seconds (set-up + steps)",
        "|c - c_exact| / c_exact",
        &series,
    )?)
}

/// Largest fit residual of the runs accepted by `pick`.
fn max_residual(study: &Study, pick: impl Fn(&Job) -> bool) -> f64 {
    study
        .runs
        .iter()
        .filter(|r| pick(&r.job) && r.fit_residual.is_finite())
        .map(|r| r.fit_residual)
        .fold(0.0, f64::max)
}

/// Largest difference of the relative errors of two series at equal resolution.
fn pair_series_max(study: &Study, a: SeriesKey, b: SeriesKey) -> Option<f64> {
    let mut m: Option<f64> = None;
    for &i in study.get(&a) {
        let ra = &study.runs[i];
        for &j in study.get(&b) {
            let rb = &study.runs[j];
            if rb.job.res != ra.job.res {
                continue;
            }
            if let (Some(x), Some(y)) = (ra.signed_rel_err(), rb.signed_rel_err()) {
                let d = (x - y).abs();
                m = Some(m.map_or(d, |v: f64| v.max(d)));
            }
        }
    }
    m
}

/// A criterion of the verdict.
struct Criterion {
    what: String,
    measured: String,
    required: String,
    ok: bool,
}

fn build_report(tier: Tier, study: Study) -> Result<CheckReport, CheckError> {
    use Geometry::*;
    use Smooth::*;
    use Solid::*;
    let mut rep = CheckReport::new("wave_speed", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialTotal);
    let fpm = Correction::Fpm.name();
    let go = Correction::GradientOnly.name();
    let plain = Correction::None.name();
    let mut crit: Vec<Criterion> = Vec::new();
    let mut missing: Vec<String> = Vec::new();

    // ---- headline metrics and criteria
    // (metric prefix, series, is a c_L case, order criterion)
    let headlines: [(&str, SeriesKey, bool, bool); 9] = [
        ("cL", (Line, PaperSteel, fpm, Tensor), true, true),
        ("strip2d_cL", (Strip2, PaperSteel, fpm, Tensor), true, true),
        ("strip3d_cL", (Strip3, PaperSteel, fpm, Tensor), true, true),
        ("c0", (Bar, PaperSteel, fpm, Tensor), false, false),
        ("copper_cL", (Line, Copper, fpm, Tensor), true, true),
        ("copper_c0", (Bar, Copper, fpm, Tensor), false, false),
        ("gradient_only_cL", (Line, PaperSteel, go, Tensor), false, false),
        ("none_cL", (Line, PaperSteel, plain, Tensor), false, false),
        ("none_c0", (Bar, PaperSteel, plain, Tensor), false, false),
    ];
    for (prefix, k, cl_case, order_crit) in &headlines {
        if study.get(k).is_empty() {
            continue;
        }
        let Some((r, order)) = study.finest(k) else {
            continue;
        };
        match r.rel_err() {
            Some(e) => {
                rep.metric(format!("{prefix}_rel_err_finest"), e);
            }
            None => missing.push(format!(
                "{}: {}",
                series_label(k),
                r.c_measured.as_ref().err().cloned().unwrap_or_default()
            )),
        }
        if let Some(o) = order {
            rep.metric(format!("{prefix}_observed_order"), o);
        }
        let is_pass_case = *cl_case || (k.0 == Bar && k.2 == fpm);
        if is_pass_case {
            let tol = if *cl_case {
                cl_tolerance(r.job.ppw())
            } else {
                C0_TOL
            };
            let e = r.rel_err();
            crit.push(Criterion {
                what: format!("{} at {} ppw: |c/c_exact - 1|", series_label(k), r.job.ppw()),
                measured: opt_num(e),
                required: format!("< {}", fmt_num(tol)),
                ok: e.is_some_and(|e| e < tol),
            });
        }
        if *order_crit {
            crit.push(Criterion {
                what: format!("{}: observed order (two finest)", series_label(k)),
                measured: opt_num(order),
                required: format!("> {}", fmt_num(MIN_ORDER)),
                ok: order.is_some_and(|o| o > MIN_ORDER),
            });
        }
    }

    // The linearised discrete model, energy, smoothing models and fpm vs gradient-only.
    let disc_max = study
        .runs
        .iter()
        .filter_map(Outcome::discrete_dev)
        .fold(0.0f64, f64::max);
    let disc_count = study.runs.iter().filter(|r| r.discrete_dev().is_some()).count();
    rep.metric("discrete_model_max_rel_dev", disc_max);
    crit.push(Criterion {
        what: format!(
            "line and strips, all variants ({disc_count} runs): |c / c_discrete - 1|, c_discrete \
             from the linearised scheme"
        ),
        measured: fmt_num(disc_max),
        required: format!("< {}", fmt_num(DISCRETE_TOL)),
        ok: disc_count > 0 && disc_max < DISCRETE_TOL,
    });
    let energy_max = study
        .runs
        .iter()
        .map(|r| r.energy_change)
        .filter(|e| e.is_finite())
        .fold(0.0f64, f64::max);
    rep.metric("energy_rel_change_max", energy_max);
    crit.push(Criterion {
        what: "every run: |E_end / E_0 - 1| (kinetic + internal)".into(),
        measured: fmt_num(energy_max),
        required: format!("< {}", fmt_num(ENERGY_TOL)),
        ok: energy_max < ENERGY_TOL,
    });
    let fallbacks: u64 = study.runs.iter().map(|r| r.fallbacks).sum();
    rep.metric("fallbacks_total", fallbacks as f64);
    let failed: Vec<&Outcome> = study.runs.iter().filter(|r| r.c_measured.is_err()).collect();
    crit.push(Criterion {
        what: "every run measured (no solver stop, fit inside ±50 %)".into(),
        measured: format!("{} of {} failed", failed.len(), study.runs.len()),
        required: "0 failed".into(),
        ok: failed.is_empty(),
    });
    for r in &failed {
        rep.warn(format!(
            "{} at res {}: {}",
            series_label(&key(&r.job)),
            r.job.res,
            r.c_measured.as_ref().err().cloned().unwrap_or_default()
        ));
    }
    for m in &missing {
        rep.warn(format!(
            "headline series without a measurement at its finest resolution: {m}"
        ));
    }

    // Pairwise comparisons: tensor vs constant scalar, fpm vs gradient-only (same geometry,
    // material, resolution).
    let find = |g: Geometry, s: Solid, c: &str, sm: Smooth, res: usize| {
        study.runs.iter().find(|r| {
            r.job.geom == g
                && r.job.solid == s
                && r.job.corr.name() == c
                && r.job.smooth == sm
                && r.job.res == res
        })
    };
    let pair_max = |a: (&str, Smooth), b: (&str, Smooth), geoms: &[Geometry]| -> Option<f64> {
        let mut m: Option<f64> = None;
        for r in &study.runs {
            if !geoms.contains(&r.job.geom) || r.job.corr.name() != a.0 || r.job.smooth != a.1 {
                continue;
            }
            if let Some(o) = find(r.job.geom, r.job.solid, b.0, b.1, r.job.res) {
                if let (Ok(x), Ok(y)) = (&r.c_measured, &o.c_measured) {
                    let d = (x - y).abs() / r.c_exact;
                    m = Some(m.map_or(d, |v: f64| v.max(d)));
                }
            }
        }
        m
    };
    let all_geoms = [Line, Strip2, Strip3, Bar];
    let lattice_geoms = [Line, Strip2, Strip3];
    let tensor_vs_scalar = pair_max((fpm, Tensor), (fpm, ConstantScalar), &all_geoms);
    let density_vs_scalar = pair_max((fpm, DensityScaled), (fpm, ConstantScalar), &all_geoms);
    let fpm_vs_go_lattice = pair_max((fpm, Tensor), (go, Tensor), &lattice_geoms);
    let fpm_vs_go_bar = pair_max((fpm, Tensor), (go, Tensor), &[Bar]);
    if let Some(v) = tensor_vs_scalar {
        rep.metric("tensor_vs_constant_max_rel_diff", v);
    }
    if let Some(v) = fpm_vs_go_lattice {
        rep.metric("fpm_vs_gradient_only_lattice_max_rel_diff", v);
    }
    if let Some(v) = fpm_vs_go_bar {
        rep.metric("fpm_vs_gradient_only_bar_max_rel_diff", v);
    }

    let pass = crit.iter().all(|c| c.ok);
    let m = |k: &str| rep.metrics.get(k).copied();
    let mut verdict = format!(
        "1D paper steel (fpm, tensor) c_L error {} at {} ppw, observed order {}",
        opt_num(m("cL_rel_err_finest")),
        study
            .finest(&(Line, PaperSteel, fpm, Tensor))
            .map_or(0, |(r, _)| r.job.ppw()),
        opt_num(m("cL_observed_order"))
    );
    let _ = write!(verdict, "; 2D strip {}", opt_num(m("strip2d_cL_rel_err_finest")));
    if m("strip3d_cL_rel_err_finest").is_some() {
        let _ = write!(verdict, ", 3D strip {}", opt_num(m("strip3d_cL_rel_err_finest")));
    }
    if m("c0_rel_err_finest").is_some() {
        let _ = write!(
            verdict,
            "; 3D bar c_0 (Rayleigh-corrected) error {}",
            opt_num(m("c0_rel_err_finest"))
        );
    }
    let _ = write!(
        verdict,
        "; copper c_L {}; measured vs linearised discrete scheme {}; {} of {} criteria met",
        opt_num(m("copper_cL_rel_err_finest")),
        fmt_num(disc_max),
        crit.iter().filter(|c| c.ok).count(),
        crit.len()
    );
    rep.verdict(pass, verdict);

    // ---- markdown
    let mut md = String::new();
    let _ = writeln!(md, "## Method\n");
    let _ = writeln!(
        md,
        "One standing longitudinal mode, one wavelength `lambda = {} m` in a domain periodic \
         along the wave, from a stress-free state with `v_x = V0 sin(k x)` and strain amplitude \
         `{}` (`V0 = strain * c_exact`; linear EOS, elastic strength, no viscosity). The mode \
         amplitude `a(t) = sum m v_x sin(k X) / sum m sin^2(k X)` is recorded every step for one \
         period and fitted by `alpha cos(omega t) + beta sin(omega t)` (least squares; `omega` \
         by a scan of ±50 % around the exact value and golden-section refinement); the measured \
         speed is `c = omega / k`. The error `|c - c_exact| / c_exact` against the dispersion-free \
         continuum speed is the scheme's phase-speed (dispersion) error at `k dx = 2 pi / ppw`, \
         spatial and temporal together. Why a single mode and not a pulse: a pulse is a sum of \
         wavelengths, each with its own discrete speed, and its arrival time depends on the \
         criterion chosen; a single periodic mode has one exact speed and, on a periodic \
         lattice, is an eigenvector of the linearised discrete system, so the fit is exact up \
         to the (strain-sized) nonlinearity.",
        fmt_num(WAVELENGTH),
        fmt_num(STRAIN)
    );
    let _ = writeln!(
        md,
        "\nCases: `uniaxial-1d` (a line of `ppw` particles); `uniaxial-strip-2d` and \
         `uniaxial-strip-3d` (`ppw x {w}` and `ppw x {w} x {w}` particles, periodic in every \
         direction, so that the lateral strain vanishes: uniaxial strain, plane strain in 2D), \
         all against `c_L = sqrt((K + 4G/3) / rho)`; `bar-3d` (square section `b x b` of `n` x \
         `n` particles with free lateral surfaces, periodic along the axis, `lambda = {s} b`, so \
         `ppw = {s} n`), against the bar speed with Rayleigh's lateral-inertia correction in \
         Love's form, `c = c_0 / sqrt(1 + nu^2 k^2 r_g^2)`, `c_0 = sqrt(E / rho)`, `r_g^2 = J / A \
         = b^2 / 6` for the square section (`c / c_0 ≈ 1 - nu^2 pi^2 b^2 / (3 lambda^2)`; for a \
         round bar of radius `a`, `r_g^2 = a^2 / 2` gives `1 - nu^2 pi^2 (a / lambda)^2`); the \
         neglected Pochhammer-Chree terms are `O((k r_g)^4)`, below 1e-4 here. In the bar the \
         initial velocity carries the lateral Poisson motion of the same mode, `v_y = -nu (y - \
         y_c) dv_x/dx` (likewise `z`), so that the higher (radial) branches are barely excited.",
        w = STRIP_WIDTH,
        s = SLENDERNESS
    );
    let _ = writeln!(
        md,
        "\nLattice: regular, `dx = lambda / ppw`, `h = {ETA} dx`, particle mass `rho0 dx^D`. \
         Time step fixed, `dt = {CFL} h / c_L` (scaled with `dx`, so the temporal error \
         converges with the spatial one), kick-drift-kick with the compatible energy update. \
         Variants: corrections `fpm`, `gradient-only`, `none`; smoothing `tensor` (eq. 18), \
         `constant-scalar`, and in 1D also `density-scaled`."
    );
    let _ = writeln!(
        md,
        "\n**Linearised discrete model (line and strips).** `k_eff = sum_i (grad sin(k x))_i,x \
         cos(k x_i) / sum_i cos^2(k x_i)` from the corrected operator built on the initial \
         lattice; the force is the adjoint of the same gradient, so the semi-discrete frequency \
         is `Omega = c_L k_eff`, and kick-drift-kick with a fixed step gives `cos(omega dt) = 1 - \
         (Omega dt)^2 / 2`; `c_discrete = omega / k`. The measured speed must match it to {}: \
         this checks the solver's step against the scheme it implements, at every resolution.",
        fmt_num(DISCRETE_TOL)
    );

    // Materials.
    let _ = writeln!(md, "\n## Materials and exact speeds\n");
    let mut rows = Vec::new();
    for s in [PaperSteel, Copper] {
        let el = Elastic::of(&s.material());
        let b = WAVELENGTH / SLENDERNESS as f64;
        rows.push(vec![
            s.name().to_owned(),
            fmt_num(el.rho),
            fmt_num(el.k / 1e9),
            fmt_num(el.g / 1e9),
            fmt_num(el.e / 1e9),
            fmt_num(el.nu),
            fmt_num(el.c_l()),
            fmt_num(el.c_0()),
            fmt_num(el.c_bar(b, WAVELENGTH)),
            fmt_num(el.c_bar(b, WAVELENGTH) / el.c_0() - 1.0),
        ]);
    }
    md.push_str(&md_table(
        &[
            "material",
            "rho (kg/m^3)",
            "K (GPa)",
            "G (GPa)",
            "E (GPa)",
            "nu",
            "c_L (m/s)",
            "c_0 (m/s)",
            "bar c, lambda = 10 b (m/s)",
            "Rayleigh correction",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nThe paper's steel uses the paper's moduli (`E = 200 GPa`, `G = 70 GPa`, so `K = 466.7 \
         GPa`, `nu = 0.43`; METHOD.md §8.6, §13) with the linear EOS; copper is the Taylor-benchmark \
         copper (`E = 117 GPa`, `nu = 0.35`) made purely elastic."
    );

    // Pass criteria.
    let _ = writeln!(md, "\n## Pass criteria\n");
    let _ = writeln!(
        md,
        "Tolerances, fixed before running: for `c_L` (fpm, every uniaxial case) at the finest \
         resolution, `min({}, {} (k h)^2 / 6)`: `(k h)^2 / 6` is the leading phase-speed error \
         of a centred second-order difference over the smoothing length `h`, the factor {} a \
         margin for the stencil's own constant (at 64 ppw this is the {} cap, at 256 ppw {}). \
         For the bar (fpm) {}: besides the axial dispersion, the free-surface layer of width `h` \
         is a fraction `h / b = {} / n` of the section, and `(h / b)^2` is 2.6 % at `n = 8`. \
         Observed order between the two finest resolutions > {} for the fpm / tensor \
         uniaxial series (1D, strips, copper): on a periodic lattice the stencil is symmetric, \
         so the error expansion is even in `k dx` and the scheme is second order in this \
         measure. The bar's order is reported, not judged (its surfaces break the symmetry). The linearised-model deviation < {} (nonlinear effects are of the order of \
         the strain, {}). Energy change over a run < {} (the compatible update conserves to \
         round-off). `gradient-only` and `none` are reported, not judged.\n",
        fmt_num(CL_TOL_CAP),
        fmt_num(CL_TOL_FACTOR),
        fmt_num(CL_TOL_FACTOR),
        fmt_num(CL_TOL_CAP),
        fmt_num(cl_tolerance(256)),
        fmt_num(C0_TOL),
        fmt_num(ETA),
        fmt_num(MIN_ORDER),
        fmt_num(DISCRETE_TOL),
        fmt_num(STRAIN),
        fmt_num(ENERGY_TOL)
    );
    let rows: Vec<Vec<String>> = crit
        .iter()
        .map(|c| {
            vec![
                c.what.clone(),
                c.measured.clone(),
                c.required.clone(),
                if c.ok { "yes".into() } else { "**no**".into() },
            ]
        })
        .collect();
    md.push_str(&md_table(&["criterion", "measured", "required", "met"], &rows));

    // Convergence per series.
    let _ = writeln!(md, "\n## Convergence\n");
    let _ = writeln!(
        md,
        "Per series: `|c - c_exact| / c_exact` at each resolution (particles per wavelength), \
         the observed order between successive resolutions `p = ln(e_coarse / e_fine) / \
         ln(ppw_fine / ppw_coarse)`, the sign of the error at the finest resolution, the \
         deviation from the linearised discrete model and the wall time at the finest \
         resolution. Every run is in [results.csv](results.csv).\n"
    );
    let mut rows = Vec::new();
    for (k, idx) in &study.series {
        let errs: Vec<String> = idx
            .iter()
            .map(|&i| {
                format!(
                    "{}: {}",
                    study.runs[i].job.ppw(),
                    opt_num(study.runs[i].rel_err())
                )
            })
            .collect();
        let orders: Vec<String> = idx
            .windows(2)
            .map(|w| opt_num(study.order_between(w[0], w[1])))
            .collect();
        let last = &study.runs[*idx.last().unwrap_or(&0)];
        rows.push(vec![
            k.0.name().to_owned(),
            k.1.name().to_owned(),
            k.2.to_owned(),
            k.3.name().to_owned(),
            errs.join(", "),
            orders.join(", "),
            last.signed_rel_err().map_or("-".to_owned(), |e| {
                if e < 0.0 {
                    "slow".into()
                } else {
                    "fast".into()
                }
            }),
            opt_num(last.discrete_dev()),
            fmt_num(last.wall_seconds),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "material",
            "correction",
            "smoothing",
            "ppw: error",
            "orders",
            "finest: sign",
            "finest: vs discrete model",
            "finest: wall s",
        ],
        &rows,
    ));

    // Observations.
    let _ = writeln!(md, "\n## Observations\n");
    let obs_line = |md: &mut String, s: String| {
        let _ = writeln!(md, "- {s}");
    };
    if let Some((r, o)) = study.finest(&(Line, PaperSteel, fpm, Tensor)) {
        obs_line(
            &mut md,
            format!(
                "1D, fpm: error {} at {} ppw ({}), observed order {}. The linearised model \
                 predicts the same speed to {} in every line and strip run, so the error is the \
                 scheme's own dispersion, not a defect of the step.",
                opt_num(r.rel_err()),
                r.job.ppw(),
                r.signed_rel_err()
                    .map_or("-", |e| if e < 0.0 { "too slow" } else { "too fast" }),
                opt_num(o),
                fmt_num(disc_max)
            ),
        );
    }
    if let Some((r, o)) = study.finest(&(Line, PaperSteel, plain, Tensor)) {
        let mut limits = Vec::new();
        for g in [Line, Strip2, Strip3] {
            if let Some((x, _)) = study.finest(&(g, PaperSteel, plain, Tensor)) {
                limits.push(format!("{} {}", g.name(), opt_num(x.long_wave.map(|m| m - 1.0))));
            }
        }
        obs_line(
            &mut md,
            format!(
                "Plain SPH (`none`) does not converge to `c_L`: 1D error {} at {} ppw, order {}. \
                 The uncorrected gradient of a linear field on the lattice is not exact \
                 (`sum_j V_j (x_j - x_i) grad W_ij != I`), so the long-wave limit of the \
                 semi-discrete speed is `c_L` times that moment, and `c / c_L - 1` tends to: {}; the \
                 measured speeds approach that limit as the dispersion (which makes waves slow) \
                 shrinks; where the error changes sign on the way (2D) the observed orders mean \
                 nothing. The corrected variants have the moment 1 exactly.",
                opt_num(r.rel_err()),
                r.job.ppw(),
                opt_num(o),
                limits.join(", ")
            ),
        );
    }
    let copper_vs_steel = pair_series_max(
        &study,
        (Line, PaperSteel, fpm, Tensor),
        (Line, Copper, fpm, Tensor),
    );
    if let Some(v) = copper_vs_steel {
        obs_line(
            &mut md,
            format!(
                "In uniaxial strain the relative error does not depend on the material (copper \
                 against paper steel at equal ppw: largest difference of the relative errors {}): \
                 with `dt = CFL h / c_L` the linear discrete system in the units `dx` and `dx / \
                 c_L` is the same for every material. Only the bar, through `nu`, tells the \
                 materials apart.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = fpm_vs_go_lattice {
        obs_line(
            &mut md,
            format!(
                "On the periodic lattices `fpm` and `gradient-only` give the same speed (largest \
                 difference {} of c): with every neighbourhood symmetric the off-diagonal blocks \
                 of `A_i` vanish and the two corrections have the same gradient weights.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = fpm_vs_go_bar {
        obs_line(
            &mut md,
            format!(
                "In the bar, with free surfaces, `fpm` and `gradient-only` differ by up to {} of \
                 c.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = tensor_vs_scalar {
        let extra = density_vs_scalar
            .map(|d| format!(" (density-scaled against constant: {})", fmt_num(d)))
            .unwrap_or_default();
        obs_line(
            &mut md,
            format!(
                "Tensor and constant scalar smoothing give the same speed to {}{extra}: at a \
                 strain of {} the kernels change by O(strain), so the smoothing model cannot \
                 matter in the linear regime; its effect belongs to large deformations.",
                fmt_num(v),
                fmt_num(STRAIN)
            ),
        );
    }
    if let Some((r, o)) = study.finest(&(Bar, PaperSteel, fpm, Tensor)) {
        obs_line(
            &mut md,
            format!(
                "Bar (fpm, tensor): error against the Rayleigh-corrected speed {} at {} across \
                 ({} ppw, {}), order {}; the correction itself is {} of c_0. The error is of the \
                 size of the uniaxial-strain dispersion error at a similar resolution (1D at 64 \
                 ppw: {}): the free surfaces add little, and the a-priori surface-layer allowance \
                 of the {} tolerance is not used. The fit residual of the fpm bar runs is at most \
                 {} of the amplitude (the higher branches are slightly excited; the line and \
                 strips fit to {}).",
                opt_num(r.rel_err()),
                r.job.res,
                r.job.ppw(),
                r.signed_rel_err()
                    .map_or("-", |e| if e < 0.0 { "too slow" } else { "too fast" }),
                opt_num(o),
                fmt_num(r.c_exact / r.c_reference - 1.0),
                opt_num(find(Line, PaperSteel, fpm, Tensor, 64).and_then(Outcome::rel_err)),
                fmt_num(C0_TOL),
                fmt_num(max_residual(&study, |j| j.geom == Bar && j.corr == Correction::Fpm)),
                fmt_num(max_residual(&study, |j| j.geom != Bar)),
            ),
        );
    }
    if let Some((r, _)) = study.finest(&(Bar, PaperSteel, plain, Tensor)) {
        obs_line(
            &mut md,
            format!(
                "Bar with plain SPH (`none`): error {} at {} across: the uncorrected gradient is \
                 O(1) wrong at the free surfaces.",
                opt_num(r.rel_err()),
                r.job.res
            ),
        );
    }
    obs_line(
        &mut md,
        format!(
            "Energy: largest relative change of kinetic plus internal energy over a run {}; \
             correction fallbacks {}.",
            fmt_num(energy_max),
            fallbacks
        ),
    );
    let total_wall: f64 = study
        .runs
        .iter()
        .map(|r| r.wall_seconds)
        .filter(|t| t.is_finite())
        .sum();
    let _ = writeln!(
        md,
        "\n{} runs, {} s of solver time in total (set-up and steps, on the machine's rayon pool).",
        study.runs.len(),
        fmt_num(total_wall)
    );
    rep.md(md);

    // ---- tables and plots
    rep.table(results_table(&study));
    // Plots: error against resolution and against wall time, per group of series (at most
    // nine series each, so that colours do not repeat).
    type Pick = fn(&SeriesKey) -> bool;
    let groups: [(&str, &str, Pick); 4] = [
        (
            "1d",
            "1D uniaxial strain, every variant (fpm and gradient-only coincide, as do the smoothing models)",
            |k| k.0 == Line,
        ),
        ("cases", "fpm, tensor smoothing: every case and material", |k| {
            k.2 == Correction::Fpm.name() && k.3 == Tensor
        }),
        ("strips", "2D/3D uniaxial-strain strips, every variant", |k| {
            k.0 == Strip2 || k.0 == Strip3
        }),
        ("bar", "3D bar with free surfaces, every variant", |k| k.0 == Bar),
    ];
    for (tag, title, pick) in groups {
        if !study.series.keys().any(pick) {
            continue;
        }
        rep.plot(format!("error_vs_ppw_{tag}"), error_plot(&study, title, pick)?);
        rep.plot(
            format!("error_vs_wall_{tag}"),
            work_plot(&study, &format!("Work-precision: {title}"), pick)?,
        );
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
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
