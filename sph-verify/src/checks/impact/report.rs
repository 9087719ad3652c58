//! The report of check `impact`: one function per section of `report.md` (intro and pass
//! criterion, failed runs, setup, one section per speed, the paper's claims, hourglass control,
//! other materials, figures), the two CSV tables, the plots against resolution and the verdict.
//! The 3D section is [`three_d_section`].

use super::*;

/// The runs that decide the verdict: failures by role and the energy-budget errors.
pub(super) struct Tally<'a> {
    /// Runs that stopped early.
    failed: Vec<&'a Outcome>,
    /// Failed runs of the method under test (tensor/fpm).
    method_failed: Vec<&'a Outcome>,
    /// Failed baseline runs (scalar smoothing or the `none` correction).
    baseline_failed: Vec<&'a Outcome>,
    /// Runs with an energy-budget error at or above [`ENERGY_TOL`].
    e_bad: Vec<&'a Outcome>,
    /// Largest energy-budget error of every run.
    e_max: f64,
}

impl<'a> Tally<'a> {
    pub(super) fn of(runs: &'a [Outcome]) -> Self {
        let failed: Vec<&Outcome> = runs.iter().filter(|r| r.error.is_some()).collect();
        Tally {
            method_failed: failed.iter().copied().filter(|r| r.job.is_method()).collect(),
            baseline_failed: failed.iter().copied().filter(|r| !r.job.is_method()).collect(),
            failed,
            e_bad: runs.iter().filter(|r| r.energy_err_max() >= ENERGY_TOL).collect(),
            e_max: runs.iter().map(Outcome::energy_err_max).fold(0.0, f64::max),
        }
    }
}

/// Number of tensor/fpm runs (`method == true`) or baseline runs.
fn count_role(runs: &[Outcome], method: bool) -> usize {
    runs.iter().filter(|r| r.job.is_method() == method).count()
}

/// The report: Markdown sections in order, the tables, the figures, the plots, the verdict.
pub(super) fn build_report(tier: Tier, plan: &Plan, runs: &[Outcome]) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("impact", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let speeds = [speed_800(), speed_200()];
    let tally = Tally::of(runs);
    let ts = timeseries_table(runs);
    let rt = runs_table(runs);
    run_count_metrics(&mut rep, runs, &tally);

    let mut md = String::new();
    intro_md(&mut md, runs, &tally);
    failed_runs_md(&mut md, &tally.failed);
    setup_md(&mut md, plan, &speeds);
    resolutions_md(&mut md, tier);
    metric_definitions_md(&mut md);

    let mut claims: Vec<Vec<String>> = Vec::new();
    let mut figures: Vec<(String, String)> = Vec::new();
    for s in &speeds {
        speed_section(&mut md, &mut rep, &mut claims, &mut figures, plan, runs, s);
    }
    claims.push(robustness_claim(&mut rep, runs));
    let held = claims_md(&mut md, &mut rep, &claims);
    hourglass_section(&mut md, &mut rep, &mut figures, runs);
    figures.extend(baseline_figure(runs));
    other_materials_md(&mut md, runs);
    three_d_section(&mut md, &mut rep, &mut figures, plan, runs);
    let seqs = convergence::sequences(plan, runs);
    let crit = convergence::criteria(tier, &seqs);
    convergence::convergence_md(&mut md, &mut rep, &seqs, &crit);
    figures_md(&mut md, &mut rep, figures);
    resolution_plots(&mut rep, &speeds, runs)?;

    rep.md(md);
    rep.table(ts);
    rep.table(rt);
    rep.metric("claims_claims", claims.len() as f64);
    rep.metric("claims_held", held as f64);
    pass_and_verdict(&mut rep, tier, runs, &tally, (held, claims.len()), &crit);
    Ok(rep)
}

/// The hourglass coefficient of a run, or "off".
fn hourglass_cell(j: &Job) -> Cell {
    j.hourglass.map_or(Cell::Text("off".into()), Cell::Num)
}

/// The columns of `metrics_timeseries.csv` that say which run a row belongs to (case to
/// `dx_um`).
fn job_cells(j: &Job, case: &str) -> Vec<Cell> {
    vec![
        case.into(),
        j.dim.into(),
        j.speed.v.into(),
        j.preset.into(),
        j.smoothing.name().into(),
        j.correction_name().into(),
        hourglass_cell(j),
        (j.dx() * 1e6).into(),
    ]
}

/// `metrics_timeseries.csv`: the metrics of every run at every output, and a row marked
/// failed for each run that stopped early.
fn timeseries_table(runs: &[Outcome]) -> Table {
    let mut header = vec![
        "case",
        "dim",
        "speed",
        "material",
        "smoothing",
        "correction",
        "hourglass",
        "dx_um",
        "t_us",
    ];
    header.extend(METRICS.iter().map(|(n, _)| *n));
    header.extend([
        "eps_p_max",
        "energy_err",
        "particles",
        "steps",
        "wall_seconds",
        "status",
    ]);
    let mut ts = Table::new("metrics_timeseries", &header);
    for r in runs {
        let j = &r.job;
        let case = format!("cylinder-impact-{}-{}d-{}", j.speed.v, j.dim, j.variant());
        for s in &r.samples {
            let mut row = job_cells(j, &case);
            row.push((s.t * 1e6).into());
            row.extend(METRICS.iter().map(|(_, g)| Cell::Num(g(&s.m))));
            row.extend([
                Cell::Num(s.eps_p_max),
                Cell::Num(s.energy_err),
                r.particles.into(),
                s.steps.into(),
                s.wall.into(),
                "ok".into(),
            ]);
            ts.push(row);
        }
        if let Some(e) = &r.error {
            let mut row = job_cells(j, &case);
            row.push(Cell::Failed(format!("run failed: {}", e.message)));
            row.extend(METRICS.iter().map(|_| Cell::Failed("run failed".into())));
            row.extend([
                Cell::Failed("run failed".into()),
                Cell::Failed("run failed".into()),
                r.particles.into(),
                r.steps.into(),
                r.wall.into(),
                Cell::Text(format!("failed: {}", e.message)),
            ]);
            ts.push(row);
        }
    }
    ts
}

/// `runs.csv`: one row per run (size, cost, largest energy error, status).
fn runs_table(runs: &[Outcome]) -> Table {
    let mut rt = Table::new(
        "runs",
        &[
            "dim",
            "speed",
            "variant",
            "material",
            "smoothing",
            "correction",
            "hourglass",
            "dx_um",
            "particles",
            "steps",
            "wall_seconds",
            "energy_err_max",
            "status",
        ],
    );
    for r in runs {
        let j = &r.job;
        let mut row: Vec<Cell> = vec![
            j.dim.into(),
            j.speed.v.into(),
            j.variant().into(),
            j.preset.into(),
            j.smoothing.name().into(),
            j.correction_name().into(),
            hourglass_cell(j),
            (j.dx() * 1e6).into(),
        ];
        row.extend([
            r.particles.into(),
            r.steps.into(),
            r.wall.into(),
            if r.samples.is_empty() {
                Cell::Failed("no sample".into())
            } else {
                Cell::Num(r.energy_err_max())
            },
            match &r.error {
                None => "ok".into(),
                Some(e) => Cell::Text(format!("failed: {}", e.message)),
            },
        ]);
        rt.push(row);
    }
    rt
}

/// The metrics that count runs and failures, and the largest energy error.
fn run_count_metrics(rep: &mut CheckReport, runs: &[Outcome], tally: &Tally) {
    rep.run_counts(runs.len(), tally.failed.len());
    rep.metric("runs_failed_method", tally.method_failed.len() as f64);
    rep.metric("runs_failed_baseline", tally.baseline_failed.len() as f64);
    rep.metric("runs_baseline", count_role(runs, false) as f64);
    rep.metric("energy_err_max", tally.e_max);
    rep.metric("hourglass_alpha", HOURGLASS_ALPHA);
}

/// The opening paragraph and the "Pass criterion" section with this run's counts.
fn intro_md(md: &mut String, runs: &[Outcome], tally: &Tally) {
    let _ = writeln!(
        md,
        "The paper's impact (Cherepanov & Gerasimov, section 3, Fig. 2 and 3) in 2D plane \
         strain: a steel bar 76 um wide (the paper's 38 um radius) and 190 um long on a \
         free-standing steel plate 64 um thick, at 200 and 800 m/s. Each run is the case file \
         `cases/cylinder-impact-<speed>-2d-tensor.toml` with resolution, smoothing, \
         correction, material and hourglass control set by the check.\n"
    );
    let _ = writeln!(
        md,
        "## Pass criterion\n\n\
         The method under test is tensor smoothing (eq. 18) with the `fpm` correction. The check \
         **passes** when (1) every tensor/fpm run (2D and 3D, every speed, material and \
         resolution, with and without hourglass control) reaches its end time, (2) the \
         energy-budget error |E(t) - E(0)| / KE(0) of every run, at every output it reached, \
         is below {ENERGY_TOL:e}, (3) the Fig. 2 and Fig. 3 figures are written, and (4) at \
         the full tier, the tensor's geometry has converged (section *Convergence of the \
         geometry*: crater depth, bar length and mushroom width of the main 2D runs within 2 % \
         between the two finest resolutions; below the full tier the verdict is a smoke test \
         and these are findings). A \
         baseline run (constant scalar smoothing, or the `none` correction) that stops on a \
         solver guard is a *finding*, not a failure of the check: the paper's claim is that \
         scalar smoothing breaks down at 800 m/s. Such runs are listed in the failed-runs \
         table below (step, time, particle, cause), show \"failed\" and the guard message in \
         every table and CSV, and are counted in `runs_failed_baseline` (of `runs_baseline`). \
         This run: {} of {} tensor/fpm runs failed, {} of {} baseline runs failed, largest \
         energy error {}.\n",
        tally.method_failed.len(),
        count_role(runs, true),
        tally.baseline_failed.len(),
        count_role(runs, false),
        fmt_num(tally.e_max)
    );
}

/// The "Failed runs" section: step, time, particle and cause of each run that stopped early.
fn failed_runs_md(md: &mut String, failed: &[&Outcome]) {
    md.push_str("## Failed runs\n\n");
    if failed.is_empty() {
        md.push_str("None: every run reached its end time.\n\n");
        return;
    }
    let rows: Vec<Vec<String>> = failed
        .iter()
        .map(|r| {
            let e = r.error.as_ref().expect("failed runs have an error");
            let last = r.samples.last().map_or(0.0, |x| x.t);
            vec![
                format!("{} m/s", r.job.speed.v),
                format!("{}D", r.job.dim),
                r.job.variant(),
                fmt_num(r.job.dx() * 1e6),
                if r.job.is_method() { "method" } else { "baseline" }.to_owned(),
                e.step.map_or("-".to_owned(), |x| x.to_string()),
                e.time.map_or("-".to_owned(), |t| fmt_num(t * 1e6)),
                e.particle.map_or("-".to_owned(), |x| x.to_string()),
                e.cause.clone(),
                fmt_num(last * 1e6),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "speed",
            "dim",
            "variant",
            "dx um",
            "role",
            "step",
            "t us",
            "particle",
            "cause",
            "last output us",
        ],
        &rows,
    ));
    md.push_str(
        "\n(particle: the id of the particle the guard fired on; \"-\" for a guard on the \
         whole state, e.g. a collapsed time step. The metrics up to the last output reached \
         are in the CSV; later outputs are rows marked failed.)\n\n",
    );
}

/// `dx = 76 um / N` of each `N`, comma-separated.
fn dx_list(ns: &[usize]) -> String {
    ns.iter()
        .map(|n| fmt_num(76.0 / *n as f64))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The "Setup" section: material, discretisation, contact, hourglass control, substrate,
/// energy error, and each speed's outputs and substrate width.
fn setup_md(md: &mut String, plan: &Plan, speeds: &[Speed]) {
    let _ = writeln!(md, "## Setup\n");
    let _ = writeln!(
        md,
        "- **Material (main study):** `paper-steel`: rho0 = 7870 kg/m^3, linear EOS with \
         K = 466.7 GPa (from the paper's E = 200, G = 70 GPa), perfect plasticity at \
         Y = 1.2 GPa. On record beside it, at one resolution per speed: \
         `paper-steel-printed-yield` (the printed Y = 1.2 MPa) and the realistic \
         `steel-mie-gruneisen` (rho0 = 7900, Mie-Grueneisen c0 = 4570 m/s, s = 1.49, \
         Gamma0 = 1.93, i.e. K0 = 165 GPa; G = 77 GPa, its own Y0 = 0.34 GPa, perfect \
         plasticity in place of Steinberg-Guinan).\n\
         - **Discretisation:** square lattice, dx = 76 um / N so that the lattice is symmetric \
         about the axis, h = 1.3 dx, M4 kernel, correction `fpm` (the paper's), CFL 0.3, \
         compatible (energy-exact) update. Smoothing `constant-scalar` (I) against `tensor` \
         (II, eq. 18). Plain SPH (`none`) as a baseline at 800 m/s.\n\
         - **Contact:** continuum (the paper's). **Bulk viscosity:** on, \
         q = rho (0.5 c h |div v| + 1.0 h^2 (div v)^2) in compression (its heat is in the \
         internal energy, so the budget closes).\n\
         - **Hourglass control:** the 800 m/s tensor case is run also with the scene option \
         `[stabilisation] hourglass = {HOURGLASS_ALPHA}` (`SolverConfig::hourglass`, \
         alpha = {HOURGLASS_ALPHA}).\n\
         - **Substrate thickness:** round(64 um / dx) rows (64 um at dx = 4, 2 um; 60.8 um at \
         7.6 um; 60.8 um at 15.2 um). **Plate lattice:** its columns continue the bar's \
         (an even number of cells for even N, odd for odd N), so bar and plate form one square \
         lattice with no half-spacing offset along the interface.\n\
         - **Energy-budget error:** |E(t) - E(0)| / KE(0) with E = kinetic + internal \
         (viscous heat and hourglass energy included), at every output.\n"
    );
    for s in speeds {
        let _ = writeln!(
            md,
            "- **{} m/s:** outputs at {} us (the paper's figure time {} us). Substrate \
             half-width {}",
            s.v,
            s.outputs
                .iter()
                .map(|t| fmt_num(t * 1e6))
                .collect::<Vec<_>>()
                .join(", "),
            fmt_num(s.fig_t * 1e6),
            s.width_reason
        );
    }
    let _ = writeln!(
        md,
        "- **Resolutions:** 800 m/s N = {:?} (dx = {} um), 200 m/s N = {:?} (dx = {} um); \
         plain-SPH and hourglass runs at N = {} (800), other materials at N = {} (800) and \
         N = {} (200).\n",
        plan.n800,
        dx_list(&plan.n800),
        plan.n200,
        dx_list(&plan.n200),
        plan.variant_n800,
        plan.material_n800,
        plan.variant_n200
    );
}

/// The setup item on the resolution sequences of the full tier beside this report's tier.
fn resolutions_md(md: &mut String, tier: Tier) {
    let full = super::plan(Tier::Full);
    let seq = |ns: &[usize]| format!("N = {:?} (dx = {} um)", ns, dx_list(ns));
    let _ = writeln!(
        md,
        "- **Resolution sequences by tier** (each refinement about halves dx, so the metrics' \
         convergence shows in the `*_vs_dx` plots and the cost in `wall_vs_dx` and the \
         `*_vs_wall` plots): this report is the {} tier. The full tier runs 2D 800 m/s {}, \
         2D 200 m/s {}, 3D 800 m/s {}, 3D 200 m/s {} (hours on 2 cores; a 3D 200 m/s run \
         at N = 10 alone takes several minutes).\n",
        tier.as_str(),
        seq(&full.n800),
        seq(&full.n200),
        seq(&full.n3d800),
        seq(&full.n3d200)
    );
}

/// The paragraph defining each metric of [`METRICS`].
fn metric_definitions_md(md: &mut String) {
    let _ = writeln!(
        md,
        "**Metric definitions** (`sph_core::metrics`): `mixing_fraction` = fraction of \
         particles more than half of whose neighbours belong to the other body; \
         `mixing_depth` = largest distance (in dx) from a mixed particle to the nearest \
         unmixed particle of its body; `fragments` = connected components of the neighbour \
         graph (1 = no fracture); `debris_particles` = particles in components of < 5; \
         `undersupported` = particles with < 40 % of the initial mean neighbour count; \
         `clustering_fraction` = fraction of neighbour pairs closer than 0.3 dx; \
         `min_spacing` = smallest pair distance in dx; `symmetry_rms`/`symmetry_max` = rms / \
         largest distance (in dx) from each particle's mirror image about x = 0 to the nearest \
         particle of its body; `smoothness` = rms(p_i - mean of p over i's neighbours) / \
         rms(p) (particle-scale pressure noise); `aspect_max` = largest kernel aspect ratio; \
         `crater_depth_um` = largest sinking of the substrate's top-layer particles under the \
         footprint; `bar_length_um`, `mushroom_width_um` = extent of the bar along / across \
         the axis.\n"
    );
}

/// The 2D main-study run (paper-steel, fpm, no hourglass control) at speed `v`, smoothing
/// `sm` and `dx = 76 um / n`.
fn main_at(runs: &[Outcome], v: u32, sm: SmoothingKind, n: usize) -> Option<&Outcome> {
    runs.iter().find(|r| {
        r.job.dim == 2 && r.job.speed.v == v && r.job.smoothing == sm && r.job.n == n && r.job.is_main()
    })
}

/// The main scalar and tensor samples at the figure time at `dx = 76 um / n`, if both runs
/// reached it.
fn main_pair_at<'a>(runs: &'a [Outcome], s: &Speed, n: usize) -> Option<(&'a Sample, &'a Sample)> {
    let a = main_at(runs, s.v, SmoothingKind::ConstantScalar, n).and_then(|r| r.at(s.fig_t))?;
    let b = main_at(runs, s.v, SmoothingKind::Tensor, n).and_then(|r| r.at(s.fig_t))?;
    Some((a, b))
}

/// The 2D resolutions of speed `s`.
fn speed_ns<'p>(plan: &'p Plan, s: &Speed) -> &'p [usize] {
    if s.v == 800 {
        &plan.n800
    } else {
        &plan.n200
    }
}

/// One speed's section: the table of every 2D run at the finest dx, its headline metrics,
/// its claim rows (into `claims`) and its Fig. 2/3-style figure (into `figures`).
fn speed_section(
    md: &mut String,
    rep: &mut CheckReport,
    claims: &mut Vec<Vec<String>>,
    figures: &mut Vec<(String, String)>,
    plan: &Plan,
    runs: &[Outcome],
    s: &Speed,
) {
    let ns = speed_ns(plan, s);
    let finest = *ns.iter().max().unwrap_or(&1);
    let dx_um = 76.0 / finest as f64;
    let _ = writeln!(
        md,
        "## {} m/s at t = {} us, dx = {} um\n",
        s.v,
        fmt_num(s.fig_t * 1e6),
        fmt_num(dx_um)
    );
    speed_table_md(md, runs, s, finest);

    // Headline metrics and claims from the main scalar/tensor pair.
    let sc = main_at(runs, s.v, SmoothingKind::ConstantScalar, finest);
    let te = main_at(runs, s.v, SmoothingKind::Tensor, finest);
    headline_metrics(rep, s, sc, te);
    claims.extend(speed_claims(rep, runs, ns, finest, s, sc, te));

    // Figures like the paper's: body and eps_p, scalar (I) beside tensor (II).
    let fig = if s.v == 800 { "fig3" } else { "fig2" };
    if let Some(svg) = pair_figure(
        &format!(
            "{} m/s, t = {} us, dx = {} um: scalar (I) left, tensor (II) right",
            s.v,
            fmt_num(s.fig_t * 1e6),
            fmt_num(dx_um)
        ),
        s,
        dx_um,
        (sc, te),
        ("I: constant scalar h", "II: tensor h"),
    ) {
        figures.push((format!("{fig}_{}", s.key()), svg));
    }
}

/// The table of every 2D run at speed `s` and the finest dx (main runs first) at the figure
/// time, and a line per failed run.
fn speed_table_md(md: &mut String, runs: &[Outcome], s: &Speed, finest: usize) {
    // Columns: every run at this speed and the finest dx, main ones first.
    let mut cols: Vec<&Outcome> = runs
        .iter()
        .filter(|r| r.job.dim == 2 && r.job.speed.v == s.v && r.job.n == finest)
        .collect();
    cols.sort_by_key(|r| (!r.job.is_main(), r.job.variant()));
    let mut header: Vec<String> = vec!["metric".into()];
    header.extend(cols.iter().map(|r| r.job.variant()));
    let mut rows: Vec<Vec<String>> = Vec::new();
    let cell = |r: &Outcome, f: &dyn Fn(&Sample) -> f64| -> String {
        match (r.at(s.fig_t), &r.error) {
            (Some(x), _) => fmt_num(f(x)),
            (None, Some(_)) => "failed".into(),
            (None, None) => "missing".into(),
        }
    };
    for (name, g) in METRICS {
        let mut row = vec![format!("`{name}`")];
        row.extend(cols.iter().map(|r| cell(r, &|x: &Sample| g(&x.m))));
        rows.push(row);
    }
    for (name, f) in [
        ("eps_p_max", (|x: &Sample| x.eps_p_max) as fn(&Sample) -> f64),
        ("energy_err", |x: &Sample| x.energy_err),
    ] {
        let mut row = vec![format!("`{name}`")];
        row.extend(cols.iter().map(|r| cell(r, &f)));
        rows.push(row);
    }
    let mut row = vec!["particles / steps / wall s".to_owned()];
    row.extend(cols.iter().map(|r| {
        format!(
            "{} / {} / {}{}",
            r.particles,
            r.steps,
            fmt_num(r.wall),
            if r.error.is_some() { " (failed)" } else { "" }
        )
    }));
    rows.push(row);
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    md.push_str(&md_table(&hdr, &rows));
    md.push('\n');
    for r in &cols {
        if let Some(e) = &r.error {
            let _ = writeln!(md, "- **{} failed:** {}", r.job.variant(), e.message);
        }
    }
}

/// The metrics `v<speed>_<smoothing>_<metric>` (and energy error, wall time) of the main
/// scalar and tensor runs at the finest dx.
fn headline_metrics(rep: &mut CheckReport, s: &Speed, sc: Option<&Outcome>, te: Option<&Outcome>) {
    for (label, r) in [("scalar", sc), ("tensor", te)] {
        let Some(r) = r else { continue };
        if let Some(x) = r.at(s.fig_t) {
            for (name, g) in METRICS {
                rep.metric(format!("{}_{label}_{name}", s.key()), g(&x.m));
            }
        }
        if !r.samples.is_empty() {
            rep.metric(format!("{}_{label}_energy_err", s.key()), r.energy_err_max());
        }
        rep.metric(format!("{}_{label}_wall_seconds", s.key()), r.wall);
    }
}

/// The claim rows of speed `s`: at the finest dx where both main runs reached the figure
/// time, the 800 m/s "tensor is better" claims or the 200 m/s "similar results" ones; one
/// inconclusive row if no dx has both.
fn speed_claims(
    rep: &mut CheckReport,
    runs: &[Outcome],
    ns: &[usize],
    finest: usize,
    s: &Speed,
    sc: Option<&Outcome>,
    te: Option<&Outcome>,
) -> Vec<Vec<String>> {
    // The claims compare the finest resolution at which both runs reached the figure time
    // (a run that failed at the finest one has no value there to compare).
    let claim_n = ns
        .iter()
        .copied()
        .filter(|&n| main_pair_at(runs, s, n).is_some())
        .max();
    let pair = claim_n.and_then(|n| main_pair_at(runs, s, n));
    // Said in every claim row compared below the finest resolution.
    let claim_at = match claim_n {
        Some(n) if n != finest => {
            let failed: Vec<&str> = [("scalar", sc), ("tensor", te)]
                .into_iter()
                .filter(|(_, r)| r.and_then(|r| r.at(s.fig_t)).is_none())
                .map(|(l, _)| l)
                .collect();
            format!(
                "at dx = {} um (the {} run did not reach the figure time at dx = {} um); ",
                fmt_num(76.0 / n as f64),
                failed.join(" and "),
                fmt_num(76.0 / finest as f64)
            )
        }
        _ => String::new(),
    };
    if let Some(n) = claim_n {
        rep.metric(format!("{}_claims_dx_um", s.key()), 76.0 / n as f64);
    }
    // Does the comparison hold at every resolution?
    let every_dx = |name: &str, better: &dyn Fn(f64, f64) -> bool| -> String {
        let pairs: Vec<_> = ns.iter().filter_map(|&n| main_pair_at(runs, s, n)).collect();
        let k = pairs
            .iter()
            .filter(|(a, b)| better(metric(&a.m, name), metric(&b.m, name)))
            .count();
        format!("{k}/{}", pairs.len())
    };
    match pair {
        Some((a, b)) if s.v == 800 => claims_800(&a.m, &b.m, &claim_at, &every_dx),
        Some((a, b)) => claims_200(&a.m, &b.m, &claim_at, &every_dx),
        None => vec![vec![
            format!("{} m/s claims", s.v),
            "-".into(),
            "-".into(),
            "-".into(),
            "inconclusive (a run failed)".into(),
            "see the runs table".into(),
        ]],
    }
}

/// Counts the resolutions at which a comparison of scalar `a` and tensor `b` holds, as `k/n`.
type EveryDx<'a> = dyn Fn(&str, &dyn Fn(f64, f64) -> bool) -> String + 'a;

/// The 800 m/s claim rows, scalar `a` against tensor `b`: less mixing, no numerical fracture,
/// less clustering, better symmetry, smoother solution.
fn claims_800(a: &ImpactMetrics, b: &ImpactMetrics, claim_at: &str, every_dx: &EveryDx) -> Vec<Vec<String>> {
    let f = |x: f64| fmt_num(x);
    let lt = |x: f64, y: f64| y < x;
    let items: [(&str, &str, f64, f64, String, String); 5] = [
        (
            "less mixing",
            "mixing_fraction",
            a.mixing_fraction,
            b.mixing_fraction,
            lower_verdict(a.mixing_fraction, b.mixing_fraction, 1e-4).to_owned(),
            format!("mixing_depth {} vs {}", f(a.mixing_depth), f(b.mixing_depth)),
        ),
        (
            "no numerical fracture",
            "fragments",
            a.fragments as f64,
            b.fragments as f64,
            {
                let fr = |m: &ImpactMetrics| m.fragments > 1 || m.debris_particles > 0;
                match (fr(a), fr(b)) {
                    (true, false) => "yes".into(),
                    (false, false) => "no (neither fractures)".into(),
                    (_, true) => "no (tensor fractures too)".into(),
                }
            },
            format!(
                "debris {} vs {}, undersupported {} vs {}",
                a.debris_particles, b.debris_particles, a.undersupported, b.undersupported
            ),
        ),
        (
            "less clustering",
            "clustering_fraction",
            a.clustering_fraction,
            b.clustering_fraction,
            lower_verdict(a.clustering_fraction, b.clustering_fraction, 1e-5).to_owned(),
            format!("min_spacing {} vs {} dx", f(a.min_spacing), f(b.min_spacing)),
        ),
        (
            "better symmetry",
            "symmetry_rms",
            a.symmetry_rms,
            b.symmetry_rms,
            lower_verdict(a.symmetry_rms, b.symmetry_rms, 1e-6).to_owned(),
            format!(
                "symmetry_max {} vs {} dx{}",
                f(a.symmetry_max),
                f(b.symmetry_max),
                if a.symmetry_max.max(b.symmetry_max) < 1e-6 {
                    " (both at round-off: the scheme keeps mirror symmetry exactly \
                     on a symmetric lattice, so the comparison below is noise)"
                } else {
                    ""
                }
            ),
        ),
        (
            "smoother solution",
            "smoothness",
            a.smoothness,
            b.smoothness,
            lower_verdict(a.smoothness, b.smoothness, 1e-6).to_owned(),
            "pressure noise".to_owned(),
        ),
    ];
    items
        .into_iter()
        .map(|(claim, name, x, y, verdict, extra)| {
            vec![
                format!("800 m/s, tensor: {claim}"),
                format!("`{name}`"),
                f(x),
                f(y),
                verdict,
                format!(
                    "{claim_at}{extra}; tensor lower at {} resolutions",
                    every_dx(name, &lt)
                ),
            ]
        })
        .collect()
}

/// The 200 m/s claim rows, scalar `a` against tensor `b`: similar shape, mixing, symmetry
/// and smoothness (within 10 %).
fn claims_200(a: &ImpactMetrics, b: &ImpactMetrics, claim_at: &str, every_dx: &EveryDx) -> Vec<Vec<String>> {
    let close = |x: f64, y: f64| rel_diff(x, y) <= 0.1;
    [
        "bar_length_um",
        "mushroom_width_um",
        "crater_depth_um",
        "mixing_fraction",
        "symmetry_rms",
        "smoothness",
    ]
    .into_iter()
    .map(|name| {
        let (x, y) = (metric(a, name), metric(b, name));
        let d = rel_diff(x, y);
        let verdict = if d <= 0.1
            || (x.abs().max(y.abs()) < 1e-3 && name.starts_with("mix"))
            || (x.abs().max(y.abs()) < 1e-6 && name.starts_with("sym"))
        {
            "yes"
        } else if d <= 0.25 {
            "inconclusive"
        } else {
            "no"
        };
        vec![
            "200 m/s: similar results".to_owned(),
            format!("`{name}`"),
            fmt_num(x),
            fmt_num(y),
            verdict.to_owned(),
            format!(
                "{claim_at}relative difference {}; within 10 % at {} resolutions",
                fmt_num(d),
                every_dx(name, &close)
            ),
        ]
    })
    .collect()
}

/// The robustness claim row at 800 m/s: which fpm runs (any resolution, material, dimension)
/// completed, scalar against tensor; also the metrics `v800_<smoothing>_runs_failed`.
fn robustness_claim(rep: &mut CheckReport, runs: &[Outcome]) -> Vec<String> {
    let done = |sm: SmoothingKind| -> (usize, usize, Vec<String>) {
        let rs: Vec<&Outcome> = runs
            .iter()
            .filter(|r| r.job.speed.v == 800 && r.job.smoothing == sm && r.job.correction == Correction::Fpm)
            .collect();
        let bad: Vec<String> = rs
            .iter()
            .filter_map(|r| {
                r.error.as_ref().map(|e| {
                    format!(
                        "{} dx={} um: {}",
                        r.job.label(),
                        fmt_num(r.job.dx() * 1e6),
                        e.message
                    )
                })
            })
            .collect();
        (rs.len() - bad.len(), rs.len(), bad)
    };
    let (sa, sn, sbad) = done(SmoothingKind::ConstantScalar);
    let (ta, tn, tbad) = done(SmoothingKind::Tensor);
    let verdict = if sa < sn && ta == tn {
        "yes (scalar runs break down, tensor runs complete)"
    } else if sa == sn && ta == tn {
        "inconclusive (all complete)"
    } else {
        "no (tensor runs fail too)"
    };
    rep.metric("v800_scalar_runs_failed", (sn - sa) as f64);
    rep.metric("v800_tensor_runs_failed", (tn - ta) as f64);
    vec![
        "800 m/s, tensor: no numerical fracture (robustness)".to_owned(),
        "`runs_completed`".to_owned(),
        format!("{sa}/{sn}"),
        format!("{ta}/{tn}"),
        verdict.to_owned(),
        if sbad.is_empty() && tbad.is_empty() {
            "all fpm runs at 800 m/s, every material, resolution and dimension, to 0.05 us; none failed"
                .to_owned()
        } else {
            format!(
                "all fpm runs at 800 m/s, every material, resolution and dimension, to 0.05 us; failed: {}",
                sbad.iter().chain(&tbad).cloned().collect::<Vec<_>>().join("; ")
            )
        },
    ]
}

/// The section "The paper's claims against our numbers" with its summary, and the metrics
/// `claim_<speed>_<metric>` (1 yes, 0 inconclusive, -1 no). Returns the number of rows held.
fn claims_md(md: &mut String, rep: &mut CheckReport, claims: &[Vec<String>]) -> usize {
    md.push_str("## The paper's claims against our numbers\n\n");
    md.push_str(
        "At the paper's figure times, at the finest resolution of the main study (paper-steel, \
         fpm) where both the scalar and the tensor run reached the figure time (a note says so \
         where that is not the finest). \
         \"yes\": tensor lower than 0.8 x scalar (for 200 m/s: within 10 %); \"no (opposite)\": \
         tensor above 1.25 x scalar; otherwise inconclusive. (200 m/s: mixing fractions both \
         below 1e-3 and symmetry both at round-off count as similar.) The last column says at how many \
         resolutions the comparison goes the same way.\n\n",
    );
    md.push_str(&md_table(
        &["claim", "metric", "scalar", "tensor", "supported?", "notes"],
        claims,
    ));
    md.push('\n');
    let held = claims.iter().filter(|c| c[4].starts_with("yes")).count();
    let not_held: Vec<&Vec<String>> = claims.iter().filter(|c| !c[4].starts_with("yes")).collect();
    let _ = writeln!(
        md,
        "**Summary:** {} of {} claim rows supported. Not supported or inconclusive: {}.\n",
        held,
        claims.len(),
        if not_held.is_empty() {
            "none".to_owned()
        } else {
            not_held
                .iter()
                .map(|c| format!("{} [{}: {}]", c[0], c[1], c[4]))
                .collect::<Vec<_>>()
                .join("; ")
        }
    );
    for c in claims {
        rep.metric(
            format!(
                "claim_{}_{}",
                if c[0].starts_with("800") { "v800" } else { "v200" },
                c[1].trim_matches('`')
            ),
            match c[4].as_str() {
                v if v.starts_with("yes") => 1.0,
                "inconclusive" => 0.0,
                _ => -1.0,
            },
        );
    }
    held
}

/// The section "Hourglass control (800 m/s, tensor)": the hourglass run against its reference
/// (table, a sentence on the noise, metrics `v800_tensor_hg_*`) and its figure.
fn hourglass_section(
    md: &mut String,
    rep: &mut CheckReport,
    figures: &mut Vec<(String, String)>,
    runs: &[Outcome],
) {
    let hg = runs.iter().find(|r| r.job.hourglass.is_some());
    let te_hg_ref = hg.and_then(|h| main_at(runs, 800, SmoothingKind::Tensor, h.job.n));
    md.push_str("## Hourglass control (800 m/s, tensor)\n\n");
    let (Some(h), Some(t)) = (hg, te_hg_ref) else {
        md.push_str("(the hourglass run or its reference is missing)\n\n");
        return;
    };
    let fig_t = h.job.speed.fig_t;
    let mut rows = Vec::new();
    for name in [
        "smoothness",
        "mixing_fraction",
        "clustering_fraction",
        "symmetry_rms",
        "crater_depth_um",
        "mushroom_width_um",
    ] {
        let g = |r: &Outcome| {
            r.at(fig_t)
                .map_or("failed".to_owned(), |x| fmt_num(metric(&x.m, name)))
        };
        rows.push(vec![format!("`{name}`"), g(t), g(h)]);
    }
    rows.push(vec![
        "energy_err".into(),
        fmt_num(t.energy_err_max()),
        fmt_num(h.energy_err_max()),
    ]);
    rows.push(vec!["wall s".into(), fmt_num(t.wall), fmt_num(h.wall)]);
    md.push_str(&md_table(
        &[
            "metric",
            "tensor",
            &format!("tensor + hourglass alpha = {HOURGLASS_ALPHA}"),
        ],
        &rows,
    ));
    md.push('\n');
    if let (Some(x), Some(y)) = (t.at(fig_t), h.at(fig_t)) {
        rep.metric("v800_tensor_hg_smoothness", y.m.smoothness);
        rep.metric("v800_tensor_hg_mixing_fraction", y.m.mixing_fraction);
        rep.metric("v800_tensor_hg_energy_err", h.energy_err_max());
        let _ = writeln!(
            md,
            "Pressure noise without hourglass control {} against {} with it (dx = {} um). \
             {}\n",
            fmt_num(x.m.smoothness),
            fmt_num(y.m.smoothness),
            fmt_num(h.job.dx() * 1e6),
            if y.m.smoothness < 0.8 * x.m.smoothness {
                "The control removes a visible share of particle-scale noise: odd-even \
                 content is present without it (see the pressure figure)."
            } else {
                "The control changes the particle-scale pressure noise little: at this \
                 resolution and time, odd-even (hourglass) modes are not what dominates the \
                 noise (see the pressure figure)."
            }
        );
    }
    if let (Some(a), Some(b)) = (t.snapshot.as_ref(), h.snapshot.as_ref()) {
        figures.push(("hourglass_v800".into(), hourglass_figure(a, b, h.job.dx())));
    }
}

/// Pressure and body of the tensor run `a` beside its hourglass-controlled twin `b` (four
/// panels, a shared pressure scale); `dx` in m.
fn hourglass_figure(a: &Snapshot, b: &Snapshot, dx: f64) -> String {
    let lo = a
        .pressure
        .iter()
        .chain(&b.pressure)
        .copied()
        .fold(f64::INFINITY, f64::min);
    let hi = a
        .pressure
        .iter()
        .chain(&b.pressure)
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let rad = marker_radius(800, dx * 1e6, 560, 520);
    let mode = ColourMode::Continuous { min: lo, max: hi };
    let ti = format!("800 m/s, t = {} us, pressure (GPa)", fmt_num(a.t * 1e6));
    let pa = particles_fig_coarse(&ti, a, &a.pressure, mode, rad);
    let pb = particles_fig_coarse(&ti, b, &b.pressure, mode, rad);
    let tb = format!(
        "800 m/s, t = {} us, body (0 = bar, 1 = substrate)",
        fmt_num(a.t * 1e6)
    );
    let ea = particles_fig_coarse(&tb, a, &a.body, ColourMode::Categorical, rad);
    let eb = particles_fig_coarse(&tb, b, &b.body, ColourMode::Categorical, rad);
    plot::panels(
        &format!(
            "800 m/s tensor: without (left) and with (right) hourglass control, alpha = {HOURGLASS_ALPHA}"
        ),
        &[
            (&pa, "tensor, pressure"),
            (&pb, "tensor + hourglass, pressure"),
            (&ea, "tensor, body"),
            (&eb, "tensor + hourglass, body"),
        ],
        2,
    )
}

/// The figure `baseline_none_v800`: body of the plain-SPH (`none`) runs at 800 m/s in 2D,
/// scalar beside tensor; `None` unless both have a snapshot.
fn baseline_figure(runs: &[Outcome]) -> Option<(String, String)> {
    let none_at = |sm: SmoothingKind| {
        runs.iter().find(|r| {
            r.job.dim == 2
                && r.job.speed.v == 800
                && r.job.correction == Correction::None
                && r.job.smoothing == sm
        })
    };
    let none_sc = none_at(SmoothingKind::ConstantScalar);
    let none_te = none_at(SmoothingKind::Tensor);
    let a = none_sc.and_then(|r| r.snapshot.as_ref())?;
    let b = none_te.and_then(|r| r.snapshot.as_ref())?;
    let n = none_sc.map_or(1, |r| r.job.n);
    let rad = marker_radius(800, 76.0 / n as f64, 560, 520);
    let ti = format!("800 m/s, t = {} us, body", fmt_num(a.t * 1e6));
    let pa = particles_fig(&ti, a, &a.body, ColourMode::Categorical, (560, 520), rad);
    let pb = particles_fig(&ti, b, &b.body, ColourMode::Categorical, (560, 520), rad);
    Some((
        "baseline_none_v800".into(),
        plot::side_by_side(
            &pa,
            &pb,
            "plain SPH (none), scalar h",
            "plain SPH (none), tensor h",
        ),
    ))
}

/// The section on the 2D variant runs (other materials, plain SPH, hourglass control): shape
/// and particle-scale metrics at the figure time.
fn other_materials_md(md: &mut String, runs: &[Outcome]) {
    md.push_str("## Printed yield (1.2 MPa) and Mie-Grueneisen steel (Y0 = 0.34 GPa)\n\n");
    let mut rows = Vec::new();
    for r in runs
        .iter()
        .filter(|r| r.job.dim == 2 && (r.job.preset != "paper-steel" || r.job.correction != Correction::Fpm))
    {
        let x = r.at(r.job.speed.fig_t);
        let g = |name: &str| x.map_or("failed".to_owned(), |x| fmt_num(metric(&x.m, name)));
        rows.push(vec![
            format!("{} m/s", r.job.speed.v),
            r.job.variant(),
            fmt_num(r.job.dx() * 1e6),
            g("bar_length_um"),
            g("mushroom_width_um"),
            g("crater_depth_um"),
            g("mixing_fraction"),
            g("fragments"),
            g("clustering_fraction"),
            g("symmetry_rms"),
            g("smoothness"),
            x.map_or("failed".to_owned(), |x| fmt_num(x.eps_p_max)),
            match &r.error {
                None => "ok".into(),
                Some(e) => format!("failed: {}", e.message),
            },
        ]);
    }
    md.push_str(&md_table(
        &[
            "speed",
            "variant",
            "dx um",
            "bar length um",
            "mushroom um",
            "crater um",
            "mixing",
            "fragments",
            "clustering",
            "symmetry rms",
            "smoothness",
            "eps_p max",
            "status",
        ],
        &rows,
    ));
    md.push('\n');
}

/// The "Figures" section (one image link each) and the figures themselves as plots.
fn figures_md(md: &mut String, rep: &mut CheckReport, figures: Vec<(String, String)>) {
    md.push_str("## Figures\n\n");
    for (name, _) in &figures {
        let _ = writeln!(md, "![{name}]({name}.svg)\n");
    }
    for (name, svg) in figures {
        rep.plot(name, svg);
    }
}

/// One series per (dimension, speed, smoothing) of the main study, points `(x(r), f(r))`;
/// empty 3D series are left out.
fn series_by(
    speeds: &[Speed],
    runs: &[Outcome],
    x: &dyn Fn(&Outcome) -> f64,
    f: &dyn Fn(&Outcome) -> Option<f64>,
) -> Vec<Series> {
    let mut out = Vec::new();
    for dim in [2, 3] {
        for s in speeds {
            for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
                let pts: Vec<(f64, f64)> = runs
                    .iter()
                    .filter(|r| {
                        r.job.dim == dim && r.job.speed.v == s.v && r.job.smoothing == sm && r.job.is_main()
                    })
                    .filter_map(|r| f(r).map(|y| (x(r), y)))
                    .collect();
                if pts.is_empty() && dim == 3 {
                    continue;
                }
                let label = if sm == SmoothingKind::Tensor {
                    "tensor"
                } else {
                    "scalar"
                };
                out.push(Series::new(format!("{} m/s {dim}D {label}", s.v), pts));
            }
        }
    }
    out
}

/// The plots against resolution (`<metric>_vs_dx`, `wall_vs_dx`, `energy_err_vs_dx`) and
/// against run time (`<metric>_vs_wall`) of the main study.
fn resolution_plots(rep: &mut CheckReport, speeds: &[Speed], runs: &[Outcome]) -> Result<(), CheckError> {
    let main_series =
        |f: &dyn Fn(&Outcome) -> Option<f64>| series_by(speeds, runs, &|r: &Outcome| r.job.dx() * 1e6, f);
    let wall_series =
        |f: &dyn Fn(&Outcome) -> Option<f64>| series_by(speeds, runs, &|r: &Outcome| r.wall.max(1e-3), f);
    for (name, g) in METRICS {
        let series = main_series(&|r: &Outcome| r.at(r.job.speed.fig_t).map(|x| g(&x.m)));
        let svg = plot::linear(
            &format!("{name} at the figure time against resolution"),
            "dx (um)",
            name,
            &series,
        )?;
        rep.plot(format!("{name}_vs_dx"), svg);
    }
    // Against run time: the shape metrics and the particle-scale ones that the paper's claims
    // rest on (a completed run only: a failed run's wall time is not that of the whole run).
    for name in [
        "crater_depth_um",
        "bar_length_um",
        "mushroom_width_um",
        "mixing_fraction",
        "smoothness",
    ] {
        let series = wall_series(&|r: &Outcome| {
            if r.error.is_some() {
                return None;
            }
            r.at(r.job.speed.fig_t).map(|x| metric(&x.m, name))
        });
        let svg = plot::linear(
            &format!("{name} at the figure time against run time"),
            "wall time (s)",
            name,
            &series,
        )?;
        rep.plot(format!("{name}_vs_wall"), svg);
    }
    let series = main_series(&|r: &Outcome| r.error.is_none().then_some(r.wall));
    rep.plot(
        "wall_vs_dx",
        plot::loglog("run time against resolution", "dx (um)", "wall time (s)", &series)?,
    );
    let series = main_series(&|r: &Outcome| (!r.samples.is_empty()).then(|| r.energy_err_max().max(1e-18)));
    rep.plot(
        "energy_err_vs_dx",
        plot::loglog(
            "energy-budget error against resolution",
            "dx (um)",
            "|E - E0| / KE0",
            &series,
        )?,
    );
    Ok(())
}

/// The pass criterion ([`pass_policy`]), the metric `figures_written`, the verdict line and, below the full tier, the
/// smoke-test mark. `claims` = (held, of); `crit`: the convergence criteria.
pub(super) fn pass_and_verdict(
    rep: &mut CheckReport,
    tier: Tier,
    runs: &[Outcome],
    tally: &Tally,
    (held, claims): (usize, usize),
    crit: &[crate::study::Criterion],
) {
    // Below the full tier there are no required criteria (`all_required_met` would be false);
    // at the full tier a plan without a two-level ladder has nothing to judge and fails.
    let unconverged = crate::study::unmet_required(crit);
    let has_required = crit.iter().any(|c| c.weight == crate::study::Weight::Required);
    let converged = unconverged.is_empty() && (tier != Tier::Full || has_required);
    let (above, unmeasured): (Vec<&crate::study::Criterion>, Vec<&crate::study::Criterion>) = crit
        .iter()
        .filter(|c| unconverged.contains(&c.name))
        .partition(|c| c.value.is_some_and(f64::is_finite));
    let names =
        |v: &[&crate::study::Criterion]| v.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ");
    let figures_ok = ["fig3_v800", "fig2_v200"]
        .iter()
        .all(|f| rep.plots.iter().any(|p| p.name == *f));
    let pass = pass_policy(
        runs.len(),
        tally.method_failed.len(),
        tally.e_bad.len(),
        figures_ok,
        converged,
    );
    rep.metric("figures_written", if figures_ok { 1.0 } else { 0.0 });
    let base = format!(
        "tensor/fpm runs failed: {}/{}; baseline (scalar / none) runs failed: {}/{}{}; energy \
         error max {} (bound {ENERGY_TOL:e}); figures {}; paper claims supported: {}/{}",
        tally.method_failed.len(),
        count_role(runs, true),
        tally.baseline_failed.len(),
        count_role(runs, false),
        if tally.baseline_failed.is_empty() {
            String::new()
        } else {
            format!(" ({})", run_list(&tally.baseline_failed))
        },
        fmt_num(tally.e_max),
        if figures_ok { "written" } else { "missing" },
        held,
        claims
    );
    let tensor_change = crit
        .iter()
        .filter(|c| c.name.contains("_tensor_"))
        .filter_map(|c| c.value)
        .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))));
    let base = match tensor_change {
        Some(v) => format!(
            "{base}; tensor geometry largest last-refinement change {} % (bound {} %, {})",
            fmt_num(100.0 * v),
            100.0 * convergence::CONV_TOL,
            if tier == Tier::Full {
                "required"
            } else {
                "not judged at this tier"
            }
        ),
        None => base,
    };
    let verdict = if !tally.method_failed.is_empty() {
        format!(
            "FAIL: tensor/fpm run(s) failed ({}); {base}",
            run_list(&tally.method_failed)
        )
    } else if !tally.e_bad.is_empty() {
        format!(
            "FAIL: energy error above the bound in {} run(s); {base}",
            tally.e_bad.len()
        )
    } else if !converged {
        let mut why = Vec::new();
        if !above.is_empty() {
            why.push(format!(
                "{} above {} %",
                names(&above),
                100.0 * convergence::CONV_TOL
            ));
        }
        if !unmeasured.is_empty() {
            why.push(format!(
                "{} not measured (a level missing or failed)",
                names(&unmeasured)
            ));
        }
        if !has_required {
            why.push("no resolution ladder to judge".into());
        }
        format!("FAIL: tensor geometry not converged ({}); {base}", why.join("; "))
    } else {
        base
    };
    rep.verdict(pass, verdict);
    if tier != Tier::Full {
        // Below the full tier the verdict rests on completion and the energy budget only; the
        // geometry is too coarse to judge, so its convergence criteria are findings.
        rep.smoke_test();
    }
}
