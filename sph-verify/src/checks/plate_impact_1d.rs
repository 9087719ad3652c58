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

use std::fmt::Write as _;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::material::{self, Eos, Material, Strength};
use sph_core::operator::{Correction, OperatorConfig};
use sph_core::solver::{EnergyUpdate, Solver, SolverConfig, State, Viscosity};
use sph_core::{Domain, Particles, SmoothingModel, Vect};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::exact::{
    derivation_markdown, solve_symmetric_impact, ExactEos, PlateImpactSolution, PlateMaterial, Regime,
    State as ExactState, Wave,
};
use crate::plot::{linear, loglog, panels, Series};
use crate::progress;
use crate::report::{fmt_num, fmt_seconds, md_table};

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

/// `P_x = p - s_xx` of particle `i` at the last force evaluation (viscous pressure excluded).
fn longitudinal_stress(solver: &Solver<1>, i: usize) -> f64 {
    let sxx = solver.state.deviatoric_stress().map_or(0.0, |s| s[i][(0, 0)]);
    solver.pressure()[i] - sxx
}

impl Profile {
    fn of(solver: &Solver<1>, speed: f64) -> Self {
        let p = &solver.state.particles;
        let mut idx: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 1).collect();
        idx.sort_by(|&a, &b| p.x[a][0].total_cmp(&p.x[b][0]));
        let mut out = Profile::default();
        for i in idx {
            out.x.push(p.x[i][0]);
            out.stress.push(longitudinal_stress(solver, i));
            out.rho.push(p.rho[i]);
            out.u.push(0.5 * speed + p.v[i][0]);
            out.sxx
                .push(solver.state.deviatoric_stress().map_or(0.0, |s| s[i][(0, 0)]));
        }
        out
    }

    /// The leading crossing of `level`: scanning inward from the rear surface, the first
    /// interval where the stress rises through `level`.
    fn leading_crossing(&self, level: f64) -> Option<f64> {
        let n = self.x.len();
        let k = (0..n).rev().find(|&k| self.stress[k] >= level)?;
        if k + 1 >= n {
            return None;
        }
        Some(interp(
            self.x[k],
            self.stress[k],
            self.x[k + 1],
            self.stress[k + 1],
            level,
        ))
    }

    /// Scanning outward from the first particle at or beyond `x_start` (which must be at or
    /// above `level`), the first interval where the stress falls through `level`.
    fn crossing_outward_from(&self, x_start: f64, level: f64) -> Option<f64> {
        let n = self.x.len();
        let k0 = self.x.iter().position(|&x| x >= x_start)?;
        if self.stress[k0] < level {
            return None;
        }
        let k = (k0..n).find(|&k| self.stress[k] < level)?;
        Some(interp(
            self.x[k - 1],
            self.stress[k - 1],
            self.x[k],
            self.stress[k],
            level,
        ))
    }

    /// The largest `|u_k - (u_(k-1) + u_(k+1))/2|` over the particles with `x <= hi`: the
    /// amplitude of an odd-even (Nyquist) velocity pattern, zero on a linear profile.
    fn odd_even_velocity(&self, hi: f64) -> f64 {
        (1..self.x.len().saturating_sub(1))
            .filter(|&k| self.x[k] <= hi)
            .map(|k| (self.u[k] - 0.5 * (self.u[k - 1] + self.u[k + 1])).abs())
            .fold(0.0, f64::max)
    }

    fn plateau(&self, lo: f64, hi: f64) -> Option<Plateau> {
        let mut p = Plateau::default();
        for k in 0..self.x.len() {
            if self.x[k] >= lo && self.x[k] <= hi {
                p.stress += self.stress[k];
                p.density += self.rho[k];
                p.velocity += self.u[k];
                p.sxx += self.sxx.get(k).copied().unwrap_or(0.0);
                p.count += 1;
            }
        }
        if p.count == 0 {
            return None;
        }
        let c = p.count as f64;
        p.stress /= c;
        p.density /= c;
        p.velocity /= c;
        p.sxx /= c;
        Some(p)
    }
}

fn interp(xa: f64, pa: f64, xb: f64, pb: f64, level: f64) -> f64 {
    if pb == pa {
        0.5 * (xa + xb)
    } else {
        xa + (level - pa) * (xb - xa) / (pb - pa)
    }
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

fn max_abs(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a?.abs().max(b?.abs()))
}

impl Errors {
    fn plateau_stress(&self) -> Option<f64> {
        max_abs(self.hel_stress, self.final_stress)
    }
    fn plateau_density(&self) -> Option<f64> {
        max_abs(self.hel_density, self.final_density)
    }
    fn plateau_velocity(&self) -> Option<f64> {
        max_abs(self.hel_velocity, self.final_velocity)
    }

    /// The headline quantities (absolute values) with their metric names.
    fn headline(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("precursor_speed_rel_err", self.precursor_speed.map(f64::abs)),
            ("plastic_wave_speed_rel_err", self.plastic_speed.map(f64::abs)),
            ("plateau_stress_rel_err", self.plateau_stress()),
            ("plateau_density_rel_err", self.plateau_density()),
            ("plateau_velocity_rel_err", self.plateau_velocity()),
        ]
    }

    /// Every quantity (signed), with its name: speeds, then the final plateau, then the HEL
    /// plateau.
    fn all(&self) -> [(&'static str, Option<f64>); 8] {
        [
            ("precursor_speed", self.precursor_speed),
            ("plastic_wave_speed", self.plastic_speed),
            ("final_stress", self.final_stress),
            ("final_density", self.final_density),
            ("final_velocity", self.final_velocity),
            ("hel_stress", self.hel_stress),
            ("hel_density", self.hel_density),
            ("hel_velocity", self.hel_velocity),
        ]
    }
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

impl Exact {
    fn of(case: &Case) -> Result<Self, CheckError> {
        let mat = case.eos.material();
        let pm = exact_material(&mat).map_err(CheckError::Setup)?;
        let sol = solve_symmetric_impact(&pm, case.speed).map_err(|e| CheckError::Setup(e.to_string()))?;
        if sol.regime != Regime::TwoWave {
            return Err(CheckError::Setup(format!(
                "{}: expected the two-wave regime, the exact solution is {:?}",
                case.label(),
                sol.regime
            )));
        }
        Ok(Exact { sol, mat })
    }

    fn precursor(&self) -> &Wave {
        &self.sol.waves[0]
    }

    fn plastic(&self) -> &Wave {
        &self.sol.waves[1]
    }

    /// Measurement times.
    fn times(&self) -> [f64; 2] {
        let t_rear = PLATE_THICKNESS / self.precursor().speed;
        [T_FRACTIONS[0] * t_rear, T_FRACTIONS[1] * t_rear]
    }

    /// Plateau windows at time `t`: (HEL, final).
    fn windows(&self, t: f64) -> ((f64, f64), (f64, f64)) {
        let x_pre = self.precursor().xi * t;
        let x_pl = self.plastic().xi * t;
        let w = x_pre - x_pl;
        ((x_pl + 0.25 * w, x_pre - 0.25 * w), (0.25 * x_pl, 0.75 * x_pl))
    }

    /// Crossing levels: precursor, plastic wave.
    fn levels(&self) -> (f64, f64) {
        let hel = self.precursor().behind.longitudinal_stress;
        let fin = self.plastic().behind.longitudinal_stress;
        (0.5 * hel, 0.5 * (hel + fin))
    }

    /// Exact width of the HEL plateau at `t2` (m).
    fn hel_width(&self) -> f64 {
        (self.precursor().xi - self.plastic().xi) * self.times()[1]
    }
}

fn run_job(job: &Job, exact: &Exact) -> Outcome {
    let mat = exact.mat.clone();
    let n = job.n;
    let dx = PLATE_THICKNESS / n as f64;
    let h = job.variant.eta * dx;
    let speed = job.case.speed;
    let mut p = Particles::<1>::new();
    for body in 0..2u32 {
        for k in 0..n {
            let (x, v) = if body == 0 {
                (-PLATE_THICKNESS + (k as f64 + 0.5) * dx, 0.5 * speed)
            } else {
                ((k as f64 + 0.5) * dx, -0.5 * speed)
            };
            p.push(
                Vect::<1>::new(x),
                Vect::<1>::new(v),
                mat.rho0 * dx,
                mat.rho0,
                h,
                body,
                0,
            );
        }
    }
    let np = p.len();
    let config = SolverConfig {
        smoothing: job.variant.smoothing,
        operator: OperatorConfig {
            correction: Correction::Fpm,
            ..Default::default()
        },
        cfl: CFL,
        fixed_dt: None,
        energy_update: EnergyUpdate::Compatible,
        viscosity: job.variant.viscosity,
        hourglass: job.variant.hourglass,
        ..Default::default()
    };
    let mut out = Outcome {
        job: *job,
        dx,
        particles: np,
        steps: 0,
        wall_seconds: 0.0,
        pre_x: [None; 2],
        pl_x: [None; 2],
        pre_speed: None,
        pl_speed: None,
        hel: None,
        fin: None,
        err: Errors::default(),
        hel_width_dx: exact.hel_width() / dx,
        energy_err: f64::NAN,
        momentum_err: f64::NAN,
        symmetry_err: f64::NAN,
        odd_even_velocity: f64::NAN,
        fallbacks_total: 0,
        profile: Profile::default(),
        error: None,
    };
    let start = Instant::now();
    let mut solver = match Solver::new(State::new(p, vec![None; np]), vec![mat], Domain::open(), config) {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(format!("setup: {e}"));
            return out;
        }
    };
    solver.discard_last_good();
    let d0 = solver.diagnostics();
    let times = exact.times();
    let (pre_level, pl_level) = exact.levels();
    let mut last = Profile::default();
    for (k, &t) in times.iter().enumerate() {
        if let Err(e) = solver.advance_to(t, |_| {}) {
            out.error = Some(format!("solver: {e}"));
            out.wall_seconds = start.elapsed().as_secs_f64();
            out.steps = solver.state.step;
            return out;
        }
        let prof = Profile::of(&solver, speed);
        out.pre_x[k] = prof.leading_crossing(pre_level);
        out.pl_x[k] = prof.crossing_outward_from(0.5 * exact.plastic().xi * t, pl_level);
        last = prof;
    }
    out.wall_seconds = start.elapsed().as_secs_f64();
    out.steps = solver.state.step;
    out.fallbacks_total = solver.fallbacks_total;
    let d = solver.diagnostics();
    out.energy_err = EnergyNorm::InitialKinetic.rel_err(&d, &d0);
    let p0: f64 = solver.state.particles.m.iter().map(|m| m * 0.5 * speed).sum();
    out.momentum_err = d.momentum[0].abs() / p0;
    out.symmetry_err = symmetry_error(&solver, exact.plastic().behind.longitudinal_stress);

    let dt = times[1] - times[0];
    let half = 0.5 * speed;
    let speed_of = |x: [Option<f64>; 2]| Some((x[1]? - x[0]?) / dt + half);
    out.pre_speed = speed_of(out.pre_x);
    out.pl_speed = speed_of(out.pl_x);
    let (w_hel, w_fin) = exact.windows(times[1]);
    out.hel = last.plateau(w_hel.0, w_hel.1);
    out.fin = last.plateau(w_fin.0, w_fin.1);
    out.odd_even_velocity = last.odd_even_velocity(w_fin.1) / half;

    let (pre, pl) = (exact.precursor(), exact.plastic());
    let rho0 = exact.mat.rho0;
    let rel = |m: Option<f64>, e: f64, scale: f64| m.map(|m| (m - e) / scale);
    let (h_ex, f_ex) = (&pre.behind, &pl.behind);
    out.err = Errors {
        precursor_speed: rel(out.pre_speed, pre.speed, pre.speed),
        plastic_speed: rel(out.pl_speed, pl.speed, pl.speed),
        hel_stress: rel(
            out.hel.map(|p| p.stress),
            h_ex.longitudinal_stress,
            h_ex.longitudinal_stress,
        ),
        final_stress: rel(
            out.fin.map(|p| p.stress),
            f_ex.longitudinal_stress,
            f_ex.longitudinal_stress,
        ),
        hel_density: rel(out.hel.map(|p| p.density), h_ex.density, h_ex.density - rho0),
        final_density: rel(out.fin.map(|p| p.density), f_ex.density, f_ex.density - rho0),
        hel_velocity: rel(
            out.hel.map(|p| p.velocity),
            h_ex.particle_velocity,
            h_ex.particle_velocity,
        ),
        final_velocity: rel(
            out.fin.map(|p| p.velocity),
            f_ex.particle_velocity,
            f_ex.particle_velocity,
        ),
    };
    out.profile = last;
    out
}

/// Largest `|P_x(x) - P_x(-x)|` over mirror pairs (the `k`-th particle from the interface in
/// each plate), relative to `scale`.
fn symmetry_error(solver: &Solver<1>, scale: f64) -> f64 {
    let p = &solver.state.particles;
    let mut left: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 0).collect();
    let mut right: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 1).collect();
    left.sort_by(|&a, &b| p.x[b][0].total_cmp(&p.x[a][0]));
    right.sort_by(|&a, &b| p.x[a][0].total_cmp(&p.x[b][0]));
    left.iter()
        .zip(&right)
        .map(|(&a, &b)| (longitudinal_stress(solver, a) - longitudinal_stress(solver, b)).abs())
        .fold(0.0, f64::max)
        / scale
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

fn plan(tier: Tier, cases: &[Case]) -> Plan {
    let b = Variant::BASELINE;
    let variants = vec![
        Variant {
            smoothing: SmoothingModel::Tensor,
            ..b
        },
        Variant {
            viscosity: Some(Viscosity {
                linear: 0.5,
                quadratic: 1.0,
            }),
            ..b
        },
        Variant {
            viscosity: Some(Viscosity {
                linear: 0.0,
                quadratic: 1.0,
            }),
            ..b
        },
        Variant { viscosity: None, ..b },
        Variant {
            hourglass: Some(0.1),
            ..b
        },
    ];
    // The headline case has the narrowest HEL plateau (5 % of the plate at t2), so it gets
    // one resolution more than the others in the Full tier.
    let per_case = |base: &[usize], extra: &[usize]| -> Vec<Vec<usize>> {
        cases
            .iter()
            .map(|c| {
                let mut v = base.to_vec();
                if *c == HEADLINE {
                    v.extend_from_slice(extra);
                }
                v
            })
            .collect()
    };
    match tier {
        Tier::Quick => Plan {
            resolutions: per_case(&[200, 400], &[]),
            variant_n: 400,
            variants: vec![],
        },
        Tier::Standard => Plan {
            resolutions: per_case(&[200, 400, 800, 1600], &[]),
            variant_n: 800,
            variants,
        },
        Tier::Full => Plan {
            resolutions: per_case(&[200, 400, 800, 1600, 3200], &[6400]),
            variant_n: 1600,
            variants,
        },
    }
}

/// Run the jobs, `available_parallelism` at a time, each on a one-thread rayon pool (so its
/// wall time is the cost of one core), the most expensive first; results in job order.
fn run_all(jobs: &[Job], exacts: &[Exact], progress: bool) -> Vec<Outcome> {
    let pb = progress::bar(jobs.len() as u64, "plate_impact_1d", progress);
    let out = crate::parallel::run_parallel(
        jobs,
        |job| job.n as f64,
        |job| {
            let o = run_job(job, &exacts[job.ci]);
            pb.inc(1);
            o
        },
    );
    pb.finish_and_clear();
    out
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

fn opt_cell(x: Option<f64>) -> Cell {
    match x {
        Some(v) => Cell::Num(v),
        None => Cell::Failed("not measured".to_owned()),
    }
}

fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), fmt_num)
}

fn pct(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_owned(), |v| format!("{}%", fmt_num(100.0 * v)))
}

/// Observed order `ln(e_a / e_b) / ln(dx_a / dx_b)`.
fn order(ea: Option<f64>, eb: Option<f64>, dxa: f64, dxb: f64) -> Option<f64> {
    let (a, b) = (ea?.abs(), eb?.abs());
    if a > 0.0 && b > 0.0 {
        Some((a / b).ln() / (dxa / dxb).ln())
    } else {
        None
    }
}

fn baseline_runs(runs: &[Outcome], ci: usize) -> Vec<&Outcome> {
    let mut v: Vec<&Outcome> = runs
        .iter()
        .filter(|r| r.job.ci == ci && r.job.variant == Variant::BASELINE)
        .collect();
    v.sort_by_key(|r| r.job.n);
    v
}

fn results_table(runs: &[Outcome]) -> Table {
    let mut header: Vec<String> = [
        "case",
        "variant",
        "particles_per_plate",
        "particles",
        "dx_m",
        "steps",
        "wall_s",
        "precursor_x_t1_m",
        "precursor_x_t2_m",
        "plastic_x_t1_m",
        "plastic_x_t2_m",
        "precursor_speed_m_s",
        "plastic_speed_m_s",
        "hel_width_dx",
        "hel_stress_pa",
        "hel_density",
        "hel_velocity_m_s",
        "hel_sxx_pa",
        "final_stress_pa",
        "final_density",
        "final_velocity_m_s",
        "final_sxx_pa",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (name, _) in Errors::default().all() {
        header.push(format!("{name}_rel_err"));
    }
    for c in [
        "energy_rel_err",
        "momentum_rel_err",
        "symmetry_rel_err",
        "odd_even_velocity_rel",
        "fallbacks",
        "error",
    ] {
        header.push(c.to_owned());
    }
    let mut t = Table {
        name: "results".to_owned(),
        header,
        rows: Vec::new(),
    };
    for r in runs {
        let mut row: Vec<Cell> = vec![
            r.job.case.key().into(),
            r.job.variant.name().into(),
            r.job.n.into(),
            r.particles.into(),
            r.dx.into(),
            r.steps.into(),
            r.wall_seconds.into(),
            opt_cell(r.pre_x[0]),
            opt_cell(r.pre_x[1]),
            opt_cell(r.pl_x[0]),
            opt_cell(r.pl_x[1]),
            opt_cell(r.pre_speed),
            opt_cell(r.pl_speed),
            r.hel_width_dx.into(),
            opt_cell(r.hel.map(|p| p.stress)),
            opt_cell(r.hel.map(|p| p.density)),
            opt_cell(r.hel.map(|p| p.velocity)),
            opt_cell(r.hel.map(|p| p.sxx)),
            opt_cell(r.fin.map(|p| p.stress)),
            opt_cell(r.fin.map(|p| p.density)),
            opt_cell(r.fin.map(|p| p.velocity)),
            opt_cell(r.fin.map(|p| p.sxx)),
        ];
        for (_, v) in r.err.all() {
            row.push(opt_cell(v));
        }
        row.push(r.energy_err.into());
        row.push(r.momentum_err.into());
        row.push(r.symmetry_err.into());
        row.push(r.odd_even_velocity.into());
        row.push(r.fallbacks_total.into());
        row.push(r.error.clone().unwrap_or_default().into());
        t.push(row);
    }
    t
}

fn exact_table(cases: &[Case], exacts: &[Exact]) -> Table {
    let mut t = Table::new(
        "exact",
        &[
            "case",
            "precursor_speed_m_s",
            "plastic_speed_m_s",
            "precursor_xi_m_s",
            "plastic_xi_m_s",
            "hel_stress_pa",
            "hel_density",
            "hel_velocity_m_s",
            "hel_energy_j_kg",
            "final_stress_pa",
            "final_pressure_pa",
            "final_density",
            "final_velocity_m_s",
            "final_energy_j_kg",
            "t1_s",
            "t2_s",
            "hel_width_t2_m",
            "c_l_m_s",
            "c_b_m_s",
        ],
    );
    for (c, e) in cases.iter().zip(exacts) {
        let (pre, pl) = (e.precursor(), e.plastic());
        let (h, f) = (&pre.behind, &pl.behind);
        let [t1, t2] = e.times();
        t.push(vec![
            c.key().into(),
            pre.speed.into(),
            pl.speed.into(),
            pre.xi.into(),
            pl.xi.into(),
            h.longitudinal_stress.into(),
            h.density.into(),
            h.particle_velocity.into(),
            h.internal_energy.into(),
            f.longitudinal_stress.into(),
            f.pressure.into(),
            f.density.into(),
            f.particle_velocity.into(),
            f.internal_energy.into(),
            t1.into(),
            t2.into(),
            e.hel_width().into(),
            e.sol.longitudinal_sound_speed.into(),
            e.sol.bulk_sound_speed.into(),
        ]);
    }
    t
}

/// Most particles drawn per series in a whole-plate profile.
const MAX_PLOT_POINTS: usize = 500;

/// Stress, particle velocity and density against x at `t2`: SPH (right plate) against the
/// exact solution; `zoom` restricts x to the two waves. Series are labelled by `label`.
fn profile_plot(
    exact: &Exact,
    runs: &[&Outcome],
    title: &str,
    zoom: bool,
    label: &dyn Fn(&Outcome) -> String,
) -> Result<String, CheckError> {
    let t = exact.times()[1];
    let (pre, pl) = (exact.precursor(), exact.plastic());
    let x_pre = pre.xi * t;
    let x_pl = pl.xi * t;
    let w = x_pre - x_pl;
    let x_rear = PLATE_THICKNESS - exact.sol.piston_velocity * t;
    let (lo, hi) = if zoom {
        (x_pl - 1.5 * w, x_pre + 1.5 * w)
    } else {
        (0.0, x_rear)
    };
    let (h, f, rest) = (&pre.behind, &pl.behind, &pre.ahead);
    type Getter = fn(&ExactState) -> f64;
    let quantities: [(&str, &str, Getter, f64); 3] = [
        (
            "stress",
            "longitudinal stress P_x (GPa)",
            |s| s.longitudinal_stress,
            1e-9,
        ),
        (
            "particle velocity",
            "particle velocity u (m/s, frame of the undisturbed plate)",
            |s| s.particle_velocity,
            1.0,
        ),
        ("density", "density (kg/m^3)", |s| s.density, 1.0),
    ];
    let mut figs = Vec::new();
    for (k, (what, ylabel, get, scale)) in quantities.iter().enumerate() {
        let corners = [
            (0.0, get(f)),
            (x_pl, get(f)),
            (x_pl, get(h)),
            (x_pre, get(h)),
            (x_pre, get(rest)),
            (x_rear, get(rest)),
        ];
        let mut exact_pts: Vec<(f64, f64)> = corners
            .iter()
            .map(|&(x, y)| (x.clamp(lo, hi) * 1e3, y * scale))
            .collect();
        exact_pts.dedup();
        let mut series = vec![Series::new("exact", exact_pts)];
        for r in runs {
            let pr = &r.profile;
            let vals: &[f64] = match k {
                0 => &pr.stress,
                1 => &pr.u,
                _ => &pr.rho,
            };
            let inside: Vec<(f64, f64)> =
                pr.x.iter()
                    .zip(vals)
                    .filter(|(x, _)| **x >= lo && **x <= hi)
                    .map(|(x, v)| (x * 1e3, v * scale))
                    .collect();
            let stride = if zoom {
                1
            } else {
                inside.len().div_ceil(MAX_PLOT_POINTS).max(1)
            };
            let pts = inside.into_iter().step_by(stride).collect();
            series.push(Series::new(label(r), pts));
        }
        figs.push(linear(
            &format!("{what} at t2 = {} ns", fmt_num(t * 1e9)),
            "x (mm from the interface)",
            ylabel,
            &series,
        )?);
    }
    let refs: Vec<(&str, &str)> = figs.iter().map(|s| (s.as_str(), "")).collect();
    Ok(panels(title, &refs, 1))
}

fn error_plots(case: &Case, runs: &[&Outcome]) -> Result<(String, String), CheckError> {
    let names = [
        "precursor speed",
        "plastic-wave speed",
        "plateau stress (max of HEL, final)",
        "plateau compression (max)",
        "plateau velocity (max)",
    ];
    let mut by_dx: Vec<Series> = names.iter().map(|n| Series::new(*n, vec![])).collect();
    let mut by_t: Vec<Series> = names.iter().map(|n| Series::new(*n, vec![])).collect();
    for r in runs {
        for (k, (_, v)) in r.err.headline().iter().enumerate() {
            if let Some(v) = v {
                by_dx[k].points.push((r.dx, *v));
                by_t[k].points.push((r.wall_seconds, *v));
            }
        }
    }
    // Slope-1 and slope-2 guides through the coarsest plateau-stress point.
    if let (Some(&(x0, y0)), Some(&(x1, _))) = (by_dx[2].points.first(), by_dx[2].points.last()) {
        for p in [1.0, 2.0] {
            by_dx.push(Series::new(
                format!("slope {p}"),
                vec![(x0, y0), (x1, y0 * (x1 / x0).powf(p))],
            ));
        }
    }
    let a = loglog(
        &format!("{}: relative error against dx", case.key()),
        "dx (m)",
        "relative error",
        &by_dx,
    )?;
    let b = loglog(
        &format!("{}: relative error against run time", case.key()),
        "wall seconds per run (one thread)",
        "relative error",
        &by_t,
    )?;
    Ok((a, b))
}

/// Judge one finest-resolution run; returns the failures.
fn judge(r: &Outcome) -> Vec<String> {
    let key = r.job.case.key();
    let mut failures = Vec::new();
    if let Some(e) = &r.error {
        failures.push(format!("{key} N = {}: {e}", r.job.n));
        return failures;
    }
    for (name, v) in r.err.all() {
        let (tol, judged) = if name.contains("speed") {
            (SPEED_TOL, true)
        } else if name.starts_with("hel") {
            (PLATEAU_TOL, r.hel_judged())
        } else {
            (PLATEAU_TOL, true)
        };
        match v {
            None => failures.push(format!("{key} {name}: not measured")),
            Some(v) if judged && v.abs() > tol => failures.push(format!(
                "{key} {name} error {} > {}",
                pct(Some(v.abs())),
                pct(Some(tol))
            )),
            _ => {}
        }
    }
    if r.energy_err.is_nan() || r.energy_err > ENERGY_TOL {
        failures.push(format!(
            "{key} energy error {} > {}",
            fmt_num(r.energy_err),
            fmt_num(ENERGY_TOL)
        ));
    }
    failures
}

fn build_report(
    tier: Tier,
    plan: &Plan,
    cases: &[Case],
    exacts: &[Exact],
    runs: &[Outcome],
    elapsed: f64,
) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("plate_impact_1d", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let hi = cases.iter().position(|c| *c == HEADLINE).unwrap_or(0);
    let mut failures: Vec<String> = Vec::new();
    let mut not_judged: Vec<String> = Vec::new();

    // ---- metrics and pass criteria (baseline runs at the finest resolution of each case)
    let mut finest_runs: Vec<Option<&Outcome>> = Vec::new();
    for (ci, case) in cases.iter().enumerate() {
        let key = case.key();
        let n = plan.finest(ci);
        let r = baseline_runs(runs, ci).into_iter().find(|r| r.job.n == n);
        finest_runs.push(r);
        let Some(r) = r else {
            failures.push(format!("{key}: no run at N = {n}"));
            continue;
        };
        failures.extend(judge(r));
        if !r.hel_judged() {
            not_judged.push(format!(
                "{key} (HEL plateau {} dx wide at N = {n})",
                fmt_num(r.hel_width_dx)
            ));
        }
        for (name, v) in r.err.headline() {
            if let Some(v) = v {
                rep.metric(format!("{key}_{name}"), v);
                if ci == hi {
                    rep.metric(name, v);
                }
            }
        }
        for (name, v) in [
            ("hel_stress_rel_err", r.err.hel_stress),
            ("final_stress_rel_err", r.err.final_stress),
        ] {
            if let Some(v) = v {
                rep.metric(format!("{key}_{name}"), v.abs());
            }
        }
        rep.metric(format!("{key}_hel_width_dx"), r.hel_width_dx);
        if let Some(f) = r.fin {
            let sxx = exacts[ci].plastic().behind.deviatoric_stress_xx;
            rep.metric(
                format!("{key}_final_deviator_rel_err"),
                ((f.sxx - sxx) / sxx).abs(),
            );
        }
        rep.metric(format!("{key}_odd_even_velocity"), r.odd_even_velocity);
        rep.metric(format!("{key}_particles_per_plate"), n as f64);
        if ci == hi {
            rep.metric("headline_wall_seconds", r.wall_seconds);
        }
    }
    // Failed runs at coarser resolutions are failures too (a run must not blow up).
    for r in runs.iter().filter(|r| r.error.is_some()) {
        if r.job.variant == Variant::BASELINE && r.job.n != plan.finest(r.job.ci) {
            failures.push(format!(
                "{} N = {}: {}",
                r.job.case.key(),
                r.job.n,
                r.error.clone().unwrap_or_default()
            ));
        }
    }
    let fin_ok = |f: fn(&Outcome) -> f64| {
        runs.iter()
            .filter(|r| r.error.is_none())
            .map(f)
            .fold(0.0, f64::max)
    };
    let energy_max = fin_ok(|r| r.energy_err);
    let momentum_max = fin_ok(|r| r.momentum_err);
    let symmetry_max = fin_ok(|r| r.symmetry_err);
    rep.metric("energy_rel_err_max", energy_max);
    rep.metric("momentum_rel_err_max", momentum_max);
    rep.metric("symmetry_rel_err_max", symmetry_max);
    let pass = failures.is_empty();

    let worst = |pred: &dyn Fn(&str) -> bool, judged_only: bool| -> f64 {
        finest_runs
            .iter()
            .flatten()
            .flat_map(|r| {
                r.err
                    .all()
                    .into_iter()
                    .filter(move |(n, _)| {
                        pred(n) && (!judged_only || !n.starts_with("hel") || r.hel_judged())
                    })
                    .filter_map(|(_, v)| v.map(f64::abs))
            })
            .fold(0.0, f64::max)
    };
    let worst_speed = worst(&|n| n.contains("speed"), false);
    let worst_plateau = worst(&|n| !n.contains("speed"), true);
    let head = finest_runs[hi].map(|r| r.err).unwrap_or_default();
    let head_judged = finest_runs[hi].is_some_and(|r| r.hel_judged());
    // The HEL plateau values are named "not judged" when the plateau is unresolved, so that no
    // number beside the verdict exceeds a tolerance the verdict claims to apply.
    let plateau = format!(
        "plateau stress {}, compression {}, velocity {}",
        pct(head.plateau_stress()),
        pct(head.plateau_density()),
        pct(head.plateau_velocity())
    );
    let head_plateau = if head_judged {
        plateau
    } else {
        format!("HEL plateau unresolved at this N, not judged ({plateau})")
    };
    rep.verdict(
        pass,
        format!(
            "{}: paper steel at 800 m/s, N = {}/plate: precursor speed {}, plastic wave {}, \
             {head_plateau}; all cases: speeds within {}, judged plateaus within {} (tolerance \
             {} each){}{}",
            if pass { "PASS" } else { "FAIL" },
            plan.finest(hi),
            pct(head.precursor_speed.map(f64::abs)),
            pct(head.plastic_speed.map(f64::abs)),
            pct(Some(worst_speed)),
            pct(Some(worst_plateau)),
            pct(Some(SPEED_TOL)),
            if not_judged.is_empty() {
                String::new()
            } else {
                format!("; HEL plateau not judged: {}", not_judged.join(", "))
            },
            if pass {
                String::new()
            } else {
                format!("; failed: {}", failures.join("; "))
            }
        ),
    );

    let mut md = String::new();
    intro_md(&mut md, plan, cases, elapsed);
    exact_md(&mut md, cases, exacts);
    finest_md(&mut md, cases, exacts, &finest_runs);
    convergence_md(&mut md, cases, runs);
    if !plan.variants.is_empty() {
        variants_md(&mut md, plan, runs, hi);
    }
    acceptance_md(
        &mut md,
        pass,
        &failures,
        &not_judged,
        energy_max,
        momentum_max,
        symmetry_max,
    );
    md.push_str(
        "## What the plots show\n\nProfiles at t2 (right plate, x from the interface; the exact solution as a \
         step line): the whole plate at the finest resolution, and the two waves at every \
         resolution. Errors against dx and against wall time (log-log), per case.\n\n",
    );
    rep.md(md);

    let by_n = |r: &Outcome| format!("SPH N = {}", r.job.n);
    for (ci, case) in cases.iter().enumerate() {
        let rs = baseline_runs(runs, ci);
        if let Some(r) = finest_runs[ci] {
            let svg = profile_plot(
                &exacts[ci],
                &[r],
                &format!("{}, N = {} per plate", case.key(), r.job.n),
                false,
                &by_n,
            )?;
            rep.plot(format!("profile_{}", case.key()), svg);
        }
        let svg = profile_plot(
            &exacts[ci],
            &rs,
            &format!("{}: the two waves", case.key()),
            true,
            &by_n,
        )?;
        rep.plot(format!("profile_zoom_{}", case.key()), svg);
    }
    if !plan.variants.is_empty() {
        let mut vr: Vec<&Outcome> = runs
            .iter()
            .filter(|r| r.job.ci == hi && r.job.n == plan.variant_n)
            .collect();
        vr.sort_by_key(|r| r.job.variant != Variant::BASELINE);
        let svg = profile_plot(
            &exacts[hi],
            &vr,
            &format!("{}, N = {}: method variants", HEADLINE.key(), plan.variant_n),
            true,
            &|r: &Outcome| r.job.variant.name(),
        )?;
        rep.plot(format!("profile_zoom_variants_{}", HEADLINE.key()), svg);
    }
    for (ci, case) in cases.iter().enumerate() {
        let (a, b) = error_plots(case, &baseline_runs(runs, ci))?;
        rep.plot(format!("error_vs_dx_{}", case.key()), a);
        rep.plot(format!("error_vs_time_{}", case.key()), b);
    }
    rep.md(derivation_markdown());
    rep.table(results_table(runs));
    rep.table(exact_table(cases, exacts));
    Ok(rep)
}

fn intro_md(md: &mut String, plan: &Plan, cases: &[Case], elapsed: f64) {
    let _ = writeln!(
        md,
        "Symmetric impact of two steel plates in uniaxial strain (1D SPH) against the exact \
         elastic-plastic solution (derivation at the end of this report). **Headline case: the \
         paper's steel (linear EOS) at 800 m/s, at the finest resolution of the tier**; the \
         un-prefixed metrics are that case, the `v<V>_<eos>_` metrics each case at its finest \
         resolution. Study wall time {} ({} runs, {} at a time, each on one thread).\n",
        fmt_seconds(elapsed),
        plan.resolutions.iter().map(Vec::len).sum::<usize>() + plan.variants.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    md.push_str("## Setup\n\n");
    let res: Vec<String> = cases
        .iter()
        .zip(&plan.resolutions)
        .map(|(c, r)| format!("{}: {r:?}", c.key()))
        .collect();
    let variants = if plan.variants.is_empty() {
        "none at this tier".to_owned()
    } else {
        format!(
            "{} at N = {}: {}",
            HEADLINE.key(),
            plan.variant_n,
            plan.variants
                .iter()
                .map(Variant::name)
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    let rows = vec![
        vec![
            "dimension".to_owned(),
            "1: uniaxial strain; the deviatoric stress is 3x3, so s_yy = s_zz = -s_xx/2 are \
             tracked and von Mises yield is at |s_xx| = 2Y/3"
                .to_owned(),
        ],
        vec![
            "plates".to_owned(),
            format!(
                "two, Lp = {} mm each, touching at x = 0; left at +V/2, right at -V/2 \
                 (centre-of-mass frame), free rear surfaces",
                fmt_num(PLATE_THICKNESS * 1e3)
            ),
        ],
        vec![
            "impact speeds V".to_owned(),
            "200 and 800 m/s (piston speed V/2 = 100 and 400 m/s)".to_owned(),
        ],
        vec![
            "particles per plate N".to_owned(),
            format!("{} (dx = Lp/N, regular lattice)", res.join("; ")),
        ],
        vec![
            "smoothing".to_owned(),
            format!("constant scalar, h = {} dx", fmt_num(ETA)),
        ],
        vec![
            "correction".to_owned(),
            "fpm (consistency-restoring, paper eq. 7-11)".to_owned(),
        ],
        vec![
            "viscosity".to_owned(),
            format!(
                "bulk, q = rho (c_l c h |div v| + c_q h^2 (div v)^2) in compression (c the \
                 longitudinal sound speed), c_l = {}, c_q = {}",
                fmt_num(VISCOSITY.linear),
                fmt_num(VISCOSITY.quadratic)
            ),
        ],
        vec![
            "energy update".to_owned(),
            "compatible (kick-drift-kick, exact energy balance)".to_owned(),
        ],
        vec![
            "time step".to_owned(),
            format!("CFL {} on h_min / (c + |v|)", fmt_num(CFL)),
        ],
        vec![
            "measurement times".to_owned(),
            format!(
                "t1 = {} Lp/U_pre, t2 = {} Lp/U_pre (the precursor reaches the free rear \
                 surface at Lp/U_pre)",
                fmt_num(T_FRACTIONS[0]),
                fmt_num(T_FRACTIONS[1])
            ),
        ],
        vec!["method variants".to_owned(), variants],
    ];
    md.push_str(&md_table(&["item", "choice"], &rows));
    md.push('\n');
    let lin = EosCase::Linear.material();
    let mg = EosCase::MieGruneisen.material();
    let _ = writeln!(
        md,
        "Materials (the solver's `Material`; the exact solution's `PlateMaterial` is built from \
         the same struct, field by field, so both use the same numbers):\n\n\
         - `{}`: rho0 = {}, {:?}, {:?}\n- `{}`: rho0 = {}, {:?}, {:?} (METHOD.md §8.6 \
         Mie-Grueneisen steel with the yield raised from 0.34 GPa to 1.2 GPa: the exact \
         solution's perfectly plastic material at the paper's yield)\n",
        lin.name,
        fmt_num(lin.rho0),
        lin.eos,
        lin.strength,
        mg.name,
        fmt_num(mg.rho0),
        mg.eos,
        mg.strength
    );
    md.push_str(
        "Choices. `h = 1.3 dx` is the project's standard (METHOD.md §15.5); h = 1.1-1.5 dx changes \
         little (measured while setting up this check, quadratic viscosity only, N = 400, \
         800 m/s paper steel: HEL error 6.5-9 % against 8 % at 1.3 dx). With `fpm` in 1D every particle, the free \
         rear surfaces included, has a well-conditioned correction (`fallbacks` in \
         results.csv). **Viscosity**: the shocks need it (without it the profiles ring and the \
         plastic-wave speed does not converge, see the variants), but the linear term is a \
         diffusion with `nu = c_l c h`, and `c` here is the longitudinal speed (8.4 km/s for \
         the paper steel). The plastic shock of the paper steel is weak in the sense that \
         matters: with the linear EOS the bulk sound speed is constant, and the shock is only \
         about 2 % faster than the plastic sound speed ahead of it, so its viscous width \
         `~ nu / (U - c_ahead)` is tens of dx, wider than the HEL plateau at the coarse \
         resolutions. The usual `c_l = 0.5-1` spreads the plastic shock's foot over the whole \
         HEL plateau (variants table); `c_l = 0.1` lets the 800 m/s Mie-Grueneisen shock ring \
         (plastic-wave speed 1.3 % slow, final compression 1 % high at N = 800); `c_l = 0.2`, \
         `c_q = 1` is the compromise (`c_q` between 1 and 2 makes no measurable difference). \
         The viscosity is a particle stress, so the energy balance stays exact \
         (`energy_rel_err_max`). In 1D the tensor smoothing of eq. 18 is `h ∝ 1/rho` \
         (density-scaled smoothing); it is run as a variant.\n\n",
    );
    md.push_str("## Measurement\n\n");
    md.push_str(
        "On the right plate (the left one is its mirror image; `symmetry_rel_err_max` is the \
         largest difference of `P_x` between mirror particles, relative to the final stress):\n\n\
         - **stress** `P_x = -sigma_xx = p - s_xx` (the viscous pressure is left out: it \
         vanishes on the plateaus and the exact solution has none); **density**; **particle \
         velocity** in the frame of the undisturbed plate, `u = V/2 + v_x` (the exact \
         `particle_velocity`).\n\
         - **wave positions**: where `P_x` crosses the midpoint between the exact states ahead \
         and behind, linearly interpolated between particles: the precursor at `P_HEL/2` \
         (scanning inward from the rear surface), the plastic wave at `(P_HEL + P_final)/2` \
         (scanning outward from the middle of the final plateau, so that the ringing behind the \
         precursor is not taken for it); at t1 and t2.\n\
         - **wave speeds** `U = (x(t2) - x(t1))/(t2 - t1) + V/2`: relative to the undisturbed \
         plate, as the exact `U`; the difference of two times removes the start-up offset of \
         the numerical waves.\n\
         - **plateaus**: means at t2 over the middle half of each exact plateau: HEL \
         `[x_pl + w/4, x_pre - w/4]` with `w = x_pre - x_pl`; final `[x_pl/4, 3 x_pl/4]` \
         (away from the interface, where the start-up error stays).\n\
         - **errors** relative to the jump from rest: stress `(P - P_ex)/P_ex`, density \
         `(rho - rho_ex)/(rho_ex - rho0)` (the error of the compression: the density itself \
         changes by only 1-8 %), velocity `(u - u_ex)/u_ex`, speeds `(U - U_ex)/U_ex`. \
         The `plateau_*` metrics are the larger of the HEL and final-plateau errors.\n         - **odd-even velocity** (diagnostic, not judged): the largest \
         `|u_k - (u_(k-1) + u_(k+1))/2|` over the particles in `[0, 3 x_pl/4]` at t2, over \
         `V/2`: the amplitude of a particle-to-particle alternating velocity pattern (zero on \
         any linear profile). See the acceptance section.\n\n",
    );
}

fn exact_md(md: &mut String, cases: &[Case], exacts: &[Exact]) {
    md.push_str("## Exact solution\n\n");
    let mut rows = Vec::new();
    for (c, e) in cases.iter().zip(exacts) {
        let (pre, pl) = (e.precursor(), e.plastic());
        let (h, f) = (&pre.behind, &pl.behind);
        rows.push(vec![
            c.key(),
            fmt_num(pre.speed),
            fmt_num(pl.speed),
            fmt_num(h.longitudinal_stress * 1e-9),
            fmt_num(h.density),
            fmt_num(h.particle_velocity),
            fmt_num(f.longitudinal_stress * 1e-9),
            fmt_num(f.density),
            fmt_num(f.particle_velocity),
            fmt_num(f.internal_energy),
            format!(
                "{} µm ({}% of Lp)",
                fmt_num(e.hel_width() * 1e6),
                fmt_num(100.0 * e.hel_width() / PLATE_THICKNESS)
            ),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "U_pre (m/s)",
            "U_pl (m/s)",
            "P_HEL (GPa)",
            "rho_HEL",
            "u_HEL (m/s)",
            "P_final (GPa)",
            "rho_final",
            "u_final (m/s)",
            "e_final (J/kg)",
            "HEL plateau at t2",
        ],
        &rows,
    ));
    md.push_str("\nFull precision: [exact.csv](exact.csv).\n\n");
}

fn finest_md(md: &mut String, cases: &[Case], exacts: &[Exact], finest: &[Option<&Outcome>]) {
    md.push_str("## Results at the finest resolution\n\n");
    let mut rows = Vec::new();
    for ((c, e), r) in cases.iter().zip(exacts).zip(finest) {
        let Some(r) = r else { continue };
        let (pre, pl) = (e.precursor(), e.plastic());
        let hel_note = if r.hel_judged() { "" } else { " ¹" };
        rows.push(vec![
            format!("{} (N = {})", c.key(), r.job.n),
            format!("{} ({})", opt_num(r.pre_speed), pct(r.err.precursor_speed)),
            format!("{} ({})", opt_num(r.pl_speed), pct(r.err.plastic_speed)),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.stress * 1e-9)),
                pct(r.err.hel_stress)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.stress * 1e-9)),
                pct(r.err.final_stress)
            ),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.density)),
                pct(r.err.hel_density)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.density)),
                pct(r.err.final_density)
            ),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.velocity)),
                pct(r.err.hel_velocity)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.velocity)),
                pct(r.err.final_velocity)
            ),
            format!(
                "{} (exact {})",
                opt_num(r.fin.map(|p| p.sxx * 1e-9)),
                fmt_num(pl.behind.deviatoric_stress_xx * 1e-9)
            ),
            format!("{} / {}", fmt_num(pre.speed), fmt_num(pl.speed)),
            fmt_num(r.hel_width_dx),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "U_pre (m/s)",
            "U_pl (m/s)",
            "P_HEL (GPa)",
            "P_final (GPa)",
            "rho_HEL",
            "rho_final",
            "u_HEL (m/s)",
            "u_final (m/s)",
            "s_xx final (GPa)",
            "exact U_pre / U_pl",
            "HEL width (dx)",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nEach cell: SPH value (signed error relative to the jump from rest). ¹ HEL plateau \
         narrower than {} dx: reported, not judged. Full precision: [results.csv](results.csv).\n\n\
         **Final deviator.** The exact solution assumes monotone compression, so behind the \
         plastic shock `s_xx = -2Y/3 = -0.8 GPa`. A numerical shock that rings overshoots the \
         final compression and then re-expands, elastically, off the yield surface, leaving \
         `|s_xx|` below `2Y/3` and the density above the exact value at a lower `P_x`. With \
         the baseline viscosity this is visible at 800 m/s in the Mie-Grueneisen steel (the \
         strongest, most genuinely non-linear shock, which rings most), where it is the \
         largest final-plateau error and does not shrink with resolution (the overshoot is a \
         fixed fraction of the jump); without the linear viscosity term it appears in the \
         paper steel too (variants: `final_sxx_pa` in results.csv). More linear viscosity \
         removes it but smears the weak plastic shock of the paper steel over its HEL \
         plateau; `c_l = 0.2` keeps both within tolerance.\n",
        fmt_num(HEL_MIN_WIDTH_DX)
    );
}

fn convergence_md(md: &mut String, cases: &[Case], runs: &[Outcome]) {
    md.push_str("## Convergence and cost\n\n");
    md.push_str(
        "Absolute relative errors against resolution, with the observed order \
         `p = ln(e_a/e_b)/ln(dx_a/dx_b)` from the previous resolution in brackets (meaningless \
         where the error changes sign or sits at the measurement's resolution), the wall time \
         of the run on one thread (set-up and stepping to t2) and the steps. Plateau columns \
         are the larger of the HEL and final-plateau errors; the HEL ones separately in the \
         last columns.\n\n",
    );
    for (ci, case) in cases.iter().enumerate() {
        let rs = baseline_runs(runs, ci);
        let _ = writeln!(md, "### {}\n", case.label());
        let mut rows = Vec::new();
        for (k, r) in rs.iter().enumerate() {
            let prev = if k > 0 { Some(rs[k - 1]) } else { None };
            let mut row = vec![
                r.job.n.to_string(),
                fmt_num(r.dx),
                r.steps.to_string(),
                fmt_seconds(r.wall_seconds),
            ];
            let with_order = |cur: Option<f64>, old: Option<f64>| -> String {
                match prev.and_then(|p| order(old, cur, p.dx, r.dx)) {
                    Some(o) => format!("{} [{}]", pct(cur), fmt_num(o)),
                    None => pct(cur),
                }
            };
            let cur = r.err.headline();
            for (j, (_, v)) in cur.iter().enumerate() {
                row.push(with_order(*v, prev.and_then(|p| p.err.headline()[j].1)));
            }
            row.push(with_order(
                r.err.hel_stress.map(f64::abs),
                prev.and_then(|p| p.err.hel_stress.map(f64::abs)),
            ));
            row.push(fmt_num(r.hel_width_dx));
            row.push(pct(Some(r.odd_even_velocity)));
            row.push(r.error.clone().unwrap_or_default());
            rows.push(row);
        }
        md.push_str(&md_table(
            &[
                "N",
                "dx (m)",
                "steps",
                "wall",
                "precursor speed",
                "plastic speed",
                "plateau stress",
                "plateau compression",
                "plateau velocity",
                "HEL stress",
                "HEL width (dx)",
                "odd-even u",
                "error",
            ],
            &rows,
        ));
        md.push('\n');
    }
}

fn variants_md(md: &mut String, plan: &Plan, runs: &[Outcome], hi: usize) {
    let _ = writeln!(
        md,
        "## Method variants ({}, N = {})\n",
        HEADLINE.label(),
        plan.variant_n
    );
    let mut vr: Vec<&Outcome> = runs
        .iter()
        .filter(|r| r.job.ci == hi && r.job.n == plan.variant_n)
        .collect();
    vr.sort_by_key(|r| r.job.variant != Variant::BASELINE);
    let rows: Vec<Vec<String>> = vr
        .iter()
        .map(|r| {
            let e = &r.err;
            vec![
                r.job.variant.name(),
                pct(e.precursor_speed),
                pct(e.plastic_speed),
                pct(e.hel_stress),
                pct(e.final_stress),
                pct(e.hel_density),
                pct(e.final_density),
                pct(e.hel_velocity),
                pct(e.final_velocity),
                pct(Some(r.odd_even_velocity)),
                fmt_num(r.energy_err),
                fmt_seconds(r.wall_seconds),
                r.error.clone().unwrap_or_default(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "variant",
            "precursor speed",
            "plastic speed",
            "HEL stress",
            "final stress",
            "HEL compression",
            "final compression",
            "HEL velocity",
            "final velocity",
            "odd-even u",
            "energy error",
            "wall",
            "error",
        ],
        &rows,
    ));
    md.push_str(
        "\nSigned errors relative to the jump from rest. Profiles of the two waves: plot \
         `profile_zoom_variants_v800_linear`.\n\n",
    );
}

fn acceptance_md(
    md: &mut String,
    pass: bool,
    failures: &[String],
    not_judged: &[String],
    energy_max: f64,
    momentum_max: f64,
    symmetry_max: f64,
) {
    md.push_str("## Acceptance\n\n");
    let _ = writeln!(
        md,
        "At the finest resolution of each case: both wave speeds within {}; the final plateau \
         (stress, compression, velocity) within {}; the HEL plateau within {} where it is at \
         least {} dx wide at t2; total energy conserved to {} of the initial kinetic energy; no \
         run may fail.\n\n\
         Why. A smeared front shifts the midpoint crossing by a fraction of its width, but by \
         nearly the same amount at t1 and t2 (the front is close to steady), so the speed \
         error is that shift's change over the 0.4 Lp = 0.4 N dx the wave runs: a particle \
         spacing gives `1/(0.4 N)`, 1.25 % at N = 200; 3 % leaves room for the coarsest tier. \
         The final plateau is hundreds of dx wide, and a few per cent is what the start-up and \
         the ringing of the plastic shock leave in its middle half. The HEL plateau is narrow: \
         `(U_pre - U_pl) t2` is only 5-14 % of the plate (exact table), so at N = 400 the \
         paper steel's is 20 dx (800 m/s) and 26 dx (200 m/s) wide. The fronts on either side \
         are not a few dx wide: the precursor is an almost linear elastic wave, spread by the \
         scheme's dispersion and viscosity over 10-20 dx, and the weak plastic shock has a \
         viscous foot of about 20-30 dx (see the zoomed profiles), so below about {} dx the \
         HEL window holds only shock structure. There the HEL plateau is reported (and in the \
         snapshot) but not judged; its error falls steeply once the plateau is wider \
         (convergence tables).\n",
        pct(Some(SPEED_TOL)),
        pct(Some(PLATEAU_TOL)),
        pct(Some(PLATEAU_TOL)),
        fmt_num(HEL_MIN_WIDTH_DX),
        fmt_num(ENERGY_TOL),
        fmt_num(HEL_MIN_WIDTH_DX)
    );
    if pass {
        md.push_str("**Result: PASS.**");
    } else {
        let _ = write!(md, "**Result: FAIL.** {}", failures.join("; "));
    }
    if !not_judged.is_empty() {
        let _ = write!(md, " HEL plateau not judged: {}.", not_judged.join(", "));
    }
    md.push_str("\n\n");
    let _ = writeln!(
        md,
        "Diagnostics over all runs: energy error {} (compatible update), momentum {}, largest \
         mirror-symmetry difference of `P_x` {} of the final stress.\n\n\
         **Odd-even velocity pattern (reported, not judged).** The impact (a velocity jump of \
         V between two neighbouring particles) excites a particle-to-particle alternating \
         velocity pattern that stays behind the plastic wave, as a slowly moving packet near \
         the interface (the thick band in the whole-plate profiles). It is the spurious \
         zero-energy mode of METHOD.md §10.1: the corrected gradient of an odd-even pattern on a \
         regular lattice vanishes, so neither the stress nor the viscosity (computed with the \
         same operator) sees or damps it. Its amplitude (column `odd-even u`, relative to \
         V/2) shrinks only slowly with resolution, and the conservative hourglass control \
         does not remove it (it gives the mode stiffness, not dissipation; variants table). \
         The plateau means average it out (it alternates particle by particle), so it does not \
         enter the judged errors.\n",
        fmt_num(energy_max),
        fmt_num(momentum_max),
        fmt_num(symmetry_max)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_materials_are_the_solver_materials() {
        let lin = exact_material(&EosCase::Linear.material()).unwrap();
        let mg = exact_material(&EosCase::MieGruneisen.material()).unwrap();
        let p = PlateMaterial::paper_steel();
        assert_eq!(lin.rho0, p.rho0);
        assert_eq!(lin.shear_modulus, p.shear_modulus);
        assert_eq!(lin.yield_stress, p.yield_stress);
        match (lin.eos, p.eos) {
            (ExactEos::Linear { k: a }, ExactEos::Linear { k: b }) => {
                assert!((a - b).abs() <= 1e-14 * b, "{a} vs {b}")
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(mg, PlateMaterial::mie_gruneisen_steel(YIELD_STRESS));
        let jc = Material {
            strength: Strength::LinearHardening {
                shear_modulus: 1.0,
                yield_stress: 1.0,
                hardening_modulus: 1.0,
            },
            ..material::paper_steel()
        };
        assert!(exact_material(&jc).is_err());
    }

    #[test]
    fn every_case_is_two_wave_and_measured_before_the_rear_surface() {
        for c in cases() {
            let e = Exact::of(&c).unwrap();
            let [t1, t2] = e.times();
            assert!(t1 < t2);
            // The precursor is inside the plate at t2 with a fifth of the plate to spare.
            let x_pre = e.precursor().xi * t2;
            let x_rear = PLATE_THICKNESS - 0.5 * c.speed * t2;
            assert!(x_rear - x_pre > 0.19 * PLATE_THICKNESS, "{}", c.key());
            let ((a, b), (f0, f1)) = e.windows(t2);
            assert!(e.plastic().xi * t2 < a && a < b && b < x_pre);
            assert!(0.0 < f0 && f0 < f1 && f1 < e.plastic().xi * t2);
        }
    }

    #[test]
    fn crossings_and_plateaus_of_a_synthetic_profile() {
        // Two steps: 10 up to x = 0.3, 4 up to x = 0.7, 0 beyond.
        let x: Vec<f64> = (0..100).map(|k| (k as f64 + 0.5) * 0.01).collect();
        let stress: Vec<f64> = x
            .iter()
            .map(|&x| {
                if x < 0.3 {
                    10.0
                } else if x < 0.7 {
                    4.0
                } else {
                    0.0
                }
            })
            .collect();
        let prof = Profile {
            rho: vec![1.0; 100],
            u: vec![2.0; 100],
            sxx: vec![0.0; 100],
            x,
            stress,
        };
        let pre = prof.leading_crossing(2.0).unwrap();
        assert!((pre - 0.7).abs() < 0.01, "{pre}");
        let pl = prof.crossing_outward_from(0.15, 7.0).unwrap();
        assert!((pl - 0.3).abs() < 0.01, "{pl}");
        let p = prof.plateau(0.35, 0.65).unwrap();
        assert_eq!((p.stress, p.count), (4.0, 30));
        assert!(prof.crossing_outward_from(0.5, 7.0).is_none());
        assert!(prof.plateau(2.0, 3.0).is_none());
    }

    #[test]
    fn observed_order_of_a_power_law() {
        let o = order(Some(4e-2), Some(1e-2), 2.0, 1.0).unwrap();
        assert!((o - 2.0).abs() < 1e-12);
        assert!(order(Some(0.0), Some(1e-2), 2.0, 1.0).is_none());
        assert!(order(None, Some(1e-2), 2.0, 1.0).is_none());
    }
}
