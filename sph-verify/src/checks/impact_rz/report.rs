//! The `impact_rz` report: Markdown, CSV and plots, generated from the rows; one function
//! per part of the report.

use super::*;

/// The report of a tier's runs.
pub(super) fn report(tier: Tier, plan: &Plan, runs: &[(Job, Row)]) -> CheckReport {
    let mut rep = CheckReport::new("impact_rz", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let seqs = sequences(plan, runs);
    let crit = criteria(plan, runs, &seqs);
    rep.criteria_metrics(&crit);
    let claims = claims(runs);
    verdict(&mut rep, plan, runs, &seqs, &crit);
    sequence_metrics(&mut rep, runs, &seqs);
    let failed = runs.iter().filter(|(_, r)| r.error.is_some()).count();
    rep.metric(
        "claims_supported",
        claims.iter().filter(|c| c[4].starts_with("yes")).count() as f64,
    );
    rep.metric("claims_total", claims.len() as f64);
    rep.run_counts(runs.len(), failed);

    intro_md(&mut rep, plan);
    rep.criteria_section(&crit);
    refinement_md(&mut rep, &seqs);
    claims_md(&mut rep, &claims);
    runs_md(&mut rep, runs);
    rep.table(runs_table(runs));
    plots(&mut rep, plan, runs);
    rep
}

/// The headline of the verdict: per sequence (the scalar's only, when judged) the finest
/// geometry and its largest last change.
fn headline(plan: &Plan, runs: &[(Job, Row)], seqs: &[Sequence]) -> String {
    let headline: Vec<String> =
        seqs.iter()
            .filter(|s| s.smoothing == SmoothingKind::ConstantScalar || !plan.judge)
            .map(|s| {
                let n = s.ns.last().copied().unwrap_or(0);
                let r = &s.refinements;
                match (r[0], r[1], r[2]) {
                    (Some(c), Some(l), Some(w)) => format!(
                        "{} m/s {} N = {n}: crater {} um, length {} um, width {} um{}",
                        s.v,
                        smoothing_name(s.smoothing),
                        fmt_num(c.finest * 1e6),
                        fmt_num(l.finest * 1e6),
                        fmt_num(w.finest * 1e6),
                        if s.ns.len() >= 2 {
                            format!(
                                " (largest last change {} %)",
                                fmt_num(100.0 * c.last_change.max(l.last_change).max(w.last_change))
                            )
                        } else {
                            String::new()
                        }
                    ),
                    _ => match runs.iter().find(|(j, r)| {
                        j.v == s.v && j.smoothing == s.smoothing && j.n == n && r.error.is_none()
                    }) {
                        Some((_, row)) => format!(
                            "{} m/s {} N = {n}: crater {} um, length {} um, width {} um",
                            s.v,
                            smoothing_name(s.smoothing),
                            fmt_num(row.m.crater_depth * 1e6),
                            fmt_num(row.m.bar_length * 1e6),
                            fmt_num(row.m.mushroom_width * 1e6)
                        ),
                        None => format!("{} m/s {}: incomplete", s.v, smoothing_name(s.smoothing)),
                    },
                }
            })
            .collect();
    headline.join("; ")
}

/// The verdict: every required criterion met; smoke test below the judged tiers.
fn verdict(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)], seqs: &[Sequence], crit: &[Criterion]) {
    let pass = all_required_met(crit);
    let unmet = unmet_required(crit);
    let failed = runs.iter().filter(|(_, r)| r.error.is_some()).count();
    let e_max = runs.iter().map(|(_, r)| r.energy_err).fold(0.0, f64::max);
    let headline = headline(plan, runs, seqs);
    let base = format!(
        "{} of {} runs completed, energy error max {}",
        runs.len() - failed,
        runs.len(),
        fmt_num(e_max)
    );
    let verdict = match (plan.judge, pass) {
        (false, true) => {
            format!("smoke test (convergence not judged at this tier): {base}; {headline}")
        }
        (false, false) => format!("smoke test failed: {}; {base}", unmet.join(", ")),
        (true, true) => format!("scalar geometry converged at both speeds: {base}; {headline}"),
        (true, false) => format!("not met: {}; {base}; {headline}", unmet.join(", ")),
    };
    rep.verdict(pass, verdict);
    if !plan.judge {
        rep.smoke_test();
    }
}

/// The metrics of each sequence: finest N, the finest level's geometry, observed order and
/// Richardson estimate.
fn sequence_metrics(rep: &mut CheckReport, runs: &[(Job, Row)], seqs: &[Sequence]) {
    for s in seqs {
        let key = format!("v{}_{}", s.v, smoothing_name(s.smoothing));
        rep.metric(
            format!("{key}_finest_n"),
            s.ns.last().copied().unwrap_or(0) as f64,
        );
        // The finest level's values, also without a refinement (a single level, at Quick).
        let finest = s.ns.last().and_then(|&n| {
            runs.iter()
                .find(|(j, r)| j.v == s.v && j.smoothing == s.smoothing && j.n == n && r.error.is_none())
                .map(|(_, r)| r)
        });
        for ((q, g), r) in GEOMETRY.iter().zip(&s.refinements) {
            if let Some(row) = finest {
                rep.metric(format!("{key}_{q}_finest_um"), g(&row.m) * 1e6);
            }
            if let Some(r) = r {
                if let Some(p) = r.order {
                    rep.metric(format!("{key}_{q}_observed_order"), p);
                }
                if let Some(e) = r.extrapolated {
                    rep.metric(format!("{key}_{q}_extrapolated_um"), e * 1e6);
                }
            }
        }
    }
}

/// The opening paragraphs: the problem and its metrics, the pass criterion, the levels.
fn intro_md(rep: &mut CheckReport, plan: &Plan) {
    rep.md(format!(
        "The paper's steel cylinder (radius R0 = 38 um, length 190 um) hits a free-standing \
         steel plate 64 um thick end-on, in the axisymmetric geometry the paper modelled \
         (METHOD.md §16; cases `cases/cylinder-impact-{{800,200}}-rz-{{scalar,tensor}}.toml`, \
         paper-steel, fpm correction, continuum contact, h = 1.3 dx, CFL 0.3). `scalar` is the \
         case files' `constant-scalar` smoothing (h = 1.3 dx for all time), `tensor` the \
         paper's eq. 18. dx = 38 um / N, so the bar is N x 5N particles; the plate has \
         round(64 um / dx) rows and its case-file radius (0.46 mm at 800 m/s, 2.4 mm at \
         200 m/s) rounded up to whole columns. 800 m/s runs to 0.05 us (the case's end), \
         200 m/s to the paper's figure time 0.55 us (the 2D case's comparison time: later, \
         waves reflected at the plate's rim are back at the crater). Metrics at the end time, \
         by `impact_metrics` with the axis as the lateral centre: crater depth = largest \
         sinking of the plate's top-layer particles with r < R0; bar length = max z - min z \
         and mushroom width = 2 max r over the bar's particle centres; mixing, clustering, \
         fragments and debris as in check `impact` (its mirror-symmetry metrics mean nothing \
         in RZ and are left out). The mushroom width is that of the outermost particle \
         centre, so a lip of a few bar particles at the crater rim sets it. Energy error: `EnergyNorm::InitialKinetic`, {} (per radian), \
         the largest over the outputs. Runs are single-threaded, two side by side.\n",
        ENERGY_NORM.formula()
    ));
    rep.md(format!(
        "**Pass** (full tier): every run completes, energy error below {} in every run, \
         and the method under test, constant scalar smoothing, converged: crater depth, bar \
         length and mushroom width each change by less than {} % over the last halving of dx, \
         at both speeds. The scalar is judged because it converges further; the tensor (the \
         paper's method) is reported as a finding, with its numbers. The observed order \
         `p = log2(|f1 - f2| / |f2 - f3|)` and the Richardson estimate `f3 + (f3 - f2) / (2^p - \
         1)` use the three finest levels (none when they are not monotone or p is outside \
         [0.5, 4]). {}\n",
        fmt_num(ENERGY_TOL),
        fmt_num(100.0 * CONV_TOL),
        if plan.judge {
            ""
        } else {
            "**This tier is a smoke test**: its levels are too coarse to judge convergence, so \
             the verdict rests on completion and energy; the convergence of its levels is \
             listed as findings."
        }
    ));
    let levels: Vec<String> = plan
        .levels
        .iter()
        .map(|(v, s, ns)| format!("{v} m/s {} N = {ns:?}", smoothing_name(*s)))
        .collect();
    rep.md(format!(
        "**Levels** at this tier: {}. The finest levels are set by cost (about 2 us per \
         particle-step on one core; the `steps` column and the `steps_vs_n` plot): one more \
         halving costs 8 times the finest scalar run (4 times the particles, twice the steps) \
         and more for the tensor, whose time step shrinks with its kernel's shortest axis \
         (the `aspect max` column), so the Full tier stops at 800 m/s scalar N = 64 \
         (dx = 0.59 um), tensor N = 32, and 200 m/s scalar N = 32, tensor N = 16.\n",
        levels.join("; ")
    ));
}

/// The "Refinement of the geometry" table: per sequence and quantity the finest value, order,
/// Richardson estimate and last change.
fn refinement_md(rep: &mut CheckReport, seqs: &[Sequence]) {
    rep.md("\n## Refinement of the geometry\n");
    let opt = |x: Option<f64>| x.map_or_else(|| "n/a".into(), fmt_num);
    let mut rows_md = Vec::new();
    for s in seqs {
        for ((q, _), r) in GEOMETRY.iter().zip(&s.refinements) {
            rows_md.push(vec![
                s.v.to_string(),
                smoothing_name(s.smoothing).into(),
                q.replace('_', " "),
                format!("{:?}", s.ns),
                r.map_or_else(|| "incomplete".into(), |r| fmt_num(r.finest * 1e6)),
                r.map_or_else(|| "-".into(), |r| fmt_num(r.finest / BAR_RADIUS)),
                opt(r.and_then(|r| r.order)),
                opt(r.and_then(|r| r.extrapolated).map(|e| e * 1e6)),
                opt(r.map(|r| 100.0 * r.last_change)),
            ]);
        }
    }
    rep.md(md_table(
        &[
            "v (m/s)",
            "smoothing",
            "quantity",
            "N",
            "finest (um)",
            "finest / R0",
            "order",
            "Richardson (um)",
            "last change (%)",
        ],
        &rows_md,
    ));
}

/// The section on the paper's claims and its summary.
fn claims_md(rep: &mut CheckReport, claims: &[[String; 6]]) {
    rep.md("\n## The paper's claims against our numbers\n");
    rep.md(
        "At the finest N where both the scalar and the tensor run completed (rules as in check \
         `impact`: a \"tensor lower\" claim holds when the tensor's value is below 0.8 of the \
         scalar's).\n",
    );
    let claim_rows: Vec<Vec<String>> = claims.iter().map(|c| c.to_vec()).collect();
    rep.md(md_table(
        &["claim", "metric", "scalar", "tensor", "supported?", "notes"],
        &claim_rows,
    ));
    rep.md(format!(
        "\n**Summary:** {} of {} claim rows supported.\n",
        claims.iter().filter(|c| c[4].starts_with("yes")).count(),
        claims.len()
    ));
}

/// `runs.csv`: one row per run (cost, geometry, particle-scale metrics, energy, status).
fn runs_table(runs: &[(Job, Row)]) -> Table {
    let header = [
        "speed",
        "smoothing",
        "n",
        "dx_um",
        "particles",
        "steps",
        "wall_s",
        "crater_depth_um",
        "bar_length_um",
        "mushroom_width_um",
        "crater_over_r0",
        "bar_length_over_r0",
        "mushroom_over_r0",
        "mixing_fraction",
        "mixing_depth",
        "clustering_fraction",
        "min_spacing",
        "fragments",
        "debris_particles",
        "undersupported",
        "smoothness",
        "aspect_max",
        "eps_p_max",
        "energy_err",
        "dt_min",
        "status",
    ];
    let mut table = Table::new("runs", &header);
    for (j, r) in runs {
        let ok = r.error.is_none();
        let num = |x: f64| if ok { Cell::from(x) } else { Cell::from("failed") };
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        let m = &r.m;
        table.push(vec![
            j.v.into(),
            j.smoothing_name().into(),
            j.n.into(),
            j.dx_um().into(),
            r.particles.into(),
            r.steps.into(),
            r.wall.into(),
            num(m.crater_depth * 1e6),
            num(m.bar_length * 1e6),
            num(m.mushroom_width * 1e6),
            num(m.crater_depth / BAR_RADIUS),
            num(m.bar_length / BAR_RADIUS),
            num(m.mushroom_width / BAR_RADIUS),
            num(m.mixing_fraction),
            num(m.mixing_depth),
            num(m.clustering_fraction),
            num(m.min_spacing),
            num(m.fragments as f64),
            num(m.debris_particles as f64),
            num(m.undersupported as f64),
            num(m.smoothness),
            r.aspect_max.into(),
            r.eps_p_max.into(),
            r.energy_err.into(),
            r.dt_min.into(),
            status.clone().into(),
        ]);
    }
    table
}

/// The "Runs" section: one row per run.
fn runs_md(rep: &mut CheckReport, runs: &[(Job, Row)]) {
    rep.md("\n## Runs\n");
    let mut md_rows = Vec::new();
    for (j, r) in runs {
        let ok = r.error.is_none();
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        let m = &r.m;
        let f = |x: f64| if ok { fmt_num(x) } else { "failed".into() };
        md_rows.push(vec![
            j.v.to_string(),
            j.smoothing_name().into(),
            j.n.to_string(),
            fmt_num(j.dx_um()),
            r.particles.to_string(),
            r.steps.to_string(),
            fmt_num(r.wall),
            f(m.crater_depth * 1e6),
            f(m.bar_length * 1e6),
            f(m.mushroom_width * 1e6),
            f(m.mushroom_width / BAR_RADIUS),
            f(m.mixing_fraction),
            f(m.clustering_fraction),
            if ok {
                format!("{} / {}", m.fragments, m.debris_particles)
            } else {
                "failed".into()
            },
            fmt_num(r.aspect_max),
            fmt_num(r.energy_err),
            status,
        ]);
    }
    rep.md(md_table(
        &[
            "v",
            "smoothing",
            "N",
            "dx (um)",
            "particles",
            "steps",
            "wall (s)",
            "crater (um)",
            "length (um)",
            "width (um)",
            "width / R0",
            "mixing",
            "clustering",
            "fragments / debris",
            "aspect max",
            "energy err",
            "status",
        ],
        &md_rows,
    ));
}

/// The plots: each geometry metric against N, one line per speed and smoothing; the cost.
fn plots(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)]) {
    let series = |q: &dyn Fn(&Job, &Row) -> f64| -> Vec<Series> {
        plan.levels
            .iter()
            .map(|(v, s, _)| {
                let pts = runs
                    .iter()
                    .filter(|(j, r)| j.v == *v && j.smoothing == *s && r.error.is_none())
                    .map(|(j, r)| (j.n as f64, q(j, r)))
                    .collect();
                Series::new(format!("{v} m/s {}", smoothing_name(*s)), pts)
            })
            .collect()
    };
    for (q, g) in GEOMETRY {
        let name = format!("{q}_vs_n");
        let title = format!("{} (um)", q.replace('_', " "));
        let s = series(&|_, r| g(&r.m) * 1e6);
        rep.plot_or_warn(
            &name,
            plot::linear(
                &format!("Impact RZ: {title} at the end time"),
                "R0 / dx",
                &title,
                &s,
            ),
        );
    }
    let s = series(&|_, r| r.wall.max(1e-3));
    rep.plot_or_warn(
        "wall_vs_n",
        plot::loglog("Impact RZ: cost (one thread)", "R0 / dx", "wall time (s)", &s),
    );
    let s = series(&|_, r| r.steps as f64);
    rep.plot_or_warn(
        "steps_vs_n",
        plot::loglog("Impact RZ: steps to the end time", "R0 / dx", "steps", &s),
    );
}
