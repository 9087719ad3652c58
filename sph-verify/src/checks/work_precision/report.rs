//! The report of `work_precision`, generated from the rows: criteria, per-problem tables
//! (settings, Pareto front), the recommendation, the tensor's cost against the scalar's,
//! the runs, and error-against-cost plots.

use sph_core::diagnostics::EnergyNorm;
use sph_core::scene::SmoothingKind;

use super::{
    error_at, pareto_front, reference, run_error, Config, Job, Plan, Problem, Row, BASELINE_TAYLOR_TOL,
    BUDGET_FACTOR, ENERGY_TOL,
};
use crate::check::{Cell, CheckReport, Table, Tier};
use crate::format::{fmt_num, md_table};
use crate::plot::{self, Series};
use crate::study::{all_required_met, unmet_required, Criterion, Weight};

const PROBLEMS: [Problem; 2] = [Problem::Taylor, Problem::Impact800];

/// One setting's ladder on one problem, measured against the problem's reference.
struct Curve {
    config: Config,
    /// `(n, cpu, error)` of the completed runs, coarsest first.
    points: Vec<(usize, f64, f64)>,
    runs: usize,
    failed: usize,
}

impl Curve {
    fn finest(&self) -> Option<&(usize, f64, f64)> {
        self.points.last()
    }
    fn cost_error(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|&(_, c, e)| (c, e)).collect()
    }
}

/// What the report knows of one problem.
struct ProblemResult {
    problem: Problem,
    reference: Option<super::Reference>,
    curves: Vec<Curve>,
    /// The baseline's finest CPU time times [`BUDGET_FACTOR`].
    budget: Option<f64>,
}

impl ProblemResult {
    fn curve(&self, c: &Config) -> Option<&Curve> {
        self.curves.iter().find(|k| k.config == *c)
    }
}

fn problem_result(plan: &Plan, problem: Problem, runs: &[(Job, Row)]) -> ProblemResult {
    let reference = reference(problem, runs);
    let curves: Vec<Curve> = plan
        .ladders
        .iter()
        .filter(|(p, _, _)| *p == problem)
        .map(|(_, config, ns)| {
            let mine: Vec<&(Job, Row)> = runs
                .iter()
                .filter(|(j, _)| j.problem == problem && j.config == *config && ns.contains(&j.n))
                .collect();
            let yardstick = |j: &Job| {
                j.config == Config::BASELINE
                    && reference.as_ref().and_then(|r| r.reference_level) == Some(j.n)
            };
            let points = mine
                .iter()
                .filter(|(j, _)| !yardstick(j))
                .filter_map(|(j, r)| {
                    let e = run_error(r, &reference.as_ref()?.values)?;
                    Some((j.n, r.cpu, e))
                })
                .collect();
            Curve {
                config: *config,
                points,
                runs: mine.len(),
                failed: mine.iter().filter(|(_, r)| r.error.is_some()).count(),
            }
        })
        .collect();
    let budget = curves
        .iter()
        .find(|c| c.config == Config::BASELINE)
        .and_then(|c| c.finest())
        .map(|&(_, cpu, _)| cpu * BUDGET_FACTOR);
    ProblemResult {
        problem,
        reference,
        curves,
        budget,
    }
}

/// The recommended setting: per setting, the worst over the problems of its error at the
/// problem's budget over the best setting's error there (1 = best on every problem); `None`
/// where it has no run within a budget.
fn scores(results: &[ProblemResult]) -> Vec<(Config, Option<f64>)> {
    let configs: Vec<Config> = results
        .first()
        .map(|r| r.curves.iter().map(|c| c.config).collect())
        .unwrap_or_default();
    configs
        .into_iter()
        .map(|c| {
            let mut worst: Option<f64> = Some(1.0);
            for r in results {
                let at = |k: &Curve| r.budget.and_then(|b| error_at(&k.cost_error(), b));
                let best = r.curves.iter().filter_map(at).fold(f64::INFINITY, f64::min);
                let mine = r.curve(&c).and_then(at);
                worst = match (worst, mine) {
                    (Some(w), Some(m)) if best.is_finite() && best > 0.0 => Some(w.max(m / best)),
                    _ => None,
                };
            }
            (c, worst)
        })
        .collect()
}

/// The criteria: energy of every completed run and completion of the baseline (required at
/// every tier), the baseline's finest Taylor error (required at Standard and Full); every
/// other setting's failures as findings.
fn criteria(plan: &Plan, runs: &[(Job, Row)], results: &[ProblemResult]) -> Vec<Criterion> {
    let mut c = Vec::new();
    let e_max = runs
        .iter()
        .filter(|(_, r)| r.error.is_none())
        .map(|(_, r)| r.energy_err)
        .fold(0.0, f64::max);
    c.push(Criterion::required(
        "work_precision_energy_drift_max",
        "largest |E - E0| / K0 over every output of every completed run",
        Some(e_max),
        ENERGY_TOL,
    ));
    let base_failed = runs
        .iter()
        .filter(|(j, r)| j.config == Config::BASELINE && r.error.is_some())
        .count();
    c.push(Criterion::required(
        "work_precision_baseline_runs_failed",
        "baseline runs (constant scalar, CFL 0.3, h/dx 1.3) that stopped early",
        Some(base_failed as f64),
        0.0,
    ));
    if let Some(t) = results.iter().find(|r| r.problem == Problem::Taylor) {
        let base = t.curve(&Config::BASELINE).and_then(|k| k.finest());
        c.push(Criterion::new(
            if plan.validate {
                Weight::Required
            } else {
                Weight::Finding
            },
            "taylor_rz_scalar_err_finest",
            format!(
                "baseline's finest Taylor run (R0/dx = {}): larger of length and radius errors vs the FE band centres",
                base.map_or(0, |b| b.0)
            ),
            base.map(|b| b.2),
            BASELINE_TAYLOR_TOL,
        ));
    }
    for r in results {
        let failed: usize = r.curves.iter().map(|k| k.failed).sum();
        c.push(Criterion::finding(
            format!("{}_runs_failed", r.problem.name()),
            "runs of every setting that stopped early (robustness)",
            Some(failed as f64),
            0.0,
        ));
    }
    c
}

pub(super) fn report(tier: Tier, plan: &Plan, runs: &[(Job, Row)]) -> CheckReport {
    let mut rep = CheckReport::new("work_precision", tier);
    rep.energy_norm(EnergyNorm::InitialKinetic);
    let results: Vec<ProblemResult> = PROBLEMS.iter().map(|&p| problem_result(plan, p, runs)).collect();
    let crit = criteria(plan, runs, &results);
    rep.criteria_metrics(&crit);
    let scores = scores(&results);
    let recommended = scores
        .iter()
        .filter_map(|(c, s)| s.map(|s| (c, s)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    verdict(&mut rep, plan, &crit, recommended);
    headline_metrics(&mut rep, &results, recommended);
    rep.run_counts(runs.len(), runs.iter().filter(|(_, r)| r.error.is_some()).count());

    intro_md(&mut rep);
    rep.criteria_section(&crit);
    for r in &results {
        problem_md(&mut rep, r);
    }
    recommendation_md(&mut rep, &results, &scores, recommended);
    tensor_cost_md(&mut rep, runs, &results);
    runs_table(&mut rep, runs, &results);
    plots(&mut rep, &results);
    rep
}

fn verdict(rep: &mut CheckReport, plan: &Plan, crit: &[Criterion], recommended: Option<(&Config, f64)>) {
    let pass = all_required_met(crit);
    let unmet = unmet_required(crit);
    let rec = recommended.map_or_else(
        || "no setting has a run within every budget".to_string(),
        |(c, s)| {
            format!(
                "recommended setting {} (worst error ratio to the best {:.2})",
                c.name(),
                s
            )
        },
    );
    let v = match (plan.validate, pass) {
        (false, true) => {
            format!("smoke test (rankings not judged at this tier): energy exact, baseline complete; {rec}")
        }
        (false, false) => format!("smoke test failed: {}", unmet.join(", ")),
        (true, true) => {
            format!("energy exact, baseline complete and within {BASELINE_TAYLOR_TOL} of the FE band; {rec}")
        }
        (true, false) => format!("not met: {}; {rec}", unmet.join(", ")),
    };
    rep.verdict(pass, v);
    if !plan.validate {
        rep.smoke_test();
    }
}

fn headline_metrics(rep: &mut CheckReport, results: &[ProblemResult], recommended: Option<(&Config, f64)>) {
    for r in results {
        let p = r.problem.name();
        if let Some(b) = r.budget {
            rep.metric(format!("{p}_budget_cpu_s"), b);
        }
        for k in &r.curves {
            let c = k.config.name();
            if let Some(&(_, cpu, e)) = k.finest() {
                rep.metric(format!("{p}_{c}_err_finest"), e);
                rep.metric(format!("{p}_{c}_cpu_finest_s"), cpu);
            }
            if let Some(e) = r.budget.and_then(|b| error_at(&k.cost_error(), b)) {
                rep.metric(format!("{p}_{c}_err_at_budget"), e);
            }
        }
        let pts: Vec<(f64, f64)> = r.curves.iter().flat_map(|k| k.cost_error()).collect();
        rep.metric(format!("{p}_pareto_points"), pareto_front(&pts).len() as f64);
    }
    if let Some((_, s)) = recommended {
        rep.metric("recommended_worst_error_ratio", s);
    }
}

fn intro_md(rep: &mut CheckReport) {
    rep.md(format!(
        "Error against run time for each setting of the method (METHOD.md §15.12), on two \
         axisymmetric problems: the copper Taylor anvil of `taylor_rz` (error: the larger of the \
         length and radius errors against the FE band centres) and the 800 m/s cylinder-on-plate \
         impact of `impact_rz` (error: the largest relative error of crater depth, bar length and \
         mushroom width against the baseline's Richardson estimate where its three finest levels \
         are monotone, else its finest level). A setting is a smoothing model (constant scalar, \
         density-scaled, the paper's tensor, the tensor limited to aspect-ratio caps 2, 4, 8, 16), \
         a Courant number, an initial h/dx and the stabilisation (hourglass control alpha = {}, \
         reference renewed at Green strain {}), varied one axis at a time from the baseline \
         (constant scalar, CFL 0.3, h/dx 1.3, no stabilisation; names: the model, then `_cfl60` \
         for CFL 0.6, `_h105` for h/dx 1.05, `_hg` for the stabilisation). Each setting runs a \
         ladder of resolutions (dx halved). Cost is the CPU time of the run's own thread (runs go \
         side by side, one per core, on a possibly shared machine); wall time and steps are in the \
         runs table. The budget of a problem is the baseline's finest CPU time; a setting's error \
         at the budget is interpolated log-log along its own ladder (its finest error if the whole \
         ladder is cheaper; none if its cheapest run is dearer).\n",
        super::STAB_ALPHA,
        super::STAB_RESET_STRAIN
    ));
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".into(), fmt_num)
}

fn pct(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".into(), |v| format!("{:.2}", 100.0 * v))
}

fn problem_md(rep: &mut CheckReport, r: &ProblemResult) {
    let p = r.problem;
    rep.md(format!("\n## {}\n", p.name()));
    match &r.reference {
        Some(super::Reference {
            values: vals,
            how,
            reference_level,
        }) => {
            let (unit, scale) = p.unit();
            let list: Vec<String> = p
                .quantities()
                .iter()
                .zip(vals)
                .map(|(q, v)| format!("{q} {}", fmt_num(v / scale)))
                .collect();
            rep.md(format!("Reference ({how}), {unit}: {}.\n", list.join(", ")));
            if let Some(n) = reference_level {
                rep.md(format!(
                    "The baseline's run at {} = {n} is the reference, so it is not a point of the study.\n",
                    p.resolution_label()
                ));
            }
        }
        None => {
            rep.md("Reference: none (the baseline's ladder did not complete); no errors measured.\n");
        }
    }
    let rows: Vec<Vec<String>> = r
        .curves
        .iter()
        .map(|k| {
            let f = k.finest();
            vec![
                k.config.name(),
                format!("{}/{}", k.runs - k.failed, k.runs),
                f.map_or_else(|| "n/a".into(), |f| f.0.to_string()),
                f.map_or_else(|| "n/a".into(), |f| fmt_num(f.1)),
                pct(f.map(|f| f.2)),
                pct(r.budget.and_then(|b| error_at(&k.cost_error(), b))),
            ]
        })
        .collect();
    rep.md(format!(
        "\nBudget: {} CPU s.\n",
        r.budget.map_or_else(|| "n/a".into(), fmt_num)
    ));
    rep.md(md_table(
        &[
            "setting",
            "completed",
            &format!("finest {}", p.resolution_label()),
            "CPU s (finest)",
            "error finest (%)",
            "error at budget (%)",
        ],
        &rows,
    ));
    let pts: Vec<(Config, usize, f64, f64)> = r
        .curves
        .iter()
        .flat_map(|k| k.points.iter().map(move |&(n, c, e)| (k.config, n, c, e)))
        .collect();
    let front = pareto_front(&pts.iter().map(|t| (t.2, t.3)).collect::<Vec<_>>());
    rep.md("\nPareto front (no other run is both cheaper and more accurate), by cost:\n\n");
    let rows: Vec<Vec<String>> = front
        .iter()
        .map(|&i| {
            let (c, n, cpu, e) = pts[i];
            vec![c.name(), n.to_string(), fmt_num(cpu), format!("{:.2}", 100.0 * e)]
        })
        .collect();
    rep.md(md_table(
        &["setting", p.resolution_label(), "CPU s", "error (%)"],
        &rows,
    ));
}

fn recommendation_md(
    rep: &mut CheckReport,
    results: &[ProblemResult],
    scores: &[(Config, Option<f64>)],
    recommended: Option<(&Config, f64)>,
) {
    rep.md(
        "\n## Recommended setting\n\nPer setting, its error at each problem's budget over the best \
         setting's error there; the score is the worse of the two ratios (1 = the best on both). \
         The recommendation is the lowest score. A setting without a run within a budget has none.\n",
    );
    let mut rows = Vec::new();
    for (c, s) in scores {
        let mut row = vec![c.name()];
        for r in results {
            row.push(pct(r
                .budget
                .and_then(|b| r.curve(c).and_then(|k| error_at(&k.cost_error(), b)))));
        }
        row.push(s.map_or_else(|| "n/a".into(), |s| format!("{s:.2}")));
        rows.push(row);
    }
    let mut header = vec!["setting".to_string()];
    header.extend(
        results
            .iter()
            .map(|r| format!("{} error at budget (%)", r.problem.name())),
    );
    header.push("score".into());
    let header: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    rep.md(md_table(&header, &rows));
    rep.md(match recommended {
        Some((c, s)) => format!(
            "\nRecommended: **{}** (score {s:.2}). The case files keep their settings until a \
             full-tier run confirms it.\n",
            c.name()
        ),
        None => "\nNo setting has a run within every budget.\n".into(),
    });
}

/// The paper's claim on cost: the tensor's steps and CPU time against the constant scalar's at
/// each resolution both ran, with both errors.
fn tensor_cost_md(rep: &mut CheckReport, runs: &[(Job, Row)], results: &[ProblemResult]) {
    rep.md(
        "\n## The tensor's cost against the scalar's\n\nThe paper says the tensor \"does not need \
         significant calculation cost\". Steps and CPU time of the tensor over the constant \
         scalar's at the same resolution (both completed), with both errors:\n",
    );
    let tensor = Config::smoothing(SmoothingKind::Tensor);
    let mut rows = Vec::new();
    for r in results {
        let p = r.problem;
        let Some(refv) = r.reference.as_ref().map(|x| &x.values) else {
            continue;
        };
        let find = |c: &Config, n: usize| {
            runs.iter()
                .find(|(j, row)| j.problem == p && j.config == *c && j.n == n && row.error.is_none())
                .map(|(_, row)| row)
        };
        let mut ns: Vec<usize> = runs
            .iter()
            .filter(|(j, _)| j.problem == p && j.config == tensor)
            .map(|(j, _)| j.n)
            .collect();
        ns.sort_unstable();
        for n in ns {
            let (Some(s), Some(t)) = (find(&Config::BASELINE, n), find(&tensor, n)) else {
                continue;
            };
            let steps = t.steps as f64 / s.steps as f64;
            let cpu = t.cpu / s.cpu;
            rep.metric(format!("{}_tensor_over_scalar_steps_n{n}", p.name()), steps);
            rows.push(vec![
                p.name().to_string(),
                n.to_string(),
                format!("{steps:.2}"),
                format!("{cpu:.2}"),
                pct(run_error(s, refv)),
                pct(run_error(t, refv)),
            ]);
        }
    }
    rep.md(md_table(
        &[
            "problem",
            "resolution",
            "steps ratio",
            "CPU ratio",
            "scalar error (%)",
            "tensor error (%)",
        ],
        &rows,
    ));
}

fn runs_table(rep: &mut CheckReport, runs: &[(Job, Row)], results: &[ProblemResult]) {
    let header = [
        "problem",
        "setting",
        "smoothing",
        "cap",
        "cfl",
        "h_over_dx",
        "stabilised",
        "n",
        "particles",
        "steps",
        "wall_s",
        "cpu_s",
        "q1",
        "q2",
        "q3",
        "error",
        "energy_err",
        "aspect_max",
        "eps_p_max",
        "mixing_fraction",
        "clustering_fraction",
        "status",
    ];
    let mut table = Table::new("runs", &header);
    let mut md_rows = Vec::new();
    for (j, r) in runs {
        let refv = results
            .iter()
            .find(|x| x.problem == j.problem)
            .and_then(|x| x.reference.as_ref().map(|v| v.values.clone()));
        let err = refv.and_then(|v| run_error(r, &v));
        let ok = r.error.is_none();
        let scale = j.problem.unit().1;
        let q = |k: usize| match r.values.get(k) {
            Some(v) if ok => Cell::from(v / scale),
            _ => Cell::from("-"),
        };
        let o = |x: Option<f64>| x.map_or(Cell::from("-"), Cell::from);
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        table.push(vec![
            j.problem.name().into(),
            j.config.name().into(),
            j.config.smoothing.name().into(),
            o(j.config.cap),
            j.config.cfl.into(),
            j.config.h_over_dx.into(),
            u32::from(j.config.stabilised).into(),
            j.n.into(),
            r.particles.into(),
            r.steps.into(),
            r.wall.into(),
            r.cpu.into(),
            q(0),
            q(1),
            q(2),
            o(err),
            r.energy_err.into(),
            r.aspect_max.into(),
            r.eps_p_max.into(),
            o(r.mixing),
            o(r.clustering),
            status.clone().into(),
        ]);
        md_rows.push(vec![
            j.problem.name().to_string(),
            j.config.name(),
            j.n.to_string(),
            r.steps.to_string(),
            fmt_num(r.cpu),
            pct(err),
            fmt_num(r.energy_err),
            fmt_num(r.aspect_max),
            opt(r.mixing),
            opt(r.clustering),
            status,
        ]);
    }
    rep.md(
        "\n## Runs\n\nIn `runs.csv`, `q1`..`q3` are the quantities of the problem in its unit \
         (taylor_rz: length, radius in mm; impact800_rz: crater depth, bar length, mushroom \
         width in um).\n",
    );
    rep.md(md_table(
        &[
            "problem",
            "setting",
            "n",
            "steps",
            "CPU s",
            "error (%)",
            "energy err",
            "aspect max",
            "mixing",
            "clustering",
            "status",
        ],
        &md_rows,
    ));
    rep.table(table);
}

/// Per problem two log-log plots of error against CPU time: the smoothing models, and the
/// baseline beside the CFL, h/dx and stabilisation variants; the Pareto front as a guide.
fn plots(rep: &mut CheckReport, results: &[ProblemResult]) {
    for r in results {
        let p = r.problem.name();
        let all: Vec<(f64, f64)> = r.curves.iter().flat_map(|k| k.cost_error()).collect();
        let front: Vec<(f64, f64)> = pareto_front(&all).into_iter().map(|i| all[i]).collect();
        for (suffix, title, pick) in [
            (
                "models",
                "smoothing models",
                (|c: &Config| c.is_model_axis()) as fn(&Config) -> bool,
            ),
            ("axes", "CFL, h/dx, stabilisation", |c: &Config| {
                !c.is_model_axis() || *c == Config::BASELINE
            }),
        ] {
            let mut s: Vec<Series> = r
                .curves
                .iter()
                .filter(|k| pick(&k.config))
                .map(|k| Series::new(k.config.name(), k.cost_error()))
                .collect();
            s.push(Series::reference("Pareto front", front.clone()));
            rep.plot_or_warn(
                &format!("{p}_err_vs_cpu_{suffix}"),
                plot::loglog(
                    &format!("{p}: error against CPU time, {title}"),
                    "CPU time (s, one core)",
                    "relative error",
                    &s,
                ),
            );
        }
    }
}
