//! The report of check `consistency`: metrics and verdict, the comparison with METHOD.md
//! §15.1's expectations, one function per section of `report.md`, the table and the plots.

use super::*;

/// One comparison of the measured behaviour with METHOD.md §15.1.
struct Expectation {
    what: String,
    expected: String,
    measured: String,
    /// `yes`, `no`, or a qualified answer.
    agrees: String,
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.to_owned()
}

/// Agreement with "linear fields to <= 2e-13 everywhere", saying where and why not.
fn round_off_verdict(study: &Study, v: Correction, worst: f64) -> String {
    const LIMIT: f64 = 2e-13;
    if worst <= LIMIT {
        return "yes".to_owned();
    }
    let (units, above) = study.linear_round_off(v, LIMIT);
    let list: Vec<String> = above
        .iter()
        .map(|(d, n, u)| format!("{d}D n = {n} (round-off unit {})", fmt_num(*u)))
        .collect();
    format!(
        "no: above 2e-13 at {}; at most {} round-off units eps max|f| / (h max|grad f|) over \
         all runs, i.e. round-off growing like 1/h, not a consistency error",
        list.join(", "),
        fmt_num(units)
    )
}

/// The largest linear-field errors the verdict and the expectations use.
struct LinearMaxima {
    fpm_lin_grad: f64,
    fpm_lin_val: f64,
    go_lin_grad: f64,
    /// `none`, gradient Linf on the boundary particles.
    none_lin_surf: f64,
    /// `none`, gradient Linf on the interior particles.
    none_lin_int: f64,
}

/// Observed smooth-field orders (finest pair, 2D) by (variant name, "interior" / "boundary"
/// (regular lattice) / "jittered" (jittered0.15 interior)).
type Orders = BTreeMap<(&'static str, &'static str), Option<f64>>;

/// The order of `orders` at (variant name, class), formatted.
fn order_text(orders: &Orders, v: &str, c: &str) -> String {
    opt_num(orders[&(v, c)])
}

/// `plan`'s resolutions of dimension `d`, "/"-separated.
fn res_text(plan: &Plan, d: usize) -> String {
    plan.res[d - 1]
        .iter()
        .map(|n| n.to_string())
        .collect::<Vec<_>>()
        .join("/")
}

/// The report: metrics and verdict, the Markdown sections in order, the table, the plots.
pub(super) fn build_report(tier: Tier, plan: &Plan, study: &Study) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("consistency", tier);
    let lin = linear_metrics(&mut rep, study);
    let orders = order_metrics(&mut rep, study);
    verdict(&mut rep, study, &lin, &orders);

    let mut md = String::new();
    method_md(&mut md, tier, plan);
    let ex = expectations(study, plan, &lin, &orders);
    expectations_md(&mut md, plan, &ex);
    linear_resolution_md(&mut md, study, plan);
    finest_tables_md(&mut md, study);
    timing_md(&mut md, study, plan);
    rep.md(md);

    rep.table(results_table(study));
    plots(&mut rep, study)?;
    Ok(rep)
}

/// The linear-field metrics: largest gradient and value errors per variant (fpm, gradient-only)
/// and of `none` on the surface and in the interior.
fn linear_metrics(rep: &mut CheckReport, study: &Study) -> LinearMaxima {
    let fpm_lin_grad = study.max_over(Correction::Fpm, Field::Linear, |_| true, |s| s.grad_linf);
    let fpm_lin_val = study.max_over(Correction::Fpm, Field::Linear, |_| true, |s| s.value_linf);
    rep.metric("fpm_linear_grad_err_max", fpm_lin_grad);
    rep.metric("fpm_linear_value_err_max", fpm_lin_val);
    rep.metric(
        "fpm_linear_grad_err_max_round_off_units",
        study.linear_round_off(Correction::Fpm, f64::INFINITY).0,
    );
    let go_lin_grad = study.max_over(Correction::GradientOnly, Field::Linear, |_| true, |s| s.grad_linf);
    rep.metric("gradient_only_linear_grad_err_max", go_lin_grad);
    rep.metric(
        "gradient_only_linear_value_err_max",
        study.max_over(
            Correction::GradientOnly,
            Field::Linear,
            |_| true,
            |s| s.value_linf,
        ),
    );
    let none_lin_surf = study.max_over(
        Correction::None,
        Field::Linear,
        |c| c == Class::Boundary,
        |s| s.grad_linf,
    );
    rep.metric("none_linear_grad_err_max_surface", none_lin_surf);
    let none_lin_int = study.max_over(
        Correction::None,
        Field::Linear,
        |c| c == Class::Interior,
        |s| s.grad_linf,
    );
    rep.metric("none_linear_grad_err_max_interior", none_lin_int);
    LinearMaxima {
        fpm_lin_grad,
        fpm_lin_val,
        go_lin_grad,
        none_lin_surf,
        none_lin_int,
    }
}

/// The smooth-field metrics per variant (2D orders and errors at the finest resolution,
/// fallbacks); returns the orders.
fn order_metrics(rep: &mut CheckReport, study: &Study) -> Orders {
    let lat = Distribution::Lattice.name();
    let jit15 = Distribution::Jittered(0.15).name();
    let mut orders: Orders = BTreeMap::new();
    for v in Correction::ALL {
        let p = metric_prefix(v);
        let oi = study.finest_order(2, &lat, v, Field::Smooth, Class::Interior);
        let ob = study.finest_order(2, &lat, v, Field::Smooth, Class::Boundary);
        let oj = study.finest_order(2, &jit15, v, Field::Smooth, Class::Interior);
        orders.insert((v.name(), "interior"), oi);
        orders.insert((v.name(), "boundary"), ob);
        orders.insert((v.name(), "jittered"), oj);
        if let Some(o) = oi {
            rep.metric(format!("{p}_smooth_order_interior"), o);
        }
        if let Some(o) = ob {
            rep.metric(format!("{p}_smooth_order_surface"), o);
        }
        if let Some(o) = oj {
            rep.metric(format!("{p}_smooth_order_jittered0.15_interior"), o);
        }
        if let Some(s) = study.finest(2, &lat, v, Field::Smooth, Class::Interior) {
            rep.metric(format!("{p}_smooth_grad_err_interior"), s.grad_l2);
        }
        if let Some(s) = study.finest(2, &lat, v, Field::Smooth, Class::Boundary) {
            rep.metric(format!("{p}_smooth_grad_err_surface"), s.grad_l2);
        }
        rep.metric(format!("fallbacks_{p}"), study.fallbacks(v) as f64);
    }
    orders
}

/// The verdict: fpm exact on linear fields, second order in the 2D lattice interior, no
/// fallbacks; the line gives the orders of every variant.
fn verdict(rep: &mut CheckReport, study: &Study, lin: &LinearMaxima, orders: &Orders) {
    let (fpm_lin_grad, fpm_lin_val) = (lin.fpm_lin_grad, lin.fpm_lin_val);
    let fallbacks_total: usize = Correction::ALL.iter().map(|&v| study.fallbacks(v)).sum();
    let fpm_oi = orders[&("fpm", "interior")];
    let pass = fpm_lin_grad <= LINEAR_TOL
        && fpm_lin_val <= LINEAR_TOL
        && fpm_oi.is_some_and(|o| o >= MIN_INTERIOR_ORDER)
        && fallbacks_total == 0;
    let o = |v: &str, c: &str| order_text(orders, v, c);
    rep.verdict(
        pass,
        format!(
            "fpm linear errors: gradient {} value {} (tolerance {}); 2D lattice smooth-field \
             gradient order interior fpm {} / gradient-only {} / none {}, boundary fpm {} / \
             gradient-only {} / none {}; {} fallbacks",
            fmt_num(fpm_lin_grad),
            fmt_num(fpm_lin_val),
            fmt_num(LINEAR_TOL),
            o("fpm", "interior"),
            o("gradient-only", "interior"),
            o("none", "interior"),
            o("fpm", "boundary"),
            o("gradient-only", "boundary"),
            o("none", "boundary"),
            fallbacks_total
        ),
    );
}

/// The "Method" section: particle sets, classes, resolutions, variants, fields, errors, pass.
fn method_md(md: &mut String, tier: Tier, plan: &Plan) {
    let _ = writeln!(md, "## Method\n");
    let _ = writeln!(
        md,
        "Particle sets (`sph_core::testsets::box_set`): `n^D` particles at the cell centres of \
         `[0, 1]^D`, `dx = 1/n`, volume `dx^D`, cubic-spline kernel with `h = {ETA} dx` (support \
         `2h`), open domain (no ghosts, so the box faces are free surfaces). Distributions: \
         `lattice` (regular), `jittered0.15` and `jittered0.3` (each coordinate moved uniformly \
         by up to ±0.15 dx / ±0.3 dx, fixed seeds), `anisotropic` (regular lattice, each \
         particle with a random symmetric volume-preserving smoothing tensor, principal \
         lengths about h/1.4 to 1.4 h; left out in 1D, where it is the lattice). Particle \
         classes ([`PointClass`], by the particle's own support radius and its unjittered \
         position): `interior` (no face within the support), `surface` (one face; in 1D an end), \
         `corner` (two or more faces), `boundary` = surface ∪ corner, `all`. The free-surface \
         and corner sets of the study are these classes of the box sets."
    );
    let _ = writeln!(
        md,
        "\nResolutions (particles per side) at tier `{tier}`: 1D {}, 2D {}, 3D {}. Variants: \
         `fpm` ((D+1)x(D+1) consistency-restoring correction), `gradient-only` (D x D \
         Randles-Libersky / Bonet-Lok matrix on differences, Shepard values), `none` (plain SPH \
         gradient of differences, plain SPH sum for values), default fallback threshold \
         `rcond < 1e-4`.",
        res_text(plan, 1),
        res_text(plan, 2),
        res_text(plan, 3)
    );
    let _ = writeln!(
        md,
        "\nFields: linear `f = 0.5 + x - 0.5 y + 0.25 z` (truncated to the dimension); smooth \
         `f_D = sin(2 x_1) prod_(k>=2) cos(x_k) + sum_(k>=2) x_(k-1) x_k`, i.e. 1D `sin 2x`, 2D \
         `sin 2x cos y + x y` (METHOD.md §15.1), 3D `sin 2x cos y cos z + x y + y z` (so that each \
         restricts to the lower-dimensional one on `z = 0`, `y = 0`)."
    );
    let _ = writeln!(
        md,
        "\nErrors, per particle `i` of a set `S`: value `e_i = |f~_i - f(x_i)| / max_(j in S) \
         |f(x_j)|`, gradient `e_i = |grad~f_i - grad f(x_i)|_2 / max_(j in S) |grad f(x_j)|_2` \
         (Euclidean norm of the vector error, relative to the largest exact gradient on the \
         set). Per class: `L2 = sqrt(mean over the class of e_i^2)` (rms), `Linf = max over the \
         class`. Observed order between successive resolutions: `p = ln(E_coarse/E_fine) / \
         ln(dx_coarse/dx_fine)` of the gradient L2 error (`grad_order`; `grad_order_linf` of \
         the Linf error); not computed (`round-off`) when either error is below {}. Headline \
         orders are those between the two finest resolutions. Wall seconds: neighbour search + \
         operator build + interpolation and gradient of the field, the minimum over repeated \
         runs (repeated until {} s were spent, at most 20 times; `timing_reps` in the CSV), one \
         run after the other, each parallel inside on the rayon pool; other processes on the \
         machine disturb them.",
        fmt_num(ROUND_OFF),
        fmt_num(plan.min_time)
    );
    let _ = writeln!(
        md,
        "\nPass: `fpm` linear-field gradient and value errors (Linf over every set, class, \
         dimension and resolution) ≤ {}, `fpm` 2D regular-lattice interior smooth-field order \
         ≥ {}, and no particle of any variant falls back to a weaker correction.",
        fmt_num(LINEAR_TOL),
        fmt_num(MIN_INTERIOR_ORDER)
    );
}

/// The comparisons with METHOD.md §15.1, in the order of the report's table.
fn expectations(study: &Study, plan: &Plan, lin: &LinearMaxima, orders: &Orders) -> Vec<Expectation> {
    let mut ex: Vec<Expectation> = Vec::new();
    none_expectations(&mut ex, study, plan, lin, orders);
    order_expectations(&mut ex, orders);
    linear_expectations(&mut ex, study, lin);
    ex
}

/// The expectations on plain SPH (`none`): no convergence, the size of its interior error, O(1)
/// errors at the boundary for smooth and linear fields.
fn none_expectations(
    ex: &mut Vec<Expectation>,
    study: &Study,
    plan: &Plan,
    lin: &LinearMaxima,
    orders: &Orders,
) {
    let lat = Distribution::Lattice.name();
    let o = |v: &str, c: &str| order_text(orders, v, c);
    let (none_lin_surf, none_lin_int) = (lin.none_lin_surf, lin.none_lin_int);
    let fin = |v, c| study.finest(2, &lat, v, Field::Smooth, c);
    let n2 = plan.res[1].last().copied().unwrap_or(0);
    if let Some(s) = fin(Correction::None, Class::Interior) {
        let oi = orders[&("none", "interior")];
        ex.push(Expectation {
            what: "none, 2D lattice interior, smooth field: convergence".into(),
            expected: "no convergence".into(),
            measured: format!("order {} (n = {n2})", opt_num(oi)),
            agrees: yes_no(oi.is_some_and(|o| o.abs() < 0.5)),
        });
        // METHOD.md §15.1 does not say which norm its 2e-2 is in: give the relative L2 (this
        // check's norm), the relative Linf and the absolute Linf.
        let scale = study
            .runs
            .iter()
            .find(|r| r.dim == 2 && r.dist == lat && r.n == n2 && r.variant == Correction::None)
            .and_then(|r| r.grad_scale.get(&Field::Smooth).copied())
            .unwrap_or(f64::NAN);
        let near = |x: f64| (1e-2..=4e-2).contains(&x);
        let abs_linf = s.grad_linf * scale;
        let agrees = if near(s.grad_l2) {
            "yes".to_owned()
        } else if near(s.grad_linf) || near(abs_linf) {
            format!(
                "only in Linf: the relative L2 is {} x 2e-2",
                fmt_num(s.grad_l2 / 2e-2)
            )
        } else {
            "no".to_owned()
        };
        ex.push(Expectation {
            what: "none, 2D lattice interior, smooth field: size".into(),
            expected: "gradient error about 2e-2 (norm not stated)".into(),
            measured: format!(
                "relative L2 {}, relative Linf {}, absolute Linf {} (max |grad f| = {}), n = {n2}",
                fmt_num(s.grad_l2),
                fmt_num(s.grad_linf),
                fmt_num(abs_linf),
                fmt_num(scale)
            ),
            agrees,
        });
    }
    if let Some(s) = fin(Correction::None, Class::Boundary) {
        ex.push(Expectation {
            what: "none, 2D lattice boundary, smooth field".into(),
            expected: "O(1) error".into(),
            measured: format!(
                "gradient L2 {}, Linf {}, order {}",
                fmt_num(s.grad_l2),
                fmt_num(s.grad_linf),
                o("none", "boundary")
            ),
            agrees: yes_no(s.grad_linf >= 0.1),
        });
    }
    ex.push(Expectation {
        what: "none, linear field, boundary particles (all sets, dims)".into(),
        expected: "O(1) error".into(),
        measured: format!(
            "gradient Linf {} (interior {})",
            fmt_num(none_lin_surf),
            fmt_num(none_lin_int)
        ),
        agrees: yes_no(none_lin_surf >= 0.1),
    });
}

/// The expectations on the observed orders of `fpm` and `gradient-only` (interior, boundary,
/// jittered).
fn order_expectations(ex: &mut Vec<Expectation>, orders: &Orders) {
    for v in [Correction::Fpm, Correction::GradientOnly] {
        let n = v.name();
        for (c, exp, lo, hi) in [
            ("interior", "second order (regular-lattice interior)", 1.7, 2.5),
            ("boundary", "first order (boundary particles)", 0.7, 1.5),
            (
                "jittered",
                "about first order (±0.15 dx jitter, interior)",
                0.7,
                1.5,
            ),
        ] {
            let oo = orders[&(n, c)];
            ex.push(Expectation {
                what: format!(
                    "{n}, 2D {} {}, smooth field",
                    if c == "jittered" {
                        "jittered0.15"
                    } else {
                        "lattice"
                    },
                    if c == "jittered" { "interior" } else { c }
                ),
                expected: exp.into(),
                measured: format!("order {}", opt_num(oo)),
                agrees: yes_no(oo.is_some_and(|o| (lo..=hi).contains(&o))),
            });
        }
    }
}

/// The expectations that `fpm` and `gradient-only` are exact on linear fields (round-off).
fn linear_expectations(ex: &mut Vec<Expectation>, study: &Study, lin: &LinearMaxima) {
    let (fpm_lin_grad, fpm_lin_val, go_lin_grad) = (lin.fpm_lin_grad, lin.fpm_lin_val, lin.go_lin_grad);
    ex.push(Expectation {
        what: "fpm, linear field, everywhere (values and gradients)".into(),
        expected: "≤ 2e-13".into(),
        measured: format!(
            "gradient {}, value {}",
            fmt_num(fpm_lin_grad),
            fmt_num(fpm_lin_val)
        ),
        agrees: round_off_verdict(study, Correction::Fpm, fpm_lin_grad.max(fpm_lin_val)),
    });
    ex.push(Expectation {
        what: "gradient-only, linear field, everywhere (gradients)".into(),
        expected: "≤ 2e-13".into(),
        measured: format!("gradient {}", fmt_num(go_lin_grad)),
        agrees: round_off_verdict(study, Correction::GradientOnly, go_lin_grad),
    });
}

/// The section comparing the expectations with the measurements, and the deviations.
fn expectations_md(md: &mut String, plan: &Plan, ex: &[Expectation]) {
    let _ = writeln!(md, "\n## Expected behaviour (METHOD.md §15.1) against measured\n");
    let _ = writeln!(
        md,
        "The expectation is a 2D cubic-spline study with `h = 1.3 dx` at 20/40/80 per side; \
         here the 2D resolutions are {}. \"Agrees\" uses these ranges: second order = observed \
         order in [1.7, 2.5], first order = [0.7, 1.5], no convergence = |order| < 0.5, \
         \"about 2e-2\" = within 1e-2..4e-2, O(1) = Linf ≥ 0.1, round-off = ≤ 2e-13. Nothing was tuned to \
         match.\n",
        res_text(plan, 2)
    );
    let rows: Vec<Vec<String>> = ex
        .iter()
        .map(|e| {
            vec![
                e.what.clone(),
                e.expected.clone(),
                e.measured.clone(),
                if e.agrees == "yes" {
                    e.agrees.clone()
                } else {
                    format!("**{}**", e.agrees)
                },
            ]
        })
        .collect();
    md.push_str(&md_table(&["case", "expected", "measured", "agrees"], &rows));
    let disagree: Vec<&Expectation> = ex.iter().filter(|e| e.agrees != "yes").collect();
    if disagree.is_empty() {
        let _ = writeln!(md, "\nAll expectations are met.");
    } else {
        let _ = writeln!(md, "\n**Deviations from the expectation:**\n");
        for e in disagree {
            let _ = writeln!(
                md,
                "- {}: expected {}, measured {} ({}).",
                e.what, e.expected, e.measured, e.agrees
            );
        }
    }
}

/// The section on the linear field against resolution (round-off growth).
fn linear_resolution_md(md: &mut String, study: &Study, plan: &Plan) {
    // ---- linear field against resolution (round-off growth)
    let _ = writeln!(
        md,
        "\n## Linear field against resolution\n\nLargest Linf error over every set and class \
         of a dimension and resolution. A gradient computed from values with relative \
         round-off `eps` carries an error of order the round-off unit \
         `u = eps max|f| / (h max|grad f|)`, which grows like `1/h`; the `/ u` columns give the \
         error in these units.\n"
    );
    let mut rows = Vec::new();
    for d in 1..=3 {
        for &n in &plan.res[d - 1] {
            let mut row = vec![d.to_string(), n.to_string()];
            let mut u_any = f64::NAN;
            let mut cells = Vec::new();
            for v in [Correction::Fpm, Correction::GradientOnly] {
                let (mut g, mut val, mut units) = (0.0f64, 0.0f64, 0.0f64);
                for r in study
                    .runs
                    .iter()
                    .filter(|r| r.dim == d && r.n == n && r.variant == v)
                {
                    let u = r.grad_round_off_unit(Field::Linear);
                    u_any = u;
                    let (rg, rv) = r.max_linf(Field::Linear);
                    g = g.max(rg);
                    val = val.max(rv);
                    units = units.max(rg / u);
                }
                cells.push(fmt_num(g));
                cells.push(fmt_num(units));
                if v == Correction::Fpm {
                    cells.push(fmt_num(val));
                }
            }
            row.push(fmt_num(u_any));
            row.extend(cells);
            rows.push(row);
        }
    }
    md.push_str(&md_table(
        &[
            "D",
            "n",
            "u",
            "fpm grad Linf",
            "fpm grad / u",
            "fpm value Linf",
            "gradient-only grad Linf",
            "gradient-only grad / u",
        ],
        &rows,
    ));
}

/// The side-by-side tables at the finest resolution: smooth-field gradient errors and orders,
/// linear-field errors.
fn finest_tables_md(md: &mut String, study: &Study) {
    // ---- side-by-side tables
    for (field, title, what) in [
        (
            Field::Smooth,
            "Smooth field, finest resolution: gradient L2 error (order vs previous resolution)",
            "grad",
        ),
        (
            Field::Linear,
            "Linear field, finest resolution: gradient Linf / value Linf error",
            "lin",
        ),
    ] {
        let _ = writeln!(md, "\n## {title}\n");
        let mut header: Vec<String> = vec!["D".into(), "set".into(), "class".into(), "n".into()];
        for v in Correction::ALL {
            if what == "grad" {
                header.push(format!("{} grad L2", v.name()));
                header.push(format!("{} order", v.name()));
            } else {
                header.push(format!("{} grad Linf", v.name()));
                header.push(format!("{} value Linf", v.name()));
            }
        }
        let mut rows = Vec::new();
        for d in 1..=3 {
            for dist in distributions(d) {
                let dn = dist.name();
                for c in Class::ALL {
                    let mut row = vec![d.to_string(), dn.clone(), c.name().to_owned()];
                    let mut any = false;
                    let mut n_fin = 0;
                    let mut cells = Vec::new();
                    for v in Correction::ALL {
                        let s = study.get(d, &dn, v, field, c);
                        match s.last() {
                            Some((k, st)) => {
                                any = true;
                                n_fin = study.runs[*k].n;
                                if what == "grad" {
                                    cells.push(fmt_num(st.grad_l2));
                                    cells.push(opt_num(study.finest_order(d, &dn, v, field, c)));
                                } else {
                                    cells.push(fmt_num(st.grad_linf));
                                    cells.push(fmt_num(st.value_linf));
                                }
                            }
                            None => {
                                cells.push("-".into());
                                cells.push("-".into());
                            }
                        }
                    }
                    if any {
                        row.push(n_fin.to_string());
                        row.extend(cells);
                        rows.push(row);
                    }
                }
            }
        }
        let h: Vec<&str> = header.iter().map(String::as_str).collect();
        md.push_str(&md_table(&h, &rows));
    }
}

/// The run-time section (regular lattice, smooth field, finest resolution) and the total.
fn timing_md(md: &mut String, study: &Study, plan: &Plan) {
    let lat = Distribution::Lattice.name();
    // ---- timing
    let _ = writeln!(
        md,
        "\n## Run time (regular lattice, smooth field, finest resolution)\n"
    );
    let mut rows = Vec::new();
    for d in 1..=3 {
        let nmax = plan.res[d - 1].last().copied().unwrap_or(0);
        let find = |v: Correction| {
            study
                .runs
                .iter()
                .find(|r| r.dim == d && r.dist == lat && r.n == nmax && r.variant == v)
        };
        if let (Some(f), Some(g), Some(p)) = (
            find(Correction::Fpm),
            find(Correction::GradientOnly),
            find(Correction::None),
        ) {
            rows.push(vec![
                d.to_string(),
                nmax.to_string(),
                f.particles.to_string(),
                fmt_num(f.mean_neighbours),
                fmt_num(f.wall(Field::Smooth)),
                fmt_num(g.wall(Field::Smooth)),
                fmt_num(p.wall(Field::Smooth)),
                fmt_num(f.wall(Field::Smooth) / p.wall(Field::Smooth)),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "D",
            "n",
            "particles",
            "neighbours (mean, self included)",
            "fpm s",
            "gradient-only s",
            "none s",
            "fpm / none",
        ],
        &rows,
    ));
    let total: f64 = study
        .runs
        .iter()
        .map(|r| r.build_s + r.apply_s.values().sum::<f64>())
        .sum();
    let _ = writeln!(
        md,
        "\n{} runs; sum of their (minimum) timed build + apply: {} s. The full table with every \
         set, class and resolution is [results.csv](results.csv).",
        study.runs.len(),
        fmt_num(total)
    );
}

/// The convergence and work-precision plots.
fn plots(rep: &mut CheckReport, study: &Study) -> Result<(), CheckError> {
    let lat = Distribution::Lattice.name();
    let jit15 = Distribution::Jittered(0.15).name();
    let plots: [(usize, &str, Class); 6] = [
        (2, lat.as_str(), Class::Interior),
        (2, lat.as_str(), Class::Boundary),
        (2, jit15.as_str(), Class::Interior),
        (2, "anisotropic", Class::Interior),
        (1, lat.as_str(), Class::Interior),
        (3, lat.as_str(), Class::Interior),
    ];
    for (d, dist, c) in plots {
        let svg = convergence_plot(study, d, dist, c)?;
        rep.plot(format!("grad_vs_dx_{d}d_{dist}_{}", c.name()), svg);
    }
    for c in [Class::Interior, Class::All] {
        let svg = work_precision_plot(study, 2, &lat, c)?;
        rep.plot(format!("work_precision_2d_lattice_{}", c.name()), svg);
    }
    Ok(())
}
