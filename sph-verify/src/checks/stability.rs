//! Check `stability`: robustness of the solver and of the scene parser.
//!
//! 1. **Largest stable Courant number** per correction (fpm, gradient-only, none) x smoothing
//!    (constant scalar, tensor) on a free 8x8 2D elastic block (`paper_steel_elastic`, smooth
//!    initial velocity ~10 m/s) over a fixed number of steps. Stable: no guard tripped and
//!    `max |v|` never above 3x its initial value (kinetic energy of the physical state bounded;
//!    the compatible update keeps kinetic + internal constant, so a bounded kinetic energy is
//!    the meaningful part). Deterministic bisection on `cfl` in [0.1, 2.0] to 0.05. A value of
//!    0 means: not stable even at 0.1.
//! 2. **Degenerate neighbourhoods** (2D): a lone particle next to a block, a collinear row, a
//!    two-particle fragment. The operator is built (fallbacks counted) and a few solver steps
//!    are taken; the outcome is either "continued" (with the solver's fallback count) or the
//!    guard's error message (which names step, time, particle and cause).
//! 3. **Bad inputs**: a deterministic generator of malformed scene texts (truncations, wrong
//!    types, unknown fields, negative density/dx/end, an inline material with negative moduli
//!    (Poisson ratio out of range), overlapping bodies) fed to `Scene::from_toml_str` under
//!    `catch_unwind`. Every error must name a field or the file; no input may panic.
//!
//! Pass: no bad input panicked, every returned error names a field or the file, and every
//! degenerate case either continued with fallbacks counted or stopped with an error naming
//! step/time/particle. The stable Courant numbers are reported, not required.

use std::fmt::Write as _;
use std::panic::{self, AssertUnwindSafe};

use sph_core::material::{self, Material};
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::scene::Scene;
use sph_core::solver::{Solver, SolverConfig, State};
use sph_core::{Domain, Mat, Particles, SmoothingModel, Vect};

use crate::check::{Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::report::{fmt_num, md_table};

/// The check.
pub struct Stability;

/// Lattice spacing (m).
const DX: f64 = 1e-3;
/// Smoothing length in spacings.
const ETA: f64 = 1.3;
/// Amplitude of the initial velocity field (m/s).
const V0: f64 = 10.0;
/// Bisection bracket and resolution of the Courant number.
const CFL_LO: f64 = 0.1;
const CFL_HI: f64 = 2.0;
const CFL_TOL: f64 = 0.05;
/// Growth of `max |v|` over its initial value that counts as unstable.
const GROWTH: f64 = 3.0;

struct Plan {
    n: usize,
    steps: usize,
    degenerate_steps: usize,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            n: 8,
            steps: 200,
            degenerate_steps: 10,
        },
        Tier::Standard => Plan {
            n: 12,
            steps: 500,
            degenerate_steps: 50,
        },
        Tier::Full => Plan {
            n: 16,
            steps: 1500,
            degenerate_steps: 200,
        },
    }
}

fn variant_key(v: Correction) -> &'static str {
    match v {
        Correction::Fpm => "fpm",
        Correction::GradientOnly => "gradient_only",
        Correction::None => "none",
    }
}

fn smoothing_key(s: SmoothingModel) -> &'static str {
    match s {
        SmoothingModel::ConstantScalar => "scalar",
        SmoothingModel::Tensor => "tensor",
        _ => "other",
    }
}

fn config(correction: Correction, smoothing: SmoothingModel, cfl: f64) -> SolverConfig {
    SolverConfig {
        cfl,
        smoothing,
        operator: OperatorConfig {
            correction,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// A free `n x n` block with a smooth rotating and expanding velocity field of ~`V0`.
fn block(n: usize, mat: &Material) -> Particles<2> {
    let mut p = Particles::<2>::new();
    let l = n as f64 * DX;
    for j in 0..n {
        for i in 0..n {
            let x = Vect::<2>::new((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
            let mut v = Vect::<2>::zeros();
            for k in 0..2 {
                v[k] = 0.7 * V0 * (std::f64::consts::PI * x[(k + 1) % 2] / l).sin()
                    + 0.6 * V0 * (x[k] / l - 0.5);
            }
            p.push(x, v, mat.rho0 * DX * DX, mat.rho0, ETA * DX, 0, 0);
        }
    }
    p
}

fn max_speed(p: &Particles<2>) -> f64 {
    p.v.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// Outcome of one fixed-step run at one Courant number.
fn stable_at(n: usize, steps: usize, c: Correction, s: SmoothingModel, cfl: f64) -> Result<(), String> {
    let mat = material::paper_steel_elastic();
    let p = block(n, &mat);
    let np = p.len();
    let v0 = max_speed(&p);
    let mut solver = Solver::new(
        State::new(p, vec![None; np]),
        vec![mat],
        Domain::open(),
        config(c, s, cfl),
    )
    .map_err(|e| e.to_string())?;
    for _ in 0..steps {
        solver.step().map_err(|e| e.to_string())?;
        let vm = max_speed(&solver.state.particles);
        let d = solver.diagnostics();
        if !vm.is_finite() || vm > GROWTH * v0 || !(d.kinetic + d.internal).is_finite() {
            return Err(format!(
                "step {}: max |v| = {} m/s > {GROWTH} x initial {} m/s",
                solver.state.step,
                fmt_num(vm),
                fmt_num(v0)
            ));
        }
    }
    Ok(())
}

struct CflRow {
    correction: Correction,
    smoothing: SmoothingModel,
    max_stable: f64,
    runs: usize,
    first_failure: String,
}

/// Deterministic bisection on `cfl` in [CFL_LO, CFL_HI] to CFL_TOL.
fn bisect(n: usize, steps: usize, c: Correction, s: SmoothingModel) -> CflRow {
    let mut runs = 0;
    let mut first_failure = String::new();
    let mut test = |cfl: f64, runs: &mut usize| {
        *runs += 1;
        match stable_at(n, steps, c, s, cfl) {
            Ok(()) => true,
            Err(e) => {
                first_failure = format!("cfl {}: {e}", fmt_num(cfl));
                false
            }
        }
    };
    let max_stable = if !test(CFL_LO, &mut runs) {
        0.0
    } else if test(CFL_HI, &mut runs) {
        CFL_HI
    } else {
        let (mut lo, mut hi) = (CFL_LO, CFL_HI);
        while hi - lo > CFL_TOL {
            let mid = 0.5 * (lo + hi);
            if test(mid, &mut runs) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    CflRow {
        correction: c,
        smoothing: s,
        max_stable,
        runs,
        first_failure,
    }
}

// ---------------------------------------------------------------------------------------------
// Part 2: degenerate neighbourhoods
// ---------------------------------------------------------------------------------------------

struct DegenerateRow {
    case: &'static str,
    correction: Correction,
    particles: usize,
    op_fallbacks: usize,
    solver_fallbacks: u64,
    steps: u64,
    error: Option<String>,
}

impl DegenerateRow {
    fn ok(&self) -> bool {
        match &self.error {
            // Continued: the fallbacks are counted (zero is legitimate for `none`, which has no
            // correction to fall back from, and for a neighbourhood that stays well-posed).
            None => true,
            Some(e) => e.contains("step ") && e.contains("t = ") && e.contains("particle"),
        }
    }
}

fn degenerate_sets() -> Vec<(&'static str, Vec<Vect<2>>)> {
    let mut lone = Vec::new();
    for j in 0..5 {
        for i in 0..5 {
            lone.push(Vect::<2>::new(i as f64 * DX, j as f64 * DX));
        }
    }
    // Just inside the support of the right column only.
    lone.push(Vect::<2>::new(4.0 * DX + 2.2 * DX, 2.0 * DX));
    let row: Vec<Vect<2>> = (0..8).map(|i| Vect::<2>::new(i as f64 * DX, 0.0)).collect();
    let pair = vec![Vect::<2>::new(0.0, 0.0), Vect::<2>::new(DX, 0.0)];
    vec![
        ("lone particle next to a block", lone),
        ("collinear row", row),
        ("two-particle fragment", pair),
    ]
}

fn degenerate_one(case: &'static str, x: &[Vect<2>], c: Correction, steps: usize) -> DegenerateRow {
    let mat = material::paper_steel_elastic();
    let np = x.len();
    let h = ETA * DX;
    let vol = vec![DX * DX; np];
    let g = vec![Mat::<2>::identity() / h; np];
    let opcfg = OperatorConfig {
        correction: c,
        ..Default::default()
    };
    let op = build_from_tensors(x, &vol, &g, &Domain::open(), opcfg);
    let op_fallbacks = op.fallbacks.total();
    let mut p = Particles::<2>::new();
    for (k, xi) in x.iter().enumerate() {
        let v = Vect::<2>::new(V0 * (k as f64 * 0.7).sin(), V0 * (k as f64 * 1.3).cos());
        p.push(*xi, v, mat.rho0 * DX * DX, mat.rho0, h, 0, 0);
    }
    let mut row = DegenerateRow {
        case,
        correction: c,
        particles: np,
        op_fallbacks,
        solver_fallbacks: 0,
        steps: 0,
        error: None,
    };
    let cfg = config(c, SmoothingModel::Tensor, 0.3);
    let mut solver = match Solver::new(State::new(p, vec![None; np]), vec![mat], Domain::open(), cfg) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(e.to_string());
            return row;
        }
    };
    for _ in 0..steps {
        if let Err(e) = solver.step() {
            row.error = Some(e.to_string());
            break;
        }
    }
    row.steps = solver.state.step;
    row.solver_fallbacks = solver.fallbacks_total;
    row
}

// ---------------------------------------------------------------------------------------------
// Part 3: bad inputs
// ---------------------------------------------------------------------------------------------

/// A small valid scene (100 particles), the seed of the generator.
const BASE: &str = r#"[scene]
name = "stability-base"
dimension = 2

[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 2e-9
cfl = 0.3
output_every = 1e-9

[[materials]]
name = "steel"
preset = "paper-steel-elastic"

[[bodies]]
name = "block"
material = "steel"
velocity = [0.0, 0.0]
shapes = [ { type = "box", min = [-5e-6, -5e-6], max = [5e-6, 5e-6] } ]
"#;

/// Inline material with a negative shear modulus: Poisson ratio above 0.5.
const BAD_NU: &str = r#"
[[materials]]
name = "bad"
rho0 = 7900.0
eos = { type = "linear", bulk_modulus = 160e9 }
strength = { type = "elastic", shear_modulus = -77e9 }
"#;

/// A second body over the first.
const OVERLAP: &str = r#"
[[bodies]]
name = "ghost"
material = "steel"
shapes = [ { type = "box", min = [-2e-6, -2e-6], max = [2e-6, 2e-6] } ]
"#;

/// The malformed inputs: (kind, text).
fn bad_inputs() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    // Truncations at every ~20th byte (on char boundaries; the text is ASCII).
    let mut k = 7;
    while k < BASE.len() {
        out.push(("truncation", BASE[..k].to_owned()));
        k += 20;
    }
    // Wrong types / bad values for every `key = value` line, and unknown fields per table.
    let lines: Vec<&str> = BASE.lines().collect();
    let replacements = [
        "\"oops\"",
        "true",
        "[1.0, 2.0]",
        "-1.0",
        "0",
        "{ a = 1 }",
        "",
        "nan",
    ];
    for (li, line) in lines.iter().enumerate() {
        if let Some(eq) = line.find(" = ") {
            for r in replacements {
                let mut l2 = lines.clone();
                let new = format!("{} = {r}", &line[..eq]);
                l2[li] = &new;
                out.push(("wrong value", l2.join("\n")));
            }
        } else if line.starts_with('[') {
            let mut l2: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l2.insert(li + 1, "bogus_field = 1".to_owned());
            out.push(("unknown field", l2.join("\n")));
        }
    }
    // Negative density (inline material), dx, end.
    out.push((
        "negative density",
        BASE.replace(
            "preset = \"paper-steel-elastic\"",
            "rho0 = -7900.0\neos = { type = \"linear\", bulk_modulus = 160e9 }\nstrength = { type = \"none\" }",
        ),
    ));
    out.push(("negative dx", BASE.replace("dx = 1e-6", "dx = -1e-6")));
    out.push(("negative end", BASE.replace("end = 2e-9", "end = -2e-9")));
    let bad_nu = format!("{BASE}{BAD_NU}").replace("material = \"steel\"", "material = \"bad\"");
    out.push(("nu out of range", bad_nu));
    let bad_k = format!("{BASE}{BAD_NU}")
        .replace("shear_modulus = -77e9", "shear_modulus = 77e9")
        .replace("bulk_modulus = 160e9", "bulk_modulus = -160e9")
        .replace("material = \"steel\"", "material = \"bad\"");
    out.push(("nu out of range", bad_k));
    out.push(("overlapping bodies", format!("{BASE}{OVERLAP}")));
    out
}

#[derive(Default)]
struct BadInputs {
    tried: usize,
    errors: usize,
    accepted: usize,
    panicked: usize,
    unnamed: usize,
    rows: Vec<(usize, &'static str, String)>,
}

fn run_bad_inputs() -> BadInputs {
    let mut b = BadInputs::default();
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    for (k, (kind, text)) in bad_inputs().into_iter().enumerate() {
        b.tried += 1;
        let source = format!("bad-input-{k}.toml");
        let outcome = match panic::catch_unwind(AssertUnwindSafe(|| Scene::from_toml_str(&text, &source))) {
            Err(_) => {
                b.panicked += 1;
                "PANICKED".to_owned()
            }
            Ok(Ok(_)) => {
                b.accepted += 1;
                "accepted".to_owned()
            }
            Ok(Err(e)) => {
                b.errors += 1;
                let msg = e.to_string();
                if e.field.is_empty() && (e.file != source || !msg.contains(&source)) {
                    b.unnamed += 1;
                }
                msg
            }
        };
        b.rows.push((k, kind, outcome));
    }
    panic::set_hook(hook);
    b
}

impl Check for Stability {
    fn name(&self) -> &'static str {
        "stability"
    }

    fn description(&self) -> &'static str {
        "Largest stable Courant number per variant, degenerate neighbourhoods, malformed scene inputs"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let mut rep = CheckReport::new(self.name(), ctx.tier);
        let mut md = String::new();

        // Part 1.
        let mut cfl_rows = Vec::new();
        for c in Correction::ALL {
            for s in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
                let r = bisect(plan.n, plan.steps, c, s);
                rep.metric(
                    format!("max_stable_cfl_{}_{}", variant_key(c), smoothing_key(s)),
                    r.max_stable,
                );
                cfl_rows.push(r);
            }
        }
        let _ = writeln!(
            md,
            "## Largest stable Courant number\n\nFree {n}x{n} 2D block, paper-steel-elastic, \
             initial max |v| ~ {v} m/s, {steps} steps per run; stable = no guard tripped and \
             max |v| <= {GROWTH} x initial. Bisection on cfl in [{CFL_LO}, {CFL_HI}] to \
             {CFL_TOL}; 0 = unstable even at {CFL_LO}.\n",
            n = plan.n,
            v = fmt_num(V0),
            steps = plan.steps
        );
        let rows: Vec<Vec<String>> = cfl_rows
            .iter()
            .map(|r| {
                vec![
                    r.correction.name().to_owned(),
                    smoothing_key(r.smoothing).to_owned(),
                    fmt_num(r.max_stable),
                    r.runs.to_string(),
                    r.first_failure.clone(),
                ]
            })
            .collect();
        md.push_str(&md_table(
            &[
                "correction",
                "smoothing",
                "max stable cfl",
                "runs",
                "last failure seen",
            ],
            &rows,
        ));
        let mut t = Table::new(
            "cfl",
            &[
                "correction",
                "smoothing",
                "max_stable_cfl",
                "runs",
                "last_failure",
            ],
        );
        for r in &cfl_rows {
            t.push(vec![
                r.correction.name().into(),
                smoothing_key(r.smoothing).into(),
                r.max_stable.into(),
                r.runs.into(),
                r.first_failure.clone().into(),
            ]);
        }
        rep.table(t);

        // Part 2.
        let mut deg = Vec::new();
        for (case, x) in degenerate_sets() {
            for c in Correction::ALL {
                deg.push(degenerate_one(case, &x, c, plan.degenerate_steps));
            }
        }
        let deg_fallbacks: usize = deg.iter().map(|d| d.op_fallbacks).sum();
        let deg_ok = deg.iter().all(DegenerateRow::ok);
        rep.metric("degenerate_fallbacks_counted", deg_fallbacks as f64);
        rep.metric(
            "degenerate_cases_failed",
            deg.iter().filter(|d| !d.ok()).count() as f64,
        );
        let _ = writeln!(
            md,
            "\n## Degenerate neighbourhoods\n\nOperator built with `build_from_tensors` \
             (scalar `G = I/h`), then up to {} solver steps (tensor smoothing, cfl 0.3).\n",
            plan.degenerate_steps
        );
        let rows: Vec<Vec<String>> = deg
            .iter()
            .map(|d| {
                vec![
                    d.case.to_owned(),
                    d.correction.name().to_owned(),
                    d.particles.to_string(),
                    d.op_fallbacks.to_string(),
                    d.solver_fallbacks.to_string(),
                    d.steps.to_string(),
                    d.error.clone().unwrap_or_else(|| "continued".into()),
                    if d.ok() { "yes" } else { "**no**" }.to_owned(),
                ]
            })
            .collect();
        md.push_str(&md_table(
            &[
                "case",
                "correction",
                "particles",
                "operator fallbacks",
                "solver fallback particle-steps",
                "steps",
                "outcome",
                "ok",
            ],
            &rows,
        ));
        let mut t = Table::new(
            "degenerate",
            &[
                "case",
                "correction",
                "particles",
                "op_fallbacks",
                "solver_fallbacks",
                "steps",
                "error",
            ],
        );
        for d in &deg {
            t.push(vec![
                d.case.into(),
                d.correction.name().into(),
                d.particles.into(),
                d.op_fallbacks.into(),
                d.solver_fallbacks.into(),
                d.steps.into(),
                d.error.clone().unwrap_or_default().into(),
            ]);
        }
        rep.table(t);

        // Part 3.
        let b = run_bad_inputs();
        rep.metric("bad_inputs_tried", b.tried as f64);
        rep.metric("bad_inputs_errors", b.errors as f64);
        rep.metric("bad_inputs_accepted", b.accepted as f64);
        rep.metric("bad_inputs_panicked", b.panicked as f64);
        rep.metric("bad_inputs_errors_unnamed", b.unnamed as f64);
        let _ = writeln!(
            md,
            "\n## Bad inputs\n\n{} malformed scene texts: {} errors returned, {} accepted \
             (e.g. truncations that happen to be valid), {} panics, {} errors naming neither \
             a field nor the file. Full list in `bad_inputs.csv`.\n",
            b.tried, b.errors, b.accepted, b.panicked, b.unnamed
        );
        let mut t = Table::new("bad_inputs", &["index", "kind", "outcome"]);
        for (k, kind, outcome) in &b.rows {
            t.push(vec![
                (*k).into(),
                (*kind).into(),
                outcome.replace('\n', " ").into(),
            ]);
        }
        rep.table(t);

        let _ = writeln!(
            md,
            "\n## Not done\n\n* No snapshot test of the metrics.\n* Stability is judged by \
             max |v| growth only (plus the solver guards), not by a separate energy bound.\n\
             * The bisection assumes stability is monotone in cfl (not verified).\n* The \
             degenerate cases run in 2D only, without viscosity or contact."
        );
        rep.md(md);

        let pass = b.panicked == 0 && b.unnamed == 0 && deg_ok;
        let fpm_tensor = cfl_rows
            .iter()
            .find(|r| r.correction == Correction::Fpm && r.smoothing == SmoothingModel::Tensor)
            .map_or(0.0, |r| r.max_stable);
        rep.verdict(
            pass,
            format!(
                "{} bad inputs, {} panics; degenerate cases {}; max stable cfl fpm/tensor {}",
                b.tried,
                b.panicked,
                if deg_ok { "all handled" } else { "NOT all handled" },
                fmt_num(fpm_tensor)
            ),
        );
        Ok(rep)
    }
}
