//! The `taylor_rz` report: criteria and verdict, Markdown, CSV and plots, generated from the
//! rows; one function per part of the report.

use super::*;

/// The report of a tier's runs.
pub(super) fn report(tier: Tier, plan: &Plan, runs: &[(Job, Row)]) -> CheckReport {
    let mut rep = CheckReport::new("taylor_rz", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let models = model_results(plan, runs);
    let crit = criteria(plan, runs, &models);
    rep.criteria_metrics(&crit);
    verdict(&mut rep, plan, &crit, &models);
    model_metrics(&mut rep, &models);
    let finest = finest_n(plan);
    rep.metric("taylor_rz_finest_r0_over_dx", finest as f64);
    rep.run_counts(runs.len(), runs.iter().filter(|(_, r)| r.error.is_some()).count());

    intro_md(&mut rep);
    rep.criteria_section(&crit);
    refinement_md(&mut rep, &models);
    if !plan.stabilised.is_empty() {
        stabilisation_md(&mut rep, plan, runs);
    }
    runs_md(&mut rep, runs);
    rep.table(runs_table(runs));
    resolution_plots(&mut rep, plan, runs, finest);
    wall_plots(&mut rep, plan, runs);
    rep
}

/// The finest R0/dx of the RZ levels.
fn finest_n(plan: &Plan) -> usize {
    plan.rz
        .iter()
        .flat_map(|(_, ns)| ns.iter().copied())
        .max()
        .unwrap_or(0)
}

/// The geometry column: "rz" or "3d".
fn geom_name(j: &Job) -> &'static str {
    match j.geom {
        Geom::Rz => "rz",
        Geom::ThreeD => "3d",
    }
}

/// The verdict: every required criterion met (validation only at the tiers that validate), with
/// the constant scalar's finest and extrapolated length and radius.
fn verdict(rep: &mut CheckReport, plan: &Plan, crit: &[Criterion], models: &[ModelResult]) {
    let pass = all_required_met(crit);
    let scalar = models
        .iter()
        .find(|m| m.smoothing == SmoothingKind::ConstantScalar);
    let headline = scalar
        .and_then(|m| {
            m.length
                .zip(m.radius)
                .map(|(l, r)| (m.ns.last().copied().unwrap_or(0), l, r))
        })
        .map(|(n, l, r)| {
            let ext = |x: Option<f64>| x.map_or_else(|| "n/a".into(), |v| format!("{:.3} mm", v * 1e3));
            format!(
                "constant scalar at R0/dx = {n}: L = {:.3} mm, R = {:.3} mm; extrapolated L = {}, R = {}",
                l.finest * 1e3,
                r.finest * 1e3,
                ext(l.extrapolated),
                ext(r.extrapolated)
            )
        })
        .unwrap_or_else(|| "constant-scalar refinement incomplete".into());
    let unmet = unmet_required(crit);
    let verdict = match (plan.validate, pass) {
        (false, true) => format!(
            "smoke test (validation not judged at this tier): energy exact, runs complete; {headline}"
        ),
        (false, false) => format!("smoke test failed: {}", unmet.join(", ")),
        (true, true) => format!("converged and within the FE band targets: {headline}"),
        (true, false) => format!("not met: {}; {headline}", unmet.join(", ")),
    };
    rep.verdict(pass, verdict);
    if !plan.validate {
        rep.smoke_test();
    }
}

/// The metrics of each model: finest length and radius, observed order, extrapolation.
fn model_metrics(rep: &mut CheckReport, models: &[ModelResult]) {
    for m in models {
        let name = m.smoothing.name().replace('-', "_");
        for (q, r) in [
            ("length", m.length),
            ("radius", m.radius),
            ("radius_face", m.radius_face),
        ] {
            if let Some(r) = r {
                rep.metric(format!("taylor_rz_{name}_{q}_finest_mm"), r.finest * 1e3);
                if let Some(p) = r.order {
                    rep.metric(format!("taylor_rz_{name}_{q}_observed_order"), p);
                }
                if let Some(e) = r.extrapolated {
                    rep.metric(format!("taylor_rz_{name}_{q}_extrapolated_mm"), e * 1e3);
                }
            }
        }
    }
}

/// The opening paragraph: problem, reference, refinement and extrapolation.
fn intro_md(rep: &mut CheckReport) {
    rep.md(format!(
        "Copper bar L0 = 32.4 mm, R0 = 3.2 mm, 227 m/s onto a rigid frictionless wall, to 80 us, \
         in the axisymmetric geometry (METHOD.md §16; scene `cases/taylor-anvil-rz.toml`). \
         Reference (converged FE: Simo 1992, Zienkiewicz et al. 1998, Foulk et al. 2021): \
         length {}-{} mm, mushroom radius at the wall {}-{} mm (ours: the largest radius, \
         `max r + dx/2`; see the module docs); errors against the band centres \
         {LENGTH_REF_MM} and {RADIUS_REF_MM} mm. dx is halved from level to level; the observed \
         order `p = log2(|f1 - f2| / |f2 - f3|)` and the Richardson estimate \
         `f3 + (f3 - f2) / (2^p - 1)` come from the three finest levels (no estimate when they \
         are not monotone or `p` is outside [0.5, 4]). Energies are per radian. Runs are \
         single-threaded, side by side.\n",
        LENGTH_BAND_MM.0, LENGTH_BAND_MM.1, RADIUS_BAND_MM.0, RADIUS_BAND_MM.1
    ));
}

/// The "Refinement per model" table.
fn refinement_md(rep: &mut CheckReport, models: &[ModelResult]) {
    rep.md("\n## Refinement per model\n");
    let mut rows_md = Vec::new();
    for m in models {
        for (q, r, reference) in [
            ("length", m.length, LENGTH_REF_MM),
            ("radius", m.radius, RADIUS_REF_MM),
            ("face radius (reported)", m.radius_face, RADIUS_REF_MM),
        ] {
            let opt = |x: Option<f64>| x.map_or_else(|| "n/a".into(), fmt_num);
            rows_md.push(vec![
                m.smoothing.name().to_string(),
                q.to_string(),
                format!("{:?}", m.ns),
                r.map_or_else(|| "incomplete".into(), |r| fmt_num(r.finest * 1e3)),
                opt(r.and_then(|r| r.order)),
                opt(r.and_then(|r| r.extrapolated).map(|e| e * 1e3)),
                opt(r
                    .and_then(|r| r.extrapolated)
                    .map(|e| 100.0 * (e * 1e3 - reference) / reference)),
                opt(r.map(|r| 100.0 * r.last_change)),
            ]);
        }
    }
    rep.md(md_table(
        &[
            "smoothing",
            "quantity",
            "R0/dx",
            "finest (mm)",
            "order",
            "extrapolated (mm)",
            "extrapolated err (%)",
            "last change (%)",
        ],
        &rows_md,
    ));
}

/// The "Stabilisation" section: hourglass control (fixed and renewed reference) against none,
/// changes in %.
fn stabilisation_md(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)]) {
    rep.md(format!(
        "\n## Stabilisation\n\nConstant scalar, hourglass control alpha = {STAB_ALPHA} over \
         the initial configuration (`hourglass`) and with the reference renewed at Green strain \
         {STAB_RESET_STRAIN} (`hourglass_renewed`, METHOD.md §10.4), against no stabilisation \
         at the same R0/dx (changes in %; bounds {} / {} / {} % for length / radius / peak \
         plastic strain).\n\n",
        100.0 * STAB_BOUNDS.0,
        100.0 * STAB_BOUNDS.1,
        100.0 * STAB_BOUNDS.2
    ));
    let mut rows_s = Vec::new();
    for &n in &plan.stabilised {
        for stab in [Stab::Fixed, Stab::Renewed] {
            let pct = |x: Option<f64>| x.map_or_else(|| "failed".into(), |v| format!("{:+.2}", 100.0 * v));
            let ch = stab_change(runs, n, stab);
            rows_s.push(vec![
                n.to_string(),
                stab.name().to_string(),
                pct(ch.map(|t| t.0)),
                pct(ch.map(|t| t.1)),
                pct(ch.map(|t| t.2)),
            ]);
        }
    }
    rep.md(md_table(
        &[
            "R0/dx",
            "stabilisation",
            "length (%)",
            "radius (%)",
            "peak eps_p (%)",
        ],
        &rows_s,
    ));
}

/// `runs.csv`: one row per run (cost, length, radii and their errors, energy, status).
fn runs_table(runs: &[(Job, Row)]) -> Table {
    let header = [
        "geometry",
        "smoothing",
        "r0_over_dx",
        "particles",
        "steps",
        "wall_s",
        "length_mm",
        "radius_mm",
        "radius_moment_mm",
        "radius_face_mm",
        "lip_height_mm",
        "length_rel_err",
        "radius_rel_err",
        "energy_err",
        "dt_min",
        "aspect_max",
        "eps_p_max",
        "status",
    ];
    let mut table = Table::new("runs", &header);
    for (j, r) in runs {
        let ok = r.error.is_none();
        let num = |x: f64| if ok { Cell::from(x) } else { Cell::from("failed") };
        let geom = geom_name(j);
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        table.push(vec![
            geom.into(),
            j.model().into(),
            j.n.into(),
            r.particles.into(),
            r.steps.into(),
            r.wall.into(),
            num(r.length * 1e3),
            num(r.radius * 1e3),
            num(r.radius_moment * 1e3),
            num(r.radius_face * 1e3),
            num(r.lip_height * 1e3),
            num(rel_err(r.length, LENGTH_REF_MM)),
            num(rel_err(r.radius, RADIUS_REF_MM)),
            r.energy_err.into(),
            r.dt_min.into(),
            r.aspect_max.into(),
            r.eps_p_max.into(),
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
        let geom = geom_name(j);
        let status = r.error.clone().unwrap_or_else(|| "ok".into());
        let f = |x: f64| if ok { fmt_num(x) } else { "failed".into() };
        md_rows.push(vec![
            geom.into(),
            j.model(),
            j.n.to_string(),
            r.particles.to_string(),
            r.steps.to_string(),
            fmt_num(r.wall),
            f(r.length * 1e3),
            f(r.radius * 1e3),
            f(r.radius_moment * 1e3),
            f(r.radius_face * 1e3),
            f(r.lip_height * 1e3),
            fmt_num(r.energy_err),
            fmt_num(r.aspect_max),
            status,
        ]);
    }
    rep.md(md_table(
        &[
            "geometry",
            "smoothing",
            "R0/dx",
            "particles",
            "steps",
            "wall (s)",
            "length (mm)",
            "radius (mm)",
            "moment radius (mm)",
            "face radius (mm)",
            "lip height (mm)",
            "energy err",
            "aspect max",
            "status",
        ],
        &md_rows,
    ));
}

/// The plots of length and radius against R0/dx, with the FE band.
fn resolution_plots(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)], finest: usize) {
    // Plots: length and radius against R0/dx (with the band), and the error against wall time.
    let series = |q: fn(&Row) -> f64, x: fn(&Job, &Row) -> f64| -> Vec<Series> {
        plan.rz
            .iter()
            .map(|(s, _)| {
                let pts = runs
                    .iter()
                    .filter(|(j, r)| {
                        j.geom == Geom::Rz && j.smoothing == *s && j.stab == Stab::Off && r.error.is_none()
                    })
                    .map(|(j, r)| (x(j, r), q(r)))
                    .collect();
                Series::new(s.name(), pts)
            })
            .collect()
    };
    let band = |lo: f64, hi: f64, xs: (f64, f64)| {
        vec![
            Series::reference("FE band", vec![(xs.0, lo), (xs.1, lo)]),
            Series::reference("", vec![(xs.0, hi), (xs.1, hi)]),
        ]
    };
    let xs = (4.0, finest.max(8) as f64);
    for (name, q, b, title) in [
        (
            "length_vs_resolution",
            (|r: &Row| r.length * 1e3) as fn(&Row) -> f64,
            LENGTH_BAND_MM,
            "final length (mm)",
        ),
        (
            "radius_vs_resolution",
            |r: &Row| r.radius * 1e3,
            RADIUS_BAND_MM,
            "mushroom radius (mm)",
        ),
    ] {
        let mut s = series(q, |j, _| j.n as f64);
        s.extend(band(b.0, b.1, xs));
        rep.plot_or_warn(
            name,
            plot::linear(&format!("Taylor anvil RZ: {title}"), "R0 / dx", title, &s),
        );
    }
}

/// The plots of the length and radius errors against run time.
fn wall_plots(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Row)]) {
    for (name, q, reference) in [
        (
            "length_err_vs_wall",
            (|r: &Row| r.length) as fn(&Row) -> f64,
            LENGTH_REF_MM,
        ),
        ("radius_err_vs_wall", |r: &Row| r.radius, RADIUS_REF_MM),
    ] {
        let s: Vec<Series> = plan
            .rz
            .iter()
            .map(|(sm, _)| {
                let pts = runs
                    .iter()
                    .filter(|(j, r)| {
                        j.geom == Geom::Rz && j.smoothing == *sm && j.stab == Stab::Off && r.error.is_none()
                    })
                    .map(|(_, r)| (r.wall, rel_err(q(r), reference)))
                    .collect();
                Series::new(sm.name(), pts)
            })
            .collect();
        rep.plot_or_warn(
            name,
            plot::loglog(
                "Taylor anvil RZ: error against run time (one thread)",
                "wall time (s)",
                "relative error vs band centre",
                &s,
            ),
        );
    }
}
