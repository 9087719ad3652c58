//! The `wave_speed` report: the criteria of the verdict, metrics and the Markdown. One
//! function per group of criteria and per section of `report.md`.

use std::fmt::Write as _;

use sph_core::operator::Correction;

use super::plots::{error_plot, work_plot};
use super::study::{cl_tolerance, max_residual, pair_series_max};
use super::tables::results_table;
use super::Geometry::{self, *};
use super::Smooth::{self, *};
use super::Solid::{self, *};
use super::{
    key, series_label, Criterion, Elastic, Outcome, SeriesKey, Study, C0_TOL, CFL, CL_TOL_CAP, CL_TOL_FACTOR,
    DISCRETE_TOL, ENERGY_TOL, ETA, MIN_ORDER, SLENDERNESS, STRAIN, STRIP_WIDTH, WAVELENGTH,
};
use crate::check::{CheckError, CheckReport, Tier};
use crate::report::{fmt_num, md_table};

fn opt_num(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), fmt_num)
}

/// The correction names the series keys carry: fpm, gradient-only, none.
fn names() -> (&'static str, &'static str, &'static str) {
    (
        Correction::Fpm.name(),
        Correction::GradientOnly.name(),
        Correction::None.name(),
    )
}

/// The report: criteria and metrics, the verdict, the Markdown sections, the table, the plots.
pub(super) fn build_report(tier: Tier, study: Study) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("wave_speed", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialTotal);
    let mut crit: Vec<Criterion> = Vec::new();
    let missing = headline_criteria(&mut rep, &study, &mut crit);
    let totals = run_criteria(&mut rep, &study, &mut crit);
    failure_warnings(&mut rep, &study, &missing);
    let cmp = comparisons(&mut rep, &study);
    verdict(&mut rep, &study, &crit, totals.disc_max);

    let mut md = String::new();
    method_md(&mut md);
    materials_md(&mut md);
    criteria_md(&mut md, &crit);
    convergence_md(&mut md, &study);
    let _ = writeln!(md, "\n## Observations\n");
    dispersion_observations(&mut md, &study, totals.disc_max);
    variant_observations(&mut md, &study, &cmp);
    bar_observations(&mut md, &study);
    totals_observations(&mut md, &study, &totals);
    rep.md(md);

    rep.table(results_table(&study));
    plots(&mut rep, &study)?;
    Ok(rep)
}

/// The headline series' metrics (error at the finest resolution, observed order) and their
/// criteria; returns the headline series without a measurement at their finest resolution.
fn headline_criteria(rep: &mut CheckReport, study: &Study, crit: &mut Vec<Criterion>) -> Vec<String> {
    let (fpm, go, plain) = names();
    let mut missing: Vec<String> = Vec::new();
    // (metric prefix, series, is a c_L case, order criterion)
    let headlines: [(&str, SeriesKey, bool, bool); 9] = [
        ("cL", (Line, PaperSteel, fpm, Tensor), true, true),
        ("strip2d_cL", (Strip2, PaperSteel, fpm, Tensor), true, true),
        ("strip3d_cL", (Strip3, PaperSteel, fpm, Tensor), true, true),
        ("c0", (Bar, PaperSteel, fpm, Tensor), false, false),
        ("copper_cL", (Line, Copper, fpm, Tensor), true, true),
        ("copper_c0", (Bar, Copper, fpm, Tensor), false, false),
        ("gradient_only_cL", (Line, PaperSteel, go, Tensor), false, false),
        ("none_cL", (Line, PaperSteel, plain, Tensor), false, false),
        ("none_c0", (Bar, PaperSteel, plain, Tensor), false, false),
    ];
    for (prefix, k, cl_case, order_crit) in &headlines {
        if study.get(k).is_empty() {
            continue;
        }
        let Some((r, order)) = study.finest(k) else {
            continue;
        };
        match r.rel_err() {
            Some(e) => {
                rep.metric(format!("{prefix}_rel_err_finest"), e);
            }
            None => missing.push(format!(
                "{}: {}",
                series_label(k),
                r.c_measured.as_ref().err().cloned().unwrap_or_default()
            )),
        }
        if let Some(o) = order {
            rep.metric(format!("{prefix}_observed_order"), o);
        }
        let is_pass_case = *cl_case || (k.0 == Bar && k.2 == fpm);
        if is_pass_case {
            let tol = if *cl_case {
                cl_tolerance(r.job.ppw())
            } else {
                C0_TOL
            };
            let e = r.rel_err();
            crit.push(Criterion {
                what: format!("{} at {} ppw: |c/c_exact - 1|", series_label(k), r.job.ppw()),
                measured: opt_num(e),
                required: format!("< {}", fmt_num(tol)),
                ok: e.is_some_and(|e| e < tol),
            });
        }
        if *order_crit {
            crit.push(Criterion {
                what: format!("{}: observed order (two finest)", series_label(k)),
                measured: opt_num(order),
                required: format!("> {}", fmt_num(MIN_ORDER)),
                ok: order.is_some_and(|o| o > MIN_ORDER),
            });
        }
    }
    missing
}

/// The totals over every run that the criteria, the verdict and the observations share.
struct Totals {
    /// Largest deviation from the linearised discrete model.
    disc_max: f64,
    /// Largest relative energy change over a run.
    energy_max: f64,
    /// Correction fallbacks over every run.
    fallbacks: u64,
}

/// The criteria over every run (linearised discrete model, energy, every run measured) and
/// their metrics.
fn run_criteria(rep: &mut CheckReport, study: &Study, crit: &mut Vec<Criterion>) -> Totals {
    let disc_max = study
        .runs
        .iter()
        .filter_map(Outcome::discrete_dev)
        .fold(0.0f64, f64::max);
    let disc_count = study.runs.iter().filter(|r| r.discrete_dev().is_some()).count();
    rep.metric("discrete_model_max_rel_dev", disc_max);
    crit.push(Criterion {
        what: format!(
            "line and strips, all variants ({disc_count} runs): |c / c_discrete - 1|, c_discrete \
             from the linearised scheme"
        ),
        measured: fmt_num(disc_max),
        required: format!("< {}", fmt_num(DISCRETE_TOL)),
        ok: disc_count > 0 && disc_max < DISCRETE_TOL,
    });
    let energy_max = study
        .runs
        .iter()
        .map(|r| r.energy_change)
        .filter(|e| e.is_finite())
        .fold(0.0f64, f64::max);
    rep.metric("energy_rel_change_max", energy_max);
    crit.push(Criterion {
        what: "every run: |E_end / E_0 - 1| (kinetic + internal)".into(),
        measured: fmt_num(energy_max),
        required: format!("< {}", fmt_num(ENERGY_TOL)),
        ok: energy_max < ENERGY_TOL,
    });
    let fallbacks: u64 = study.runs.iter().map(|r| r.fallbacks).sum();
    rep.metric("fallbacks_total", fallbacks as f64);
    let failed: Vec<&Outcome> = study.runs.iter().filter(|r| r.c_measured.is_err()).collect();
    crit.push(Criterion {
        what: "every run measured (no solver stop, fit inside ±50 %)".into(),
        measured: format!("{} of {} failed", failed.len(), study.runs.len()),
        required: "0 failed".into(),
        ok: failed.is_empty(),
    });
    Totals {
        disc_max,
        energy_max,
        fallbacks,
    }
}

/// A warning per failed run and per headline series without a measurement.
fn failure_warnings(rep: &mut CheckReport, study: &Study, missing: &[String]) {
    let failed: Vec<&Outcome> = study.runs.iter().filter(|r| r.c_measured.is_err()).collect();
    for r in &failed {
        rep.warn(format!(
            "{} at res {}: {}",
            series_label(&key(&r.job)),
            r.job.res,
            r.c_measured.as_ref().err().cloned().unwrap_or_default()
        ));
    }
    for m in missing {
        rep.warn(format!(
            "headline series without a measurement at its finest resolution: {m}"
        ));
    }
}

/// The run with geometry `g`, material `s`, correction `c`, smoothing `sm` and resolution
/// `res`, if it was run.
fn find<'a>(study: &'a Study, g: Geometry, s: Solid, c: &str, sm: Smooth, res: usize) -> Option<&'a Outcome> {
    study.runs.iter().find(|r| {
        r.job.geom == g
            && r.job.solid == s
            && r.job.corr.name() == c
            && r.job.smooth == sm
            && r.job.res == res
    })
}

/// Largest `|c_a - c_b| / c_exact` over the pairs of measured runs of variants `a` and `b`
/// (correction, smoothing) at the same geometry (one of `geoms`), material and resolution.
fn pair_max(study: &Study, a: (&str, Smooth), b: (&str, Smooth), geoms: &[Geometry]) -> Option<f64> {
    let mut m: Option<f64> = None;
    for r in &study.runs {
        if !geoms.contains(&r.job.geom) || r.job.corr.name() != a.0 || r.job.smooth != a.1 {
            continue;
        }
        if let Some(o) = find(study, r.job.geom, r.job.solid, b.0, b.1, r.job.res) {
            if let (Ok(x), Ok(y)) = (&r.c_measured, &o.c_measured) {
                let d = (x - y).abs() / r.c_exact;
                m = Some(m.map_or(d, |v: f64| v.max(d)));
            }
        }
    }
    m
}

/// The pairwise comparisons of variants: tensor vs constant scalar, fpm vs gradient-only
/// (same geometry, material, resolution).
struct Comparisons {
    tensor_vs_scalar: Option<f64>,
    density_vs_scalar: Option<f64>,
    fpm_vs_go_lattice: Option<f64>,
    fpm_vs_go_bar: Option<f64>,
}

/// The pairwise comparisons and their metrics.
fn comparisons(rep: &mut CheckReport, study: &Study) -> Comparisons {
    let (fpm, go, _) = names();
    let all_geoms = [Line, Strip2, Strip3, Bar];
    let lattice_geoms = [Line, Strip2, Strip3];
    let c = Comparisons {
        tensor_vs_scalar: pair_max(study, (fpm, Tensor), (fpm, ConstantScalar), &all_geoms),
        density_vs_scalar: pair_max(study, (fpm, DensityScaled), (fpm, ConstantScalar), &all_geoms),
        fpm_vs_go_lattice: pair_max(study, (fpm, Tensor), (go, Tensor), &lattice_geoms),
        fpm_vs_go_bar: pair_max(study, (fpm, Tensor), (go, Tensor), &[Bar]),
    };
    if let Some(v) = c.tensor_vs_scalar {
        rep.metric("tensor_vs_constant_max_rel_diff", v);
    }
    if let Some(v) = c.fpm_vs_go_lattice {
        rep.metric("fpm_vs_gradient_only_lattice_max_rel_diff", v);
    }
    if let Some(v) = c.fpm_vs_go_bar {
        rep.metric("fpm_vs_gradient_only_bar_max_rel_diff", v);
    }
    c
}

/// The verdict: pass if every criterion is met; the line sums up the headline errors.
fn verdict(rep: &mut CheckReport, study: &Study, crit: &[Criterion], disc_max: f64) {
    let fpm = names().0;
    let pass = crit.iter().all(|c| c.ok);
    let m = |k: &str| rep.metrics.get(k).copied();
    let mut verdict = format!(
        "1D paper steel (fpm, tensor) c_L error {} at {} ppw, observed order {}",
        opt_num(m("cL_rel_err_finest")),
        study
            .finest(&(Line, PaperSteel, fpm, Tensor))
            .map_or(0, |(r, _)| r.job.ppw()),
        opt_num(m("cL_observed_order"))
    );
    let _ = write!(verdict, "; 2D strip {}", opt_num(m("strip2d_cL_rel_err_finest")));
    if m("strip3d_cL_rel_err_finest").is_some() {
        let _ = write!(verdict, ", 3D strip {}", opt_num(m("strip3d_cL_rel_err_finest")));
    }
    if m("c0_rel_err_finest").is_some() {
        let _ = write!(
            verdict,
            "; 3D bar c_0 (Rayleigh-corrected) error {}",
            opt_num(m("c0_rel_err_finest"))
        );
    }
    let _ = write!(
        verdict,
        "; copper c_L {}; measured vs linearised discrete scheme {}; {} of {} criteria met",
        opt_num(m("copper_cL_rel_err_finest")),
        fmt_num(disc_max),
        crit.iter().filter(|c| c.ok).count(),
        crit.len()
    );
    rep.verdict(pass, verdict);
}

/// The "Method" section: the standing mode and its fit, the cases, the lattice and step, the
/// linearised discrete model.
fn method_md(md: &mut String) {
    let _ = writeln!(md, "## Method\n");
    let _ = writeln!(
        md,
        "One standing longitudinal mode, one wavelength `lambda = {} m` in a domain periodic \
         along the wave, from a stress-free state with `v_x = V0 sin(k x)` and strain amplitude \
         `{}` (`V0 = strain * c_exact`; linear EOS, elastic strength, no viscosity). The mode \
         amplitude `a(t) = sum m v_x sin(k X) / sum m sin^2(k X)` is recorded every step for one \
         period and fitted by `alpha cos(omega t) + beta sin(omega t)` (least squares; `omega` \
         by a scan of ±50 % around the exact value and golden-section refinement); the measured \
         speed is `c = omega / k`. The error `|c - c_exact| / c_exact` against the dispersion-free \
         continuum speed is the scheme's phase-speed (dispersion) error at `k dx = 2 pi / ppw`, \
         spatial and temporal together. Why a single mode and not a pulse: a pulse is a sum of \
         wavelengths, each with its own discrete speed, and its arrival time depends on the \
         criterion chosen; a single periodic mode has one exact speed and, on a periodic \
         lattice, is an eigenvector of the linearised discrete system, so the fit is exact up \
         to the (strain-sized) nonlinearity.",
        fmt_num(WAVELENGTH),
        fmt_num(STRAIN)
    );
    let _ = writeln!(
        md,
        "\nCases: `uniaxial-1d` (a line of `ppw` particles); `uniaxial-strip-2d` and \
         `uniaxial-strip-3d` (`ppw x {w}` and `ppw x {w} x {w}` particles, periodic in every \
         direction, so that the lateral strain vanishes: uniaxial strain, plane strain in 2D), \
         all against `c_L = sqrt((K + 4G/3) / rho)`; `bar-3d` (square section `b x b` of `n` x \
         `n` particles with free lateral surfaces, periodic along the axis, `lambda = {s} b`, so \
         `ppw = {s} n`), against the bar speed with Rayleigh's lateral-inertia correction in \
         Love's form, `c = c_0 / sqrt(1 + nu^2 k^2 r_g^2)`, `c_0 = sqrt(E / rho)`, `r_g^2 = J / A \
         = b^2 / 6` for the square section (`c / c_0 ≈ 1 - nu^2 pi^2 b^2 / (3 lambda^2)`; for a \
         round bar of radius `a`, `r_g^2 = a^2 / 2` gives `1 - nu^2 pi^2 (a / lambda)^2`); the \
         neglected Pochhammer-Chree terms are `O((k r_g)^4)`, below 1e-4 here. In the bar the \
         initial velocity carries the lateral Poisson motion of the same mode, `v_y = -nu (y - \
         y_c) dv_x/dx` (likewise `z`), so that the higher (radial) branches are barely excited.",
        w = STRIP_WIDTH,
        s = SLENDERNESS
    );
    let _ = writeln!(
        md,
        "\nLattice: regular, `dx = lambda / ppw`, `h = {ETA} dx`, particle mass `rho0 dx^D`. \
         Time step fixed, `dt = {CFL} h / c_L` (scaled with `dx`, so the temporal error \
         converges with the spatial one), kick-drift-kick with the compatible energy update. \
         Variants: corrections `fpm`, `gradient-only`, `none`; smoothing `tensor` (eq. 18), \
         `constant-scalar`, and in 1D also `density-scaled`."
    );
    let _ = writeln!(
        md,
        "\n**Linearised discrete model (line and strips).** `k_eff = sum_i (grad sin(k x))_i,x \
         cos(k x_i) / sum_i cos^2(k x_i)` from the corrected operator built on the initial \
         lattice; the force is the adjoint of the same gradient, so the semi-discrete frequency \
         is `Omega = c_L k_eff`, and kick-drift-kick with a fixed step gives `cos(omega dt) = 1 - \
         (Omega dt)^2 / 2`; `c_discrete = omega / k`. The measured speed must match it to {}: \
         this checks the solver's step against the scheme it implements, at every resolution.",
        fmt_num(DISCRETE_TOL)
    );
}

/// The "Materials and exact speeds" section.
fn materials_md(md: &mut String) {
    // Materials.
    let _ = writeln!(md, "\n## Materials and exact speeds\n");
    let mut rows = Vec::new();
    for s in [PaperSteel, Copper] {
        let el = Elastic::of(&s.material());
        let b = WAVELENGTH / SLENDERNESS as f64;
        rows.push(vec![
            s.name().to_owned(),
            fmt_num(el.rho),
            fmt_num(el.k / 1e9),
            fmt_num(el.g / 1e9),
            fmt_num(el.e / 1e9),
            fmt_num(el.nu),
            fmt_num(el.c_l()),
            fmt_num(el.c_0()),
            fmt_num(el.c_bar(b, WAVELENGTH)),
            fmt_num(el.c_bar(b, WAVELENGTH) / el.c_0() - 1.0),
        ]);
    }
    md.push_str(&md_table(
        &[
            "material",
            "rho (kg/m^3)",
            "K (GPa)",
            "G (GPa)",
            "E (GPa)",
            "nu",
            "c_L (m/s)",
            "c_0 (m/s)",
            "bar c, lambda = 10 b (m/s)",
            "Rayleigh correction",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nThe paper's steel uses the paper's moduli (`E = 200 GPa`, `G = 70 GPa`, so `K = 466.7 \
         GPa`, `nu = 0.43`; METHOD.md §8.6, §13) with the linear EOS; copper is the Taylor-benchmark \
         copper (`E = 117 GPa`, `nu = 0.35`) made purely elastic."
    );
}

/// The "Pass criteria" section: the tolerances and why, and the criteria table.
fn criteria_md(md: &mut String, crit: &[Criterion]) {
    // Pass criteria.
    let _ = writeln!(md, "\n## Pass criteria\n");
    let _ = writeln!(
        md,
        "Tolerances, fixed before running: for `c_L` (fpm, every uniaxial case) at the finest \
         resolution, `min({}, {} (k h)^2 / 6)`: `(k h)^2 / 6` is the leading phase-speed error \
         of a centred second-order difference over the smoothing length `h`, the factor {} a \
         margin for the stencil's own constant (at 64 ppw this is the {} cap, at 256 ppw {}). \
         For the bar (fpm) {}: besides the axial dispersion, the free-surface layer of width `h` \
         is a fraction `h / b = {} / n` of the section, and `(h / b)^2` is 2.6 % at `n = 8`. \
         Observed order between the two finest resolutions > {} for the fpm / tensor \
         uniaxial series (1D, strips, copper): on a periodic lattice the stencil is symmetric, \
         so the error expansion is even in `k dx` and the scheme is second order in this \
         measure. The bar's order is reported, not judged (its surfaces break the symmetry). The linearised-model deviation < {} (nonlinear effects are of the order of \
         the strain, {}). Energy change over a run < {} (the compatible update conserves to \
         round-off). `gradient-only` and `none` are reported, not judged.\n",
        fmt_num(CL_TOL_CAP),
        fmt_num(CL_TOL_FACTOR),
        fmt_num(CL_TOL_FACTOR),
        fmt_num(CL_TOL_CAP),
        fmt_num(cl_tolerance(256)),
        fmt_num(C0_TOL),
        fmt_num(ETA),
        fmt_num(MIN_ORDER),
        fmt_num(DISCRETE_TOL),
        fmt_num(STRAIN),
        fmt_num(ENERGY_TOL)
    );
    let rows: Vec<Vec<String>> = crit
        .iter()
        .map(|c| {
            vec![
                c.what.clone(),
                c.measured.clone(),
                c.required.clone(),
                if c.ok { "yes".into() } else { "**no**".into() },
            ]
        })
        .collect();
    md.push_str(&md_table(&["criterion", "measured", "required", "met"], &rows));
}

/// The "Convergence" section: per series the error at each resolution, the observed orders
/// and the finest run's sign, model deviation and wall time.
fn convergence_md(md: &mut String, study: &Study) {
    // Convergence per series.
    let _ = writeln!(md, "\n## Convergence\n");
    let _ = writeln!(
        md,
        "Per series: `|c - c_exact| / c_exact` at each resolution (particles per wavelength), \
         the observed order between successive resolutions `p = ln(e_coarse / e_fine) / \
         ln(ppw_fine / ppw_coarse)`, the sign of the error at the finest resolution, the \
         deviation from the linearised discrete model and the wall time at the finest \
         resolution. Every run is in [results.csv](results.csv).\n"
    );
    let mut rows = Vec::new();
    for (k, idx) in &study.series {
        let errs: Vec<String> = idx
            .iter()
            .map(|&i| {
                format!(
                    "{}: {}",
                    study.runs[i].job.ppw(),
                    opt_num(study.runs[i].rel_err())
                )
            })
            .collect();
        let orders: Vec<String> = idx
            .windows(2)
            .map(|w| opt_num(study.order_between(w[0], w[1])))
            .collect();
        let last = &study.runs[*idx.last().unwrap_or(&0)];
        rows.push(vec![
            k.0.name().to_owned(),
            k.1.name().to_owned(),
            k.2.to_owned(),
            k.3.name().to_owned(),
            errs.join(", "),
            orders.join(", "),
            last.signed_rel_err().map_or("-".to_owned(), |e| {
                if e < 0.0 {
                    "slow".into()
                } else {
                    "fast".into()
                }
            }),
            opt_num(last.discrete_dev()),
            fmt_num(last.wall_seconds),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "material",
            "correction",
            "smoothing",
            "ppw: error",
            "orders",
            "finest: sign",
            "finest: vs discrete model",
            "finest: wall s",
        ],
        &rows,
    ));
}

/// One bullet of the "Observations" section.
fn obs_line(md: &mut String, s: String) {
    let _ = writeln!(md, "- {s}");
}

/// The observations on the 1D dispersion error (fpm) and on plain SPH's long-wave limit.
fn dispersion_observations(md: &mut String, study: &Study, disc_max: f64) {
    let (fpm, _, plain) = names();
    if let Some((r, o)) = study.finest(&(Line, PaperSteel, fpm, Tensor)) {
        obs_line(
            md,
            format!(
                "1D, fpm: error {} at {} ppw ({}), observed order {}. The linearised model \
                 predicts the same speed to {} in every line and strip run, so the error is the \
                 scheme's own dispersion, not a defect of the step.",
                opt_num(r.rel_err()),
                r.job.ppw(),
                r.signed_rel_err()
                    .map_or("-", |e| if e < 0.0 { "too slow" } else { "too fast" }),
                opt_num(o),
                fmt_num(disc_max)
            ),
        );
    }
    if let Some((r, o)) = study.finest(&(Line, PaperSteel, plain, Tensor)) {
        let mut limits = Vec::new();
        for g in [Line, Strip2, Strip3] {
            if let Some((x, _)) = study.finest(&(g, PaperSteel, plain, Tensor)) {
                limits.push(format!("{} {}", g.name(), opt_num(x.long_wave.map(|m| m - 1.0))));
            }
        }
        obs_line(
            md,
            format!(
                "Plain SPH (`none`) does not converge to `c_L`: 1D error {} at {} ppw, order {}. \
                 The uncorrected gradient of a linear field on the lattice is not exact \
                 (`sum_j V_j (x_j - x_i) grad W_ij != I`), so the long-wave limit of the \
                 semi-discrete speed is `c_L` times that moment, and `c / c_L - 1` tends to: {}; the \
                 measured speeds approach that limit as the dispersion (which makes waves slow) \
                 shrinks; where the error changes sign on the way (2D) the observed orders mean \
                 nothing. The corrected variants have the moment 1 exactly.",
                opt_num(r.rel_err()),
                r.job.ppw(),
                opt_num(o),
                limits.join(", ")
            ),
        );
    }
}

/// The observations on the variants: copper against steel, fpm against gradient-only, tensor
/// against scalar smoothing.
fn variant_observations(md: &mut String, study: &Study, cmp: &Comparisons) {
    let fpm = names().0;
    let copper_vs_steel = pair_series_max(
        study,
        (Line, PaperSteel, fpm, Tensor),
        (Line, Copper, fpm, Tensor),
    );
    if let Some(v) = copper_vs_steel {
        obs_line(
            md,
            format!(
                "In uniaxial strain the relative error does not depend on the material (copper \
                 against paper steel at equal ppw: largest difference of the relative errors {}): \
                 with `dt = CFL h / c_L` the linear discrete system in the units `dx` and `dx / \
                 c_L` is the same for every material. Only the bar, through `nu`, tells the \
                 materials apart.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = cmp.fpm_vs_go_lattice {
        obs_line(
            md,
            format!(
                "On the periodic lattices `fpm` and `gradient-only` give the same speed (largest \
                 difference {} of c): with every neighbourhood symmetric the off-diagonal blocks \
                 of `A_i` vanish and the two corrections have the same gradient weights.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = cmp.fpm_vs_go_bar {
        obs_line(
            md,
            format!(
                "In the bar, with free surfaces, `fpm` and `gradient-only` differ by up to {} of \
                 c.",
                fmt_num(v)
            ),
        );
    }
    if let Some(v) = cmp.tensor_vs_scalar {
        let extra = cmp
            .density_vs_scalar
            .map(|d| format!(" (density-scaled against constant: {})", fmt_num(d)))
            .unwrap_or_default();
        obs_line(
            md,
            format!(
                "Tensor and constant scalar smoothing give the same speed to {}{extra}: at a \
                 strain of {} the kernels change by O(strain), so the smoothing model cannot \
                 matter in the linear regime; its effect belongs to large deformations.",
                fmt_num(v),
                fmt_num(STRAIN)
            ),
        );
    }
}

/// The observations on the bar with free surfaces (fpm and plain SPH).
fn bar_observations(md: &mut String, study: &Study) {
    let (fpm, _, plain) = names();
    if let Some((r, o)) = study.finest(&(Bar, PaperSteel, fpm, Tensor)) {
        obs_line(
            md,
            format!(
                "Bar (fpm, tensor): error against the Rayleigh-corrected speed {} at {} across \
                 ({} ppw, {}), order {}; the correction itself is {} of c_0. The error is of the \
                 size of the uniaxial-strain dispersion error at a similar resolution (1D at 64 \
                 ppw: {}): the free surfaces add little, and the a-priori surface-layer allowance \
                 of the {} tolerance is not used. The fit residual of the fpm bar runs is at most \
                 {} of the amplitude (the higher branches are slightly excited; the line and \
                 strips fit to {}).",
                opt_num(r.rel_err()),
                r.job.res,
                r.job.ppw(),
                r.signed_rel_err()
                    .map_or("-", |e| if e < 0.0 { "too slow" } else { "too fast" }),
                opt_num(o),
                fmt_num(r.c_exact / r.c_reference - 1.0),
                opt_num(find(study, Line, PaperSteel, fpm, Tensor, 64).and_then(Outcome::rel_err)),
                fmt_num(C0_TOL),
                fmt_num(max_residual(study, |j| j.geom == Bar && j.corr == Correction::Fpm)),
                fmt_num(max_residual(study, |j| j.geom != Bar)),
            ),
        );
    }
    if let Some((r, _)) = study.finest(&(Bar, PaperSteel, plain, Tensor)) {
        obs_line(
            md,
            format!(
                "Bar with plain SPH (`none`): error {} at {} across: the uncorrected gradient is \
                 O(1) wrong at the free surfaces.",
                opt_num(r.rel_err()),
                r.job.res
            ),
        );
    }
}

/// The observation on energy and fallbacks, and the line on the number of runs and their
/// solver time.
fn totals_observations(md: &mut String, study: &Study, totals: &Totals) {
    obs_line(
        md,
        format!(
            "Energy: largest relative change of kinetic plus internal energy over a run {}; \
             correction fallbacks {}.",
            fmt_num(totals.energy_max),
            totals.fallbacks
        ),
    );
    let total_wall: f64 = study
        .runs
        .iter()
        .map(|r| r.wall_seconds)
        .filter(|t| t.is_finite())
        .sum();
    let _ = writeln!(
        md,
        "\n{} runs, {} s of solver time in total (set-up and steps, on the machine's rayon pool).",
        study.runs.len(),
        fmt_num(total_wall)
    );
}

/// The plots of the error against resolution and against wall time, per group of series.
fn plots(rep: &mut CheckReport, study: &Study) -> Result<(), CheckError> {
    // Plots: error against resolution and against wall time, per group of series (at most
    // nine series each, so that colours do not repeat).
    type Pick = fn(&SeriesKey) -> bool;
    let groups: [(&str, &str, Pick); 4] = [
        (
            "1d",
            "1D uniaxial strain, every variant (fpm and gradient-only coincide, as do the smoothing models)",
            |k| k.0 == Line,
        ),
        ("cases", "fpm, tensor smoothing: every case and material", |k| {
            k.2 == Correction::Fpm.name() && k.3 == Tensor
        }),
        ("strips", "2D/3D uniaxial-strain strips, every variant", |k| {
            k.0 == Strip2 || k.0 == Strip3
        }),
        ("bar", "3D bar with free surfaces, every variant", |k| k.0 == Bar),
    ];
    for (tag, title, pick) in groups {
        if !study.series.keys().any(pick) {
            continue;
        }
        rep.plot(format!("error_vs_ppw_{tag}"), error_plot(study, title, pick)?);
        rep.plot(
            format!("error_vs_wall_{tag}"),
            work_plot(study, &format!("Work-precision: {title}"), pick)?,
        );
    }
    Ok(())
}
