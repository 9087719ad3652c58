//! Check `energy`: energy and momentum conservation of the variational scheme (METHOD.md §6
//! "Variational forces", §7 "Time integration", §15.2).
//!
//! Three parts:
//!
//! 1. **Semi-discrete identity on random states.** On a box lattice jittered by ±0.3 dx, with
//!    random volumes (±20 %), random velocities, random symmetric stresses and either scalar
//!    smoothing `G = I / h` or random anisotropic `G = Q1 diag(a) Q2 / h` (`a` in
//!    [0.75, 1.35], `Q1`, `Q2` random rotations), for each correction variant and 1D/2D/3D, the
//!    operator is built once and
//!    `e_id = |sum_n v_n . F_n + sum_i V_i sigma_i : eps_dot_i| / sum_n |v_n . F_n|` with
//!    `F = -L^T(V sigma)` and `eps_dot = sym(L(v))`. Also recorded: the net force
//!    `|sum F| / sum |F|` and the net torque `|sum (x - x_c) x F| / sum |x - x_c| |F|`.
//!    The same identity is evaluated on the solver's own state after every step of every run
//!    (`identity_err` in `runs.csv`): forces and `L(v^{n+1})` of the same operator.
//! 2. **Whole runs.** An elastic vibration (a free block with a smooth, rotating, expanding
//!    initial velocity field, `paper_steel_elastic`) and an elastic-plastic impact (a
//!    projectile block hitting a target block off-centre, `paper_steel` with yield 1.2 GPa,
//!    continuum contact, at the speeds of the tier), for each correction variant x smoothing
//!    (constant scalar, tensor) x viscosity (off, on with `c_l = 0.5`, `c_q = 1.0`) in 2D, and
//!    a 3D subset (tensor smoothing; vibration without and impact with viscosity); per
//!    variant also a 2D impact of a Mie-Grueneisen steel (pressure depends on `u`). Per run,
//!    maxima over every step `n` (and `t = 0`):
//!    * energy `E = kinetic + internal - boundary work`, `e_E = max_n |E_n - E_0| / E_0`
//!      (`E_0` = initial kinetic energy: the runs start with zero internal energy);
//!    * linear momentum `P = sum m v`, `e_P = max_n |P_n - P_0|_2 / sum m |v_0|`;
//!    * angular momentum about the initial centre of mass `c` (a fixed point),
//!      `J = sum m (x - c) x v`, `e_J = max_n |J_n - J_0|_2 / sum m |x_0 - c| |v_0|`;
//!    * `eps_p_max`, the largest equivalent plastic strain at the end (must be > 0 in the
//!      impacts: plasticity really ran).
//! 3. **Drift against dt.** The 2D vibration (fpm, tensor smoothing, no viscosity) at fixed
//!    `dt0, dt0/2, dt0/4, ...` over the same end time, with the `Explicit` and the
//!    `Compatible` energy update; observed order `p = log2(e(dt) / e(dt/2))` of `e_E`.
//!
//! Pass criteria are per variant: the identity, energy and linear momentum for all three
//! variants; angular momentum only for `fpm` and `gradient-only` (`none` is not linearly
//! consistent, so its forces carry a net torque: reported, not required). A run whose kinetic
//! energy exceeds `E_0 (1 + UNSTABLE_EXCESS)` is unstable from that step: its conservation
//! errors are judged up to that step (whole-run maxima reported beside them); stability
//! is required of `fpm` and reported for the comparison variants.

mod explicit_order;
mod identity;
mod plan;
mod plots;
mod report;
mod runs;
mod tables;

use sph_core::material::{self, Material};
use sph_core::operator::Correction;
use sph_core::solver::{EnergyUpdate, Viscosity};
use sph_core::SmoothingModel;

use crate::check::{Check, CheckContext, CheckError, CheckReport};
use crate::progress;

use identity::identity_one;
use plan::{diagnosis_specs, drift_base, plan, run_specs};
use report::build_report;
use runs::{order, run_dispatch};

/// The check.
pub struct Energy;

/// Target: semi-discrete identity, relative to `sum |v . F|`.
pub const IDENTITY_TOL: f64 = 1e-12;
/// Target: relative energy error of compatible runs.
pub const ENERGY_TOL: f64 = 1e-10;
/// Target: relative linear momentum error.
pub const MOMENTUM_TOL: f64 = 1e-12;
/// Target: relative angular momentum error (`fpm`, `gradient-only`).
pub const ANGULAR_TOL: f64 = 1e-10;
/// The `Explicit` update must converge at least at this observed order.
pub const MIN_EXPLICIT_ORDER: f64 = 0.8;

/// Lattice spacing of the runs (m).
const DX: f64 = 1e-3;
/// Relative excess of the kinetic over the initial total energy that marks a run unstable.
const UNSTABLE_EXCESS: f64 = 1e-3;
/// The Courant number of the runs (the solver's default).
const DEFAULT_CFL: f64 = 0.3;
/// Hourglass-control coefficient of the diagnosis reruns (as in the impact checks).
const DIAGNOSIS_HOURGLASS: f64 = 0.1;
/// The diagnosis reruns: half the Courant number with twice the steps; hourglass control.
const DIAG_HALF_CFL: &str = "cfl / 2, 2x steps";
const DIAG_HOURGLASS: &str = "hourglass control";
/// Smoothing length in spacings.
const ETA: f64 = 1.3;
/// Bulk viscosity of the runs with viscosity.
const VISCOSITY: Viscosity = Viscosity {
    linear: 0.5,
    quadratic: 1.0,
};

// ---------------------------------------------------------------------------------------------
// Plan
// ---------------------------------------------------------------------------------------------

/// Sizes of one tier.
struct Plan {
    /// Particles per side of the identity sets, per dimension.
    id_n: [usize; 3],
    /// Random states per (dimension, set, variant).
    id_seeds: u64,
    /// 2D vibration: particles per side, steps.
    vib2: (usize, usize),
    /// 2D impact: target (nx, ny), projectile (nx, ny), steps.
    imp2: ([usize; 2], [usize; 2], usize),
    /// 3D vibration: per side, steps.
    vib3: (usize, usize),
    /// 3D impact: target, projectile, steps.
    imp3: ([usize; 3], [usize; 3], usize),
    /// Impact speeds (m/s).
    speeds: Vec<f64>,
    /// Drift: per side, steps at dt0, number of dt levels.
    drift: (usize, usize, usize),
}

// ---------------------------------------------------------------------------------------------
// Part 1: identity on random states
// ---------------------------------------------------------------------------------------------

/// One random state.
struct IdentityRow {
    dim: usize,
    set: &'static str,
    variant: Correction,
    seed: u64,
    particles: usize,
    mean_neighbours: f64,
    fallbacks: usize,
    sum_vf: f64,
    sum_power: f64,
    scale: f64,
    err: f64,
    force_sum_err: f64,
    torque_err: Option<f64>,
    wall: f64,
}

fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

// ---------------------------------------------------------------------------------------------
// Part 2 and 3: runs
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Case {
    Vibration,
    Impact { speed: f64 },
}

impl Case {
    fn name(self) -> &'static str {
        match self {
            Case::Vibration => "vibration",
            Case::Impact { .. } => "impact",
        }
    }
    fn speed(self) -> Option<f64> {
        match self {
            Case::Vibration => None,
            Case::Impact { speed } => Some(speed),
        }
    }
}

/// The material of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MatChoice {
    /// `material::paper_steel_elastic()` (linear EOS, elastic).
    PaperSteelElastic,
    /// `material::paper_steel()` (linear EOS, perfectly plastic, `Y = 1.2 GPa`).
    PaperSteel,
    /// `material::steel_mie_gruneisen()` (Mie-Grueneisen EOS: the pressure depends on `u`).
    SteelMieGruneisen,
}

impl MatChoice {
    fn material(self) -> Material {
        match self {
            MatChoice::PaperSteelElastic => material::paper_steel_elastic(),
            MatChoice::PaperSteel => material::paper_steel(),
            MatChoice::SteelMieGruneisen => material::steel_mie_gruneisen(),
        }
    }
}

/// What one run is.
#[derive(Clone, Debug)]
struct RunSpec {
    case: Case,
    material: MatChoice,
    dim: usize,
    variant: Correction,
    smoothing: SmoothingModel,
    viscosity: bool,
    update: EnergyUpdate,
    /// Vibration: `[n; D]`; impact: target then projectile sizes.
    target: [usize; 3],
    projectile: [usize; 3],
    steps: usize,
    fixed_dt: Option<f64>,
    /// Courant number (`SolverConfig::cfl`; the default except in the diagnosis reruns).
    cfl: f64,
    /// Hourglass control `alpha` (off except in the diagnosis reruns).
    hourglass: Option<f64>,
}

/// What one run measured.
#[derive(Clone, Debug)]
struct RunResult {
    spec: RunSpec,
    particles: usize,
    steps: u64,
    end_time: f64,
    /// Judged maxima (`energy_err`, `momentum_err`, `angular_err`) are taken over the stable
    /// window: every step of a stable run, the steps up to `unstable_from` of an unstable one.
    energy_err: f64,
    /// Whole-run maximum of the energy error (equal to `energy_err` for a stable run).
    energy_err_run: f64,
    /// Whole-run maximum of `|E_n - E_0|` relative to the largest energy magnitude the run has
    /// held so far, `max_(m <= n) (K_m + |U_m| + |W_m|)`: the scale of round-off in the sum.
    energy_err_held: f64,
    /// `max_n (K_n + |U_n| + |W_n|) / E_0`: how far the energies grew (1 for a stable run
    /// without internal energy of both signs); `energy_err_held` loses sensitivity by this
    /// factor.
    energy_growth: f64,
    energy_err_final: f64,
    /// Signed `(E_end - E_0) / E_0`.
    energy_change_final: f64,
    /// Explicit update only: the leading truncation term of its energy change,
    /// `-(dt/2) sum_n sum_i (S_i^(n+1) - S_i^n) : sym(L_i^n + L_i^(n+1)) / 2`, over `E_0`.
    predicted_change: Option<f64>,
    momentum_err: f64,
    angular_err: f64,
    /// Whole-run maxima (equal to the judged ones for a stable run).
    momentum_err_run: f64,
    angular_err_run: f64,
    identity_err: f64,
    eps_p_max: f64,
    fallbacks: u64,
    /// Particles that lost all neighbours and flew on (`IsolatedParticles::Ballistic`).
    isolated: u64,
    /// First step at which the kinetic energy exceeded the initial total energy by more
    /// than `UNSTABLE_EXCESS` of it (the last step of the stable window): the internal energy
    /// has turned negative, so the motion
    /// draws on a non-physical (unstable) mode. The budget can still balance exactly.
    unstable_from: Option<u64>,
    wall: f64,
    /// `(t, relative energy error)` after every step.
    history: Vec<(f64, f64)>,
    error: Option<String>,
}

impl RunResult {
    /// Completed every step.
    fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// Took at least one step: its maxima are measurements over the steps it took (a run that
    /// stopped is measured up to its stop).
    fn measured(&self) -> bool {
        self.steps > 0
    }
}

/// One dt level of the drift study.
struct DriftRow {
    update: EnergyUpdate,
    dt: f64,
    run: RunResult,
    order: Option<f64>,
}

/// A rerun of an unstable run with one change, to tell what its instability needs.
struct Diagnosis {
    /// Index of the unstable run in part 2.
    of: usize,
    /// The change.
    what: &'static str,
    run: RunResult,
}

// ---------------------------------------------------------------------------------------------
// The check
// ---------------------------------------------------------------------------------------------

impl Check for Energy {
    fn name(&self) -> &'static str {
        "energy"
    }

    fn description(&self) -> &'static str {
        "Energy and momentum conservation of the variational scheme: the semi-discrete identity \
         on random states, energy / momentum / angular momentum over elastic and elastic-plastic \
         runs per correction, smoothing and viscosity, and the drift of the explicit energy \
         update against dt"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let specs = run_specs(&plan);
        let (drift_spec, dt0) = drift_base(&plan)?;
        let levels = plan.drift.2;
        let n_id = 3 * 2 * 3 * plan.id_seeds as usize;
        let pb = progress::bar((n_id + specs.len() + 2 * levels) as u64, "energy", ctx.progress);

        // Part 1.
        let mut ident = Vec::new();
        for d in 1..=3 {
            for aniso in [false, true] {
                for v in Correction::ALL {
                    for seed in 0..plan.id_seeds {
                        let sd = 100 * d as u64 + 10 * seed + u64::from(aniso);
                        let n = plan.id_n[d - 1];
                        ident.push(match d {
                            1 => identity_one::<1>(n, aniso, v, sd),
                            2 => identity_one::<2>(n, aniso, v, sd),
                            _ => identity_one::<3>(n, aniso, v, sd),
                        });
                        pb.inc(1);
                    }
                }
            }
        }

        // Part 2.
        let mut runs = Vec::with_capacity(specs.len());
        for spec in &specs {
            runs.push(run_dispatch(spec));
            pb.inc(1);
        }
        // Diagnosis of the unstable runs: the same run at half the Courant number (twice the
        // steps: about the same end time) and with hourglass control.
        let mut diag = Vec::new();
        for (k, r) in runs.iter().enumerate() {
            if r.unstable_from.is_none() {
                continue;
            }
            for (what, spec) in diagnosis_specs(&r.spec) {
                diag.push(Diagnosis {
                    of: k,
                    what,
                    run: run_dispatch(&spec),
                });
            }
        }

        // Part 3.
        let mut drift = Vec::new();
        for update in [EnergyUpdate::Compatible, EnergyUpdate::Explicit] {
            let mut rows: Vec<DriftRow> = Vec::new();
            for k in 0..levels {
                let dt = dt0 / f64::from(1u32 << k);
                let spec = RunSpec {
                    update,
                    fixed_dt: Some(dt),
                    steps: drift_spec.steps << k,
                    ..drift_spec.clone()
                };
                let run = run_dispatch(&spec);
                let order = rows
                    .last()
                    .and_then(|prev| order(prev.run.energy_err, run.energy_err));
                rows.push(DriftRow {
                    update,
                    dt,
                    run,
                    order,
                });
                pb.inc(1);
            }
            drift.extend(rows);
        }
        pb.finish_and_clear();
        build_report(ctx.tier, &plan, &ident, &runs, &diag, &drift)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use sph_core::Mat;

    use super::identity::random_orthogonal;
    use super::runs::{order, scene_of};

    #[test]
    fn random_orthogonal_is_orthogonal() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let q = random_orthogonal::<3>(&mut rng);
        assert!((q.transpose() * q - Mat::<3>::identity()).norm() < 1e-14);
    }

    /// The impact scene: a 6 x 3 target below y = 0 and a 2 x 2 projectile on it, one
    /// lattice: the target's top row at `-dx/2` exactly, the nearest pair across the
    /// interface one spacing apart.
    #[test]
    fn impact_blocks_continue_the_lattice() {
        let spec = RunSpec {
            case: Case::Impact { speed: 100.0 },
            material: MatChoice::PaperSteel,
            dim: 2,
            variant: Correction::Fpm,
            smoothing: SmoothingModel::Tensor,
            viscosity: false,
            update: EnergyUpdate::Compatible,
            target: [6, 3, 0],
            projectile: [2, 2, 0],
            steps: 1,
            fixed_dt: None,
            cfl: DEFAULT_CFL,
            hourglass: None,
        };
        let p = scene_of(&spec).unwrap().build::<2>().unwrap().particles;
        assert_eq!(p.len(), 18 + 4);
        let top =
            p.x.iter()
                .map(|x| x[1])
                .filter(|&y| y < 0.0)
                .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(top.to_bits(), (-(0.5 * DX)).to_bits());
        // Nearest pair across the interface is one spacing apart.
        let mut dmin = f64::INFINITY;
        for i in 0..p.len() {
            for j in 0..p.len() {
                if p.body[i] != p.body[j] {
                    dmin = dmin.min((p.x[i] - p.x[j]).norm());
                }
            }
        }
        assert!((dmin - DX).abs() < 1e-15);
    }

    #[test]
    fn order_of_halving() {
        assert!((order(4e-6, 1e-6).unwrap() - 2.0).abs() < 1e-12);
        assert!(order(1e-15, 1e-16).is_none());
    }
}
