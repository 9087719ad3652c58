//! The 3D part of the report: setup, the scalar/tensor pair per speed, the 800 m/s claims in
//! 3D, the substrate-width study at 200 m/s, headline metrics and mid-plane-slice figures.

use super::*;

/// The 3D part of the report: setup, the scalar/tensor pair at the finest 3D resolution per
/// speed (with the baseline or the width-study run beside it), the 800 m/s claims in 3D, the
/// substrate-width study at 200 m/s, headline metrics `v<speed>_3d_<smoothing>_<metric>`, and
/// mid-plane-slice figures.
pub(super) fn three_d_section(
    md: &mut String,
    rep: &mut CheckReport,
    figures: &mut Vec<(String, String)>,
    plan: &Plan,
    runs: &[Outcome],
) {
    md.push_str("## 3D: cylinder on a square plate\n\n");
    if plan.n3d800.is_empty() && plan.n3d200.is_empty() {
        md.push_str("(no 3D runs at this tier)\n\n");
        return;
    }
    md.push_str(&setup_text(plan));
    let mut out = Out { md, rep, figures };
    for s in [speed_800(), speed_200()] {
        speed_section(&mut out, plan, runs, &s);
    }
}

/// Where the 3D section writes: the report's text, its metrics and its figures.
struct Out<'a> {
    md: &'a mut String,
    rep: &'a mut CheckReport,
    figures: &'a mut Vec<(String, String)>,
}

/// The 3D setup: geometry, resolutions, the mid-plane slice and why the plates are this wide.
fn setup_text(plan: &Plan) -> String {
    let mut md = String::new();
    let (hw8, hw2) = (HALF_WIDTH_3D_800, HALF_WIDTH_3D_200);
    let _ = writeln!(
        md,
        "A steel cylinder (radius 38 um, length 190 um, axis z) on a free-standing square plate \
         64 um thick (round(64 um / dx) rows), half-width {} mm at 800 m/s and {} mm at 200 m/s \
         (the lattice rounds it up to whole columns), paper-steel, fpm, the same viscosity and \
         CFL as in 2D; cases `cases/cylinder-impact-<speed>-3d-<smoothing>.toml` (the 200 m/s \
         files carry a ±2.4 mm plate, which this check narrows). Resolutions: 800 m/s N = {:?}, \
         200 m/s N = {:?} (dx = 76 um / N); plain SPH (`none`, scalar h) at 800 m/s and the \
         width study at 200 m/s at the coarsest. Figures are the mid-plane slice: the particles \
         that started in the lattice layer nearest to y = 0 (a material slice, y_0 = 0 for odd \
         N, dx/2 for even N), drawn at their current (x, z).\n\n\
         **Substrate width.** 800 m/s: the longitudinal wave (c_L = {C_L} m/s) leaving the \
         impact zone at 38 um covers {} um by the figure time 0.03 us, so it has not reached \
         the edges ({} um < {} um); reflected and back it returns to the crater after \
         2 (W/2 - 38 um) / c_L = {} us, later than the last output 0.05 us. 200 m/s: by 0.55 us \
         the wave covers {} mm, and the round-trip bound (±2.4 mm, 400 000 particles at \
         dx = 15.2 um) is affordable only at the coarsest 3D resolution. Check `impact_width` \
         ran that edge-free plate and narrower ones at dx = 15.2 um: from ±{} mm on, every \
         plate is within 1 % of it in crater depth, bar length and mushroom width at every \
         output, both smoothings, and ±{} mm is not (that report gives the numbers). So the 200 m/s \
         plate is ±{} mm; the width study below repeats that comparison inside this check (the \
         tensor case also on the ±{} mm plate).\n",
        fmt_num(hw8 * 1e3),
        fmt_num(hw2 * 1e3),
        plan.n3d800,
        plan.n3d200,
        fmt_num(C_L * 0.03e-6 * 1e6),
        fmt_num((BAR_RADIUS + C_L * 0.03e-6) * 1e6),
        fmt_num(hw8 * 1e6),
        fmt_num(2.0 * (hw8 - BAR_RADIUS) / C_L * 1e6),
        fmt_num(C_L * 0.55e-6 * 1e3),
        fmt_num(hw2 * 1e3),
        fmt_num(HALF_WIDTH_3D_NARROW * 1e3),
        fmt_num(hw2 * 1e3),
        fmt_num(HALF_WIDTH_3D_NARROW * 1e3),
    );
    md
}

/// The 3D run of `runs` at speed `v` and resolution `n` whose job satisfies `f`.
fn find<'a>(runs: &'a [Outcome], v: u32, n: usize, f: &dyn Fn(&Job) -> bool) -> Option<&'a Outcome> {
    runs.iter()
        .find(|r| r.job.dim == 3 && r.job.speed.v == v && r.job.n == n && f(&r.job))
}

/// One speed's 3D subsection: metrics table, headline metrics, claims or width study, figure.
fn speed_section(out: &mut Out, plan: &Plan, runs: &[Outcome], s: &Speed) {
    let Some(&finest) = plan.n3d(s.v).iter().max() else {
        return;
    };
    let coarse = plan.n3d(s.v).first().copied().unwrap_or(finest);
    let sc = find(runs, s.v, finest, &|j| {
        j.is_main() && j.smoothing == SmoothingKind::ConstantScalar
    });
    let te = find(runs, s.v, finest, &|j| {
        j.is_main() && j.smoothing == SmoothingKind::Tensor
    });
    let extra = find(runs, s.v, coarse, &|j| !j.is_main());
    let mut cols: Vec<&Outcome> = [sc, te].into_iter().flatten().collect();
    let extra_n = extra.map(|r| r.job.n);
    if let Some(x) = extra {
        cols.push(x);
    }
    let dx_um = 76.0 / finest as f64;
    let _ = writeln!(
        out.md,
        "### 3D, {} m/s at t = {} us, dx = {} um{}\n",
        s.v,
        fmt_num(s.fig_t * 1e6),
        fmt_num(dx_um),
        match extra_n {
            Some(n) if n != finest => format!(" (last column: dx = {} um)", fmt_num(76.0 / n as f64)),
            _ => String::new(),
        }
    );
    out.md.push_str(&md_table_of(s, &cols));
    out.md.push('\n');
    headline_metrics(out.rep, s, sc, te);
    // The 800 m/s claims in 3D (same verdict rule as in 2D).
    if let (800, Some(a), Some(b)) = (
        s.v,
        sc.and_then(|r| r.at(s.fig_t)),
        te.and_then(|r| r.at(s.fig_t)),
    ) {
        claims_table(out.md, &a.m, &b.m);
    }
    // Width study (200 m/s): the tensor run on the narrow plate against the same run on the
    // standard plate, at every output time.
    if s.v == 200 {
        let wide = find(runs, s.v, coarse, &|j| {
            j.is_main() && j.smoothing == SmoothingKind::Tensor
        });
        if let (Some(w), Some(nr)) = (wide, extra) {
            width_study(out, s, w, nr);
        }
    }
    slice_figure(out.figures, s, dx_um, (sc, te));
}

/// The metrics table of one speed: every impact metric, energy error and cost per column run.
fn md_table_of(s: &Speed, cols: &[&Outcome]) -> String {
    let cell = |r: &Outcome, f: &dyn Fn(&Sample) -> f64| -> String {
        match (r.at(s.fig_t), &r.error) {
            (Some(x), _) => fmt_num(f(x)),
            (None, Some(_)) => "failed".into(),
            (None, None) => "missing".into(),
        }
    };
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (name, g) in METRICS {
        let mut row = vec![format!("`{name}`")];
        row.extend(cols.iter().map(|r| cell(r, &|x: &Sample| g(&x.m))));
        rows.push(row);
    }
    let mut row = vec!["`energy_err` (max)".to_owned()];
    row.extend(cols.iter().map(|r| {
        if r.samples.is_empty() {
            "failed".to_owned()
        } else {
            fmt_num(r.energy_err_max())
        }
    }));
    rows.push(row);
    let mut row = vec!["particles / steps / wall s / status".to_owned()];
    row.extend(cols.iter().map(|r| {
        format!(
            "{} / {} / {} / {}",
            r.particles,
            r.steps,
            fmt_num(r.wall),
            r.error
                .as_ref()
                .map_or("ok".to_owned(), |e| format!("failed: {}", e.message))
        )
    }));
    rows.push(row);
    let mut header = vec!["metric".to_owned()];
    header.extend(cols.iter().map(|r| r.job.variant()));
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    md_table(&hdr, &rows)
}

/// The headline metrics `v<speed>_3d_<smoothing>_<metric>` of the scalar and tensor runs.
fn headline_metrics(rep: &mut CheckReport, s: &Speed, sc: Option<&Outcome>, te: Option<&Outcome>) {
    for (label, r) in [("scalar", sc), ("tensor", te)] {
        let Some(r) = r else { continue };
        if let Some(x) = r.at(s.fig_t) {
            for (name, g) in METRICS {
                rep.metric(format!("{}_3d_{label}_{name}", s.key()), g(&x.m));
            }
        }
        if !r.samples.is_empty() {
            rep.metric(format!("{}_3d_{label}_energy_err", s.key()), r.energy_err_max());
        }
        rep.metric(format!("{}_3d_{label}_wall_seconds", s.key()), r.wall);
    }
}

/// The paper's 800 m/s claims in 3D: scalar `a` against tensor `b`.
fn claims_table(md: &mut String, a: &ImpactMetrics, b: &ImpactMetrics) {
    let fr = |m: &ImpactMetrics| m.fragments > 1 || m.debris_particles > 0;
    let rows: Vec<Vec<String>> = vec![
        vec![
            "less mixing".into(),
            "`mixing_fraction`".into(),
            fmt_num(a.mixing_fraction),
            fmt_num(b.mixing_fraction),
            lower_verdict(a.mixing_fraction, b.mixing_fraction, 1e-4).into(),
        ],
        vec![
            "no numerical fracture".into(),
            "`fragments`".into(),
            a.fragments.to_string(),
            b.fragments.to_string(),
            match (fr(a), fr(b)) {
                (true, false) => "yes",
                (false, false) => "no (neither fractures)",
                (_, true) => "no (tensor fractures too)",
            }
            .into(),
        ],
        vec![
            "less clustering".into(),
            "`clustering_fraction`".into(),
            fmt_num(a.clustering_fraction),
            fmt_num(b.clustering_fraction),
            lower_verdict(a.clustering_fraction, b.clustering_fraction, 1e-5).into(),
        ],
        vec![
            "better symmetry".into(),
            "`symmetry_rms`".into(),
            fmt_num(a.symmetry_rms),
            fmt_num(b.symmetry_rms),
            lower_verdict(a.symmetry_rms, b.symmetry_rms, 1e-6).into(),
        ],
        vec![
            "smoother solution".into(),
            "`smoothness`".into(),
            fmt_num(a.smoothness),
            fmt_num(b.smoothness),
            lower_verdict(a.smoothness, b.smoothness, 1e-6).into(),
        ],
    ];
    md.push_str(
        "The paper's 800 m/s claims in 3D at this resolution (same rule as the 2D claims table):\n\n",
    );
    md.push_str(&md_table(
        &[
            "claim (tensor vs scalar)",
            "metric",
            "scalar",
            "tensor",
            "supported?",
        ],
        &rows,
    ));
    md.push('\n');
}

/// The 200 m/s width study: the tensor run on the standard plate `w` against the narrow `nr`.
fn width_study(out: &mut Out, s: &Speed, w: &Outcome, nr: &Outcome) {
    let _ = writeln!(
        out.md,
        "**Width study** (200 m/s, tensor, dx = {} um): crater depth on plates of \
         half-width {} mm and {} mm at every output.\n",
        fmt_num(w.job.dx() * 1e6),
        fmt_num(HALF_WIDTH_3D_200 * 1e3),
        fmt_num(HALF_WIDTH_3D_NARROW * 1e3)
    );
    let mut rows = Vec::new();
    let mut worst: f64 = 0.0;
    for x in w.samples.iter().filter(|x| x.t > 0.0) {
        let y = nr.at(x.t);
        let d = y.map(|y| rel_diff(x.m.crater_depth, y.m.crater_depth));
        if let Some(d) = d {
            worst = worst.max(d);
        }
        rows.push(vec![
            fmt_num(x.t * 1e6),
            fmt_num(x.m.crater_depth * 1e6),
            y.map_or("failed".into(), |y| fmt_num(y.m.crater_depth * 1e6)),
            d.map_or("failed".into(), fmt_num),
            fmt_num(x.m.mushroom_width * 1e6),
            y.map_or("failed".into(), |y| fmt_num(y.m.mushroom_width * 1e6)),
        ]);
    }
    out.md.push_str(&md_table(
        &[
            "t us",
            &format!("crater um, hw {} mm", fmt_num(HALF_WIDTH_3D_200 * 1e3)),
            &format!("crater um, hw {} mm", fmt_num(HALF_WIDTH_3D_NARROW * 1e3)),
            "relative difference",
            &format!("mushroom um, hw {} mm", fmt_num(HALF_WIDTH_3D_200 * 1e3)),
            &format!("mushroom um, hw {} mm", fmt_num(HALF_WIDTH_3D_NARROW * 1e3)),
        ],
        &rows,
    ));
    let at_fig = match (w.at(s.fig_t), nr.at(s.fig_t)) {
        (Some(a), Some(b)) => Some(rel_diff(a.m.crater_depth, b.m.crater_depth)),
        _ => None,
    };
    if let Some(d) = at_fig {
        out.rep.metric("v200_3d_width_crater_rel_diff", d);
    }
    out.rep.metric("v200_3d_width_crater_rel_diff_max", worst);
    let _ = writeln!(
        out.md,
        "\nLargest relative difference of the crater depth between the two widths: \
         {} ({} at the figure time). {}\n",
        fmt_num(worst),
        at_fig.map_or("failed".to_owned(), fmt_num),
        if worst <= 0.05 {
            "Halving the plate changes the crater by at most 5 % at every output."
        } else {
            "Halving the plate changes the crater by more than 5 % at some output: \
             the narrow plate's edges act on the crater at 200 m/s (check \
             `impact_width` measures the standard plate against an edge-free one)."
        }
    );
}

/// The mid-plane-slice figure of one speed, scalar beside tensor.
fn slice_figure(
    figures: &mut Vec<(String, String)>,
    s: &Speed,
    dx_um: f64,
    pair: (Option<&Outcome>, Option<&Outcome>),
) {
    let fig = if s.v == 800 { "fig3" } else { "fig2" };
    if let Some(svg) = pair_figure(
        &format!(
            "3D mid-plane slice, {} m/s, t = {} us, dx = {} um: scalar (I) left, tensor (II) right",
            s.v,
            fmt_num(s.fig_t * 1e6),
            fmt_num(dx_um)
        ),
        s,
        dx_um,
        pair,
        ("I: constant scalar h", "II: tensor h"),
    ) {
        figures.push((format!("{fig}_{}_3d", s.key()), svg));
    }
}
