//! Check `stability`: the stability map of the solver on stiff and extreme cases, and the
//! robustness of the scene parser.
//!
//! 1. **Largest stable Courant number** per correction (fpm, gradient-only, none) x smoothing
//!    (constant scalar, tensor) on a free `n x n` 2D block with a smooth initial velocity, over
//!    a fixed number of steps, for an elastic case (`paper_steel_elastic`, ~10 m/s) and an
//!    elastic-plastic one (`paper_steel`, Y = 1.2 GPa, ~200 m/s: strains of ~2 %, beyond
//!    yield). Stable: no guard tripped, `max |v|` never above 3x its initial value, and the
//!    energy budget and linear momentum bounded (relative drift below 1e-6: both are exact to
//!    round-off until the run blows up). Deterministic bisection on `cfl` in [0.1, 2.0] to
//!    0.05. A value of 0 means: not stable even at 0.1.
//! 2. **Near-incompressible materials** ([`incompressible`]), **stiff against soft bodies in
//!    contact** ([`contact`]), **impact speeds to 6 km/s** ([`hypervelocity`]), **tension**
//!    (bar and rubber rings, [`tension`]) and **sustained shear** ([`shear`]): each a table of
//!    survival, time step, energy error and the case's own metrics, failed runs marked failed
//!    with the guard's message.
//! 3. **Degenerate neighbourhoods** (2D): a lone particle next to a block, a collinear row, a
//!    two-particle fragment. The operator is built (fallbacks counted) and a few solver steps
//!    are taken; the outcome is either "continued" (with the solver's fallback count) or the
//!    guard's error message (which names step, time, particle and cause).
//! 4. **Bad inputs** ([`bad_inputs`]): deterministic generators of malformed scene texts
//!    (truncations, wrong types, unknown fields, negative density/dx/end, an inline material
//!    with negative moduli, overlapping bodies) and of valid but hostile scenes (absurd
//!    velocities, smoothing lengths, fixed time steps, moduli; every smoothing x correction;
//!    1D to 3D), each parsed, built and run a few steps under `catch_unwind`, timed against a
//!    wall-time bound. Every error must name a field, the file or a step; no input may panic
//!    or exceed the bound.
//! 5. **Blow-ups** ([`blowups`]): deliberately unstable scenes (a fixed `dt` 10x and 2x the
//!    stable step and 1e-7x it, `h_over_dx` 0.1 and 1000, velocities of +-1e30 m/s, a particle
//!    with no neighbour at step 0; 1D and 2D), each run as `sph-verify scene` runs it: each must
//!    end with an error (validation or a solver guard); `blowups_undetected` counts those that
//!    complete, panic or hang.
//! 6. **Restart** ([`restart`]): two small impacts (a linear and a Mie-Grueneisen EOS), each
//!    checkpointed mid-run, restored into a fresh solver and run to the end;
//!    `restart_bit_identical` is 1 if every final state is bit-identical to the uninterrupted
//!    run's with 1 and 2 threads.
//!
//! Pass: no bad input panicked or hung, every returned error names a field, the file or a
//! step, every degenerate case either continued with fallbacks counted or stopped with an
//! error naming step/time/particle, `blowups_undetected == 0`, `restart_bit_identical == 1`,
//! and the stability map's outcomes for the method under test (fpm correction, tensor
//! smoothing), as required criteria ([`map_criteria`]): every fpm/tensor run of the map
//! survives (impacts, disks, bar, rings, contact), and the default Courant number (0.3) is at
//! most half the largest stable one, elastic and elastic-plastic. A baseline variant (other
//! corrections, scalar smoothing) that does not survive a case is a finding.

pub mod bad_inputs;
pub mod blowups;
pub mod common;
pub mod contact;
mod degenerate;
pub mod hypervelocity;
pub mod incompressible;
pub mod restart;
pub mod shear;
pub mod tension;

use std::fmt::Write as _;
use std::time::Instant;

use sph_core::diagnostics::EnergyNorm;
use sph_core::material::{self, Material};
use sph_core::operator::Correction;
use sph_core::solver::SolverConfig;
use sph_core::{Particles, SmoothingModel, Vect};

use crate::box_scene::BoxBody;
use crate::check::{Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::report::{fmt_num, md_table};
use crate::study::{all_required_met, criteria_table, Criterion};

/// The check.
pub struct Stability;

/// Lattice spacing (m).
const DX: f64 = 1e-3;
/// Smoothing length in spacings.
const ETA: f64 = 1.3;
/// Amplitude of the initial velocity field (m/s), elastic case.
const V0: f64 = 10.0;
/// Amplitude of the initial velocity field (m/s), elastic-plastic case: strains of order
/// `V / c_L ~ 2 %`, ten times the yield strain of `paper_steel`.
const V0_PLASTIC: f64 = 200.0;
/// Bisection bracket and resolution of the Courant number.
const CFL_LO: f64 = 0.1;
const CFL_HI: f64 = 2.0;
const CFL_TOL: f64 = 0.05;
/// Growth of `max |v|` over its initial value that counts as unstable.
const GROWTH: f64 = 3.0;
/// Drift of the energy budget (relative to the initial kinetic energy) and of the linear
/// momentum (relative to `sum m |v|`) that counts as unstable: both are exact to round-off in
/// a stable run.
const DRIFT: f64 = 1e-6;

struct Plan {
    n: usize,
    steps: usize,
    degenerate_steps: usize,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            n: 8,
            steps: 200,
            degenerate_steps: 10,
        },
        Tier::Standard => Plan {
            n: 12,
            steps: 500,
            degenerate_steps: 50,
        },
        Tier::Full => Plan {
            n: 16,
            steps: 1500,
            degenerate_steps: 200,
        },
    }
}

fn variant_key(v: Correction) -> &'static str {
    common::corr_key(v)
}

fn smoothing_key(s: SmoothingModel) -> &'static str {
    common::smooth_key(s)
}

/// The two cases of the Courant-number study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CflCase {
    Elastic,
    Plastic,
}

impl CflCase {
    fn material(self) -> Material {
        match self {
            CflCase::Elastic => material::paper_steel_elastic(),
            CflCase::Plastic => material::paper_steel(),
        }
    }
    fn v0(self) -> f64 {
        match self {
            CflCase::Elastic => V0,
            CflCase::Plastic => V0_PLASTIC,
        }
    }
    fn name(self) -> &'static str {
        match self {
            CflCase::Elastic => "elastic",
            CflCase::Plastic => "elastic-plastic",
        }
    }
    /// Suffix of the metric names (the elastic names are the original ones).
    fn suffix(self) -> &'static str {
        match self {
            CflCase::Elastic => "",
            CflCase::Plastic => "_plastic",
        }
    }
}

/// The velocity at `x` of a free block of side `l`: a smooth rotating and expanding field of
/// ~`v0`.
fn block_velocity(x: &Vect<2>, l: f64, v0: f64) -> Vect<2> {
    let mut v = Vect::<2>::zeros();
    for k in 0..2 {
        v[k] = 0.7 * v0 * (std::f64::consts::PI * x[(k + 1) % 2] / l).sin() + 0.6 * v0 * (x[k] / l - 0.5);
    }
    v
}

fn max_speed(p: &Particles<2>) -> f64 {
    p.v.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// Outcome of one fixed-step run at one Courant number: the largest plastic strain reached,
/// or why it is unstable.
fn stable_at(
    case: CflCase,
    n: usize,
    steps: usize,
    c: Correction,
    s: SmoothingModel,
    cfl: f64,
) -> Result<f64, String> {
    let l = n as f64 * DX;
    let (v0, zero) = (case.v0(), vec![0.0; 2]);
    let block = BoxBody::new("block", zero.clone(), vec![l, l], zero);
    let mut scene = common::scene("cfl-block", DX, vec![case.material()], vec![block])?;
    let (mut solver, init) = common::build_variant(&mut scene, c, s, cfl, |init| {
        common::set_velocity(init, 0, |x| block_velocity(x, l, v0))
    })?;
    let p = &init.particles;
    let v0 = max_speed(p);
    let mv0: f64 = p.v.iter().zip(&p.m).map(|(v, m)| m * v.norm()).sum();
    let d0 = solver.diagnostics();
    let mut eps_p: f64 = 0.0;
    for _ in 0..steps {
        solver.step().map_err(|e| e.to_string())?;
        let vm = max_speed(&solver.state.particles);
        let d = solver.diagnostics();
        eps_p = eps_p.max(d.eps_p_max);
        if !vm.is_finite() || vm > GROWTH * v0 || !(d.kinetic + d.internal).is_finite() {
            return Err(format!(
                "step {}: max |v| = {} m/s > {GROWTH} x initial {} m/s",
                solver.state.step,
                fmt_num(vm),
                fmt_num(v0)
            ));
        }
        let de = EnergyNorm::InitialKinetic.rel_err(&d, &d0);
        let dp = (0..2)
            .map(|k| (d.momentum[k] - d0.momentum[k]).abs())
            .fold(0.0, f64::max)
            / mv0;
        if de > DRIFT || dp > DRIFT {
            return Err(format!(
                "step {}: energy budget drift {} or momentum drift {} > {DRIFT}",
                solver.state.step,
                fmt_num(de),
                fmt_num(dp)
            ));
        }
    }
    Ok(eps_p)
}

struct CflRow {
    case: CflCase,
    correction: Correction,
    smoothing: SmoothingModel,
    max_stable: f64,
    eps_p_at_max: f64,
    runs: usize,
    first_failure: String,
}

/// Deterministic bisection on `cfl` in [CFL_LO, CFL_HI] to CFL_TOL.
fn bisect(case: CflCase, n: usize, steps: usize, c: Correction, s: SmoothingModel) -> CflRow {
    let mut runs = 0;
    let mut first_failure = String::new();
    let mut eps_p_at = std::collections::BTreeMap::new();
    let mut test = |cfl: f64, runs: &mut usize| {
        *runs += 1;
        match stable_at(case, n, steps, c, s, cfl) {
            Ok(e) => {
                eps_p_at.insert(cfl.to_bits(), e);
                true
            }
            Err(e) => {
                first_failure = format!("cfl {}: {e}", fmt_num(cfl));
                false
            }
        }
    };
    let max_stable = if !test(CFL_LO, &mut runs) {
        0.0
    } else if test(CFL_HI, &mut runs) {
        CFL_HI
    } else {
        let (mut lo, mut hi) = (CFL_LO, CFL_HI);
        while hi - lo > CFL_TOL {
            let mid = 0.5 * (lo + hi);
            if test(mid, &mut runs) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    CflRow {
        case,
        correction: c,
        smoothing: s,
        max_stable,
        eps_p_at_max: eps_p_at.get(&max_stable.to_bits()).copied().unwrap_or(0.0),
        runs,
        first_failure,
    }
}

impl Check for Stability {
    fn name(&self) -> &'static str {
        "stability"
    }

    fn description(&self) -> &'static str {
        "Largest stable Courant number per variant, degenerate neighbourhoods, malformed scene inputs"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let mut rep = CheckReport::new(self.name(), ctx.tier);
        rep.energy_norm(EnergyNorm::InitialKinetic);
        let mut md = String::new();

        let t_start = Instant::now();
        let cfl_rows = cfl_part(&plan, &mut rep, &mut md);
        md.push('\n');
        let mut walls = vec![("Courant numbers", t_start.elapsed().as_secs_f64())];
        let mut findings = vec![cfl_finding(&cfl_rows)];
        map_parts(ctx.tier, &mut rep, &mut findings, &mut md, &mut walls);
        let (deg_md, deg_ok) = degenerate::run(plan.degenerate_steps, &mut rep);
        md.push_str(&deg_md);
        let b = bad_inputs_part(&mut rep, &mut md, &mut walls);
        let (blown, undetected) = blowups_part(&mut rep, &mut md, &mut walls);
        let restarts = restart_part(&mut rep, &mut md, &mut walls);
        let restart_ok = restarts.iter().all(restart::RestartRun::identical);
        findings.push(blowups_restart_finding(blown, undetected, &restarts));
        md.push_str(&walls_section(&walls));
        md.push_str(NOT_DONE);
        rep.md(findings_section(&findings) + &md);

        let map = map_criteria(&rep.metrics);
        let map_ok = all_required_met(&map);
        map_section(&mut rep, &map);
        let pass = b.panicked == 0
            && b.hung == 0
            && b.unnamed == 0
            && deg_ok
            && undetected == 0
            && restart_ok
            && map_ok;
        let verdict = verdict_text(&rep, &b, deg_ok, (blown, undetected), restart_ok, &cfl_rows, &map);
        rep.verdict(pass, verdict);
        Ok(rep)
    }
}

/// Part 1, the Courant numbers: the bisections side by side, their metrics, table and section.
fn cfl_part(plan: &Plan, rep: &mut CheckReport, md: &mut String) -> Vec<CflRow> {
    let mut cfl_jobs = Vec::new();
    for case in [CflCase::Elastic, CflCase::Plastic] {
        for (c, s) in common::all_variants() {
            cfl_jobs.push((case, c, s));
        }
    }
    let cfl_rows = common::run_parallel(
        &cfl_jobs,
        |_| 1.0,
        |&(case, c, s)| bisect(case, plan.n, plan.steps, c, s),
    );
    for r in &cfl_rows {
        rep.metric(
            format!(
                "max_stable_cfl_{}_{}{}",
                variant_key(r.correction),
                smoothing_key(r.smoothing),
                r.case.suffix()
            ),
            r.max_stable,
        );
    }
    let _ = writeln!(
        md,
        "## Largest stable Courant number\n\nFree {n}x{n} 2D block, {steps} steps per run. \
         Elastic: paper-steel-elastic, initial max |v| ~ {v} m/s. Elastic-plastic: \
         paper-steel (Y = 1.2 GPa), initial max |v| ~ {vp} m/s (the largest plastic strain \
         reached at the stable cfl is listed). Stable = no guard tripped, max |v| <= \
         {GROWTH} x initial, energy-budget and momentum drift <= {DRIFT}. Bisection on cfl \
         in [{CFL_LO}, {CFL_HI}] to {CFL_TOL}; 0 = unstable even at {CFL_LO}.\n",
        n = plan.n,
        v = fmt_num(V0),
        vp = fmt_num(V0_PLASTIC),
        steps = plan.steps
    );
    let rows: Vec<Vec<String>> = cfl_rows
        .iter()
        .map(|r| {
            vec![
                r.case.name().to_owned(),
                r.correction.name().to_owned(),
                smoothing_key(r.smoothing).to_owned(),
                fmt_num(r.max_stable),
                fmt_num(r.eps_p_at_max),
                r.runs.to_string(),
                r.first_failure.clone(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "case",
            "correction",
            "smoothing",
            "max stable cfl",
            "max eps_p at it",
            "runs",
            "last failure seen",
        ],
        &rows,
    ));
    let mut t = Table::new(
        "cfl",
        &[
            "case",
            "correction",
            "smoothing",
            "max_stable_cfl",
            "eps_p_max_at_max_stable",
            "runs",
            "last_failure",
        ],
    );
    for r in &cfl_rows {
        t.push(vec![
            r.case.name().into(),
            r.correction.name().into(),
            smoothing_key(r.smoothing).into(),
            r.max_stable.into(),
            r.eps_p_at_max.into(),
            r.runs.into(),
            r.first_failure.clone().into(),
        ]);
    }
    rep.table(t);
    cfl_rows
}

/// The finding of part 1: the limits per correction and the smallest over all variants.
fn cfl_finding(cfl_rows: &[CflRow]) -> String {
    let min_cfl = cfl_rows
        .iter()
        .map(|r| r.max_stable)
        .fold(f64::INFINITY, f64::min);
    let plastic_ok = cfl_rows
        .iter()
        .filter(|r| r.case == CflCase::Plastic)
        .filter(|p| {
            cfl_rows.iter().any(|e| {
                e.case == CflCase::Elastic
                    && e.correction == p.correction
                    && e.smoothing == p.smoothing
                    && p.max_stable >= e.max_stable
            })
        })
        .count();
    let get = |case: CflCase, c: Correction| {
        cfl_rows
            .iter()
            .find(|r| r.case == case && r.correction == c && r.smoothing == SmoothingModel::Tensor)
            .map_or(0.0, |r| r.max_stable)
    };
    format!(
        "**Courant number** (tensor smoothing; elastic / elastic-plastic): fpm {} / {}, \
         gradient-only {} / {}, none {} / {}; over all {} variant-cases the smallest \
         limit is {} ({} x the default 0.3); the elastic-plastic limit is {} the elastic \
         one in {} of 6 variants.",
        fmt_num(get(CflCase::Elastic, Correction::Fpm)),
        fmt_num(get(CflCase::Plastic, Correction::Fpm)),
        fmt_num(get(CflCase::Elastic, Correction::GradientOnly)),
        fmt_num(get(CflCase::Plastic, Correction::GradientOnly)),
        fmt_num(get(CflCase::Elastic, Correction::None)),
        fmt_num(get(CflCase::Plastic, Correction::None)),
        cfl_rows.len(),
        fmt_num(min_cfl),
        fmt_num(min_cfl / 0.3),
        "at or above",
        plastic_ok,
    )
}

/// The stiff and extreme cases, each part's jobs side by side: their sections into `md`, their
/// findings and wall times.
fn map_parts(
    tier: Tier,
    rep: &mut CheckReport,
    findings: &mut Vec<String>,
    md: &mut String,
    walls: &mut Vec<(&'static str, f64)>,
) {
    type Part = fn(Tier, &mut CheckReport, &mut Vec<String>) -> String;
    let parts: [(&str, Part); 5] = [
        ("near-incompressible", incompressible::run),
        ("stiff-soft contact", contact::run),
        ("impact speeds", hypervelocity::run),
        ("tension", tension::run),
        ("shear", shear::run),
    ];
    for (name, part) in parts {
        let t0 = Instant::now();
        md.push_str(&part(tier, rep, findings));
        walls.push((name, t0.elapsed().as_secs_f64()));
    }
}

/// Part 4, the bad inputs: their metrics, table and section.
fn bad_inputs_part(
    rep: &mut CheckReport,
    md: &mut String,
    walls: &mut Vec<(&'static str, f64)>,
) -> bad_inputs::BadInputs {
    let t_bad = Instant::now();
    let b = bad_inputs::run_bad_inputs();
    walls.push(("bad inputs", t_bad.elapsed().as_secs_f64()));
    rep.metric("bad_inputs_tried", b.tried as f64);
    rep.metric("bad_inputs_tried_parse", b.tried_parse as f64);
    rep.metric("bad_inputs_tried_build", b.tried_build as f64);
    rep.metric("bad_inputs_tried_run", b.tried_run as f64);
    rep.metric("bad_inputs_errors", b.errors as f64);
    rep.metric("bad_inputs_accepted", b.accepted as f64);
    rep.metric("bad_inputs_panicked", b.panicked as f64);
    rep.metric("bad_inputs_hung", b.hung as f64);
    rep.metric("bad_inputs_errors_unnamed", b.unnamed as f64);
    let _ = writeln!(
        md,
        "\n## Bad inputs\n\n{} inputs (malformed scene texts, and valid scenes with absurd \
         values), each parsed, built and run for at most {} steps: decided at the parse {}, \
         at the build {}, run {}. {} errors returned, {} accepted (ran their steps without \
         an error), {} panics, {} over the {} s wall-time bound, {} errors naming neither \
         a field, the file nor a step. Full list in `bad_inputs.csv`.\n",
        b.tried,
        bad_inputs::RUN_STEPS,
        b.tried_parse,
        b.tried_build,
        b.tried_run,
        b.errors,
        b.accepted,
        b.panicked,
        b.hung,
        bad_inputs::WALL_BOUND_S,
        b.unnamed
    );
    let mut t = Table::new("bad_inputs", &["index", "kind", "stage", "outcome", "wall_s"]);
    for (k, kind, stage, outcome, wall) in &b.rows {
        t.push(vec![
            (*k).into(),
            (*kind).into(),
            (*stage).into(),
            outcome.replace('\n', " ").into(),
            (*wall).into(),
        ]);
    }
    rep.table(t);
    b
}

/// Part 5, the blow-ups: their metrics, table and section; returns (scenes, undetected).
fn blowups_part(
    rep: &mut CheckReport,
    md: &mut String,
    walls: &mut Vec<(&'static str, f64)>,
) -> (usize, usize) {
    let t_blow = Instant::now();
    let blow = blowups::run_blowups();
    walls.push(("blow-ups", t_blow.elapsed().as_secs_f64()));
    let undetected = blow.iter().filter(|b| !b.ending.detected()).count();
    rep.metric("blowups_tried", blow.len() as f64);
    rep.metric("blowups_undetected", undetected as f64);
    let _ = writeln!(
        md,
        "\n## Blow-ups\n\n{} deliberately unstable scenes, each run as `sph-verify scene` \
         runs it (parse and validation, `build_solver` with the scene's configuration, \
         `run_schedule` to the end time): each must be rejected at validation or stopped by \
         a solver guard. {} completed, panicked or ran over {} s (undetected).\n",
        blow.len(),
        undetected,
        blowups::WALL_BOUND_S
    );
    let rows: Vec<Vec<String>> = blow
        .iter()
        .map(|b| {
            vec![
                format!("{}D", b.dim),
                b.what.clone(),
                b.steps.to_string(),
                fmt_num(b.wall),
                b.ending.text().replace('\n', " "),
                if b.ending.detected() { "yes" } else { "**no**" }.to_owned(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &["dim", "unstable scene", "steps", "wall (s)", "ending", "detected"],
        &rows,
    ));
    let mut t = Table::new(
        "blowups",
        &["dim", "scene", "steps", "wall_s", "ending", "detected"],
    );
    for b in &blow {
        t.push(vec![
            b.dim.into(),
            b.what.clone().into(),
            b.steps.into(),
            b.wall.into(),
            b.ending.text().replace('\n', " ").into(),
            common::flag(b.ending.detected()).into(),
        ]);
    }
    rep.table(t);
    (blow.len(), undetected)
}

/// Part 6, the restarts: the metric, table and section; returns the runs.
fn restart_part(
    rep: &mut CheckReport,
    md: &mut String,
    walls: &mut Vec<(&'static str, f64)>,
) -> Vec<restart::RestartRun> {
    let t_restart = Instant::now();
    let restarts = restart::run_restart();
    walls.push(("restart", t_restart.elapsed().as_secs_f64()));
    let restart_ok = restarts.iter().all(restart::RestartRun::identical);
    rep.metric("restart_bit_identical", common::flag(restart_ok));
    let _ = writeln!(
        md,
        "\n## Restart\n\nEach scene (tensor smoothing, FPM, bulk viscosity) run to its \
         end time; the same run checkpointed at the first step past half the end time \
         (encoded and decoded, the scene's hash checked), restored into a fresh solver and \
         run to the end. Every bit of the final state (positions, velocities, smoothing \
         tensors, densities, internal energies, every registered field, time, step, \
         diagnostics) compared. `restart_bit_identical` is 1 only if every row is \
         bit-identical.\n"
    );
    let rows: Vec<Vec<String>> = restarts
        .iter()
        .map(|r| {
            vec![
                r.case.to_owned(),
                r.threads.to_string(),
                r.steps.to_string(),
                r.checkpoint_step.to_string(),
                r.checkpoint_bytes.to_string(),
                r.words.to_string(),
                r.differing.to_string(),
                r.error.clone().unwrap_or_else(|| {
                    if r.identical() {
                        "bit-identical"
                    } else {
                        "**differs**"
                    }
                    .into()
                }),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "scene",
            "threads",
            "steps",
            "checkpoint at step",
            "checkpoint bytes",
            "64-bit words compared",
            "differing",
            "outcome",
        ],
        &rows,
    ));
    restarts
}

/// The finding of parts 5 and 6 (`blown` scenes, `undetected` of them).
fn blowups_restart_finding(blown: usize, undetected: usize, restarts: &[restart::RestartRun]) -> String {
    format!(
        "**Blow-ups and restart**: {} of {} deliberately unstable scenes caught with an \
     error; restarted runs bit-identical to the uninterrupted ones (1 and 2 threads): \
     {}.",
        blown - undetected,
        blown,
        restart::CASES
            .iter()
            .map(|(case, _, _)| {
                let ok = restarts
                    .iter()
                    .filter(|r| r.case == *case)
                    .all(restart::RestartRun::identical);
                format!("{case} {}", if ok { "yes" } else { "**NO**" })
            })
            .collect::<Vec<_>>()
            .join("; ")
    )
}

/// The wall time of each part.
fn walls_section(walls: &[(&str, f64)]) -> String {
    let mut md = String::new();
    let wall_rows: Vec<Vec<String>> = walls
        .iter()
        .map(|(n, t)| vec![(*n).to_owned(), fmt_num(*t)])
        .collect();
    let _ = writeln!(
        &mut md,
        "\n## Wall time per part\n\nEach part runs its jobs side by side, one thread \
         each.\n\n{}",
        md_table(&["part", "wall (s)"], &wall_rows)
    );
    md
}

/// What the check does not cover.
const NOT_DONE: &str = "\n## Not done\n\n* The bisection assumes stability is monotone in cfl (not \
             verified).\n* The degenerate cases run in 2D only, without viscosity or contact.\n\
             * The impact-speed runs use the linear EOS of paper-steel: at km/s speeds they \
             probe the numerics, not a steel's shock response (no Mie-Grueneisen runs here).\n\
             * The rings run in separable contact only (continuum coupling would glue them), \
             with an initial gap of one spacing; their rebound is not compared with the \
             paper's figures.\n* The rings are scenes built in code (two disks with \
             `inner_radius`); there is no case file for them.\n* The shear runs have no \
             Lees-Edwards boundary: the flow is driven by prescribed rows, and plastic \
             localisation near them is part of what is measured.\n* Only the 6 km/s disk is \
             a case file (`cases/hypervelocity-disk-6000-2d.toml`); the bar's linear initial \
             velocity field is not expressible in a scene.\n\
             * Core changes that would make this cleaner: a linear initial velocity field \
             (`v = v0 + A x`) for scene bodies; a separable-contact penalty built on the \
             reference spacing and modulus (conservative in the positions, so the physical \
             energy would be conserved to O(dt^2)); the fragment and clustering metrics of \
             `sph_core::metrics::impact_metrics` as functions of their own (the tension part \
             calls the impact metrics with a dummy geometry).\n";

/// The findings, first in the report.
fn findings_section(findings: &[String]) -> String {
    let mut top = String::from(
        "## Findings\n\nWhat fails and what holds, from the tables below (a variant that does \
         not survive a case is a finding of this map, not hidden):\n\n",
    );
    for f in findings {
        let _ = writeln!(top, "* {f}");
    }
    top.push('\n');
    top
}

/// The required outcomes of the map: their metrics and section.
fn map_section(rep: &mut CheckReport, map: &[Criterion]) {
    for c in map {
        if let Some(v) = c.value {
            rep.metric(c.name.clone(), v);
        }
    }
    rep.md(format!(
        "\n## Required outcomes of the stability map\n\nThe method under test is fpm with \
         tensor smoothing.\n\n{}",
        criteria_table(map)
    ));
}

/// The verdict line.
fn verdict_text(
    rep: &CheckReport,
    b: &bad_inputs::BadInputs,
    deg_ok: bool,
    (blown, undetected): (usize, usize),
    restart_ok: bool,
    cfl_rows: &[CflRow],
    map: &[Criterion],
) -> String {
    let fpm_tensor = cfl_rows
        .iter()
        .find(|r| r.correction == Correction::Fpm && r.smoothing == SmoothingModel::Tensor)
        .map_or(0.0, |r| r.max_stable);
    let metric = |k: &str| rep.metrics.get(k).copied().unwrap_or(-1.0);
    let survived_word = |x: f64| if x == 1.0 { "survived" } else { "FAILED" };
    let lost = map
        .iter()
        .find(|c| c.name == "map_method_runs_lost")
        .and_then(|c| c.value)
        .unwrap_or(f64::NAN);
    format!(
        "{} bad inputs, {} panics, {} hung; degenerate cases {}; blow-ups undetected {} of \
             {}; restart {}; fpm/tensor map runs lost {} (required 0); max stable cfl fpm/tensor {} \
             (elastic-plastic {}); impact runs not surviving: {} of {} (6 km/s fpm/tensor: \
             blocks {}, disk {}); rings fpm/tensor fragments {} ({} with hourglass control)",
        b.tried,
        b.panicked,
        b.hung,
        if deg_ok { "all handled" } else { "NOT all handled" },
        undetected,
        blown,
        if restart_ok {
            "bit-identical"
        } else {
            "NOT bit-identical"
        },
        fmt_num(lost),
        fmt_num(fpm_tensor),
        fmt_num(metric("max_stable_cfl_fpm_tensor_plastic")),
        metric("impact_runs_failed"),
        metric("impact_runs"),
        survived_word(metric("v6000_survived_fpm_tensor")),
        survived_word(metric("disk_v6000_survived_fpm_tensor")),
        metric("rings_fragments_fpm_tensor"),
        metric("rings_fragments_fpm_tensor_hg"),
    )
}

/// The required outcomes of the stability map for the method under test (fpm, tensor), from
/// the map's metrics: `map_method_runs_lost`, the number of `*survived*fpm_tensor*` runs that
/// did not survive (required 0; a map with no such run is "not measured" and fails), and
/// `map_cfl_margin[_plastic]`, the default Courant number over the largest stable one
/// (required <= 0.5, a safety factor of two).
pub fn map_criteria(metrics: &std::collections::BTreeMap<String, f64>) -> Vec<Criterion> {
    let survival: Vec<f64> = metrics
        .iter()
        .filter(|(k, _)| k.contains("survived") && k.contains("fpm_tensor"))
        .map(|(_, v)| *v)
        .collect();
    let lost = (!survival.is_empty()).then(|| survival.iter().filter(|&&v| v != 1.0).count() as f64);
    let default_cfl = SolverConfig::default().cfl;
    let margin = |k: &str| metrics.get(k).filter(|v| **v > 0.0).map(|v| default_cfl / v);
    vec![
        Criterion::required(
            "map_method_runs_lost",
            format!(
                "fpm/tensor runs of the map (impacts, disks, bar, rings, contact; {} runs) that \
                 stopped on a guard",
                survival.len()
            ),
            lost,
            0.0,
        ),
        Criterion::required(
            "map_cfl_margin",
            format!("default cfl {default_cfl} over the largest stable cfl, fpm/tensor, elastic"),
            margin("max_stable_cfl_fpm_tensor"),
            0.5,
        ),
        Criterion::required(
            "map_cfl_margin_plastic",
            format!(
                "default cfl {default_cfl} over the largest stable cfl, fpm/tensor, \
                 elastic-plastic"
            ),
            margin("max_stable_cfl_fpm_tensor_plastic"),
            0.5,
        ),
    ]
}

#[cfg(test)]
mod map_criteria_tests {
    use super::*;
    use std::collections::BTreeMap;

    fn metrics(pairs: &[(&str, f64)]) -> BTreeMap<String, f64> {
        pairs.iter().map(|(k, v)| ((*k).to_owned(), *v)).collect()
    }

    #[test]
    fn a_lost_method_run_fails_the_map_and_a_lost_baseline_does_not() {
        let ok = metrics(&[
            ("v6000_survived_fpm_tensor", 1.0),
            ("disk_v6000_survived_fpm_scalar", 0.0),
            ("max_stable_cfl_fpm_tensor", 1.08),
            ("max_stable_cfl_fpm_tensor_plastic", 1.17),
        ]);
        assert!(all_required_met(&map_criteria(&ok)));
        let mut lost = ok.clone();
        lost.insert("rings_survived_fpm_tensor_hg".into(), 0.0);
        let c = map_criteria(&lost);
        assert!(!all_required_met(&c));
        assert_eq!(c[0].value, Some(1.0));
    }

    #[test]
    fn a_stable_limit_below_twice_the_default_cfl_fails() {
        let m = metrics(&[
            ("v200_survived_fpm_tensor", 1.0),
            ("max_stable_cfl_fpm_tensor", 0.5),
            ("max_stable_cfl_fpm_tensor_plastic", 1.2),
        ]);
        assert!(!all_required_met(&map_criteria(&m)));
        // No survival runs at all: not measured, so not met.
        let none = metrics(&[
            ("max_stable_cfl_fpm_tensor", 1.0),
            ("max_stable_cfl_fpm_tensor_plastic", 1.0),
        ]);
        assert!(!all_required_met(&map_criteria(&none)));
    }
}
