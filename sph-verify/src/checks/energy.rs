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

use std::fmt::Write as _;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sph_core::diagnostics::{cross3, pad3, EnergyNorm};
use sph_core::material::{self, Material};
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::solver::{EnergyUpdate, IsolatedParticles, Solver, SolverConfig, State, Viscosity};
use sph_core::testsets::{box_set, Distribution};
use sph_core::{Domain, Mat, Particles, SmoothingModel, Vect};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{loglog, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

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

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            id_n: [32, 10, 5],
            id_seeds: 2,
            vib2: (10, 100),
            imp2: ([12, 6], [6, 6], 60),
            vib3: (5, 40),
            imp3: ([6, 6, 3], [3, 3, 3], 30),
            speeds: vec![200.0, 800.0],
            drift: (8, 20, 3),
        },
        Tier::Standard => Plan {
            id_n: [64, 20, 8],
            id_seeds: 4,
            vib2: (20, 400),
            imp2: ([24, 12], [12, 12], 250),
            vib3: (8, 100),
            imp3: ([10, 10, 5], [5, 5, 5], 80),
            speeds: vec![200.0, 800.0],
            drift: (12, 40, 4),
        },
        Tier::Full => Plan {
            id_n: [128, 40, 12],
            id_seeds: 8,
            vib2: (30, 1000),
            imp2: ([40, 20], [20, 20], 600),
            vib3: (10, 300),
            imp3: ([16, 16, 8], [8, 8, 8], 200),
            speeds: vec![200.0, 400.0, 800.0],
            drift: (14, 50, 5),
        },
    }
}

fn variant_key(v: Correction) -> &'static str {
    match v {
        Correction::Fpm => "fpm",
        Correction::GradientOnly => "gradient_only",
        Correction::None => "none",
    }
}

/// Angular momentum is a target for this variant.
fn angular_required(v: Correction) -> bool {
    v != Correction::None
}

fn smoothing_name(s: SmoothingModel) -> &'static str {
    match s {
        SmoothingModel::ConstantScalar => "constant-scalar",
        SmoothingModel::Tensor => "tensor",
        SmoothingModel::DensityScaled { .. } => "density-scaled",
        SmoothingModel::TensorLimited(_) => "tensor-limited",
    }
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

/// A random orthogonal matrix (Gram-Schmidt on a random matrix).
fn random_orthogonal<const D: usize>(rng: &mut ChaCha8Rng) -> Mat<D> {
    loop {
        let a = Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let mut q = Mat::<D>::zeros();
        let mut ok = true;
        for c in 0..D {
            let mut v: Vect<D> = a.column(c).into_owned();
            for k in 0..c {
                let qk: Vect<D> = q.column(k).into_owned();
                v -= qk * qk.dot(&v);
            }
            let nv = v.norm();
            if nv < 1e-2 {
                ok = false;
                break;
            }
            q.set_column(c, &(v / nv));
        }
        if ok {
            return q;
        }
    }
}

/// `x x F`-type torque of `D`-vectors, as 3 components.
fn torque<const D: usize>(r: &Vect<D>, f: &Vect<D>) -> [f64; 3] {
    cross3(pad3(r), pad3(f))
}

fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn identity_one<const D: usize>(n: usize, aniso: bool, variant: Correction, seed: u64) -> IdentityRow {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(7919).wrapping_add(17));
    let set = box_set::<D>(n, ETA, Distribution::Jittered(0.3), seed);
    let np = set.x.len();
    let vol: Vec<f64> = set
        .vol
        .iter()
        .map(|v| v * (1.0 + rng.random_range(-0.2..0.2)))
        .collect();
    let g: Vec<Mat<D>> = if aniso {
        (0..np)
            .map(|_| {
                let q1 = random_orthogonal::<D>(&mut rng);
                let q2 = random_orthogonal::<D>(&mut rng);
                let a = Vect::<D>::from_fn(|_, _| rng.random_range(0.75..1.35));
                q1 * Mat::<D>::from_diagonal(&a) * q2 / set.h
            })
            .collect()
    } else {
        set.g.clone()
    };
    let v: Vec<Vect<D>> = (0..np)
        .map(|_| Vect::<D>::from_fn(|_, _| 100.0 * rng.random_range(-1.0..1.0)))
        .collect();
    let s: Vec<Mat<D>> = (0..np)
        .map(|i| {
            let a = Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            (a + a.transpose()) * (0.5e9 * vol[i])
        })
        .collect();
    let t = Instant::now();
    let op = build_from_tensors(
        &set.x,
        &vol,
        &g,
        &Domain::open(),
        OperatorConfig {
            correction: variant,
            ..Default::default()
        },
    );
    let mut l = vec![Mat::<D>::zeros(); np];
    let mut at = vec![Vect::<D>::zeros(); np];
    op.velocity_gradient(&v, &mut l);
    op.apply_transpose(&s, &mut at);
    let wall = t.elapsed().as_secs_f64();
    let f: Vec<Vect<D>> = at.iter().map(|a| -a).collect();
    let mut sum_vf = 0.0;
    let mut scale = 0.0;
    let mut sum_power = 0.0;
    let mut fsum = Vect::<D>::zeros();
    let mut fabs = 0.0;
    let xc: Vect<D> = set.x.iter().sum::<Vect<D>>() / np as f64;
    let mut tsum = [0.0; 3];
    let mut tabs = 0.0;
    for i in 0..np {
        let vf = v[i].dot(&f[i]);
        sum_vf += vf;
        scale += vf.abs();
        let eps_dot = (l[i] + l[i].transpose()) * 0.5;
        sum_power += s[i].dot(&eps_dot);
        fsum += f[i];
        fabs += f[i].norm();
        let r = set.x[i] - xc;
        let tq = torque(&r, &f[i]);
        for k in 0..3 {
            tsum[k] += tq[k];
        }
        tabs += r.norm() * f[i].norm();
    }
    IdentityRow {
        dim: D,
        set: if aniso { "jittered+anisotropic" } else { "jittered" },
        variant,
        seed,
        particles: np,
        mean_neighbours: op.nl.pairs() as f64 / np as f64,
        fallbacks: op.fallbacks.total(),
        sum_vf,
        sum_power,
        scale,
        err: (sum_vf + sum_power).abs() / scale,
        force_sum_err: fsum.norm() / fabs,
        torque_err: (D > 1).then(|| norm3(tsum) / tabs),
        wall,
    }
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

/// A free block of `n^D` particles with a smooth initial velocity field: a sine shear, a
/// uniform expansion and a rigid rotation, `v_k = 20 sin(pi xi_(k+1)) + 30 (xi_k - 1/2)` m/s
/// plus `omega x (x - x_c)` with `|omega| L/2 = 15 m/s`, `xi = x / L`.
fn vibration_block<const D: usize>(n: usize, rho0: f64) -> Particles<D> {
    let mut p = Particles::<D>::new();
    let l = n as f64 * DX;
    let omega = [0.3, -0.5, 1.0];
    let onorm = norm3(omega);
    let w = 15.0 / (0.5 * l) / onorm;
    for flat in 0..n.pow(D as u32) {
        let mut x = Vect::<D>::zeros();
        let mut r = flat;
        for k in 0..D {
            x[k] = ((r % n) as f64 + 0.5) * DX;
            r /= n;
        }
        let mut v = Vect::<D>::zeros();
        for k in 0..D {
            v[k] = 20.0 * (std::f64::consts::PI * x[(k + 1) % D] / l).sin() + 30.0 * (x[k] / l - 0.5);
        }
        let rc = pad3(&x.map(|c| c - 0.5 * l));
        let om = if D == 2 {
            [0.0, 0.0, w * onorm]
        } else {
            [w * omega[0], w * omega[1], w * omega[2]]
        };
        let rot = cross3(om, rc);
        for k in 0..D {
            v[k] += rot[k];
        }
        p.push(x, v, rho0 * DX.powi(D as i32), rho0, ETA * DX, 0, 0);
    }
    p
}

/// A target block (`target` particles per axis, below `x_(D-1) = 0`) and a projectile block
/// on top of it (continuing the lattice, shifted off-centre by 2 spacings along `x_0`) moving
/// at `-speed` along `x_(D-1)`.
fn impact_blocks<const D: usize>(
    target: &[usize; 3],
    projectile: &[usize; 3],
    speed: f64,
    rho0: f64,
) -> Particles<D> {
    let mut p = Particles::<D>::new();
    let m = rho0 * DX.powi(D as i32);
    let up = D - 1;
    for (body, dims) in [(0u32, target), (1u32, projectile)] {
        let count: usize = dims[..D].iter().product();
        for flat in 0..count {
            let mut x = Vect::<D>::zeros();
            let mut r = flat;
            for k in 0..D {
                let i = r % dims[k];
                r /= dims[k];
                x[k] = if k == up {
                    if body == 0 {
                        -((i as f64) + 0.5) * DX
                    } else {
                        ((i as f64) + 0.5) * DX
                    }
                } else {
                    let shift = if body == 1 {
                        (target[k] - projectile[k]) / 2 + if k == 0 { 2 } else { 0 }
                    } else {
                        0
                    };
                    ((i + shift) as f64 + 0.5) * DX
                };
            }
            let mut v = Vect::<D>::zeros();
            if body == 1 {
                v[up] = -speed;
            }
            p.push(x, v, m, rho0, ETA * DX, body, 0);
        }
    }
    p
}

fn solver_config(spec: &RunSpec) -> SolverConfig {
    SolverConfig {
        smoothing: spec.smoothing,
        operator: OperatorConfig {
            correction: spec.variant,
            ..Default::default()
        },
        fixed_dt: spec.fixed_dt,
        cfl: spec.cfl,
        hourglass: spec.hourglass,
        energy_update: spec.update,
        viscosity: spec.viscosity.then_some(VISCOSITY),
        // A particle knocked out of its neighbourhood (spall of the weaker variants at
        // 800 m/s) flies on ballistically, counted in `isolated_events`: the budget is what
        // this check measures, and a lone particle keeps it.
        isolated: IsolatedParticles::Ballistic,
        ..Default::default()
    }
}

fn build_solver<const D: usize>(spec: &RunSpec) -> Result<Solver<D>, String> {
    let mat = spec.material.material();
    let p: Particles<D> = match spec.case {
        Case::Vibration => vibration_block::<D>(spec.target[0], mat.rho0),
        Case::Impact { speed } => impact_blocks::<D>(&spec.target, &spec.projectile, speed, mat.rho0),
    };
    let n = p.len();
    let mut s = Solver::new(
        State::new(p, vec![None; n]),
        vec![mat],
        Domain::open(),
        solver_config(spec),
    )
    .map_err(|e| format!("setup: {e}"))?;
    s.discard_last_good();
    Ok(s)
}

/// Momentum and angular momentum about `c` of the current state.
fn momenta<const D: usize>(s: &Solver<D>, c: &Vect<D>) -> ([f64; 3], [f64; 3]) {
    let p = &s.state.particles;
    let mut mom = [0.0; 3];
    let mut ang = [0.0; 3];
    for i in 0..p.len() {
        let mv = pad3(&(p.v[i] * p.m[i]));
        let j = cross3(pad3(&(p.x[i] - c)), mv);
        for k in 0..3 {
            mom[k] += mv[k];
            ang[k] += j[k];
        }
    }
    (mom, ang)
}

/// The semi-discrete identity on the solver's current state: forces and `L(v)` of the same
/// operator, relative to `sum |v . F|`.
fn solver_identity<const D: usize>(s: &Solver<D>) -> f64 {
    let v = &s.state.particles.v;
    let sv = s.stress_volume();
    let mut a = 0.0;
    let mut b = 0.0;
    let mut scale = 0.0;
    for i in 0..v.len() {
        let vf = v[i].dot(&s.forces()[i]);
        a += vf;
        scale += vf.abs();
        let l = &s.velocity_gradient()[i];
        b += sv[i].dot(&((l + l.transpose()) * 0.5));
    }
    if scale > 0.0 {
        (a + b).abs() / scale
    } else {
        0.0
    }
}

fn run_one<const D: usize>(spec: &RunSpec) -> RunResult {
    let mut res = RunResult {
        spec: spec.clone(),
        particles: 0,
        steps: 0,
        end_time: 0.0,
        energy_err: 0.0,
        energy_err_run: 0.0,
        energy_err_held: 0.0,
        energy_growth: 1.0,
        energy_err_final: 0.0,
        energy_change_final: 0.0,
        predicted_change: None,
        momentum_err: 0.0,
        angular_err: 0.0,
        momentum_err_run: 0.0,
        angular_err_run: 0.0,
        identity_err: 0.0,
        eps_p_max: 0.0,
        fallbacks: 0,
        isolated: 0,
        unstable_from: None,
        wall: 0.0,
        history: Vec::new(),
        error: None,
    };
    let t_setup = Instant::now();
    let mut s = match build_solver::<D>(spec) {
        Ok(s) => s,
        Err(e) => {
            res.error = Some(e);
            return res;
        }
    };
    res.wall += t_setup.elapsed().as_secs_f64();
    let p = &s.state.particles;
    res.particles = p.len();
    let mtot: f64 = p.m.iter().sum();
    let c: Vect<D> = p.x.iter().zip(&p.m).map(|(x, m)| x * *m).sum::<Vect<D>>() / mtot;
    let pscale: f64 = p.m.iter().zip(&p.v).map(|(m, v)| m * v.norm()).sum();
    let jscale: f64 = (0..p.len())
        .map(|i| p.m[i] * (p.x[i] - c).norm() * p.v[i].norm())
        .sum();
    let d0 = s.diagnostics();
    let e_ref = EnergyNorm::InitialKineticInternal.scale(&d0);
    let mut held = e_ref + d0.boundary_work.abs();
    let (p0, j0) = momenta(&s, &c);
    res.identity_err = solver_identity(&s);
    let explicit = spec.update == EnergyUpdate::Explicit;
    // Stress-volume and velocity gradient of the previous step by particle id (the solver
    // re-sorts its particles).
    let by_id = |s: &Solver<D>| -> (Vec<Mat<D>>, Vec<Mat<D>>) {
        let n = s.len();
        let mut sv = vec![Mat::<D>::zeros(); n];
        let mut l = vec![Mat::<D>::zeros(); n];
        for (k, &id) in s.state.particles.id.iter().enumerate() {
            sv[id as usize] = s.stress_volume()[k];
            l[id as usize] = s.velocity_gradient()[k];
        }
        (sv, l)
    };
    let mut prev = if explicit { Some(by_id(&s)) } else { None };
    let mut predicted = 0.0;
    for _ in 0..spec.steps {
        let t = Instant::now();
        let r = s.step();
        res.wall += t.elapsed().as_secs_f64();
        if let Err(e) = r {
            res.error = Some(e.to_string());
            break;
        }
        if let Some((sv0, l0)) = &prev {
            let (sv1, l1) = by_id(&s);
            let dt = s.dt_last;
            for i in 0..sv1.len() {
                let l = (l0[i] + l1[i]) * 0.5;
                predicted -= 0.5 * dt * (sv1[i] - sv0[i]).dot(&((l + l.transpose()) * 0.5));
            }
            prev = Some((sv1, l1));
        }
        let d = s.diagnostics();
        let signed = (d.total - d0.total) / e_ref;
        let e = signed.abs();
        held = held.max(d.kinetic + d.internal.abs() + d.boundary_work.abs());
        res.energy_err_held = res.energy_err_held.max((d.total - d0.total).abs() / held);
        res.energy_err_run = res.energy_err_run.max(e);
        res.energy_err_final = e;
        res.energy_change_final = signed;
        res.history.push((d.t, e));
        let (pm, jm) = momenta(&s, &c);
        let (em, ej) = (norm3(sub3(pm, p0)) / pscale, norm3(sub3(jm, j0)) / jscale);
        res.momentum_err_run = res.momentum_err_run.max(em);
        res.angular_err_run = res.angular_err_run.max(ej);
        // The conservation targets judge the stable window (see `RunResult::energy_err`),
        // which includes the onset step itself: a jump in energy cannot hide as an onset.
        if res.unstable_from.is_none() {
            res.energy_err = res.energy_err.max(e);
            res.momentum_err = res.momentum_err.max(em);
            res.angular_err = res.angular_err.max(ej);
            // Only where energy is conserved does a kinetic-energy excess mean instability
            // (the explicit update drifts by construction).
            if !explicit && d.kinetic > (d0.kinetic + d0.internal) * (1.0 + UNSTABLE_EXCESS) {
                res.unstable_from = Some(s.state.step);
            }
        }
        res.identity_err = res.identity_err.max(solver_identity(&s));
        res.eps_p_max = d.eps_p_max;
    }
    res.energy_growth = held / e_ref;
    if explicit {
        res.predicted_change = Some(predicted / e_ref);
    }
    res.steps = s.state.step;
    res.end_time = s.state.t;
    res.fallbacks = s.fallbacks_total;
    res.isolated = s.isolated_events;
    res
}

fn run_dispatch(spec: &RunSpec) -> RunResult {
    match spec.dim {
        2 => run_one::<2>(spec),
        3 => run_one::<3>(spec),
        _ => run_one::<1>(spec),
    }
}

/// The runs of part 2.
fn run_specs(plan: &Plan) -> Vec<RunSpec> {
    let mut specs = Vec::new();
    let base = |case: Case, dim, variant, smoothing, viscosity, target, projectile, steps| RunSpec {
        case,
        material: match case {
            Case::Vibration => MatChoice::PaperSteelElastic,
            Case::Impact { .. } => MatChoice::PaperSteel,
        },
        dim,
        variant,
        smoothing,
        viscosity,
        update: EnergyUpdate::Compatible,
        target,
        projectile,
        steps,
        fixed_dt: None,
        cfl: DEFAULT_CFL,
        hourglass: None,
    };
    let smoothings = [SmoothingModel::ConstantScalar, SmoothingModel::Tensor];
    let fastest = plan.speeds.iter().copied().fold(0.0, f64::max);
    let (t2, p2, steps_i2) = plan.imp2;
    let (t2, p2) = ([t2[0], t2[1], 0], [p2[0], p2[1], 0]);
    for v in Correction::ALL {
        for sm in smoothings {
            for visc in [false, true] {
                let (n, steps) = plan.vib2;
                specs.push(base(Case::Vibration, 2, v, sm, visc, [n, n, 0], [0; 3], steps));
                for &speed in &plan.speeds {
                    specs.push(base(Case::Impact { speed }, 2, v, sm, visc, t2, p2, steps_i2));
                }
            }
        }
        // A pressure that depends on the internal energy (Mie-Grueneisen steel).
        specs.push(RunSpec {
            material: MatChoice::SteelMieGruneisen,
            ..base(
                Case::Impact { speed: fastest },
                2,
                v,
                SmoothingModel::Tensor,
                true,
                t2,
                p2,
                steps_i2,
            )
        });
    }
    // 3D subset: tensor smoothing, vibration without viscosity, impact (fastest speed) with.
    for v in Correction::ALL {
        let (n, steps) = plan.vib3;
        specs.push(base(
            Case::Vibration,
            3,
            v,
            SmoothingModel::Tensor,
            false,
            [n, n, n],
            [0; 3],
            steps,
        ));
        let (t, p, steps) = plan.imp3;
        specs.push(base(
            Case::Impact { speed: fastest },
            3,
            v,
            SmoothingModel::Tensor,
            true,
            t,
            p,
            steps,
        ));
    }
    specs
}

/// The drift study: base spec and the CFL time step of its first step.
fn drift_base(plan: &Plan) -> Result<(RunSpec, f64), CheckError> {
    let (n, steps, _) = plan.drift;
    let spec = RunSpec {
        case: Case::Vibration,
        material: MatChoice::PaperSteelElastic,
        dim: 2,
        variant: Correction::Fpm,
        smoothing: SmoothingModel::Tensor,
        viscosity: false,
        update: EnergyUpdate::Compatible,
        target: [n, n, 0],
        projectile: [0; 3],
        steps,
        fixed_dt: None,
        cfl: DEFAULT_CFL,
        hourglass: None,
    };
    let s = build_solver::<2>(&spec).map_err(CheckError::Solver)?;
    Ok((spec, s.time_step()))
}

/// One dt level of the drift study.
struct DriftRow {
    update: EnergyUpdate,
    dt: f64,
    run: RunResult,
    order: Option<f64>,
}

fn update_name(u: EnergyUpdate) -> &'static str {
    match u {
        EnergyUpdate::Compatible => "compatible",
        EnergyUpdate::Explicit => "explicit",
    }
}

/// Observed order between errors at `dt` and `dt / 2`; `None` when either is round-off.
fn order(e_coarse: f64, e_fine: f64) -> Option<f64> {
    (e_coarse > 1e-13 && e_fine > 1e-13 && e_coarse.is_finite() && e_fine.is_finite())
        .then(|| (e_coarse / e_fine).log2())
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

fn opt_cell(x: Option<f64>) -> Cell {
    x.map_or_else(|| Cell::Text("-".into()), Cell::Num)
}

fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), fmt_num)
}

fn max_of(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, f64::max)
}

fn pass_str(b: bool) -> String {
    if b { "PASS" } else { "**FAIL**" }.to_owned()
}

/// A run's name in report lists: case (and speed), dimension, variant, smoothing, viscosity.
fn run_label(spec: &RunSpec) -> String {
    format!(
        "{}{} {}D {} {} viscosity {}",
        spec.case.name(),
        spec.case
            .speed()
            .map_or_else(String::new, |v| format!(" {} m/s", fmt_num(v))),
        spec.dim,
        spec.variant.name(),
        smoothing_name(spec.smoothing),
        if spec.viscosity { "on" } else { "off" },
    )
}

/// A rerun of an unstable run with one change, to tell what its instability needs.
struct Diagnosis {
    /// Index of the unstable run in part 2.
    of: usize,
    /// The change.
    what: &'static str,
    run: RunResult,
}

/// The diagnosis reruns of an unstable run: half the Courant number with twice the steps
/// (about the same end time), and the default Courant number with hourglass control.
fn diagnosis_specs(spec: &RunSpec) -> Vec<(&'static str, RunSpec)> {
    vec![
        (
            DIAG_HALF_CFL,
            RunSpec {
                cfl: spec.cfl / 2.0,
                steps: 2 * spec.steps,
                ..spec.clone()
            },
        ),
        (
            DIAG_HOURGLASS,
            RunSpec {
                hourglass: Some(DIAGNOSIS_HOURGLASS),
                ..spec.clone()
            },
        ),
    ]
}

/// The diagnosis reruns as a table.
fn diagnosis_table(runs: &[RunResult], diag: &[Diagnosis]) -> Table {
    let mut t = Table::new(
        "diagnosis",
        &[
            "run",
            "rerun_with",
            "cfl",
            "hourglass",
            "steps",
            "end_time",
            "unstable_from_step",
            "energy_err",
            "energy_err_whole_run",
            "momentum_err",
            "angular_err",
            "fallbacks_total",
            "isolated_events",
            "error",
        ],
    );
    for d in diag {
        let r = &d.run;
        t.push(vec![
            run_label(&runs[d.of].spec).into(),
            d.what.into(),
            r.spec.cfl.into(),
            opt_cell(r.spec.hourglass),
            r.steps.into(),
            r.end_time.into(),
            opt_cell(r.unstable_from.map(|k| k as f64)),
            run_failed_cell(r, r.energy_err),
            run_failed_cell(r, r.energy_err_run),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
            r.fallbacks.into(),
            r.isolated.into(),
            r.error.clone().unwrap_or_default().into(),
        ]);
    }
    t
}

/// A measurement of a run; `failed` only if the run took no step at all.
fn run_failed_cell(r: &RunResult, x: f64) -> Cell {
    match &r.error {
        Some(e) if !r.measured() => Cell::Failed(format!("run failed: {e}")),
        _ => Cell::Num(x),
    }
}

fn build_report(
    tier: Tier,
    plan: &Plan,
    ident: &[IdentityRow],
    runs: &[RunResult],
    diag: &[Diagnosis],
    drift: &[DriftRow],
) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("energy", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKineticInternal);

    for t in tables(ident, runs, drift) {
        rep.table(t);
    }
    if !diag.is_empty() {
        rep.table(diagnosis_table(runs, diag));
    }
    rep.metric("diagnosis_runs", diag.len() as f64);
    rep.metric(
        "diagnosis_runs_stable",
        diag.iter()
            .filter(|d| d.run.ok() && d.run.unstable_from.is_none())
            .count() as f64,
    );

    // ---- metrics and targets
    let id_max = max_of(ident.iter().map(|r| r.err));
    rep.metric("energy_identity_err_max", id_max);
    rep.metric("identity_states", ident.len() as f64);
    let force_sum_max = max_of(ident.iter().map(|r| r.force_sum_err));
    rep.metric("force_sum_err_max", force_sum_max);
    // Conservation is measured over every step a run took (up to its stop, if it stopped; up
    // to its onset, if it became unstable).
    let ok_runs: Vec<&RunResult> = runs.iter().filter(|r| r.measured()).collect();
    let completed = runs.iter().filter(|r| r.ok()).count();
    // A run that a guard stopped after it had become unstable is counted as unstable (the stop
    // is the consequence of the instability), not as a failed run.
    let failed_runs: Vec<&RunResult> = runs.iter().filter(|r| !r.ok()).collect();
    let stopped_stable = |r: &&&RunResult| !r.ok() && r.unstable_from.is_none();
    rep.metric("runs_total", runs.len() as f64);
    rep.metric(
        "runs_failed",
        failed_runs.iter().filter(stopped_stable).count() as f64,
    );
    rep.metric(
        "runs_stopped_after_unstable",
        failed_runs.iter().filter(|r| r.unstable_from.is_some()).count() as f64,
    );
    rep.metric(
        "isolated_events_total",
        runs.iter().map(|r| r.isolated).sum::<u64>() as f64,
    );
    rep.metric(
        "runs_unstable",
        runs.iter().filter(|r| r.unstable_from.is_some()).count() as f64,
    );
    let solver_id_max = max_of(ok_runs.iter().map(|r| r.identity_err));
    rep.metric("solver_identity_err_max", solver_id_max);
    let energy_max = max_of(
        ok_runs.iter().map(|r| r.energy_err).chain(
            drift
                .iter()
                .filter(|d| d.update == EnergyUpdate::Compatible && d.run.ok())
                .map(|d| d.run.energy_err),
        ),
    );
    rep.metric("energy_drift_max", energy_max);
    // The same maxima over whole runs, unstable windows included (reported, not judged).
    rep.metric(
        "energy_drift_max_whole_runs",
        max_of(ok_runs.iter().map(|r| r.energy_err_run)),
    );
    rep.metric(
        "energy_err_held_max",
        max_of(ok_runs.iter().map(|r| r.energy_err_held)),
    );
    let mom_max = max_of(ok_runs.iter().map(|r| r.momentum_err));
    rep.metric("momentum_err_max", mom_max);
    let ang_max = max_of(
        ok_runs
            .iter()
            .filter(|r| angular_required(r.spec.variant))
            .map(|r| r.angular_err),
    );
    rep.metric("angular_momentum_err_max", ang_max);
    let impacts: Vec<&RunResult> = runs
        .iter()
        .filter(|r| matches!(r.spec.case, Case::Impact { .. }))
        .collect();
    let eps_p_min = impacts
        .iter()
        .filter(|r| r.measured())
        .map(|r| r.eps_p_max)
        .fold(f64::INFINITY, f64::min);
    let eps_p_min = if eps_p_min.is_finite() { eps_p_min } else { 0.0 };
    rep.metric("impact_eps_p_max_min", eps_p_min);
    rep.metric(
        "impact_eps_p_max_max",
        max_of(impacts.iter().filter(|r| r.measured()).map(|r| r.eps_p_max)),
    );

    struct VariantSummary {
        v: Correction,
        identity: f64,
        torque: Option<f64>,
        energy: f64,
        momentum: f64,
        angular: f64,
        solver_identity: f64,
        runs: usize,
        failed: usize,
        unstable: usize,
        stopped_unstable: usize,
        held: f64,
        fallbacks: u64,
    }
    let mut per_variant = Vec::new();
    for v in Correction::ALL {
        let key = variant_key(v);
        let idr: Vec<&IdentityRow> = ident.iter().filter(|r| r.variant == v).collect();
        let rr: Vec<&&RunResult> = ok_runs.iter().filter(|r| r.spec.variant == v).collect();
        let s = VariantSummary {
            v,
            identity: max_of(idr.iter().map(|r| r.err)),
            torque: idr.iter().filter_map(|r| r.torque_err).reduce(f64::max),
            energy: max_of(rr.iter().map(|r| r.energy_err)),
            momentum: max_of(rr.iter().map(|r| r.momentum_err)),
            angular: max_of(rr.iter().map(|r| r.angular_err)),
            solver_identity: max_of(rr.iter().map(|r| r.identity_err)),
            runs: runs.iter().filter(|r| r.spec.variant == v).count(),
            failed: failed_runs
                .iter()
                .filter(|r| r.spec.variant == v)
                .filter(stopped_stable)
                .count(),
            unstable: runs
                .iter()
                .filter(|r| r.spec.variant == v && r.unstable_from.is_some())
                .count(),
            stopped_unstable: runs
                .iter()
                .filter(|r| r.spec.variant == v && !r.ok() && r.unstable_from.is_some())
                .count(),
            held: max_of(rr.iter().map(|r| r.energy_err_held)),
            fallbacks: rr.iter().map(|r| r.fallbacks).sum(),
        };
        rep.metric(format!("{key}_energy_identity_err_max"), s.identity);
        if let Some(tq) = s.torque {
            rep.metric(format!("{key}_torque_err_max"), tq);
        }
        rep.metric(format!("{key}_energy_drift_max"), s.energy);
        rep.metric(format!("{key}_momentum_err_max"), s.momentum);
        rep.metric(format!("{key}_angular_momentum_err_max"), s.angular);
        rep.metric(format!("{key}_runs_failed"), s.failed as f64);
        rep.metric(format!("{key}_runs_unstable"), s.unstable as f64);
        rep.metric(format!("{key}_fallbacks_total"), s.fallbacks as f64);
        per_variant.push(s);
    }

    // Drift.
    let drift_of = |u: EnergyUpdate| -> Vec<&DriftRow> { drift.iter().filter(|d| d.update == u).collect() };
    let expl = drift_of(EnergyUpdate::Explicit);
    let comp = drift_of(EnergyUpdate::Compatible);
    // A drift run that failed or became unstable (fpm: stability is required; only compatible
    // runs are tested for it) fails the study.
    let drift_failed = drift
        .iter()
        .filter(|d| !d.run.ok() || d.run.unstable_from.is_some())
        .count();
    let expl_order = expl.last().and_then(|d| d.order);
    if let Some(p) = expl_order {
        rep.metric("explicit_drift_order", p);
    }
    let expl_orders: Vec<f64> = expl.iter().filter_map(|d| d.order).collect();
    if let (Some(lo), Some(hi)) = (
        expl_orders.iter().copied().reduce(f64::min),
        expl_orders.iter().copied().reduce(f64::max),
    ) {
        rep.metric("explicit_drift_order_min", lo);
        rep.metric("explicit_drift_order_max", hi);
    }
    let expl_coarse = expl.first().map_or(f64::NAN, |d| d.run.energy_err);
    let expl_fine = expl.last().map_or(f64::NAN, |d| d.run.energy_err);
    rep.metric("explicit_drift_err_coarsest", expl_coarse);
    rep.metric("explicit_drift_err_finest", expl_fine);
    let comp_max = max_of(comp.iter().map(|d| d.run.energy_err));
    rep.metric("compatible_drift_err_max", comp_max);
    rep.metric("drift_runs_failed", drift_failed as f64);
    if let Some(r) = expl
        .last()
        .filter(|d| d.run.ok())
        .and_then(|d| d.run.predicted_change.map(|p| d.run.energy_change_final / p))
    {
        rep.metric("explicit_drift_over_predicted", r);
    }

    // Pass per target.
    struct Target {
        what: String,
        variants: String,
        criterion: String,
        measured: String,
        pass: Option<bool>,
    }
    let mut targets: Vec<Target> = Vec::new();
    for s in &per_variant {
        let n = s.v.name();
        targets.push(Target {
            what: "semi-discrete identity, random states".into(),
            variants: n.into(),
            criterion: format!("≤ {}", fmt_num(IDENTITY_TOL)),
            measured: fmt_num(s.identity),
            pass: Some(s.identity <= IDENTITY_TOL),
        });
        targets.push(Target {
            what: "semi-discrete identity, solver states (every step)".into(),
            variants: n.into(),
            criterion: format!("≤ {}", fmt_num(IDENTITY_TOL)),
            measured: fmt_num(s.solver_identity),
            pass: Some(s.solver_identity <= IDENTITY_TOL),
        });
        targets.push(Target {
            what: "runs completed (or stopped only after becoming unstable)".into(),
            variants: n.into(),
            criterion: "all".into(),
            measured: if s.stopped_unstable > 0 {
                format!(
                    "{} of {} completed, {} stopped after the onset",
                    s.runs - s.failed - s.stopped_unstable,
                    s.runs,
                    s.stopped_unstable
                )
            } else {
                format!("{} of {}", s.runs - s.failed, s.runs)
            },
            pass: Some(s.failed == 0),
        });
        // Stability is required of the paper's operator; for the comparison variants it is a
        // finding (the stability check maps it), and their conservation is judged over the
        // stable window.
        let stable_required = s.v == Correction::Fpm;
        targets.push(Target {
            what: format!(
                "runs stable (kinetic energy never above E_0 (1 + {}))",
                fmt_num(UNSTABLE_EXCESS)
            ),
            variants: n.into(),
            criterion: if stable_required {
                "all".into()
            } else {
                "reported only".into()
            },
            measured: format!("{} of {}", s.runs - s.unstable, s.runs),
            pass: stable_required.then_some(s.unstable == 0),
        });
        targets.push(Target {
            what: "energy error, compatible runs (stable window)".into(),
            variants: n.into(),
            criterion: format!("≤ {}", fmt_num(ENERGY_TOL)),
            measured: fmt_num(s.energy),
            pass: Some(s.energy <= ENERGY_TOL),
        });
        targets.push(Target {
            what: "energy error over whole runs, relative to the largest energy held".into(),
            variants: n.into(),
            criterion: format!("≤ {}", fmt_num(ENERGY_TOL)),
            measured: fmt_num(s.held),
            pass: Some(s.held <= ENERGY_TOL),
        });
        targets.push(Target {
            what: "linear momentum error (stable window)".into(),
            variants: n.into(),
            criterion: format!("≤ {}", fmt_num(MOMENTUM_TOL)),
            measured: fmt_num(s.momentum),
            pass: Some(s.momentum <= MOMENTUM_TOL),
        });
        targets.push(Target {
            what: "angular momentum error (stable window)".into(),
            variants: n.into(),
            criterion: if angular_required(s.v) {
                format!("≤ {}", fmt_num(ANGULAR_TOL))
            } else {
                "reported only".into()
            },
            measured: fmt_num(s.angular),
            pass: angular_required(s.v).then_some(s.angular <= ANGULAR_TOL),
        });
    }
    let impacts_ok = impacts.iter().all(|r| r.measured());
    targets.push(Target {
        what: "plasticity ran in every impact (eps_p_max > 0)".into(),
        variants: "all".into(),
        criterion: "> 0".into(),
        measured: format!("min over impacts {}", fmt_num(eps_p_min)),
        pass: Some(impacts_ok && !impacts.is_empty() && eps_p_min > 0.0),
    });
    targets.push(Target {
        what: "compatible update at every dt of the drift study".into(),
        variants: "fpm".into(),
        criterion: format!("≤ {}", fmt_num(ENERGY_TOL)),
        measured: fmt_num(comp_max),
        pass: Some(drift_failed == 0 && comp_max <= ENERGY_TOL),
    });
    targets.push(Target {
        what: "explicit update converges (observed order, finest pair)".into(),
        variants: "fpm".into(),
        criterion: format!(
            "≥ {} (reference: ~2 expected by the issue)",
            fmt_num(MIN_EXPLICIT_ORDER)
        ),
        measured: opt_num(expl_order),
        pass: Some(expl_order.is_some_and(|p| p >= MIN_EXPLICIT_ORDER)),
    });
    let pass = targets.iter().all(|t| t.pass != Some(false));
    let n_fail = targets.iter().filter(|t| t.pass == Some(false)).count();
    let none_ang = per_variant
        .iter()
        .find(|s| s.v == Correction::None)
        .map_or(f64::NAN, |s| s.angular);
    rep.verdict(
        pass,
        format!(
            "{}: identity max {} (random states), {} (solver states); compatible runs: energy \
             {}, momentum {}, angular momentum {} (fpm/gradient-only; none: {}); explicit drift \
             order {}; {} of {} runs completed{}{}",
            if pass { "PASS" } else { "FAIL" },
            fmt_num(id_max),
            fmt_num(solver_id_max),
            fmt_num(energy_max),
            fmt_num(mom_max),
            fmt_num(ang_max),
            fmt_num(none_ang),
            opt_num(expl_order),
            completed,
            runs.len(),
            {
                let unstable: Vec<String> = per_variant
                    .iter()
                    .filter(|s| s.unstable > 0)
                    .map(|s| format!("{} {}", s.unstable, s.v.name()))
                    .collect();
                if unstable.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; unstable runs (conservation judged up to the onset): {}",
                        unstable.join(", ")
                    )
                }
            },
            if n_fail > 0 {
                format!("; {n_fail} target(s) failed")
            } else {
                String::new()
            }
        ),
    );

    // ---- markdown
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Energy and momentum conservation of the variational scheme (METHOD.md §6 \"Variational \
         forces\", §7 \"Time integration\", §15.2)."
    );
    let _ = writeln!(md, "\n## Definitions\n");
    let _ = writeln!(
        md,
        "- **Semi-discrete identity.** With `F_n = -sum_i V_i V_n sigma_i g_in` (the adjoint of \
         the velocity gradient `L_i = sum_j V_j v_j g_ij^T`) and `eps_dot_i = sym(L_i)`, \
         `e_id = |sum_n v_n . F_n + sum_i V_i sigma_i : eps_dot_i| / sum_n |v_n . F_n|`. \
         Random states: box lattice with {} / {} / {} particles per side (1D / 2D / 3D), \
         jittered by ±0.3 dx, volumes `dx^D (1 ± 0.2)`, `h = {ETA} dx`; velocities uniform in \
         ±100 m/s per component; stresses random symmetric with entries up to 1 GPa; \
         smoothing either scalar (`jittered`) or a random anisotropic \
         `G = Q1 diag(a) Q2 / h`, `a` uniform in [0.75, 1.35], `Q1`, `Q2` random rotations \
         (`jittered+anisotropic`); {} seeds per dimension, set and variant. Also \
         `force_sum_err = |sum F| / sum |F|` and \
         `torque_err = |sum (x - x_c) x F| / sum |x - x_c| |F|` (`x_c` the centroid). \
         *Solver states*: the same `e_id` on the solver's state at `t = 0` and after every \
         step of every run (forces `F` and `L(v^(n+1))` of the operator at `x^(n+1)`).",
        plan.id_n[0], plan.id_n[1], plan.id_n[2], plan.id_seeds
    );
    let _ = writeln!(
        md,
        "- **Runs.** `vibration`: a free {n}x{n} block (2D; {n3}^3 in 3D), `dx = 1 mm`, \
         `h = {ETA} dx`, paper steel, elastic (`K = 466.7 GPa`, `G = 70 GPa`), initial velocity \
         `v_k = 20 sin(pi x_(k+1)/L) + 30 (x_k/L - 1/2)` m/s plus a rigid rotation of \
         15 m/s at the block's half-width. `impact`: a target block of {t0}x{t1} (3D \
         {t30}x{t31}x{t32}) at rest and a projectile block of {p0}x{p1} (3D {p30}x{p31}x{p32}) \
         on top of it, continuing the lattice (no gap), shifted 2 spacings off-centre, moving \
         down at the impact speed; paper steel, perfectly plastic with `Y = 1.2 GPa`; \
         continuum contact (METHOD.md §11.1: the two bodies couple as one continuum). Speeds: {speeds} \
         m/s in 2D, the fastest in 3D. Every variant x smoothing (`constant-scalar`, `tensor`) x \
         viscosity (`off`, `on`: bulk viscosity `c_l = 0.5`, `c_q = 1.0`) in 2D; per variant \
         also the 2D impact at the fastest speed with the Mie-Grueneisen steel \
         (`steel_mie_gruneisen`, perfectly plastic with `Y = 0.34 GPa`: its pressure depends on \
         the internal energy, so `u` feeds back into the motion), tensor smoothing, viscosity \
         on; in 3D every variant with tensor smoothing, the vibration without and the impact \
         with viscosity. \
         CFL time step (Courant number 0.3), compatible energy update, {s2v} / {s2i} steps \
         (2D vibration / impact), {s3v} / {s3i} (3D).",
        n = plan.vib2.0,
        n3 = plan.vib3.0,
        t0 = plan.imp2.0[0],
        t1 = plan.imp2.0[1],
        p0 = plan.imp2.1[0],
        p1 = plan.imp2.1[1],
        t30 = plan.imp3.0[0],
        t31 = plan.imp3.0[1],
        t32 = plan.imp3.0[2],
        p30 = plan.imp3.1[0],
        p31 = plan.imp3.1[1],
        p32 = plan.imp3.1[2],
        speeds = plan
            .speeds
            .iter()
            .map(|s| fmt_num(*s))
            .collect::<Vec<_>>()
            .join(", "),
        s2v = plan.vib2.1,
        s2i = plan.imp2.2,
        s3v = plan.vib3.1,
        s3i = plan.imp3.2,
    );
    let _ = writeln!(
        md,
        "- **Errors of a run** (maxima over `t = 0` and every step): energy \
         `E = kinetic + internal - boundary work` (no prescribed particles or walls here, so \
         the boundary work is 0), `energy_err = max |E(t) - E(0)| / E(0)` (`E(0)` is the \
         initial kinetic energy: the runs start with zero internal energy); \
         `momentum_err = max |P(t) - P(0)|_2 / sum m |v(0)|`, `P = sum m v`; \
         `angular_err = max |J(t) - J(0)|_2 / sum m |x(0) - c| |v(0)|`, \
         `J = sum m (x - c) x v` about the *initial* centre of mass `c` (a fixed point; 2D: the \
         z component). For a run that became unstable (below) these three are the maxima \
         up to the onset step; `*_whole_run` in runs.csv are over every step, and \
         `energy_err_held = max_n |E_n - E_0| / max_(m <= n) (K_m + |U_m| + |W_m|)` relates the \
         error to the largest energy the run has held (the scale of round-off; \
         `energy_growth` = that largest energy over `E_0`). `eps_p_max`: \
         largest equivalent plastic strain at the end of the run. `wall_seconds`: solver setup \
         plus the steps (not the diagnostics)."
    );
    let _ = writeln!(
        md,
        "- **Drift against dt.** The 2D vibration ({dn}x{dn}, fpm, tensor smoothing, no \
         viscosity) with fixed `dt = dt0 / 2^k`, `k = 0..{kmax}`, `dt0` = the CFL step of the \
         initial state ({dt0} s), {ds} x 2^k steps (the same end time), with the `explicit` \
         energy update (`u += dt S^n : L(v^(n+1/2)) / m` once per step) and the `compatible` \
         one. Observed order `p = log2(e(dt) / e(dt/2))` of `energy_err` (not computed where \
         either error is below 1e-13: round-off).",
        dn = plan.drift.0,
        kmax = plan.drift.2 - 1,
        dt0 = drift.first().map_or_else(|| "-".into(), |d| fmt_num(d.dt)),
        ds = plan.drift.1,
    );

    let _ = writeln!(
        md,
        "- **Headline metrics.** `energy_identity_err_max`: max `e_id` over the random states \
         (`solver_identity_err_max`: over the solver states); `energy_drift_max`: max \
         `energy_err` over every compatible run (part 2 and the compatible runs of the drift \
         study); `momentum_err_max`: max `momentum_err` over every run of part 2 (all \
         variants); `angular_momentum_err_max`: max `angular_err` over the `fpm` and \
         `gradient-only` runs; `<variant>_...`: the same per variant (`none_angular_...` \
         included); `explicit_drift_order`: observed order of the explicit update between the \
         two finest dts; `impact_eps_p_max_min`: the smallest `eps_p_max` over the impacts; \
         `energy_drift_max_whole_runs`, `energy_err_held_max`: the energy maxima over whole \
         runs, unstable steps included (reported); `runs_unstable`, `<variant>_runs_unstable`, \
         `runs_stopped_after_unstable`: counts."
    );
    let _ = writeln!(md, "\n## Targets\n");
    let rows: Vec<Vec<String>> = targets
        .iter()
        .map(|t| {
            vec![
                t.what.clone(),
                t.variants.clone(),
                t.criterion.clone(),
                t.measured.clone(),
                match t.pass {
                    Some(b) => pass_str(b),
                    None => "reported".into(),
                },
            ]
        })
        .collect();
    md.push_str(&md_table(
        &["target", "variant", "criterion", "measured (max)", "result"],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nAngular momentum is exact only for a linearly consistent operator \
         (`sum_j V_j (x_j - x_i) g_ij^T = I`), which `fpm` and `gradient-only` are (unless a \
         particle falls back to plain SPH: see `fallbacks_total` in runs.csv); `none` (plain \
         SPH gradient of differences) is not, so its forces carry a net torque of the size of \
         its gradient error: it is reported, not required. Linear momentum is exact for every \
         variant (`sum_j V_j g_ij = 0`, closed by the self pair)."
    );
    let above: Vec<String> = ok_runs
        .iter()
        .filter_map(|r| {
            let mut what = Vec::new();
            if r.identity_err > IDENTITY_TOL {
                what.push(format!("identity {}", fmt_num(r.identity_err)));
            }
            if r.energy_err > ENERGY_TOL {
                what.push(format!("energy {}", fmt_num(r.energy_err)));
            }
            if r.momentum_err > MOMENTUM_TOL {
                what.push(format!("momentum {}", fmt_num(r.momentum_err)));
            }
            if angular_required(r.spec.variant) && r.angular_err > ANGULAR_TOL {
                what.push(format!("angular momentum {}", fmt_num(r.angular_err)));
            }
            (!what.is_empty()).then(|| {
                format!(
                    "- {}: {}; {} particle-steps fell back to a weaker correction{}",
                    run_label(&r.spec),
                    what.join(", "),
                    r.fallbacks,
                    if r.ok() {
                        String::new()
                    } else {
                        format!("; stopped at step {}", r.steps)
                    }
                )
            })
        })
        .collect();
    if !above.is_empty() {
        let _ = writeln!(
            md,
            "\n**Runs above a target** (a particle that falls back to plain SPH loses the linear \
             consistency that makes the torque vanish):\n\n{}",
            above.join("\n")
        );
    }
    let isolated: Vec<String> = runs
        .iter()
        .filter(|r| r.isolated > 0)
        .map(|r| format!("- {}: {} particle(s)", run_label(&r.spec), r.isolated))
        .collect();
    let _ = writeln!(
        md,
        "\n**Isolated particles.** The runs use `IsolatedParticles::Ballistic`: a particle whose \
         support comes to hold only itself flies on with zero force (its corrected gradient is \
         zero) instead of stopping the run, and is counted (`isolated_events` in runs.csv). \
         Its kinetic and internal energy stay in the budget, so the conservation targets apply \
         unchanged. {}",
        if isolated.is_empty() {
            "No particle was isolated in these runs.".to_owned()
        } else {
            format!("Runs with isolated particles:\n\n{}", isolated.join("\n"))
        }
    );
    let unstable: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            r.unstable_from.map(|k| {
                format!(
                    "- {}: from step {k} of {} steps taken ({} planned{}); energy error up to \
                     the onset {}, over the whole run {} (relative to the largest energy held: \
                     {}, with energies grown to {} E_0, so this last figure is {} times less \
                     sensitive); momentum {} / {}, angular momentum {} / {} (up to the onset / \
                     whole run)",
                    run_label(&r.spec),
                    r.steps,
                    r.spec.steps,
                    r.error
                        .as_ref()
                        .map_or(String::new(), |e| format!("; then stopped: {e}")),
                    fmt_num(r.energy_err),
                    fmt_num(r.energy_err_run),
                    fmt_num(r.energy_err_held),
                    fmt_num(r.energy_growth),
                    fmt_num(r.energy_growth),
                    fmt_num(r.momentum_err),
                    fmt_num(r.momentum_err_run),
                    fmt_num(r.angular_err),
                    fmt_num(r.angular_err_run),
                )
            })
        })
        .collect();
    let _ = writeln!(
        md,
        "\n**Unstable runs.** A run is marked unstable from the first step at which its kinetic \
         energy exceeds the initial total energy by more than {} of it: its internal energy has \
         turned negative, so the motion feeds on a non-physical mode. The budget may still \
         balance to round-off, but round-off relative to energies that have grown by orders of \
         magnitude is no longer small relative to `E_0`, and a guard may stop the run once \
         particles fly apart. This check measures conservation, so its energy and momentum \
         targets judge the *stable window* (the steps up to the onset; every step of a stable \
         run); the whole-run maxima and the error relative to the largest energy the run held \
         are listed here and in runs.csv (`energy_err_whole_run`, `energy_err_held`). \
         Stability itself is a target for `fpm` (the paper's operator) and a reported finding \
         for the comparison variants (the stability check maps their limits); a run stopped by \
         a guard after its onset counts as unstable, not as failed. {}",
        fmt_num(UNSTABLE_EXCESS),
        if unstable.is_empty() {
            "No run was unstable.".to_owned()
        } else {
            format!("Unstable runs:\n\n{}", unstable.join("\n"))
        }
    );
    if !diag.is_empty() {
        let _ = writeln!(
            md,
            "\n**Diagnosis of the unstable runs.** Each unstable run is repeated with one change: \
             half the Courant number ({} instead of {}) with twice the steps, so about the same \
             planned end time; and the default Courant number with hourglass control \
             (`alpha = {}`, `sph_core::hourglass`; its energy is part of the internal energy, so \
             the budget still closes). Energy errors up to the onset of a rerun that is itself \
             unstable, and over its whole run. Reported, not judged (`diagnosis.csv`).\n",
            fmt_num(DEFAULT_CFL / 2.0),
            fmt_num(DEFAULT_CFL),
            fmt_num(DIAGNOSIS_HOURGLASS),
        );
        let rows: Vec<Vec<String>> = diag
            .iter()
            .map(|d| {
                let r = &d.run;
                vec![
                    run_label(&runs[d.of].spec),
                    d.what.to_owned(),
                    match (r.unstable_from, &r.error) {
                        (Some(k), _) => format!("no: unstable from step {k}"),
                        (None, Some(e)) => format!("stopped: {e}"),
                        (None, None) => "yes".to_owned(),
                    },
                    format!("{} of {}", r.steps, r.spec.steps),
                    fmt_num(r.end_time),
                    fmt_num(r.energy_err),
                    fmt_num(r.energy_err_run),
                    fmt_num(r.momentum_err),
                    fmt_num(r.angular_err),
                    r.fallbacks.to_string(),
                ]
            })
            .collect();
        md.push_str(&md_table(
            &[
                "run",
                "rerun with",
                "stable",
                "steps",
                "end time (s)",
                "energy_err (up to onset)",
                "energy_err (whole run)",
                "momentum_err",
                "angular_err",
                "fallbacks",
            ],
            &rows,
        ));
    }
    if !diag.is_empty() {
        let count = |what: &str| -> (usize, usize) {
            let of: Vec<&Diagnosis> = diag.iter().filter(|d| d.what == what).collect();
            let stable = of
                .iter()
                .filter(|d| d.run.ok() && d.run.unstable_from.is_none())
                .count();
            (stable, of.len())
        };
        let (hs, hn) = count(DIAG_HOURGLASS);
        let (cs, cn) = count(DIAG_HALF_CFL);
        let _ = writeln!(
            md,
            "\nStable reruns: with hourglass control {hs} of {hn}, at half the Courant number {cs} \
             of {cn}.{}",
            if hs == hn && cs == 0 {
                " Hourglass control removes the instability where a smaller time step does not, \
                 consistent with growth in the modes the hourglass control penalises (the \
                 operator's zero-energy modes, METHOD.md §10.1) rather than a time-step limit."
            } else if hs == hn && cs < cn {
                " Hourglass control removed every instability; halving the Courant number \
                 removed only some, so a time-step limit alone does not explain them."
            } else {
                ""
            }
        );
    }
    if !failed_runs.is_empty() {
        let _ = writeln!(
            md,
            "\n**Runs that stopped** (a solver guard, METHOD.md §12.1; their judged errors are measured \
             over the steps they took, up to the onset for an unstable run; the `runs completed` \
             target fails for the variant of a \
             run that stopped while still stable):\n"
        );
        for r in &failed_runs {
            let _ = writeln!(
                md,
                "- {}, {} of {} steps: {}",
                run_label(&r.spec),
                r.steps,
                r.spec.steps,
                r.error.as_deref().unwrap_or("")
            );
        }
    }

    // Identity summary.
    let _ = writeln!(
        md,
        "\n## Semi-discrete identity on random states (max over seeds)\n"
    );
    let mut rows = Vec::new();
    for d in 1..=3 {
        for set in ["jittered", "jittered+anisotropic"] {
            for v in Correction::ALL {
                let rs: Vec<&IdentityRow> = ident
                    .iter()
                    .filter(|r| r.dim == d && r.set == set && r.variant == v)
                    .collect();
                if rs.is_empty() {
                    continue;
                }
                rows.push(vec![
                    d.to_string(),
                    set.to_owned(),
                    v.name().to_owned(),
                    rs[0].particles.to_string(),
                    fmt_num(rs[0].mean_neighbours),
                    fmt_num(max_of(rs.iter().map(|r| r.err))),
                    fmt_num(max_of(rs.iter().map(|r| r.force_sum_err))),
                    opt_num(rs.iter().filter_map(|r| r.torque_err).reduce(f64::max)),
                    rs.iter().map(|r| r.fallbacks).sum::<usize>().to_string(),
                ]);
            }
        }
    }
    md.push_str(&md_table(
        &[
            "D",
            "set",
            "variant",
            "particles",
            "neighbours",
            "identity_err",
            "force_sum_err",
            "torque_err",
            "fallbacks",
        ],
        &rows,
    ));

    // Runs summary.
    let _ = writeln!(md, "\n## Runs (compatible energy update)\n");
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let s = &r.spec;
            let f = |x: f64| if r.measured() { fmt_num(x) } else { "failed".into() };
            vec![
                match (s.case.speed(), s.material) {
                    (Some(v), MatChoice::SteelMieGruneisen) => {
                        format!("impact {} m/s, Mie-Grueneisen steel", fmt_num(v))
                    }
                    (Some(v), _) => format!("impact {} m/s", fmt_num(v)),
                    (None, _) => "vibration".into(),
                },
                s.dim.to_string(),
                s.variant.name().to_owned(),
                smoothing_name(s.smoothing).to_owned(),
                if s.viscosity { "on" } else { "off" }.to_owned(),
                r.particles.to_string(),
                r.steps.to_string(),
                f(r.energy_err),
                f(r.momentum_err),
                f(r.angular_err),
                f(r.identity_err),
                f(r.eps_p_max),
                r.fallbacks.to_string(),
                fmt_num(r.wall),
                match &r.error {
                    None => "yes".to_owned(),
                    Some(_) => format!("**stopped at step {}**", r.steps),
                },
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "case",
            "D",
            "variant",
            "smoothing",
            "viscosity",
            "particles",
            "steps",
            "energy_err",
            "momentum_err",
            "angular_err",
            "identity_err",
            "eps_p_max",
            "fallbacks",
            "wall s",
            "completed",
        ],
        &rows,
    ));

    // Drift summary.
    let _ = writeln!(md, "\n## Drift of the energy against dt\n");
    let rows: Vec<Vec<String>> = drift
        .iter()
        .map(|d| {
            vec![
                update_name(d.update).to_owned(),
                fmt_num(d.dt),
                d.run.steps.to_string(),
                if d.run.ok() {
                    fmt_num(d.run.energy_err)
                } else {
                    "failed".into()
                },
                if d.dt == drift[0].dt {
                    String::new()
                } else {
                    d.order.map_or_else(|| "round-off".into(), fmt_num)
                },
                fmt_num(d.run.energy_change_final),
                opt_num(d.run.predicted_change),
                fmt_num(d.run.wall),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "update",
            "dt (s)",
            "steps",
            "energy_err",
            "observed order",
            "(E_end - E_0) / E_0",
            "predicted first-order term",
            "wall s",
        ],
        &rows,
    ));
    let signs: Vec<f64> = expl
        .iter()
        .filter(|d| d.run.ok())
        .map(|d| d.run.energy_change_final)
        .collect();
    let ratio = expl
        .last()
        .filter(|d| d.run.ok())
        .and_then(|d| d.run.predicted_change.map(|p| d.run.energy_change_final / p));
    let _ = writeln!(
        md,
        "\n{}",
        explicit_order_note(expl_order, &expl_orders, &signs, ratio)
    );
    rep.md(md);

    for (name, svg) in plots(runs, &comp, &expl)? {
        rep.plot(name, svg);
    }
    Ok(rep)
}

/// The CSV tables `identity`, `runs` and `drift`.
fn tables(ident: &[IdentityRow], runs: &[RunResult], drift: &[DriftRow]) -> Vec<Table> {
    let mut out = Vec::new();
    let mut t = Table::new(
        "identity",
        &[
            "dim",
            "set",
            "variant",
            "seed",
            "particles",
            "mean_neighbours",
            "fallbacks",
            "sum_v_dot_f",
            "sum_stress_power",
            "sum_abs_v_dot_f",
            "identity_err",
            "force_sum_err",
            "torque_err",
            "wall_seconds",
        ],
    );
    for r in ident {
        t.push(vec![
            r.dim.into(),
            r.set.into(),
            r.variant.name().into(),
            r.seed.into(),
            r.particles.into(),
            r.mean_neighbours.into(),
            r.fallbacks.into(),
            r.sum_vf.into(),
            r.sum_power.into(),
            r.scale.into(),
            r.err.into(),
            r.force_sum_err.into(),
            opt_cell(r.torque_err),
            r.wall.into(),
        ]);
    }
    out.push(t);

    let mut t = Table::new(
        "runs",
        &[
            "case",
            "dim",
            "variant",
            "smoothing",
            "viscosity",
            "particles",
            "steps",
            "energy_err",
            "momentum_err",
            "angular_err",
            "eps_p_max",
            "wall_seconds",
            "speed",
            "material",
            "end_time",
            "energy_err_final",
            "identity_err",
            "fallbacks_total",
            "isolated_events",
            "unstable_from_step",
            "energy_err_whole_run",
            "energy_err_held",
            "energy_growth",
            "momentum_err_whole_run",
            "angular_err_whole_run",
            "error",
        ],
    );
    for r in runs {
        let s = &r.spec;
        t.push(vec![
            s.case.name().into(),
            s.dim.into(),
            s.variant.name().into(),
            smoothing_name(s.smoothing).into(),
            if s.viscosity { "on" } else { "off" }.into(),
            r.particles.into(),
            r.steps.into(),
            run_failed_cell(r, r.energy_err),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
            run_failed_cell(r, r.eps_p_max),
            r.wall.into(),
            opt_cell(s.case.speed()),
            s.material.material().name.into(),
            r.end_time.into(),
            run_failed_cell(r, r.energy_err_final),
            run_failed_cell(r, r.identity_err),
            r.fallbacks.into(),
            r.isolated.into(),
            opt_cell(r.unstable_from.map(|k| k as f64)),
            run_failed_cell(r, r.energy_err_run),
            run_failed_cell(r, r.energy_err_held),
            run_failed_cell(r, r.energy_growth),
            run_failed_cell(r, r.momentum_err_run),
            run_failed_cell(r, r.angular_err_run),
            r.error.clone().unwrap_or_default().into(),
        ]);
    }
    out.push(t);

    let mut t = Table::new(
        "drift",
        &[
            "update",
            "dt",
            "energy_err",
            "observed_order",
            "wall_seconds",
            "steps",
            "end_time",
            "energy_err_final",
            "energy_change_final",
            "predicted_change",
            "momentum_err",
            "angular_err",
        ],
    );
    for d in drift {
        let r = &d.run;
        t.push(vec![
            update_name(d.update).into(),
            d.dt.into(),
            run_failed_cell(r, r.energy_err),
            match (d.order, d.dt == drift[0].dt) {
                (_, true) => Cell::Text(String::new()),
                (Some(p), _) => Cell::Num(p),
                (None, _) => Cell::Text("round-off".into()),
            },
            r.wall.into(),
            r.steps.into(),
            r.end_time.into(),
            run_failed_cell(r, r.energy_err_final),
            run_failed_cell(r, r.energy_change_final),
            opt_cell(r.predicted_change),
            run_failed_cell(r, r.momentum_err),
            run_failed_cell(r, r.angular_err),
        ]);
    }
    out.push(t);
    out
}

/// The plots: energy error against dt, against wall time, and against simulated time.
fn plots(
    runs: &[RunResult],
    comp: &[&DriftRow],
    expl: &[&DriftRow],
) -> Result<Vec<(String, String)>, CheckError> {
    let mut out = Vec::new();
    let mut series = Vec::new();
    for rows in [comp, expl] {
        if let Some(first) = rows.first() {
            series.push(Series::new(
                update_name(first.update),
                rows.iter()
                    .filter(|d| d.run.ok())
                    .map(|d| (d.dt, d.run.energy_err))
                    .collect(),
            ));
        }
    }
    if let (Some(a), Some(b)) = (expl.first(), expl.last()) {
        let (x0, y0, x1) = (a.dt, a.run.energy_err, b.dt);
        for p in [1.0, 2.0] {
            series.push(Series::new(
                format!("slope {p}"),
                vec![(x0, y0), (x1, y0 * (x1 / x0).powf(p))],
            ));
        }
    }
    out.push((
        "energy_err_vs_dt".to_owned(),
        loglog(
            "Drift of the energy against dt (2D vibration, fpm, tensor)",
            "dt (s)",
            "max |E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    let series: Vec<Series> = [comp, expl]
        .iter()
        .filter_map(|rows| {
            rows.first().map(|first| {
                Series::new(
                    update_name(first.update),
                    rows.iter()
                        .filter(|d| d.run.ok())
                        .map(|d| (d.run.wall, d.run.energy_err))
                        .collect(),
                )
            })
        })
        .collect();
    out.push((
        "energy_err_vs_wall".to_owned(),
        loglog(
            "Energy error against run time (drift study)",
            "wall seconds",
            "max |E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    let mut series = Vec::new();
    for d in [expl.first(), expl.last(), comp.first(), comp.last()]
        .into_iter()
        .flatten()
    {
        series.push(Series::new(
            format!("{} dt = {}", update_name(d.update), fmt_num(d.dt)),
            d.run.history.clone(),
        ));
    }
    if let Some(r) = runs.iter().find(|r| {
        r.spec.dim == 2
            && r.spec.variant == Correction::Fpm
            && r.spec.viscosity
            && matches!(r.spec.case, Case::Impact { .. })
            && r.spec.smoothing == SmoothingModel::Tensor
    }) {
        series.push(Series::new(
            "compatible, 2D impact (fpm, tensor, viscosity)",
            r.history.clone(),
        ));
    }
    out.push((
        "energy_err_history".to_owned(),
        loglog(
            "Energy error against simulated time",
            "t (s)",
            "|E(t) - E(0)| / E(0)",
            &series,
        )?,
    ));
    Ok(out)
}

/// What the measured order of the explicit update says, against the expectation
/// (about 2) and the truncation analysis of the implemented formula (1).
fn explicit_order_note(order: Option<f64>, all: &[f64], signs: &[f64], ratio: Option<f64>) -> String {
    let listed = all.iter().map(|p| fmt_num(*p)).collect::<Vec<_>>().join(", ");
    let Some(p) = order else {
        return "The explicit update's order could not be measured (round-off or failed runs).".to_owned();
    };
    let all_negative = !signs.is_empty() && signs.iter().all(|s| *s < 0.0);
    let signs_text = signs.iter().map(|s| fmt_num(*s)).collect::<Vec<_>>().join(", ");
    let mut t = format!(
        "Observed orders of the explicit update: {listed} (finest pair {}). The compatible \
         update stays at round-off at every dt.\n\n",
        fmt_num(p)
    );
    let near2 = (p - 2.0).abs() <= 0.3;
    let near1 = (p - 1.0).abs() <= 0.2;
    t.push_str(&format!(
        "**Expected order about 2 (issue; the solver documents `EnergyUpdate::Explicit` as \
         O(dt^2)): {}.** ",
        if near2 {
            "agrees".to_owned()
        } else {
            format!("does not agree, measured {}", fmt_num(p))
        }
    ));
    t.push_str(
        "Truncation analysis of the implemented formula: over one step the compatible update \
         (exact) books `(dt/4) [S^n : (L^n + L^(n+1/2)) + S^(n+1) : (L'^(n+1/2) + L^(n+1))]` \
         (`L'` with the operator at `x^(n+1)`), the explicit one `dt S^n : L^(n+1/2)`. With \
         `S^(n+1) = S^n + dt S' + O(dt^2)` the difference is `-(dt^2 / 2) S' : L + O(dt^3)` per \
         step, and it does not telescope: for an elastic material `S' : L ~ V eps_dot : C : \
         eps_dot >= 0`, so the explicit update removes energy at the rate \
         `(dt/2) sum_i V_i eps_dot_i : C : eps_dot_i`, a global error of first order in dt, \
         negative (dissipative). It uses the stress at the start of the step while the kick \
         pair applies the mean of the forces at both ends. An O(dt^2) explicit update needs the \
         mid-step stress power, e.g. `(dt/2) [S^n : L_(x^n)(v^(n+1/2)) + S^(n+1) : \
         L_(x^(n+1))(v^(n+1/2))]`. ",
    );
    t.push_str(&format!(
        "Measured against this analysis: order {} ({}); signed final energy change \
         `(E_end - E_0) / E_0` of the explicit runs {} ({}).",
        fmt_num(p),
        if near1 { "agrees" } else { "does not agree" },
        signs_text,
        if all_negative {
            "all negative, as predicted"
        } else {
            "not all negative"
        }
    ));
    t.push_str(&format!(
        " The column `predicted first-order term` evaluates the leading term along each explicit \
         run from the solver's states, `-(dt/2) sum_n sum_i (S_i^(n+1) - S_i^n) : \
         sym(L_i^n + L_i^(n+1)) / 2`, over `E_0` (the linear EOS does not depend on `u`, so the \
         explicit and compatible runs have the same motion and differ only in `u`); measured \
         change / predicted term at the finest dt: {}.",
        opt_num(ratio)
    ));
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_orthogonal_is_orthogonal() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let q = random_orthogonal::<3>(&mut rng);
        assert!((q.transpose() * q - Mat::<3>::identity()).norm() < 1e-14);
    }

    #[test]
    fn impact_blocks_continue_the_lattice() {
        let p = impact_blocks::<2>(&[6, 3, 0], &[2, 2, 0], 100.0, 7870.0);
        assert_eq!(p.len(), 18 + 4);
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
