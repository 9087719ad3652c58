//! The `plate_impact_1d` report: the acceptance judgement of the finest runs, metrics, tables
//! and plots.

use super::markdown::{acceptance_md, convergence_md, exact_md, finest_md, intro_md, variants_md};
use super::plots::{error_plots, profile_plot};
use super::tables::{baseline_runs, exact_table, pct, results_table};
use super::{Case, Exact, Outcome, Plan, Variant, ENERGY_TOL, HEADLINE, PLATEAU_TOL, SPEED_TOL};
use crate::check::{CheckError, CheckReport, Tier};
use crate::exact::derivation_markdown;
use crate::report::fmt_num;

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

/// The report: per-case metrics and judgement at the finest resolution, the verdict, the
/// Markdown sections, the plots and the tables.
pub(super) fn build_report(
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
    let finest_runs = finest_metrics(
        &mut rep,
        plan,
        cases,
        exacts,
        runs,
        hi,
        &mut failures,
        &mut not_judged,
    );
    failures.extend(coarse_failures(plan, runs));
    let (energy_max, momentum_max, symmetry_max) = conservation_metrics(&mut rep, runs);
    let pass = failures.is_empty();
    verdict(&mut rep, plan, &finest_runs, hi, pass, &failures, &not_judged);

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

    profile_plots(&mut rep, cases, exacts, runs, &finest_runs)?;
    if !plan.variants.is_empty() {
        variants_plot(&mut rep, plan, exacts, runs, hi)?;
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

/// Metrics and judgement of each case's baseline run at its finest resolution (failures and
/// unresolved HEL plateaus into `failures`, `not_judged`); returns those runs by case.
#[allow(clippy::too_many_arguments)]
fn finest_metrics<'a>(
    rep: &mut CheckReport,
    plan: &Plan,
    cases: &[Case],
    exacts: &[Exact],
    runs: &'a [Outcome],
    hi: usize,
    failures: &mut Vec<String>,
    not_judged: &mut Vec<String>,
) -> Vec<Option<&'a Outcome>> {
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
    finest_runs
}

/// Failed baseline runs at coarser resolutions: failures too (a run must not blow up).
fn coarse_failures(plan: &Plan, runs: &[Outcome]) -> Vec<String> {
    let mut failures = Vec::new();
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
    failures
}

/// The largest energy, momentum and symmetry errors over the completed runs, and their metrics.
fn conservation_metrics(rep: &mut CheckReport, runs: &[Outcome]) -> (f64, f64, f64) {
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
    (energy_max, momentum_max, symmetry_max)
}

/// The verdict: the headline case's errors, the worst speed and judged plateau errors over all
/// cases, the unjudged HEL plateaus and the failures.
fn verdict(
    rep: &mut CheckReport,
    plan: &Plan,
    finest_runs: &[Option<&Outcome>],
    hi: usize,
    pass: bool,
    failures: &[String],
    not_judged: &[String],
) {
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
}

/// The profile plots of each case: the whole plate at the finest resolution and the two waves
/// at every resolution.
fn profile_plots(
    rep: &mut CheckReport,
    cases: &[Case],
    exacts: &[Exact],
    runs: &[Outcome],
    finest_runs: &[Option<&Outcome>],
) -> Result<(), CheckError> {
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
    Ok(())
}

/// The profile plot of the method variants of the headline case.
fn variants_plot(
    rep: &mut CheckReport,
    plan: &Plan,
    exacts: &[Exact],
    runs: &[Outcome],
    hi: usize,
) -> Result<(), CheckError> {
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
    Ok(())
}
