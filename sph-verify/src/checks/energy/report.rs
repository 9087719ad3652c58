//! The `energy` report: metrics, pass criteria and the Markdown, from the measured rows. One
//! function per group of metrics, per group of targets and per section of `report.md`.

use std::fmt::Write as _;

use sph_core::operator::Correction;
use sph_core::solver::EnergyUpdate;

use super::explicit_order::explicit_order_note;
use super::plan::{angular_required, smoothing_name, update_name, variant_key};
use super::plots::plots;
use super::tables::{diagnosis_table, opt_num, run_label, tables};
use super::{
    Case, Diagnosis, DriftRow, IdentityRow, MatChoice, Plan, RunResult, ANGULAR_TOL, DEFAULT_CFL,
    DIAGNOSIS_HOURGLASS, DIAG_HALF_CFL, DIAG_HOURGLASS, ENERGY_TOL, ETA, IDENTITY_TOL, MIN_EXPLICIT_ORDER,
    MOMENTUM_TOL, UNSTABLE_EXCESS,
};
use crate::check::{CheckError, CheckReport, Tier};
use crate::report::{fmt_num, md_table};

fn max_of(it: impl Iterator<Item = f64>) -> f64 {
    it.fold(0.0, f64::max)
}

fn pass_str(b: bool) -> String {
    if b { "PASS" } else { "**FAIL**" }.to_owned()
}

/// A run that a guard stopped while it was still stable (one that stopped after becoming
/// unstable is counted as unstable: the stop is the consequence of the instability).
fn stopped_stable(r: &RunResult) -> bool {
    !r.ok() && r.unstable_from.is_none()
}

/// The report: tables, metrics, targets and verdict, then the Markdown sections and the plots.
pub(super) fn build_report(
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

    let stats = run_metrics(&mut rep, ident, runs, drift);
    let per_variant: Vec<VariantSummary> = Correction::ALL
        .into_iter()
        .map(|v| variant_summary(&mut rep, v, ident, runs, &stats.ok_runs))
        .collect();
    let dr = drift_metrics(&mut rep, drift);
    let mut targets: Vec<Target> = per_variant.iter().flat_map(variant_targets).collect();
    targets.extend(study_targets(&stats, &dr));
    verdict(&mut rep, runs, &stats, &per_variant, &dr, &targets);

    let ok_runs = &stats.ok_runs;
    let failed_runs = &stats.failed_runs;
    let mut md = String::new();
    definitions_md(&mut md, plan, drift);
    targets_md(&mut md, &targets);
    above_targets_md(&mut md, ok_runs);
    isolated_md(&mut md, runs);
    unstable_md(&mut md, runs);
    diagnosis_md(&mut md, runs, diag);
    diagnosis_summary_md(&mut md, diag);
    stopped_md(&mut md, failed_runs);
    identity_md(&mut md, ident);
    runs_md(&mut md, runs);
    drift_md(&mut md, drift, &dr);
    rep.md(md);

    for (name, svg) in plots(runs, &dr.comp, &dr.expl)? {
        rep.plot(name, svg);
    }
    Ok(rep)
}

/// Whole-study maxima and counts over the identity states and the runs, shared by the
/// metrics, the targets and the verdict.
struct RunStats<'a> {
    /// Runs that took at least one step (conservation is measured over the steps a run took:
    /// up to its stop, if it stopped; up to its onset, if it became unstable).
    ok_runs: Vec<&'a RunResult>,
    /// Runs that did not complete every step.
    failed_runs: Vec<&'a RunResult>,
    /// The impact runs.
    impacts: Vec<&'a RunResult>,
    completed: usize,
    id_max: f64,
    solver_id_max: f64,
    energy_max: f64,
    mom_max: f64,
    ang_max: f64,
    /// Smallest `eps_p_max` over the measured impacts (0 if there are none).
    eps_p_min: f64,
}

/// The whole-study metrics (identity, run counts, conservation maxima, plastic strain of the
/// impacts).
fn run_metrics<'a>(
    rep: &mut CheckReport,
    ident: &[IdentityRow],
    runs: &'a [RunResult],
    drift: &[DriftRow],
) -> RunStats<'a> {
    let id_max = max_of(ident.iter().map(|r| r.err));
    rep.metric("energy_identity_err_max", id_max);
    rep.metric("identity_states", ident.len() as f64);
    let force_sum_max = max_of(ident.iter().map(|r| r.force_sum_err));
    rep.metric("force_sum_err_max", force_sum_max);
    let ok_runs: Vec<&RunResult> = runs.iter().filter(|r| r.measured()).collect();
    let completed = runs.iter().filter(|r| r.ok()).count();
    let failed_runs: Vec<&RunResult> = runs.iter().filter(|r| !r.ok()).collect();
    rep.run_counts(
        runs.len(),
        failed_runs.iter().filter(|r| stopped_stable(r)).count(),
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
    RunStats {
        ok_runs,
        failed_runs,
        impacts,
        completed,
        id_max,
        solver_id_max,
        energy_max,
        mom_max,
        ang_max,
        eps_p_min,
    }
}

/// One correction variant's maxima and counts.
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

/// The summary of variant `v` and its metrics `<variant>_*`.
fn variant_summary(
    rep: &mut CheckReport,
    v: Correction,
    ident: &[IdentityRow],
    runs: &[RunResult],
    ok_runs: &[&RunResult],
) -> VariantSummary {
    let key = variant_key(v);
    let idr: Vec<&IdentityRow> = ident.iter().filter(|r| r.variant == v).collect();
    let rr: Vec<&&RunResult> = ok_runs.iter().filter(|r| r.spec.variant == v).collect();
    let of_v = |r: &&RunResult| r.spec.variant == v;
    let s = VariantSummary {
        v,
        identity: max_of(idr.iter().map(|r| r.err)),
        torque: idr.iter().filter_map(|r| r.torque_err).reduce(f64::max),
        energy: max_of(rr.iter().map(|r| r.energy_err)),
        momentum: max_of(rr.iter().map(|r| r.momentum_err)),
        angular: max_of(rr.iter().map(|r| r.angular_err)),
        solver_identity: max_of(rr.iter().map(|r| r.identity_err)),
        runs: runs.iter().filter(of_v).count(),
        failed: runs.iter().filter(of_v).filter(|r| stopped_stable(r)).count(),
        unstable: runs
            .iter()
            .filter(of_v)
            .filter(|r| r.unstable_from.is_some())
            .count(),
        stopped_unstable: runs
            .iter()
            .filter(of_v)
            .filter(|r| !r.ok() && r.unstable_from.is_some())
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
    s
}

/// The drift study's rows by energy update and its observed orders.
struct DriftStats<'a> {
    expl: Vec<&'a DriftRow>,
    comp: Vec<&'a DriftRow>,
    /// Drift runs that failed or became unstable.
    failed: usize,
    /// Observed order of the explicit update between the two finest dts.
    order: Option<f64>,
    /// Every observed order of the explicit update.
    orders: Vec<f64>,
    /// Largest energy error of the compatible update.
    comp_max: f64,
    /// `(E_end - E_0) / E_0` over its predicted first-order term, explicit update, finest dt.
    over_predicted: Option<f64>,
}

/// The metrics of the drift study (`explicit_drift_*`, `compatible_drift_err_max`,
/// `drift_runs_failed`).
fn drift_metrics<'a>(rep: &mut CheckReport, drift: &'a [DriftRow]) -> DriftStats<'a> {
    let drift_of = |u: EnergyUpdate| -> Vec<&DriftRow> { drift.iter().filter(|d| d.update == u).collect() };
    let expl = drift_of(EnergyUpdate::Explicit);
    let comp = drift_of(EnergyUpdate::Compatible);
    // A drift run that failed or became unstable (fpm: stability is required; only compatible
    // runs are tested for it) fails the study.
    let failed = drift
        .iter()
        .filter(|d| !d.run.ok() || d.run.unstable_from.is_some())
        .count();
    let order = expl.last().and_then(|d| d.order);
    if let Some(p) = order {
        rep.metric("explicit_drift_order", p);
    }
    let orders: Vec<f64> = expl.iter().filter_map(|d| d.order).collect();
    if let (Some(lo), Some(hi)) = (
        orders.iter().copied().reduce(f64::min),
        orders.iter().copied().reduce(f64::max),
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
    rep.metric("drift_runs_failed", failed as f64);
    let over_predicted = expl
        .last()
        .filter(|d| d.run.ok())
        .and_then(|d| d.run.predicted_change.map(|p| d.run.energy_change_final / p));
    if let Some(r) = over_predicted {
        rep.metric("explicit_drift_over_predicted", r);
    }
    DriftStats {
        expl,
        comp,
        failed,
        order,
        orders,
        comp_max,
        over_predicted,
    }
}

/// One row of the targets table; `pass: None` is reported only.
struct Target {
    what: String,
    variants: String,
    criterion: String,
    measured: String,
    pass: Option<bool>,
}

/// The targets of one variant: identity (random and solver states), completion, stability,
/// energy, linear and angular momentum.
fn variant_targets(s: &VariantSummary) -> Vec<Target> {
    let n = s.v.name();
    let at_most = |tol: f64, x: f64| Target {
        what: String::new(),
        variants: n.into(),
        criterion: format!("≤ {}", fmt_num(tol)),
        measured: fmt_num(x),
        pass: Some(x <= tol),
    };
    // Stability is required of the paper's operator; for the comparison variants it is a
    // finding (the stability check maps it), and their conservation is judged over the
    // stable window.
    let stable_required = s.v == Correction::Fpm;
    vec![
        Target {
            what: "semi-discrete identity, random states".into(),
            ..at_most(IDENTITY_TOL, s.identity)
        },
        Target {
            what: "semi-discrete identity, solver states (every step)".into(),
            ..at_most(IDENTITY_TOL, s.solver_identity)
        },
        Target {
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
        },
        Target {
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
        },
        Target {
            what: "energy error, compatible runs (stable window)".into(),
            ..at_most(ENERGY_TOL, s.energy)
        },
        Target {
            what: "energy error over whole runs, relative to the largest energy held".into(),
            ..at_most(ENERGY_TOL, s.held)
        },
        Target {
            what: "linear momentum error (stable window)".into(),
            ..at_most(MOMENTUM_TOL, s.momentum)
        },
        Target {
            what: "angular momentum error (stable window)".into(),
            variants: n.into(),
            criterion: if angular_required(s.v) {
                format!("≤ {}", fmt_num(ANGULAR_TOL))
            } else {
                "reported only".into()
            },
            measured: fmt_num(s.angular),
            pass: angular_required(s.v).then_some(s.angular <= ANGULAR_TOL),
        },
    ]
}

/// The targets over the whole study: plasticity in every impact, the compatible update at
/// every dt of the drift study, the explicit update's observed order.
fn study_targets(stats: &RunStats, dr: &DriftStats) -> [Target; 3] {
    let impacts_ok = stats.impacts.iter().all(|r| r.measured());
    [
        Target {
            what: "plasticity ran in every impact (eps_p_max > 0)".into(),
            variants: "all".into(),
            criterion: "> 0".into(),
            measured: format!("min over impacts {}", fmt_num(stats.eps_p_min)),
            pass: Some(impacts_ok && !stats.impacts.is_empty() && stats.eps_p_min > 0.0),
        },
        Target {
            what: "compatible update at every dt of the drift study".into(),
            variants: "fpm".into(),
            criterion: format!("≤ {}", fmt_num(ENERGY_TOL)),
            measured: fmt_num(dr.comp_max),
            pass: Some(dr.failed == 0 && dr.comp_max <= ENERGY_TOL),
        },
        Target {
            what: "explicit update converges (observed order, finest pair)".into(),
            variants: "fpm".into(),
            criterion: format!(
                "≥ {} (reference: ~2 expected by the issue)",
                fmt_num(MIN_EXPLICIT_ORDER)
            ),
            measured: opt_num(dr.order),
            pass: Some(dr.order.is_some_and(|p| p >= MIN_EXPLICIT_ORDER)),
        },
    ]
}

/// The verdict: pass if no target failed; the line sums up the headline maxima, the unstable
/// runs per variant and the failed targets.
fn verdict(
    rep: &mut CheckReport,
    runs: &[RunResult],
    stats: &RunStats,
    per_variant: &[VariantSummary],
    dr: &DriftStats,
    targets: &[Target],
) {
    let pass = targets.iter().all(|t| t.pass != Some(false));
    let n_fail = targets.iter().filter(|t| t.pass == Some(false)).count();
    let none_ang = per_variant
        .iter()
        .find(|s| s.v == Correction::None)
        .map_or(f64::NAN, |s| s.angular);
    let unstable: Vec<String> = per_variant
        .iter()
        .filter(|s| s.unstable > 0)
        .map(|s| format!("{} {}", s.unstable, s.v.name()))
        .collect();
    rep.verdict(
        pass,
        format!(
            "{}: identity max {} (random states), {} (solver states); compatible runs: energy \
             {}, momentum {}, angular momentum {} (fpm/gradient-only; none: {}); explicit drift \
             order {}; {} of {} runs completed{}{}",
            if pass { "PASS" } else { "FAIL" },
            fmt_num(stats.id_max),
            fmt_num(stats.solver_id_max),
            fmt_num(stats.energy_max),
            fmt_num(stats.mom_max),
            fmt_num(stats.ang_max),
            fmt_num(none_ang),
            opt_num(dr.order),
            stats.completed,
            runs.len(),
            if unstable.is_empty() {
                String::new()
            } else {
                format!(
                    "; unstable runs (conservation judged up to the onset): {}",
                    unstable.join(", ")
                )
            },
            if n_fail > 0 {
                format!("; {n_fail} target(s) failed")
            } else {
                String::new()
            }
        ),
    );
}

/// The opening sentence and the "Definitions" section: identity, runs, errors, drift,
/// headline metrics.
fn definitions_md(md: &mut String, plan: &Plan, drift: &[DriftRow]) {
    let _ = writeln!(
        md,
        "Energy and momentum conservation of the variational scheme (METHOD.md §6 \"Variational \
         forces\", §7 \"Time integration\", §15.2)."
    );
    let _ = writeln!(md, "\n## Definitions\n");
    identity_definition_md(md, plan);
    runs_definition_md(md, plan);
    errors_definition_md(md);
    drift_definition_md(md, plan, drift);
    headline_metrics_md(md);
}

/// The definition of the semi-discrete identity and its random states.
fn identity_definition_md(md: &mut String, plan: &Plan) {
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
}

/// The definition of the runs of part 2 (cases, materials, variants, steps).
fn runs_definition_md(md: &mut String, plan: &Plan) {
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
}

/// The definition of a run's errors (energy, momentum, angular momentum, held energy).
fn errors_definition_md(md: &mut String) {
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
}

/// The definition of the drift study against dt.
fn drift_definition_md(md: &mut String, plan: &Plan, drift: &[DriftRow]) {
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
}

/// The definition of the headline metrics.
fn headline_metrics_md(md: &mut String) {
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
}

/// The "Targets" section: the targets table and why angular momentum is not required of `none`.
fn targets_md(md: &mut String, targets: &[Target]) {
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
}

/// The list of runs above a target, if any.
fn above_targets_md(md: &mut String, ok_runs: &[&RunResult]) {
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
}

/// The paragraph on isolated particles and the runs that had them.
fn isolated_md(md: &mut String, runs: &[RunResult]) {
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
}

/// The paragraph on unstable runs and the list of them (onset, errors up to it and over the
/// whole run).
fn unstable_md(md: &mut String, runs: &[RunResult]) {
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
}

/// The table of the diagnosis reruns of the unstable runs, if any.
fn diagnosis_md(md: &mut String, runs: &[RunResult], diag: &[Diagnosis]) {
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
}

/// The count of stable diagnosis reruns per change and what it suggests, if any.
fn diagnosis_summary_md(md: &mut String, diag: &[Diagnosis]) {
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
}

/// The list of runs that a guard stopped, if any.
fn stopped_md(md: &mut String, failed_runs: &[&RunResult]) {
    if !failed_runs.is_empty() {
        let _ = writeln!(
            md,
            "\n**Runs that stopped** (a solver guard, METHOD.md §12.1; their judged errors are measured \
             over the steps they took, up to the onset for an unstable run; the `runs completed` \
             target fails for the variant of a \
             run that stopped while still stable):\n"
        );
        for r in failed_runs {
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
}

/// The section on the identity on random states: maxima per dimension, set and variant.
fn identity_md(md: &mut String, ident: &[IdentityRow]) {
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
}

/// The section with one row per run of part 2.
fn runs_md(md: &mut String, runs: &[RunResult]) {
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
}

/// The section on the drift against dt: one row per dt and update, and the note on the
/// explicit update's order.
fn drift_md(md: &mut String, drift: &[DriftRow], dr: &DriftStats) {
    let (expl, expl_order, expl_orders) = (&dr.expl, dr.order, &dr.orders);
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
    let ratio = dr.over_predicted;
    let _ = writeln!(
        md,
        "\n{}",
        explicit_order_note(expl_order, expl_orders, &signs, ratio)
    );
}
