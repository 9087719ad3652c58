//! The report of check `taylor_anvil`: one function per section of `report.md` (setup,
//! definitions, pass criterion, runs, failed runs, validation target, caveats, figures), the
//! two CSV tables, the plots and the verdict.

use super::*;

/// A run that did not reach t = 80 us, with its status (the solver's error or "incomplete").
type Failed = (Job, String);

/// The report: Markdown sections in order, the tables, the plots, the metrics, the verdict.
pub(super) fn build_report(
    tier: Tier,
    plan: &Plan,
    runs: &[(Job, Outcome)],
) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("taylor_anvil", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let mut md = String::new();
    setup_md(&mut md, plan);
    definitions_md(&mut md);
    pass_md(&mut md, tier);
    runs_md(&mut md, runs);

    let e_max = runs.iter().map(|(_, o)| o.energy_err()).fold(0.0f64, f64::max);
    let failed: Vec<Failed> = runs
        .iter()
        .filter(|(_, o)| !o.completed())
        .map(|(j, o)| (*j, o.error.clone().unwrap_or_else(|| "incomplete".into())))
        .collect();
    let method_failed: Vec<&Failed> = failed.iter().filter(|(j, _)| j.is_method()).collect();
    let baseline_failed: Vec<&Failed> = failed.iter().filter(|(j, _)| !j.is_method()).collect();
    failed_runs_md(&mut md, runs, &failed);

    let finest = plan.ns.iter().copied().max().unwrap_or(0);
    let (mut target_lines, band_met) = finest_targets(&mut rep, runs, finest);
    let converged = convergence(&mut rep, &plan.ns, runs, &mut target_lines);
    let target_met = band_met && converged;
    target_lines.extend(scalar_only_target(&mut rep, runs, finest));
    rep.run_counts(runs.len(), failed.len());
    rep.metric("runs_failed_method", method_failed.len() as f64);
    rep.metric("runs_failed_baseline", baseline_failed.len() as f64);
    rep.metric("runs_baseline", (runs.len() - method_count(runs)) as f64);
    rep.metric("energy_err_max", e_max);
    rep.metric("validation_target_met", if target_met { 1.0 } else { 0.0 });
    rep.metric("validation_band_met", if band_met { 1.0 } else { 0.0 });
    rep.metric("tensor_converged", if converged { 1.0 } else { 0.0 });
    rep.metric("finest_r0_over_dx", finest as f64);
    validation_md(&mut md, &target_lines, target_met);
    caveats_md(&mut md, &mut rep, plan, runs, &failed, (finest, converged));

    resolution_plots(&mut rep, plan, runs)?;
    final_shape_plot(&mut rep, runs);
    figures_md(&mut md, &rep);
    rep.md(md);
    rep.table(runs_table(runs));
    rep.table(history_table(runs));

    let energy_ok = e_max < ENERGY_TOL;
    let validation_needed = tier != Tier::Quick;
    let pass = pass_policy(
        runs.len(),
        method_failed.len(),
        energy_ok,
        !validation_needed || target_met,
    );
    let verdict = verdict_line(
        runs.len(),
        failed.len(),
        (&method_failed, &baseline_failed),
        e_max,
        &target_lines,
        validation_needed,
    );
    rep.verdict(pass, verdict);
    if !validation_needed {
        rep.smoke_test();
    }
    Ok(rep)
}

/// Number of tensor (method) runs.
fn method_count(runs: &[(Job, Outcome)]) -> usize {
    runs.iter().filter(|(j, _)| j.is_method()).count()
}

/// The opening paragraphs: problem, material, reference, discretisation, nominal step count.
fn setup_md(md: &mut String, plan: &Plan) {
    let c_l = {
        let k: f64 = 117e9 / (3.0 * (1.0 - 2.0 * 0.35));
        let g = 117e9 / (2.0 * 1.35);
        ((k + 4.0 * g / 3.0) / 8930.0).sqrt()
    };
    let _ = writeln!(
        md,
        "Copper bar L0 = 32.4 mm, R0 = 3.2 mm, 227 m/s onto a rigid frictionless wall (penalty \
         wall, `sph_core::contact`), run to 80 us. Material `copper-taylor`: rho0 = 8930, linear \
         EOS K = 130 GPa (E = 117 GPa, nu = 0.35), G = 43.3 GPa, linear hardening Y0 = 400 MPa, \
         H = 100 MPa. Reference (converged FE: Simo 1992, Zienkiewicz et al. 1998, Foulk et al. \
         2021): final length {}-{} mm, final radius at the wall {}-{} mm; errors are against the \
         band centres {LENGTH_REF_MM} and {RADIUS_REF_MM} mm.\n\n\
         **Full 3D**: the solver has no axisymmetric mode, so the resolutions are coarse \
         (R0/dx = {:?} at this tier). Square lattice, h = 1.3 dx, fpm correction, CFL 0.3, \
         bulk viscosity linear 0.5, quadratic 1.0 (q = rho (0.5 c h |div v| + 1.0 h^2 \
         (div v)^2) in compression), compatible energy update. Hourglass control off, and on \
         (alpha = {HOURGLASS_ALPHA}) at R0/dx = {:?}.{}\n\n\
         Nominal step count: c_L = {} m/s, dt = 0.3 x 1.3 dx / (c_L + 227 m/s), so 80 us takes \
         {} steps at R0/dx = 4 with the initial h. Tensor smoothing shrinks h_min in the \
         compressed mushroom (the kernel aspect ratio grows to tens), so its real step is many \
         times smaller (see `steps` and `dt_min` below).\n",
        LENGTH_BAND_MM.0,
        LENGTH_BAND_MM.1,
        RADIUS_BAND_MM.0,
        RADIUS_BAND_MM.1,
        plan.ns,
        plan.hg,
        if plan.scalar_only.is_empty() {
            String::new()
        } else {
            format!(
                " Scalar smoothing alone also at R0/dx = {:?} (the tensor run's cost there is \
                 out of reach: see the steps below).",
                plan.scalar_only
            )
        },
        fmt_num(c_l),
        fmt_num((T_END / (0.3 * 1.3 * (R0 / 4.0) / (c_l + 227.0))).ceil()),
    );
}

/// The lattice's bias at t = 0 and the definitions of the measured length and radii.
fn definitions_md(md: &mut String) {
    let _ = writeln!(
        md,
        "The lattice fills floor(L0/dx) layers, so its length at t = 0 is below L0 = {} mm when \
         L0/dx is not whole (R0/dx = 4: 40 layers, 32.0 mm), and the lattice disk's area differs \
         from pi R0^2 by a few per cent: a discretisation bias that the finer runs remove.\n",
        fmt_num(L0 * 1e3)
    );
    md.push_str(
        "**Definitions** (wall at z = 0, axis z). `length` = max z - min z + dx over all \
         particles (outermost centres plus half a spacing at each end; at t = 0 it is the \
         lattice's length, which is below L0 when L0/dx is not whole). `radius` = \
         sqrt(2 sum V r^2 / sum V) over the particles with z < min z + dx (the slab one spacing \
         thick at the wall; V = m / rho, r = sqrt(x^2 + y^2)): the footprint's second-moment \
         radius, which is exactly R for a disc of material of radius R filling the slab and \
         averages over the azimuth as the axisymmetric references do. It is not the outer \
         radius of the contact face itself: it reads low where the rim is thinner than the slab \
         or the foot narrows within it, and high where the rim is thicker. `radius (half slab)`, \
         the same over z < min z + dx/2, shows how much it depends on the slab (see the \
         caveats). `radius x R0/R(t=0)` = the radius scaled by the same measure's reading of \
         the undeformed lattice bar, which removes the lattice disc's area error (a few per \
         cent at coarse R0/dx) that the radius carries from the start; reported beside, not \
         compared. \
         **`length` and `radius` are compared with the reference.** Beside them: `radius_max` = \
         the largest r in the same slab plus dx/2 (outermost centre plus half a spacing; the \
         measure this check compared until 2026-12-13) and `radius_centres` = the largest r. On \
         the square lattice the disc's most protruding particle lies off the lattice axes, so \
         `radius_max` overstates even the undeformed bar (t = 0 column below: up to 14 % at \
         R0/dx = 3, 5 % at R0/dx = 8), and the foot stretches that bias with the material.\n\n",
    );
}

/// The pass criterion (the validation target is required above the quick tier).
fn pass_md(md: &mut String, tier: Tier) {
    let _ = writeln!(
        md,
        "**Pass** = every tensor run (the method under test) completes, and every run has an \
         energy-budget error |E(t) - E(0)| / KE(0) < {ENERGY_TOL:e} at every output it \
         reached{}. A scalar run (the baseline) that stops on a solver guard is a *finding*, not \
         a failure of the check (as in `impact`: the paper's claim is that scalar smoothing \
         breaks down); it is listed under *Failed runs* with step, time, particle and cause, \
         shows \"failed\" in every table and CSV, and is counted in `runs_failed_baseline`.\n",
        if tier == Tier::Quick {
            "; the quick tier (R0/dx = 2) is a smoke test, not the validation: the targets are \
             reported but not required"
        } else {
            "; and the validation target for the tensor run: at the finest resolution, length \
             within 1 % and radius within 3 % of the band centres, and converged, the larger of \
             its length and radius changes over the last refinement at most 1 %"
        }
    );
}

/// The status column of a run: "ok", or "failed: " and why.
fn status(o: &Outcome) -> String {
    match &o.error {
        None if o.completed() => "ok".to_owned(),
        None => "failed: incomplete".to_owned(),
        Some(e) => format!("failed: {e}"),
    }
}

/// The radius `s` scaled by the run's own t = 0 reading ([`normalised_radius`]), mm.
fn scaled_mm(o: &Outcome, s: &Shape) -> f64 {
    normalised_radius(s.radius, o.initial.radius) * 1e3
}

/// `runs.csv`: one row per run (cost, t = 0 and final shape, errors against the reference);
/// the final-shape cells of a failed run are marked failed.
fn runs_table(runs: &[(Job, Outcome)]) -> Table {
    let mut table = Table::new(
        "runs",
        &[
            "variant",
            "R0_over_dx",
            "dx_mm",
            "particles",
            "steps",
            "dt_min_s",
            "wall_s",
            "status",
            "length_t0_mm",
            "radius_t0_mm",
            "radius_max_t0_mm",
            "final_length_mm",
            "final_length_centres_mm",
            "length_rel_err",
            "final_radius_mm",
            "final_radius_half_slab_mm",
            "final_radius_max_mm",
            "final_radius_centres_mm",
            "final_radius_normalised_mm",
            "radius_rel_err",
            "radius_max_rel_err",
            "radius_normalised_rel_err",
            "eps_p_max",
            "aspect_max",
            "energy_err",
        ],
    );
    for (job, o) in runs {
        let fs = o.final_shape();
        let scaled = |s: &Shape| scaled_mm(o, s);
        let num = |f: &dyn Fn(&Shape) -> f64| -> Cell {
            fs.map_or(
                Cell::Failed(o.error.clone().unwrap_or_else(|| "incomplete".into())),
                |s| Cell::Num(f(&s)),
            )
        };
        table.push(vec![
            job.variant().into(),
            job.n.into(),
            (job.dx() * 1e3).into(),
            o.particles.into(),
            o.steps.into(),
            if o.dt_min.is_finite() {
                o.dt_min.into()
            } else {
                Cell::Failed("no step".into())
            },
            o.wall.into(),
            status(o).into(),
            (o.initial.length * 1e3).into(),
            (o.initial.radius * 1e3).into(),
            (o.initial.radius_max * 1e3).into(),
            num(&|s| s.length * 1e3),
            num(&|s| s.length_centres * 1e3),
            num(&|s| rel(s.length * 1e3, LENGTH_REF_MM)),
            num(&|s| s.radius * 1e3),
            num(&|s| s.radius_half_slab * 1e3),
            num(&|s| s.radius_max * 1e3),
            num(&|s| s.radius_centres * 1e3),
            num(&scaled),
            num(&|s| rel(s.radius * 1e3, RADIUS_REF_MM)),
            num(&|s| rel(s.radius_max * 1e3, RADIUS_REF_MM)),
            num(&|s| rel(scaled(s), RADIUS_REF_MM)),
            o.eps_p_max.into(),
            o.aspect_max.into(),
            o.energy_err().into(),
        ]);
    }
    table
}

/// `history.csv`: length, radii and energy error of every run at every output.
fn history_table(runs: &[(Job, Outcome)]) -> Table {
    let mut hist = Table::new(
        "history",
        &[
            "variant",
            "R0_over_dx",
            "t_us",
            "length_mm",
            "radius_mm",
            "radius_half_slab_mm",
            "radius_max_mm",
            "energy_err",
        ],
    );
    for (job, o) in runs {
        for (t, s, e) in &o.history {
            hist.push(vec![
                job.variant().into(),
                job.n.into(),
                (t * 1e6).into(),
                (s.length * 1e3).into(),
                (s.radius * 1e3).into(),
                (s.radius_half_slab * 1e3).into(),
                (s.radius_max * 1e3).into(),
                (*e).into(),
            ]);
        }
    }
    hist
}

/// The "Runs" section: one row per run, final shape and its errors in per cent.
fn runs_md(md: &mut String, runs: &[(Job, Outcome)]) {
    let mut rows = Vec::new();
    for (job, o) in runs {
        let fs = o.final_shape();
        let scaled = |s: &Shape| scaled_mm(o, s);
        let f = |g: &dyn Fn(&Shape) -> f64| fs.map_or("failed".to_owned(), |s| fmt_num(g(&s)));
        rows.push(vec![
            job.variant(),
            job.n.to_string(),
            o.particles.to_string(),
            o.steps.to_string(),
            fmt_num(o.wall),
            format!(
                "{} / {} / {}",
                fmt_num(o.initial.length * 1e3),
                fmt_num(o.initial.radius * 1e3),
                fmt_num(o.initial.radius_max * 1e3)
            ),
            f(&|s| s.length * 1e3),
            f(&|s| 100.0 * rel(s.length * 1e3, LENGTH_REF_MM)),
            f(&|s| s.radius * 1e3),
            f(&|s| 100.0 * rel(s.radius * 1e3, RADIUS_REF_MM)),
            f(&|s| s.radius_half_slab * 1e3),
            f(&|s| s.radius_max * 1e3),
            f(&|s| 100.0 * rel(s.radius_max * 1e3, RADIUS_REF_MM)),
            f(&|s| s.radius_centres * 1e3),
            f(&scaled),
            f(&|s| 100.0 * rel(scaled(s), RADIUS_REF_MM)),
            fmt_num(o.eps_p_max),
            fmt_num(o.aspect_max),
            fmt_num(o.energy_err()),
            status(o),
        ]);
    }
    md.push_str("## Runs\n\n");
    md.push_str(&md_table(
        &[
            "variant",
            "R0/dx",
            "particles",
            "steps",
            "wall s",
            "t=0 length / radius / radius_max mm",
            "final length mm",
            "length err %",
            "final radius mm",
            "radius err %",
            "radius (half slab) mm",
            "radius_max mm",
            "radius_max err %",
            "radius_centres mm",
            "radius x R0/R(t=0) mm",
            "its err %",
            "eps_p max",
            "aspect max",
            "energy err",
            "status",
        ],
        &rows,
    ));
    md.push('\n');
}

/// The "Failed runs" section: each run that did not reach t = 80 us, its role and status,
/// and the counts of failed tensor (method) and scalar (baseline) runs.
fn failed_runs_md(md: &mut String, runs: &[(Job, Outcome)], failed: &[Failed]) {
    md.push_str("## Failed runs\n\n");
    if failed.is_empty() {
        md.push_str("None: every run reached t = 80 us.\n\n");
        return;
    }
    let frows: Vec<Vec<String>> = failed
        .iter()
        .map(|(j, st)| {
            vec![
                j.variant(),
                j.n.to_string(),
                if j.is_method() {
                    "method"
                } else {
                    "baseline (finding)"
                }
                .to_owned(),
                format!("failed: {st}"),
            ]
        })
        .collect();
    md.push_str(&md_table(&["variant", "R0/dx", "role", "status"], &frows));
    let runs_method = method_count(runs);
    let method_failed = failed.iter().filter(|(j, _)| j.is_method()).count();
    let _ = writeln!(
        md,
        "\n{} of {} tensor runs failed (each fails the check), {} of {} scalar runs failed \
         (findings).\n",
        method_failed,
        runs_method,
        failed.len() - method_failed,
        runs.len() - runs_method
    );
}

/// The main (no hourglass control) run with smoothing `sm` at `R0/dx = n`.
fn main_run(runs: &[(Job, Outcome)], n: usize, sm: SmoothingKind) -> Option<&(Job, Outcome)> {
    runs.iter()
        .find(|(j, _)| j.n == n && j.smoothing == sm && j.hourglass.is_none())
}

/// Headline metrics `<variant>_*` of the main scalar and tensor runs at the finest
/// resolution, and a validation line for each; returns the lines and whether the tensor run
/// meets the target.
fn finest_targets(rep: &mut CheckReport, runs: &[(Job, Outcome)], finest: usize) -> (Vec<String>, bool) {
    let mut target_lines = Vec::new();
    let mut target_met = false;
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        let Some((job, o)) = main_run(runs, finest, sm) else {
            continue;
        };
        let key = job.variant();
        rep.metric(format!("{key}_energy_err"), o.energy_err());
        rep.metric(format!("{key}_wall_s"), o.wall);
        let Some(s) = o.final_shape() else {
            target_lines.push(format!("{key} (R0/dx = {finest}): run failed"));
            continue;
        };
        let (l, r) = (s.length * 1e3, s.radius * 1e3);
        let (el, er) = (rel(l, LENGTH_REF_MM), rel(r, RADIUS_REF_MM));
        rep.metric(format!("{key}_final_length_mm"), l);
        rep.metric(format!("{key}_final_radius_mm"), r);
        rep.metric(
            format!("{key}_final_radius_half_slab_mm"),
            s.radius_half_slab * 1e3,
        );
        rep.metric(format!("{key}_final_radius_max_mm"), s.radius_max * 1e3);
        rep.metric(format!("{key}_final_radius_centres_mm"), s.radius_centres * 1e3);
        rep.metric(
            format!("{key}_final_radius_normalised_mm"),
            normalised_radius(s.radius, o.initial.radius) * 1e3,
        );
        rep.metric(format!("{key}_length_rel_err"), el);
        rep.metric(format!("{key}_radius_rel_err"), er);
        let met = el.abs() <= LENGTH_TARGET && er.abs() <= RADIUS_TARGET;
        if sm == SmoothingKind::Tensor {
            target_met = met;
        }
        target_lines.push(format!(
            "{key} (R0/dx = {finest}): length {} mm ({:+.1} %), radius {} mm ({:+.1} %): \
             target {} (radius_max {} mm, {:+.1} %)",
            fmt_num(l),
            100.0 * el,
            fmt_num(r),
            100.0 * er,
            if met { "met" } else { "NOT met" },
            fmt_num(s.radius_max * 1e3),
            100.0 * rel(s.radius_max * 1e3, RADIUS_REF_MM)
        ));
    }
    (target_lines, target_met)
}

/// The convergence half of the validation target: per smoothing, the length and radius of the
/// main runs over the tier's resolutions (`Refinement::of_resolutions`: last change, observed
/// order, Richardson estimate), metrics `<variant>_last_refinement_change`,
/// `<variant>_{length,radius}_order` and `..._extrapolated_mm`, and a line each. Returns
/// whether the tensor run is converged: the larger of its length and radius changes over the
/// last refinement at most [`LAST_CHANGE_TARGET`] (every level completed).
fn convergence(
    rep: &mut CheckReport,
    ns: &[usize],
    runs: &[(Job, Outcome)],
    lines: &mut Vec<String>,
) -> bool {
    let mut converged = false;
    if ns.len() < 2 {
        lines.push("convergence not measured (one resolution)".into());
        return false;
    }
    let levels: Vec<f64> = ns.iter().map(|&n| n as f64).collect();
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        let key = if sm == SmoothingKind::Tensor {
            "tensor"
        } else {
            "scalar"
        };
        let shapes: Option<Vec<Shape>> = ns
            .iter()
            .map(|&n| main_run(runs, n, sm).and_then(|(_, o)| o.final_shape()))
            .collect();
        let (prev, finest) = (ns[ns.len() - 2], ns[ns.len() - 1]);
        let Some(shapes) = shapes else {
            lines.push(format!(
                "{key}: convergence not measured (a run of R0/dx = {ns:?} did not complete)"
            ));
            continue;
        };
        let of = |f: fn(&Shape) -> f64| {
            Refinement::of_resolutions(&shapes.iter().map(|s| f(s) * 1e3).collect::<Vec<_>>(), &levels)
        };
        let (Some(l), Some(r)) = (of(|s| s.length), of(|s| s.radius)) else {
            lines.push(format!(
                "{key}: convergence not measured (a non-finite length or radius)"
            ));
            continue;
        };
        if !(l.last_change.is_finite() && r.last_change.is_finite()) {
            lines.push(format!(
                "{key}: convergence not measured (a zero length or radius)"
            ));
            continue;
        }
        let change = l.last_change.max(r.last_change);
        rep.metric(format!("{key}_last_refinement_change"), change);
        for (q, x) in [("length", &l), ("radius", &r)] {
            if let Some(p) = x.order {
                rep.metric(format!("{key}_{q}_order"), p);
            }
            if let Some(e) = x.extrapolated {
                rep.metric(format!("{key}_{q}_extrapolated_mm"), e);
            }
        }
        let ok = change <= LAST_CHANGE_TARGET;
        if sm == SmoothingKind::Tensor {
            converged = ok;
        }
        let est = |x: &Refinement, refv: f64| match (x.order, x.extrapolated) {
            (Some(p), Some(e)) => format!(
                "order {}, extrapolated {} mm ({:+.1} %)",
                fmt_num(p),
                fmt_num(e),
                100.0 * rel(e, refv)
            ),
            (Some(p), None) => format!("order {} (no estimate)", fmt_num(p)),
            _ => "no order (not monotone)".into(),
        };
        lines.push(format!(
            "{key} refinement R0/dx = {prev} to {finest}: length changes {:.2} %, radius {:.2} % \
             ({}; length {}, radius {}){}",
            100.0 * l.last_change,
            100.0 * r.last_change,
            if ok { "converged" } else { "NOT converged" },
            est(&l, LENGTH_REF_MM),
            est(&r, RADIUS_REF_MM),
            if sm == SmoothingKind::Tensor {
                ""
            } else {
                " (reported, not required)"
            }
        ));
    }
    converged
}

/// The validation line of the finest completed scalar-only run (refined beyond the finest
/// pair; reported, the check's target is the tensor's) and its metric.
fn scalar_only_target(rep: &mut CheckReport, runs: &[(Job, Outcome)], finest: usize) -> Option<String> {
    let (j, s) = runs
        .iter()
        .filter(|(j, _)| {
            j.n > finest && j.smoothing == SmoothingKind::ConstantScalar && j.hourglass.is_none()
        })
        .filter_map(|(j, o)| o.final_shape().map(|s| (j, s)))
        .max_by_key(|(j, _)| j.n)?;
    let (l, r) = (s.length * 1e3, s.radius * 1e3);
    let (el, er) = (rel(l, LENGTH_REF_MM), rel(r, RADIUS_REF_MM));
    let met = el.abs() <= LENGTH_TARGET && er.abs() <= RADIUS_TARGET;
    rep.metric("scalar_finest_completed_r0_over_dx", j.n as f64);
    Some(format!(
        "scalar, finest completed scalar-only run (R0/dx = {}): length {} mm ({:+.1} %), \
         radius {} mm ({:+.1} %): target {} (reported, not required)",
        j.n,
        fmt_num(l),
        100.0 * el,
        fmt_num(r),
        100.0 * er,
        if met { "met" } else { "NOT met" },
    ))
}

/// The "Validation target" section: the target lines and whether the tensor run meets it.
fn validation_md(md: &mut String, target_lines: &[String], target_met: bool) {
    md.push_str("## Validation target\n\n");
    for l in target_lines {
        let _ = writeln!(md, "* {l}");
    }
    let _ = writeln!(
        md,
        "\nTarget: at the finest resolution run, length within {} % and radius within {} % of \
         the band centres, and a change over the last refinement of at most {} % in each (the \
         orders and Richardson estimates use spacings 1/(R0/dx) over the three finest levels; \
         the ladder's ratios are not constant). {}\n",
        100.0 * LENGTH_TARGET,
        100.0 * RADIUS_TARGET,
        100.0 * LAST_CHANGE_TARGET,
        if target_met {
            "The tensor run meets it."
        } else {
            "The tensor run does **not** meet it at the resolutions run here."
        }
    );
}

/// Final radius (mm) of the completed run at `R0/dx = n` with smoothing `sm`, with (`hg`) or
/// without hourglass control.
fn final_r(runs: &[(Job, Outcome)], n: usize, sm: SmoothingKind, hg: bool) -> Option<f64> {
    runs.iter()
        .find(|(j, _)| j.n == n && j.smoothing == sm && j.hourglass.is_some() == hg)
        .and_then(|(_, o)| o.final_shape())
        .map(|s| s.radius * 1e3)
}

/// "The tensor" or "The scalar" (`capital`), else "tensor" or "scalar".
fn smoothing_word(sm: SmoothingKind, capital: bool) -> &'static str {
    match (sm == SmoothingKind::Tensor, capital) {
        (true, true) => "The tensor",
        (false, true) => "The scalar",
        (true, false) => "tensor",
        (false, false) => "scalar",
    }
}

/// Change of the radius over the last refinement of the scalar/tensor pair, as a fraction of
/// the reference: (coarser n, finer n, change).
fn last_change(plan: &Plan, runs: &[(Job, Outcome)], sm: SmoothingKind) -> Option<(usize, usize, f64)> {
    let mut ns = plan.ns.clone();
    ns.sort_unstable();
    let [.., a, b] = ns[..] else { return None };
    let (ra, rb) = (final_r(runs, a, sm, false)?, final_r(runs, b, sm, false)?);
    Some((a, b, (rb - ra) / RADIUS_REF_MM))
}

/// The "Caveats" paragraph: how much of the agreement the resolution can support
/// (`converged`: the tensor's verdict of [`convergence`]).
fn caveats_md(
    md: &mut String,
    rep: &mut CheckReport,
    plan: &Plan,
    runs: &[(Job, Outcome)],
    failed: &[Failed],
    (finest, converged): (usize, bool),
) {
    md.push_str("**Caveats.** ");
    let _ = write!(
        md,
        "At R0/dx = {finest} the outermost-particle estimates (`radius_centres`, \
         `radius_max`) differ by dx/2 = {} mm ({} % of the reference radius). ",
        fmt_num(0.5 * R0 / finest.max(1) as f64 * 1e3),
        fmt_num(50.0 * R0 / finest.max(1) as f64 * 1e3 / RADIUS_REF_MM)
    );
    measure_caveats_md(md, runs, finest);
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        if let Some((a, b, d)) = last_change(plan, runs, sm) {
            let _ = write!(
                md,
                "{} radius changes by {} % from R0/dx = {a} to {b}. ",
                smoothing_word(sm, true),
                fmt_num(100.0 * d)
            );
        }
    }
    scalar_only_caveats_md(md, rep, plan, runs, failed, finest);
    scalar_settled_md(md, plan, runs);
    for &n in &plan.hg {
        for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
            if let (Some(r0), Some(r1)) = (final_r(runs, n, sm, false), final_r(runs, n, sm, true)) {
                let _ = write!(
                    md,
                    "Hourglass control (alpha = {HOURGLASS_ALPHA}) changes the {} radius at \
                     R0/dx = {n} by {} %. ",
                    smoothing_word(sm, false),
                    fmt_num(100.0 * (r1 - r0) / RADIUS_REF_MM)
                );
            }
        }
    }
    // The check's own rule (`convergence`) decides what this paragraph says.
    md.push_str(if converged {
        "The tensor's length and radius moved by at most 1 % over the last refinement, as the \
         verdict requires. The ladder's last step is 4/3 (3 to 4, 6 to 8), not 2: for a first-order \
         quantity a 1 % change over it leaves about 3 % to the limit, so quote `taylor_rz` \
         for converged values.\n\n"
    } else {
        "The tensor run is not converged at the resolutions it can afford (its length or \
         radius moved by more than 1 % over the last refinement, or a level did not \
         complete), so the check fails whatever the finest run's error: agreement at the \
         finest affordable resolution is not a converged validation. The length is less \
         sensitive than the radius (the lattice's own t = 0 length is 1.2 % short of L0 at \
         R0/dx = 3 and 4). The converged Taylor bar is check `taylor_rz`.\n\n"
    });
}

/// The caveat sentences on what the choice of radius measure (and the slab) does to the
/// verdict at the finest resolution, per smoothing.
fn measure_caveats_md(md: &mut String, runs: &[(Job, Outcome)], finest: usize) {
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        let Some((o, s)) = main_run(runs, finest, sm).and_then(|(_, o)| o.final_shape().map(|s| (o, s)))
        else {
            continue;
        };
        let name = smoothing_word(sm, false);
        let (er, em, eh, en) = (
            rel(s.radius * 1e3, RADIUS_REF_MM),
            rel(s.radius_max * 1e3, RADIUS_REF_MM),
            rel(s.radius_half_slab * 1e3, RADIUS_REF_MM),
            rel(normalised_radius(s.radius, o.initial.radius) * 1e3, RADIUS_REF_MM),
        );
        let verdict = |e: f64| {
            if e.abs() <= RADIUS_TARGET {
                "met"
            } else {
                "not met"
            }
        };
        let _ = write!(
            md,
            "The {name} radius target at R0/dx = {finest} is {} with the compared \
             second-moment radius ({:+.1} %), {} with `radius_max` ({:+.1} %, the measure \
             compared until 2026-12-13), {} with the half slab ({:+.1} %) and {} with the \
             radius scaled by its t = 0 reading ({:+.1} %). ",
            verdict(er),
            100.0 * er,
            verdict(em),
            100.0 * em,
            verdict(eh),
            100.0 * eh,
            verdict(en),
            100.0 * en
        );
    }
}

/// The caveat sentences on the scalar-only refinement beyond the finest pair, step by step,
/// and the metrics `scalar_r<n>_final_radius_mm`.
fn scalar_only_caveats_md(
    md: &mut String,
    rep: &mut CheckReport,
    plan: &Plan,
    runs: &[(Job, Outcome)],
    failed: &[Failed],
    finest: usize,
) {
    let mut sn: Vec<usize> = plan.scalar_only.iter().copied().filter(|&n| n > finest).collect();
    sn.sort_unstable();
    let mut prev = finest;
    for &n in &sn {
        match (
            final_r(runs, prev, SmoothingKind::ConstantScalar, false),
            final_r(runs, n, SmoothingKind::ConstantScalar, false),
        ) {
            (Some(ra), Some(rb)) => {
                let e = rel(rb, RADIUS_REF_MM);
                rep.metric(format!("scalar_r{n}_final_radius_mm"), rb);
                let _ = write!(
                    md,
                    "Refined further with scalar smoothing alone, the scalar radius changes by \
                     {} % from R0/dx = {prev} to {n}, to {} mm ({:+.1} %, target {}). ",
                    fmt_num(100.0 * (rb - ra) / RADIUS_REF_MM),
                    fmt_num(rb),
                    100.0 * e,
                    if e.abs() <= RADIUS_TARGET {
                        "met"
                    } else {
                        "not met"
                    }
                );
            }
            (None, Some(rb)) => {
                rep.metric(format!("scalar_r{n}_final_radius_mm"), rb);
                let _ = write!(
                    md,
                    "The scalar-only run at R0/dx = {n} reaches {} mm ({:+.1} %; the run at \
                     R0/dx = {prev} did not complete). ",
                    fmt_num(rb),
                    100.0 * rel(rb, RADIUS_REF_MM)
                );
            }
            (_, None) => {
                // Every incomplete run is in `failed`, with its cause.
                let cause = failed
                    .iter()
                    .find(|(j, _)| j.n == n && !j.is_method() && j.hourglass.is_none())
                    .map_or("incomplete", |(_, c)| c.as_str());
                let _ = write!(
                    md,
                    "The scalar-only run at R0/dx = {n} did not complete ({cause}; a \
                     finding, see *Failed runs*). "
                );
            }
        }
        prev = n;
    }
}

/// The caveat sentence on whether the scalar radius settles over all its completed
/// resolutions (main and scalar-only): settled here means it moved by less than 1 % of the
/// reference over its last completed refinement.
fn scalar_settled_md(md: &mut String, plan: &Plan, runs: &[(Job, Outcome)]) {
    let mut all: Vec<usize> = plan.ns.iter().chain(&plan.scalar_only).copied().collect();
    all.sort_unstable();
    all.dedup();
    let done: Vec<(usize, f64)> = all
        .iter()
        .filter_map(|&n| final_r(runs, n, SmoothingKind::ConstantScalar, false).map(|r| (n, r)))
        .collect();
    let broke: Vec<usize> = all
        .iter()
        .copied()
        .filter(|&n| done.iter().all(|d| d.0 != n))
        .collect();
    let [.., (na, ra), (nb, rb)] = done[..] else {
        return;
    };
    let d = (rb - ra) / RADIUS_REF_MM;
    let _ = write!(
        md,
        "The scalar radius at R0/dx = {}: {} mm; {} ({} % over its last completed \
         refinement, R0/dx = {na} to {nb}){}. ",
        done.iter()
            .map(|d| d.0.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        done.iter().map(|d| fmt_num(d.1)).collect::<Vec<_>>().join(", "),
        if d.abs() < 0.01 {
            "it has settled"
        } else {
            "it is **not converged**"
        },
        fmt_num(100.0 * d),
        if broke.is_empty() {
            String::new()
        } else {
            format!(
                ", and the scalar run breaks down at R0/dx = {}",
                broke.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
            )
        }
    );
}

/// One series per (smoothing, hourglass control) of the completed runs, points
/// `(xf(run), g(final shape))`, labelled with the variant.
fn series(
    runs: &[(Job, Outcome)],
    g: &dyn Fn(&Shape) -> f64,
    xf: &dyn Fn(&Job, &Outcome) -> f64,
) -> Vec<Series> {
    let mut out = Vec::new();
    for (sm, hg) in [
        (SmoothingKind::ConstantScalar, false),
        (SmoothingKind::Tensor, false),
        (SmoothingKind::ConstantScalar, true),
        (SmoothingKind::Tensor, true),
    ] {
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .filter(|(j, _)| j.smoothing == sm && j.hourglass.is_some() == hg)
            .filter_map(|(j, o)| o.final_shape().map(|s| (xf(j, o), g(&s))))
            .collect();
        if !pts.is_empty() {
            let label = runs
                .iter()
                .find(|(j, _)| j.smoothing == sm && j.hourglass.is_some() == hg)
                .map_or(String::new(), |(j, _)| j.variant());
            out.push(Series::new(label, pts));
        }
    }
    out
}

/// The plots of the final length and radius against dx and against run time, with the
/// reference band.
fn resolution_plots(rep: &mut CheckReport, plan: &Plan, runs: &[(Job, Outcome)]) -> Result<(), CheckError> {
    let dx_of = |j: &Job, _: &Outcome| j.dx() * 1e3;
    let wall_of = |_: &Job, o: &Outcome| o.wall;
    let dxs: Vec<f64> = plan
        .ns
        .iter()
        .chain(&plan.scalar_only)
        .map(|&n| R0 / n as f64 * 1e3)
        .collect();
    let (dlo, dhi) = (
        dxs.iter().copied().fold(f64::INFINITY, f64::min),
        dxs.iter().copied().fold(0.0, f64::max),
    );
    let walls: Vec<f64> = runs.iter().map(|(_, o)| o.wall).filter(|w| *w > 0.0).collect();
    let (wlo, whi) = (
        walls.iter().copied().fold(f64::INFINITY, f64::min).min(1e9),
        walls.iter().copied().fold(0.0, f64::max).max(1e-9),
    );
    for (what, g, band, xlabel, xf, lo, hi) in [
        (
            "length",
            (|s: &Shape| s.length * 1e3) as fn(&Shape) -> f64,
            LENGTH_BAND_MM,
            "dx (mm)",
            &dx_of as &dyn Fn(&Job, &Outcome) -> f64,
            dlo,
            dhi,
        ),
        (
            "radius",
            |s: &Shape| s.radius * 1e3,
            RADIUS_BAND_MM,
            "dx (mm)",
            &dx_of,
            dlo,
            dhi,
        ),
        (
            "length",
            |s: &Shape| s.length * 1e3,
            LENGTH_BAND_MM,
            "wall time (s)",
            &wall_of,
            wlo,
            whi,
        ),
        (
            "radius",
            |s: &Shape| s.radius * 1e3,
            RADIUS_BAND_MM,
            "wall time (s)",
            &wall_of,
            wlo,
            whi,
        ),
    ] {
        let mut s = series(runs, &g, xf);
        s.push(Series::reference(
            "reference band low",
            vec![(lo, band.0), (hi, band.0)],
        ));
        s.push(Series::reference(
            "reference band high",
            vec![(lo, band.1), (hi, band.1)],
        ));
        let suffix = if xlabel.starts_with("dx") { "dx" } else { "wall" };
        let name = format!("{what}_vs_{suffix}");
        let svg = plot::linear(
            &format!("final {what} (mm) against {xlabel}, reference band"),
            xlabel,
            &format!("final {what} (mm)"),
            &s,
        )?;
        rep.plot(name, svg);
    }
    Ok(())
}

/// The figure `final_shape`: side view of the final state, scalar beside tensor, at the finest
/// resolution where both completed (a failed run's particles are the state it stopped in, not
/// t = 80 us).
fn final_shape_plot(rep: &mut CheckReport, runs: &[(Job, Outcome)]) {
    let pair_at = |n: usize| {
        let find = |sm: SmoothingKind| {
            runs.iter()
                .find(|(j, o)| j.n == n && j.smoothing == sm && j.hourglass.is_none() && o.completed())
        };
        find(SmoothingKind::ConstantScalar).zip(find(SmoothingKind::Tensor))
    };
    let mut both: Vec<usize> = runs.iter().map(|(j, _)| j.n).collect();
    both.sort_unstable();
    both.dedup();
    let shown = both.into_iter().rev().find_map(|n| pair_at(n).map(|p| (n, p)));
    if let Some((n_shown, ((ja, a), (_, b)))) = shown {
        if !a.side.is_empty() && !b.side.is_empty() {
            let hi = a
                .side_eps
                .iter()
                .chain(&b.side_eps)
                .copied()
                .fold(0.0f64, f64::max)
                .max(1e-6);
            let mode = ColourMode::Continuous { min: 0.0, max: hi };
            let (w, h) = (420u32, 560u32);
            let scale = (f64::from(h) * 0.8 / 25.0).min(f64::from(w) * 0.8 / 18.0);
            let rad = (0.45 * ja.dx() * 1e3 * scale).round().max(1.0) as u32;
            let frame = plot::ParticleFrame {
                title: "x-z side view (|y| < dx), eq. plastic strain",
                axes: ["x (mm)", "z (mm)"],
                size_px: (w, h),
                marker_radius_px: rad,
            };
            let pa = plot::scatter_particles(&frame, &a.side, &a.side_eps, mode);
            let pb = plot::scatter_particles(&frame, &b.side, &b.side_eps, mode);
            rep.plot(
                "final_shape",
                plot::side_by_side(
                    &pa,
                    &pb,
                    &format!("scalar h, t = 80 us, R0/dx = {n_shown}"),
                    &format!("tensor h, t = 80 us, R0/dx = {n_shown}"),
                ),
            );
        }
    }
}

/// The "Figures" section (the plots that were written) and the list of tables.
fn figures_md(md: &mut String, rep: &CheckReport) {
    md.push_str("## Figures\n\n");
    for name in [
        "length_vs_dx",
        "radius_vs_dx",
        "length_vs_wall",
        "radius_vs_wall",
        "final_shape",
    ] {
        if rep.plots.iter().any(|p| p.name == name) {
            let _ = writeln!(md, "![{name}]({name}.svg)\n");
        }
    }
    md.push_str(
        "Tables: `runs.csv` (one row per run; a failed run is a row marked failed), \
         `history.csv` (length and radius every 10 us).\n",
    );
}

/// The verdict line: runs completed, failed tensor and scalar runs, largest energy error, the
/// validation lines.
fn verdict_line(
    runs: usize,
    failed: usize,
    (method_failed, baseline_failed): (&[&Failed], &[&Failed]),
    e_max: f64,
    target_lines: &[String],
    validation_needed: bool,
) -> String {
    let energy_ok = e_max < ENERGY_TOL;
    let list = |v: &[&Failed]| {
        v.iter()
            .map(|(j, _)| format!("{} R0/dx={}", j.variant(), j.n))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "{} of {} runs completed (tensor runs failed: {}{}; scalar runs failed: {}{}), energy \
         error max {}{}; {}{}",
        runs - failed,
        runs,
        method_failed.len(),
        if method_failed.is_empty() {
            String::new()
        } else {
            format!(" ({})", list(method_failed))
        },
        baseline_failed.len(),
        if baseline_failed.is_empty() {
            String::new()
        } else {
            format!(" ({}, findings)", list(baseline_failed))
        },
        fmt_num(e_max),
        if energy_ok { "" } else { " (above tolerance)" },
        target_lines.join("; "),
        if validation_needed {
            ""
        } else {
            " (quick tier: smoke test, target not required)"
        }
    )
}
