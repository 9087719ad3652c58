//! Check `bending`: a thin elastic cantilever plate against plate theory (METHOD.md §15.11),
//! the classic SPH bending test (Gray, Monaghan and Swift 2001). It tests what the other
//! checks do not: a slow, smooth flexural motion of a free surface, where the corrected
//! gradient's spurious zero-energy modes (METHOD.md §10) can swamp the physical motion.
//!
//! Scene `cases/cantilever-2d.toml` (compiled in; plane strain, paper-steel-elastic): a plate
//! `L = 0.2 m` beyond its clamp, `H = 0.02 m` thick, clamped over `x in [-H, 0]` (a fixed
//! group), released stress-free with the first cantilever mode of thin-plate theory as its
//! velocity (tip velocity 2 m/s, amplitude 0.035 H). `dx = H / n` with `n` particles through
//! the thickness. The tip deflection `u(t)` is the mean vertical displacement of the last
//! column of particles, recorded every step; it rises, returns and crosses zero at half a
//! period, so the period is `T = 2 t0` with `t0` the first downward zero crossing (linear
//! interpolation between steps). Runs end at 0.65 of the thin-plate period (0.9 at the quick
//! tier, whose plates at n = 4 swing 30 % slower).
//!
//! References: thin-plate (Euler-Bernoulli, plane strain) `omega = (kL)^2 / L^2 H
//! sqrt(E' / (12 rho))`, `kL = 1.8751`, `E' = E / (1 - nu^2)` (the criterion, as the issue
//! states it); and the Timoshenko plate (shear deformation and rotary inertia, shear
//! coefficient 5/6), solved here by shooting ([`timoshenko_omega`]), whose period is 1.0 %
//! longer at L/H = 10: a finding beside it, the better continuum reference.
//!
//! Models: constant scalar and the paper's tensor, each with and without the stabilisation
//! (hourglass control, `alpha` = [`HOURGLASS_ALPHA`]). Each run also measures the
//! particle-scale velocity noise ([`sph_core::measure::velocity_noise_ratio`]), the
//! diagnostic the run output warns with.
//!
//! The check is a declarative study: [`plan`] lists the jobs per tier, [`run_job`] gives one
//! typed [`Row`] per job, `criteria` judges the rows, and the report is generated from them.

use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::measure::velocity_noise_ratio;
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::{Scene, SmoothingKind};

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::format::{fmt_num, md_table};
use crate::plot::{self, Series};
use crate::study::{all_required_met, unmet_required, Criterion, Weight};

/// Energy-budget error bound `|E - E0| / K0` of every run (round-off).
pub const ENERGY_TOL: f64 = 1e-12;
/// Period error against thin-plate theory at the finest level, with stabilisation.
pub const PERIOD_TARGET: f64 = 0.03;
/// The finest `n` at which the period target is judged (coarser levels are findings).
pub const JUDGED_FROM_N: usize = 20;
/// Hourglass-control coefficient of the stabilised runs.
pub const HOURGLASS_ALPHA: f64 = 0.1;
/// Largest particle-scale noise ratio of a clean run (a finding; the run output warns above
/// `sph_core::measure::NOISE_WARN_RATIO`).
pub const NOISE_TARGET: f64 = 0.1;

/// Plate length beyond the clamp (m).
pub const L: f64 = 0.2;
/// Plate thickness (m).
pub const H: f64 = 0.02;
/// First root of `1 + cos(kL) cosh(kL) = 0`.
pub const KL: f64 = 1.875_104_068_711_961;
/// Tip velocity of the initial mode (m/s).
pub const V_TIP: f64 = 2.0;

const CASE: &str = include_str!("../../../cases/cantilever-2d.toml");

/// The check.
pub struct Bending;

/// One run: smoothing, stabilisation, `n` particles through the thickness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Job {
    /// Smoothing model.
    pub smoothing: SmoothingKind,
    /// Hourglass control on.
    pub stabilised: bool,
    /// `H / dx`.
    pub n: usize,
}

impl Job {
    fn dx(&self) -> f64 {
        H / self.n as f64
    }
    /// Model name, e.g. `constant_scalar_stabilised`.
    pub fn model(&self) -> String {
        model_name(self.smoothing, self.stabilised)
    }
    /// Rough cost: particles ~ n^2, steps ~ n, twice with hourglass control.
    fn cost(&self) -> f64 {
        let n = self.n as f64;
        n * n * n * if self.stabilised { 2.0 } else { 1.0 }
    }
}

fn model_name(s: SmoothingKind, stabilised: bool) -> String {
    format!(
        "{}_{}",
        s.name().replace('-', "_"),
        if stabilised { "stabilised" } else { "plain" }
    )
}

/// The result of one job.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time (s).
    pub wall: f64,
    /// Period `2 t0` (s), if the tip crossed zero downwards.
    pub period: Option<f64>,
    /// Largest tip deflection (m).
    pub amplitude: f64,
    /// Largest `|E - E0| / K0` over the run.
    pub energy_err: f64,
    /// Largest particle-scale noise ratio over the samples after `t = 0`.
    pub noise_max: f64,
    /// Tip deflection history `(t, u)`, down-sampled.
    pub history: Vec<(f64, f64)>,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
}

/// The jobs of a tier: per model, the levels `n`.
pub struct Plan {
    /// `(smoothing, stabilised, levels)`.
    pub models: Vec<(SmoothingKind, bool, Vec<usize>)>,
    /// At Quick the check is a smoke test (energy, completion, a measured period).
    pub validate: bool,
    /// End time over the thin-plate period (the coarsest plates swing slowest).
    pub end_fraction: f64,
}

/// The plan of a tier. Measured cost (standard tier, two runs side by side on 2 cores, to
/// 0.65 T): n = 10 40 s (64 s stabilised), n = 20 386 s (664 s); the standard tier took 11
/// minutes. Each doubling of n costs about 8 times as much, so the full tier's n = 40 runs are
/// about 50 and 90 minutes each (some 2.5 hours in all on 2 cores).
pub fn plan(tier: Tier) -> Plan {
    use SmoothingKind::*;
    match tier {
        Tier::Quick => Plan {
            models: vec![(ConstantScalar, false, vec![4]), (ConstantScalar, true, vec![4])],
            validate: false,
            end_fraction: 0.9,
        },
        Tier::Standard => Plan {
            models: vec![
                (ConstantScalar, false, vec![10, 20]),
                (ConstantScalar, true, vec![10, 20]),
                (Tensor, false, vec![10]),
                (Tensor, true, vec![10]),
            ],
            validate: true,
            end_fraction: 0.65,
        },
        Tier::Full => Plan {
            models: vec![
                (ConstantScalar, false, vec![10, 20, 40]),
                (ConstantScalar, true, vec![10, 20, 40]),
                (Tensor, false, vec![10, 20]),
                (Tensor, true, vec![10, 20]),
            ],
            validate: true,
            end_fraction: 0.65,
        },
    }
}

fn jobs(plan: &Plan) -> Vec<Job> {
    plan.models
        .iter()
        .flat_map(|(s, st, ns)| {
            ns.iter().map(|&n| Job {
                smoothing: *s,
                stabilised: *st,
                n,
            })
        })
        .collect()
}

/// The plate's material constants `(rho0, K, G)` from the case file.
fn material() -> Result<(f64, f64, f64), String> {
    let s = Scene::from_toml_str(CASE, "cantilever-2d.toml").map_err(|e| e.to_string())?;
    let m = &s.materials[0].material;
    Ok((
        m.rho0,
        m.eos.reference_bulk_modulus(m.rho0),
        m.strength.shear_modulus(),
    ))
}

/// The plane-strain modulus `E' = E / (1 - nu^2) = 4 G (K + G/3) / (K + 4G/3)`.
pub fn plane_strain_modulus(k: f64, g: f64) -> f64 {
    4.0 * g * (k + g / 3.0) / (k + 4.0 * g / 3.0)
}

/// Thin-plate (Euler-Bernoulli) first cantilever frequency
/// `omega = (kL / L)^2 sqrt(E' I / (rho A))`, `I / A = H^2 / 12`.
pub fn thin_plate_omega(l: f64, h: f64, e: f64, rho: f64) -> f64 {
    (KL / l).powi(2) * h * (e / (12.0 * rho)).sqrt()
}

/// First cantilever frequency of a Timoshenko plate (plane strain modulus `e`, shear modulus
/// `g`, shear coefficient `kappa`), per unit width: harmonic motion of `w'' ` with
/// `Q = kappa G A (w' - psi)`, `M = E' I psi'`, `Q' = -rho A omega^2 w`,
/// `M' = -Q - rho I omega^2 psi`, clamped (`w = psi = 0`) at `x = 0` and free (`M = Q = 0`)
/// at `x = L`. Shooting with RK4 (2000 steps) from the clamp with the two free-end unknowns,
/// and bisection on the determinant below the thin-plate frequency.
pub fn timoshenko_omega(l: f64, h: f64, e: f64, g: f64, rho: f64, kappa: f64) -> f64 {
    let (i, a) = (h * h * h / 12.0, h);
    let shoot = |om: f64, y0: [f64; 4]| {
        let f = |y: [f64; 4]| {
            let [w, psi, m, q] = y;
            [
                psi + q / (kappa * g * a),
                m / (e * i),
                -q - rho * i * om * om * psi,
                -rho * a * om * om * w,
            ]
        };
        let n = 2000;
        let dx = l / n as f64;
        let mut y = y0;
        let add = |y: [f64; 4], k: [f64; 4], s: f64| std::array::from_fn(|c| y[c] + s * k[c]);
        for _ in 0..n {
            let k1 = f(y);
            let k2 = f(add(y, k1, dx / 2.0));
            let k3 = f(add(y, k2, dx / 2.0));
            let k4 = f(add(y, k3, dx));
            y = std::array::from_fn(|c| y[c] + dx / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]));
        }
        y
    };
    let det = |om: f64| {
        let (p, q) = (shoot(om, [0.0, 0.0, 1.0, 0.0]), shoot(om, [0.0, 0.0, 0.0, 1.0]));
        p[2] * q[3] - p[3] * q[2]
    };
    let eb = thin_plate_omega(l, h, e, rho);
    let (mut lo, mut hi) = (0.8 * eb, 1.0001 * eb);
    let dlo = det(lo);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if (det(mid) > 0.0) == (dlo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The two reference periods `(thin plate, Timoshenko)` of the case's plate.
pub fn reference_periods() -> Result<(f64, f64), String> {
    let (rho, k, g) = material()?;
    let e = plane_strain_modulus(k, g);
    let tau = 2.0 * std::f64::consts::PI;
    Ok((
        tau / thin_plate_omega(L, H, e, rho),
        tau / timoshenko_omega(L, H, e, g, rho, 5.0 / 6.0),
    ))
}

fn scene_of(job: &Job, t_end: f64) -> Result<Scene, String> {
    let mut s = Scene::from_toml_str(CASE, "cantilever-2d.toml").map_err(|e| e.to_string())?;
    s.discretisation.dx = job.dx();
    s.discretisation.smoothing = job.smoothing;
    s.hourglass = job.stabilised.then_some(HOURGLASS_ALPHA);
    s.time.end = t_end;
    s.time.output_every = None;
    s.time.output_times = vec![t_end];
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

/// The first downward zero crossing of `u` after it has risen, by linear interpolation.
pub fn first_down_crossing(history: &[(f64, f64)]) -> Option<f64> {
    let mut risen = false;
    for w in history.windows(2) {
        let ((t0, u0), (t1, u1)) = (w[0], w[1]);
        if u0 > 0.0 {
            risen = true;
        }
        if risen && u0 > 0.0 && u1 <= 0.0 {
            return Some(t0 + (t1 - t0) * u0 / (u0 - u1));
        }
    }
    None
}

/// Run one job to `t_end` (errors become the row's `error`).
pub fn run_job(job: &Job, t_end: f64) -> Row {
    let start = Instant::now();
    let mut row = Row::default();
    let scene = match scene_of(job, t_end) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(format!("scene: {e}"));
            return row;
        }
    };
    let (mut solver, _) = match build_solver::<2>(&scene, solver_config(&scene)) {
        Ok(x) => x,
        Err(e) => {
            row.error = Some(format!("setup: {e}"));
            return row;
        }
    };
    solver.discard_last_good();
    let p = &solver.state.particles;
    row.particles = p.len();
    // The tip: the last column of particles, followed by id across re-sorts.
    let xmax = p.x.iter().map(|x| x[0]).fold(f64::NEG_INFINITY, f64::max);
    let mut tip = vec![false; p.id.iter().map(|&i| i as usize + 1).max().unwrap_or(0)];
    let mut count = 0usize;
    for i in 0..p.len() {
        if p.x[i][0] > xmax - 0.5 * job.dx() {
            tip[p.id[i] as usize] = true;
            count += 1;
        }
    }
    let tip_y = |s: &sph_core::solver::Solver<2>| {
        let p = &s.state.particles;
        let sum: f64 = (0..p.len())
            .filter(|&i| tip[p.id[i] as usize])
            .map(|i| p.x[i][1])
            .sum();
        sum / count as f64
    };
    let y0 = tip_y(&solver);
    let d0 = solver.diagnostics();
    let mut history = vec![(0.0, 0.0)];
    let mut energy_err = 0.0f64;
    let mut noise_max = 0.0f64;
    let noise_every = t_end / 20.0;
    let mut next_noise = noise_every;
    let r = solver.advance_to(t_end, |s| {
        history.push((s.state.t, tip_y(s) - y0));
        if s.state.t >= next_noise {
            next_noise += noise_every;
            if let Some(r) = velocity_noise_ratio(s) {
                noise_max = noise_max.max(r);
            }
            energy_err = energy_err.max(EnergyNorm::InitialKinetic.rel_err(&s.diagnostics(), &d0));
        }
    });
    if let Err(e) = r {
        row.error = Some(format!("solver: {e}"));
    }
    let d = solver.diagnostics();
    row.energy_err = energy_err.max(EnergyNorm::InitialKinetic.rel_err(&d, &d0));
    row.noise_max = noise_max;
    row.steps = solver.state.step;
    row.amplitude = history.iter().map(|h| h.1).fold(0.0, f64::max);
    row.period = first_down_crossing(&history).map(|t| 2.0 * t);
    let stride = (history.len() / 200).max(1);
    row.history = history.iter().step_by(stride).copied().collect();
    row.wall = start.elapsed().as_secs_f64();
    row
}

/// Per model: the levels, the period errors against both references, the observed order.
struct ModelResult {
    name: String,
    stabilised: bool,
    ns: Vec<usize>,
    /// Relative period error against thin-plate theory per level (None: not measured).
    err_thin: Vec<Option<f64>>,
    err_timo: Vec<Option<f64>>,
    /// `log2(e(n/2) / e(n))` over the last two levels, against Timoshenko.
    order: Option<f64>,
}

fn model_results(plan: &Plan, runs: &[(Job, Row)], refs: (f64, f64)) -> Vec<ModelResult> {
    plan.models
        .iter()
        .map(|(s, st, ns)| {
            let rows: Vec<Option<&Row>> = ns
                .iter()
                .map(|&n| {
                    runs.iter()
                        .find(|(j, _)| j.smoothing == *s && j.stabilised == *st && j.n == n)
                        .map(|(_, r)| r)
                        .filter(|r| r.error.is_none())
                })
                .collect();
            let err = |t_ref: f64| -> Vec<Option<f64>> {
                rows.iter()
                    .map(|r| r.and_then(|r| r.period).map(|t| (t - t_ref) / t_ref))
                    .collect()
            };
            let err_timo = err(refs.1);
            let order = match err_timo.as_slice() {
                [.., Some(a), Some(b)] if a.abs() > 0.0 && b.abs() > 0.0 && a * b > 0.0 => {
                    Some((a / b).abs().log2())
                }
                _ => None,
            };
            ModelResult {
                name: model_name(*s, *st),
                stabilised: *st,
                ns: ns.clone(),
                err_thin: err(refs.0),
                err_timo,
                order,
            }
        })
        .collect()
}

/// The criteria: every run completes with energy to round-off (required at every tier); a
/// period measured in every run (required at every tier: the plate must swing back); at
/// Standard and Full, the stabilised models' finest period within [`PERIOD_TARGET`] of
/// thin-plate theory where the finest level is at least [`JUDGED_FROM_N`] (required); the rest
/// as findings.
fn criteria(plan: &Plan, runs: &[(Job, Row)], models: &[ModelResult]) -> Vec<Criterion> {
    let mut c = Vec::new();
    let complete = runs.iter().all(|(_, r)| r.error.is_none());
    let e_max = runs.iter().map(|(_, r)| r.energy_err).fold(0.0, f64::max);
    c.push(Criterion::required(
        "bending_energy_drift_max",
        "largest |E - E0| / K0 of every run (every run completed)",
        complete.then_some(e_max),
        ENERGY_TOL,
    ));
    let missing = runs.iter().filter(|(_, r)| r.period.is_none()).count();
    c.push(Criterion::required(
        "bending_runs_without_period",
        "runs in which the tip did not swing back through zero",
        Some(missing as f64),
        0.0,
    ));
    if !plan.validate {
        return c;
    }
    for m in models {
        let finest = m.ns.last().copied().unwrap_or(0);
        let judged = m.stabilised && finest >= JUDGED_FROM_N;
        let w = if judged { Weight::Required } else { Weight::Finding };
        let last = |v: &[Option<f64>]| v.last().copied().flatten().map(f64::abs);
        c.push(Criterion::new(
            w,
            format!("bending_{}_period_rel_err_finest", m.name),
            format!("|T - T_thin| / T_thin at n = {finest}"),
            last(&m.err_thin),
            PERIOD_TARGET,
        ));
        c.push(Criterion::finding(
            format!("bending_{}_period_rel_err_timoshenko_finest", m.name),
            format!("|T - T_timoshenko| / T_timoshenko at n = {finest}"),
            last(&m.err_timo),
            PERIOD_TARGET,
        ));
    }
    for (j, r) in runs.iter().filter(|(j, _)| !j.stabilised) {
        c.push(Criterion::finding(
            format!("bending_{}_n{}_noise_ratio_max", j.model(), j.n),
            "largest particle-scale velocity noise ratio without stabilisation",
            r.error.is_none().then_some(r.noise_max),
            NOISE_TARGET,
        ));
    }
    c
}

impl Check for Bending {
    fn name(&self) -> &'static str {
        "bending"
    }

    fn description(&self) -> &'static str {
        "Cantilever plate (L/H = 10, plane strain, elastic steel) released in its first mode: \
         period against thin-plate and Timoshenko theory at 10-40 particles through the \
         thickness, constant scalar and tensor, with and without stabilisation; particle-scale \
         noise"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let refs = reference_periods().map_err(CheckError::Setup)?;
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let t_end = plan.end_fraction * refs.0;
        let pb = crate::progress::bar(jobs.len() as u64, "bending", ctx.progress);
        let rows = crate::parallel::run_parallel(&jobs, Job::cost, |j| {
            let r = run_job(j, t_end);
            pb.inc(1);
            r
        });
        pb.finish_and_clear();
        let runs: Vec<(Job, Row)> = jobs.into_iter().zip(rows).collect();
        Ok(report(ctx.tier, &plan, &runs, refs))
    }
}

/// The report: verdict, summary metrics, setup, criteria, period table, runs and plots.
fn report(tier: Tier, plan: &Plan, runs: &[(Job, Row)], refs: (f64, f64)) -> CheckReport {
    let mut rep = CheckReport::new("bending", tier);
    rep.energy_norm(EnergyNorm::InitialKinetic);
    let models = model_results(plan, runs, refs);
    let crit = criteria(plan, runs, &models);
    rep.criteria_metrics(&crit);
    verdict(&mut rep, plan, &models, &crit);
    summary_metrics(&mut rep, runs, &models, refs);
    rep.md(intro(refs));
    rep.criteria_section(&crit);
    period_section(&mut rep, &models);
    runs_section(&mut rep, runs, refs);
    err_plots(&mut rep, plan, runs, refs);
    tip_plot(&mut rep, plan, runs, refs);
    rep
}

/// The verdict: smoke test or validation, with the stabilised models' finest period errors.
fn verdict(rep: &mut CheckReport, plan: &Plan, models: &[ModelResult], crit: &[Criterion]) {
    let pass = all_required_met(crit);
    let unmet = unmet_required(crit);
    let headline = models
        .iter()
        .filter(|m| m.stabilised)
        .filter_map(|m| {
            let e = m.err_thin.last().copied().flatten()?;
            Some(format!(
                "{} at n = {}: period {:+.2} % against thin-plate theory",
                m.name,
                m.ns.last().copied().unwrap_or(0),
                100.0 * e
            ))
        })
        .collect::<Vec<_>>()
        .join("; ");
    let verdict = match (plan.validate, pass) {
        (false, true) => format!("smoke test (the period is not judged at this tier): runs complete, energy exact, the plate swings back; {headline}"),
        (false, false) => format!("smoke test failed: {}", unmet.join(", ")),
        (true, true) => format!("the stabilised plate's period within {} % of thin-plate theory: {headline}", 100.0 * PERIOD_TARGET),
        (true, false) => format!("not met: {}; {headline}", unmet.join(", ")),
    };
    rep.verdict(pass, verdict);
    if !plan.validate {
        rep.smoke_test();
    }
}

/// The reference periods, the observed orders and the run counts as metrics.
fn summary_metrics(rep: &mut CheckReport, runs: &[(Job, Row)], models: &[ModelResult], refs: (f64, f64)) {
    rep.metric("period_thin_plate_ms", refs.0 * 1e3);
    rep.metric("period_timoshenko_ms", refs.1 * 1e3);
    for m in models {
        if let Some(p) = m.order {
            rep.metric(format!("bending_{}_period_observed_order", m.name), p);
        }
    }
    rep.run_counts(runs.len(), runs.iter().filter(|(_, r)| r.error.is_some()).count());
}

/// The setup paragraph: plate, release, references, stabilisation and noise ratio.
fn intro(refs: (f64, f64)) -> String {
    format!(
        "Cantilever plate, plane strain, L = {L} m beyond the clamp, H = {H} m (L/H = 10), \
         clamped over one thickness, paper-steel-elastic, released stress-free in the first \
         thin-plate mode with tip velocity {V_TIP} m/s (scene `cases/cantilever-2d.toml`; \
         METHOD.md §15.11). The period is twice the first downward zero crossing of the mean \
         deflection of the tip column. References: thin-plate theory T = {} ms (the \
         criterion), Timoshenko plate (shear coefficient 5/6) T = {} ms, {:+.2} % (the better \
         continuum reference; a finding). Stabilisation: hourglass control, alpha = \
         {HOURGLASS_ALPHA} (METHOD.md §10). The noise ratio is the part of the velocity no \
         linear field through the neighbours explains, over the motion (METHOD.md §10.3). \
         Runs side by side on the machine's cores.\n",
        fmt_num(refs.0 * 1e3),
        fmt_num(refs.1 * 1e3),
        100.0 * (refs.1 - refs.0) / refs.0
    )
}

/// The period error per model and level against both references, with the observed order.
fn period_section(rep: &mut CheckReport, models: &[ModelResult]) {
    rep.md("\n## Period per model and level\n");
    let opt = |x: Option<f64>| x.map_or_else(|| "n/a".into(), |v| format!("{:+.2}", 100.0 * v));
    let mut rows_md = Vec::new();
    for m in models {
        for (k, n) in m.ns.iter().enumerate() {
            rows_md.push(vec![
                m.name.clone(),
                n.to_string(),
                opt(m.err_thin[k]),
                opt(m.err_timo[k]),
                if k + 1 == m.ns.len() {
                    m.order.map_or_else(|| "n/a".into(), fmt_num)
                } else {
                    String::new()
                },
            ]);
        }
    }
    rep.md(md_table(
        &[
            "model",
            "n (H/dx)",
            "period err vs thin plate (%)",
            "period err vs Timoshenko (%)",
            "observed order (Timoshenko)",
        ],
        &rows_md,
    ));
}

/// The runs: `runs.csv` and the report's runs table.
fn runs_section(rep: &mut CheckReport, runs: &[(Job, Row)], refs: (f64, f64)) {
    rep.md("\n## Runs\n");
    let header = [
        "model",
        "n",
        "particles",
        "steps",
        "wall_s",
        "period_ms",
        "period_rel_err_thin",
        "period_rel_err_timoshenko",
        "amplitude_mm",
        "noise_ratio_max",
        "energy_err",
        "status",
    ];
    let mut table = Table::new("runs", &header);
    let mut md_rows = Vec::new();
    for (j, r) in runs {
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        let period = |t_ref: f64| r.period.map(|t| (t - t_ref) / t_ref);
        let cell = |x: Option<f64>| x.map_or_else(|| Cell::from("not measured"), Cell::from);
        table.push(vec![
            j.model().into(),
            j.n.into(),
            r.particles.into(),
            r.steps.into(),
            r.wall.into(),
            cell(r.period.map(|t| t * 1e3)),
            cell(period(refs.0)),
            cell(period(refs.1)),
            (r.amplitude * 1e3).into(),
            r.noise_max.into(),
            r.energy_err.into(),
            status.clone().into(),
        ]);
        md_rows.push(vec![
            j.model(),
            j.n.to_string(),
            r.particles.to_string(),
            r.steps.to_string(),
            fmt_num(r.wall),
            r.period
                .map_or_else(|| "not measured".into(), |t| fmt_num(t * 1e3)),
            fmt_num(r.amplitude * 1e3),
            fmt_num(r.noise_max),
            fmt_num(r.energy_err),
            status,
        ]);
    }
    rep.md(md_table(
        &[
            "model",
            "n",
            "particles",
            "steps",
            "wall (s)",
            "period (ms)",
            "tip amplitude (mm)",
            "noise ratio max",
            "energy err",
            "status",
        ],
        &md_rows,
    ));
    rep.table(table);
}

/// The period error against resolution and against wall time (log-log).
fn err_plots(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)], refs: (f64, f64)) {
    let err_series = |x: fn(&Job, &Row) -> f64| -> Vec<Series> {
        plan.models
            .iter()
            .map(|(s, st, _)| {
                let pts = runs
                    .iter()
                    .filter(|(j, r)| j.smoothing == *s && j.stabilised == *st && r.error.is_none())
                    .filter_map(|(j, r)| r.period.map(|t| (x(j, r), ((t - refs.0) / refs.0).abs())))
                    .collect();
                Series::new(model_name(*s, *st), pts)
            })
            .collect()
    };
    for (name, xl, x) in [
        (
            "period_err_vs_resolution",
            "particles through the thickness",
            (|j: &Job, _: &Row| j.n as f64) as fn(&Job, &Row) -> f64,
        ),
        ("period_err_vs_wall", "wall time (s)", |_: &Job, r: &Row| r.wall),
    ] {
        let mut s = err_series(x);
        let xs: Vec<f64> = runs.iter().map(|(j, r)| x(j, r)).collect();
        let (lo, hi) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(0.0, f64::max),
        );
        if lo.is_finite() && hi > lo {
            s.push(Series::reference(
                "target 3 %",
                vec![(lo, PERIOD_TARGET), (hi, PERIOD_TARGET)],
            ));
        }
        rep.plot_or_warn(
            name,
            plot::loglog(
                "Cantilever plate: period error against thin-plate theory",
                xl,
                "|T - T_thin| / T_thin",
                &s,
            ),
        );
    }
}

/// The tip histories of every model's finest level beside thin-plate theory's.
fn tip_plot(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)], refs: (f64, f64)) {
    let omega = 2.0 * std::f64::consts::PI / refs.0;
    let t_max = runs
        .iter()
        .filter_map(|(_, r)| r.history.last().map(|h| h.0))
        .fold(0.0, f64::max);
    let mut s: Vec<Series> =
        runs.iter()
            .filter(|(j, r)| {
                r.error.is_none()
                    && plan.models.iter().any(|(sm, st, ns)| {
                        *sm == j.smoothing && *st == j.stabilised && ns.last() == Some(&j.n)
                    })
            })
            .map(|(j, r)| {
                Series::new(
                    format!("{} n = {}", j.model(), j.n),
                    r.history.iter().map(|&(t, u)| (t * 1e3, u * 1e3)).collect(),
                )
            })
            .collect();
    s.push(Series::reference(
        "thin plate",
        (0..=100)
            .map(|k| {
                let t = t_max * k as f64 / 100.0;
                (t * 1e3, V_TIP / omega * (omega * t).sin() * 1e3)
            })
            .collect(),
    ));
    rep.plot_or_warn(
        "tip_deflection",
        plot::linear(
            "Cantilever plate: tip deflection (finest level per model)",
            "t (ms)",
            "tip deflection (mm)",
            &s,
        ),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timoshenko_tends_to_thin_plate_for_a_slender_plate_and_is_lower_for_a_thick_one() {
        let (e, g, rho) = (245e9, 70e9, 7870.0);
        let slender = timoshenko_omega(2.0, 0.02, e, g, rho, 5.0 / 6.0) / thin_plate_omega(2.0, 0.02, e, rho);
        assert!((slender - 1.0).abs() < 2e-4, "L/H = 100: {slender}");
        let thick = timoshenko_omega(0.1, 0.02, e, g, rho, 5.0 / 6.0) / thin_plate_omega(0.1, 0.02, e, rho);
        assert!(thick < 0.97, "L/H = 5: {thick}");
    }

    #[test]
    fn the_reference_period_follows_from_the_case_material() {
        let (thin, timo) = reference_periods().unwrap();
        assert!((thin - 2.219e-3).abs() < 1e-6, "{thin}");
        assert!(timo > thin && timo < 1.02 * thin, "{timo}");
    }

    #[test]
    fn first_down_crossing_interpolates_and_needs_a_rise() {
        let h = [(0.0, 0.0), (1.0, 1.0), (2.0, 0.5), (3.0, -0.5)];
        assert_eq!(first_down_crossing(&h), Some(2.5));
        assert_eq!(first_down_crossing(&[(0.0, 0.0), (1.0, -1.0)]), None);
    }

    fn plan_of(ns: Vec<usize>) -> Plan {
        Plan {
            models: vec![(SmoothingKind::ConstantScalar, true, ns)],
            validate: true,
            end_fraction: 0.65,
        }
    }

    fn run(n: usize, period: Option<f64>) -> (Job, Row) {
        (
            Job {
                smoothing: SmoothingKind::ConstantScalar,
                stabilised: true,
                n,
            },
            Row {
                period,
                energy_err: 1e-15,
                ..Default::default()
            },
        )
    }

    #[test]
    fn a_period_off_by_more_than_the_target_fails_and_a_missing_one_fails() {
        let refs = (1.0, 1.01);
        let p = plan_of(vec![10, 20]);
        let ok = [run(10, Some(1.06)), run(20, Some(1.02))];
        let m = model_results(&p, &ok, refs);
        assert!(all_required_met(&criteria(&p, &ok, &m)));
        // Against Timoshenko the errors are 4.95 % and 0.99 %: order log2(5.0) = 2.32.
        assert!((m[0].order.unwrap() - (0.05f64 / 0.01 * 1.0).log2()).abs() < 0.05);
        let off = [run(10, Some(1.06)), run(20, Some(1.04))];
        let m = model_results(&p, &off, refs);
        assert!(!all_required_met(&criteria(&p, &off, &m)));
        let lost = [run(10, Some(1.06)), run(20, None)];
        let m = model_results(&p, &lost, refs);
        let c = criteria(&p, &lost, &m);
        assert!(!all_required_met(&c));
        assert!(c
            .iter()
            .any(|c| c.name == "bending_runs_without_period" && c.value == Some(1.0)));
    }
}
