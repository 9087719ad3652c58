//! Near-incompressible materials: `nu = 0.45, 0.49, 0.499` at fixed Young's modulus
//! (`E = 200 GPa`, `rho0 = 7870`), so the bulk modulus `K = E / (3 (1 - 2 nu))` grows to 167 E
//! and the longitudinal speed to 22 times the shear speed.
//!
//! * **Stability**: the free 2D block of the Courant-number study (smooth rotating and
//!   expanding velocity of 10 m/s), default Courant number 0.3, over two shear transit times
//!   `2 L / c_S` (the time step is set by `c_L`, so the step count grows with `c_L / c_S`);
//!   stable = no guard tripped, `max |v|` at most 3 x its initial value.
//! * **Wave speeds**: standing modes `v = V0 sin(k x) e` in a doubly periodic strip (one
//!   wavelength along x, 12 spacings across, so the strain is uniaxial), `e = x` for the
//!   longitudinal speed `c_L = sqrt((K + 4G/3)/rho)`, `e = y` for the shear speed
//!   `c_S = sqrt(G/rho)`. The mode amplitude `a(t) = sum m v.e sin(kX) / sum m sin^2(kX)`
//!   (reference positions `X`) starts at `V0` and oscillates as `V0 cos(omega t)`; `omega` is
//!   `pi / (t_up - t_down)` from its first downward and upward zero crossings (linear
//!   interpolation between steps). The time step is the solver's own CFL step.

use std::f64::consts::PI;
use std::fmt::Write as _;

use sph_core::operator::Correction;
use sph_core::solver::Solver;
use sph_core::{SmoothingModel, Vect};

use super::common::{self, corr_key, smooth_key, RunStats};
use crate::box_scene::BoxBody;
use crate::check::{Cell, CheckReport, Table, Tier};
use crate::report::{fmt_num, md_table};

/// Young's modulus (Pa), held fixed.
const E: f64 = 200e9;
/// Density (kg/m^3).
const RHO: f64 = 7870.0;
/// The Poisson ratios of the study.
pub const NUS: [f64; 3] = [0.45, 0.49, 0.499];
/// Lattice spacing (m).
const DX: f64 = 1e-3;
/// Courant number of every run here (the solver's default).
const CFL: f64 = 0.3;
/// Velocity amplitude of the free block (m/s).
const V_BLOCK: f64 = 10.0;
/// Strain amplitude of the standing modes.
const STRAIN: f64 = 1e-6;
/// Strip width in spacings (periodic: at least 2 support radii, 5.2 dx; METHOD.md §4).
const ACROSS: usize = 12;

/// Metric key of a Poisson ratio: 0.499 -> "nu0499".
pub fn nu_key(nu: f64) -> String {
    format!("nu0{}", format!("{nu}").trim_start_matches("0."))
}

struct Plan {
    block: usize,
    ppw: usize,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan { block: 8, ppw: 12 },
        Tier::Standard => Plan { block: 14, ppw: 20 },
        Tier::Full => Plan { block: 20, ppw: 32 },
    }
}

fn speeds(nu: f64) -> (f64, f64) {
    let k = E / (3.0 * (1.0 - 2.0 * nu));
    let g = E / (2.0 * (1.0 + nu));
    (((k + 4.0 * g / 3.0) / RHO).sqrt(), (g / RHO).sqrt())
}

fn block_run(n: usize, nu: f64, c: Correction, s: SmoothingModel) -> RunStats {
    let mat = common::elastic_material("near-incompressible", RHO, E, nu);
    let (_, c_s) = speeds(nu);
    let l = n as f64 * DX;
    let zero = vec![0.0; 2];
    let built = common::scene(
        "incompressible-block",
        DX,
        vec![mat],
        vec![BoxBody::new("block", zero.clone(), vec![l, l], zero)],
    )
    .and_then(|mut scene| {
        common::build_variant(&mut scene, c, s, CFL, |init| {
            common::set_velocity(init, 0, |x| {
                let mut v = Vect::<2>::zeros();
                for k in 0..2 {
                    v[k] = 0.7 * V_BLOCK * (PI * x[(k + 1) % 2] / l).sin() + 0.6 * V_BLOCK * (x[k] / l - 0.5);
                }
                v
            })
        })
    });
    let (mut solver, init) = match built {
        Ok(x) => x,
        Err(e) => {
            return RunStats {
                error: Some(format!("setup: {e}")),
                ..Default::default()
            }
        }
    };
    let v0 = init.particles.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let t_end = 2.0 * l / c_s;
    common::drive(
        &mut solver,
        t_end,
        1_000_000,
        |s| {
            let vm = s.state.particles.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
            (vm > 3.0 * v0)
                .then(|| format!("max |v| = {} m/s > 3 x initial {} m/s", fmt_num(vm), fmt_num(v0)))
        },
        |_| {},
    )
}

/// Result of one standing-mode run.
struct Wave {
    c_exact: f64,
    c_measured: Result<f64, String>,
    dt: f64,
    steps: u64,
}

impl Wave {
    fn rel_err(&self) -> Result<f64, String> {
        self.c_measured
            .clone()
            .map(|c| (c - self.c_exact).abs() / self.c_exact)
    }
}

fn wave_run(ppw: usize, nu: f64, c: Correction, shear: bool) -> Wave {
    let mat = common::elastic_material("near-incompressible", RHO, E, nu);
    let (c_l, c_s) = speeds(nu);
    let c_exact = if shear { c_s } else { c_l };
    let lambda = ppw as f64 * DX;
    let k = 2.0 * PI / lambda;
    let v0 = STRAIN * c_exact;
    let comp = usize::from(shear);
    let mut out = Wave {
        c_exact,
        c_measured: Err("not run".into()),
        dt: 0.0,
        steps: 0,
    };
    let zero = vec![0.0; 2];
    let width = ACROSS as f64 * DX;
    let built = common::scene(
        "incompressible-wave",
        DX,
        vec![mat],
        vec![BoxBody::new("strip", zero.clone(), vec![lambda, width], zero)],
    )
    .and_then(|mut scene| {
        scene.domain.periodic[0] = Some((0.0, lambda));
        scene.domain.periodic[1] = Some((0.0, width));
        common::build_variant_with(
            &mut scene,
            c,
            SmoothingModel::Tensor,
            CFL,
            |cfg| cfg.resort_every = 0,
            |init| {
                common::set_velocity(init, 0, |x| {
                    let mut v = Vect::<2>::zeros();
                    v[comp] = v0 * (k * x[0]).sin();
                    v
                })
            },
        )
    });
    let (mut solver, init) = match built {
        Ok(x) => x,
        Err(e) => {
            out.c_measured = Err(format!("setup: {e}"));
            return out;
        }
    };
    let p = &init.particles;
    let sin_k: Vec<f64> = p.x.iter().map(|x| (k * x[0]).sin()).collect();
    let norm: f64 = sin_k.iter().zip(&p.m).map(|(s, m)| m * s * s).sum();
    let amplitude = |s: &Solver<2>| -> f64 {
        let pp = &s.state.particles;
        (0..pp.len())
            .map(|i| pp.m[i] * pp.v[i][comp] * sin_k[pp.id[i] as usize])
            .sum::<f64>()
            / norm
    };
    let period = lambda / c_exact;
    let (mut t_prev, mut a_prev) = (0.0, amplitude(&solver));
    let mut crossings: Vec<f64> = Vec::new();
    while crossings.len() < 2 && solver.state.t < 1.5 * period {
        match solver.step() {
            Ok(dt) => out.dt = dt,
            Err(e) => {
                out.c_measured = Err(e.to_string());
                out.steps = solver.state.step;
                return out;
            }
        }
        let (t, a) = (solver.state.t, amplitude(&solver));
        if (a_prev > 0.0) != (a > 0.0) {
            crossings.push(t_prev + (t - t_prev) * a_prev / (a_prev - a));
        }
        (t_prev, a_prev) = (t, a);
    }
    out.steps = solver.state.step;
    out.c_measured = if crossings.len() == 2 {
        // a = V0 cos(omega t): zero crossings at T/4 and 3T/4.
        let omega = PI / (crossings[1] - crossings[0]);
        Ok(omega / k)
    } else {
        Err(format!(
            "amplitude crossed zero {} times in 1.5 periods",
            crossings.len()
        ))
    };
    out
}

/// A free-block stability run: Poisson's ratio, correction, smoothing.
type BlockJob = (f64, Correction, SmoothingModel);
/// A standing-wave run: Poisson's ratio, correction, shear (else longitudinal) mode.
type WaveJob = (f64, Correction, bool);

/// Run the near-incompressible part; returns its Markdown section.
pub fn run(tier: Tier, rep: &mut CheckReport, findings: &mut Vec<String>) -> String {
    let plan = plan(tier);
    let mut md = String::new();
    // Stability of the free block.
    let mut jobs = Vec::new();
    for nu in NUS {
        for (c, s) in common::all_variants() {
            jobs.push((nu, c, s));
        }
    }
    let stats = common::run_parallel(
        &jobs,
        |j| speeds(j.0).0 / speeds(j.0).1,
        |&(nu, c, s)| block_run(plan.block, nu, c, s),
    );
    let _ = writeln!(
        md,
        "## Near-incompressible materials\n\nE = {} GPa fixed, rho0 = {RHO}, linear EOS, \
         elastic; K = E / (3 (1 - 2 nu)). Stability: free {n}x{n} block, smooth velocity of \
         {V_BLOCK} m/s, cfl {CFL}, over two shear transits 2 L / c_S; stable = no guard, \
         max |v| <= 3 x initial.\n",
        E * 1e-9,
        n = plan.block
    );
    md.push_str(&block_section(rep, &jobs, &stats));

    // Wave speeds.
    let mut wjobs = Vec::new();
    for nu in NUS {
        for c in Correction::ALL {
            for shear in [false, true] {
                wjobs.push((nu, c, shear));
            }
        }
    }
    let waves = common::run_parallel(
        &wjobs,
        |j| if j.2 { speeds(j.0).0 / speeds(j.0).1 } else { 1.0 },
        |&(nu, c, shear)| wave_run(plan.ppw, nu, c, shear),
    );
    let _ = writeln!(
        md,
        "\nWave speeds: standing modes in a doubly periodic strip, {} particles per \
         wavelength, {ACROSS} across, tensor smoothing, cfl {CFL} (the solver's CFL step, set \
         by c_L); omega from the first two zero crossings of the mode amplitude.\n",
        plan.ppw
    );
    let rows = wave_table(rep, &wjobs, &waves);
    findings.push(finding(&plan, (&jobs, &stats), (&wjobs, &waves)));
    md.push_str(&md_table(
        &[
            "nu",
            "correction",
            "mode",
            "exact (m/s)",
            "measured (m/s)",
            "rel. error",
            "dt (s)",
            "steps",
        ],
        &rows,
    ));
    md
}

/// The block runs: `incompressible_stability.csv`, per-run metrics and the report's table.
fn block_section(rep: &mut CheckReport, jobs: &[BlockJob], stats: &[RunStats]) -> String {
    let mut md = String::new();
    let mut t = Table::new(
        "incompressible_stability",
        &[
            "nu",
            "K_over_G",
            "cL_over_cS",
            "correction",
            "smoothing",
            "stable",
            "dt_first",
            "dt_min",
            "steps",
            "energy_budget_err",
            "outcome",
        ],
    );
    let mut rows = Vec::new();
    for (&(nu, c, s), st) in jobs.iter().zip(stats) {
        let (cl, cs) = speeds(nu);
        let kg = (E / (3.0 * (1.0 - 2.0 * nu))) / (E / (2.0 * (1.0 + nu)));
        rep.metric(
            format!("{}_stable_{}_{}", nu_key(nu), corr_key(c), smooth_key(s)),
            common::flag(st.survived()),
        );
        t.push(vec![
            nu.into(),
            kg.into(),
            (cl / cs).into(),
            c.name().into(),
            smooth_key(s).into(),
            (if st.survived() { "yes" } else { "no" }).into(),
            st.dt_first.into(),
            st.dt_min.into(),
            st.steps.into(),
            st.if_survived(st.energy_err),
            st.outcome().into(),
        ]);
        rows.push(vec![
            fmt_num(nu),
            fmt_num(cl / cs),
            c.name().to_owned(),
            smooth_key(s).to_owned(),
            st.survived_text().to_owned(),
            fmt_num(st.dt_first),
            st.steps.to_string(),
            st.md_if_survived(st.energy_err),
            st.outcome(),
        ]);
    }
    rep.table(t);
    md.push_str(&md_table(
        &[
            "nu",
            "c_L/c_S",
            "correction",
            "smoothing",
            "stable",
            "dt (s)",
            "steps",
            "energy budget err",
            "outcome",
        ],
        &rows,
    ));

    md
}

/// The wave runs: `incompressible_waves.csv` and per-run metrics; returns the report's rows.
fn wave_table(rep: &mut CheckReport, wjobs: &[WaveJob], waves: &[Wave]) -> Vec<Vec<String>> {
    let mut t = Table::new(
        "incompressible_waves",
        &[
            "nu",
            "correction",
            "mode",
            "c_exact",
            "c_measured",
            "rel_err",
            "dt",
            "steps",
        ],
    );
    let mut rows = Vec::new();
    for (&(nu, c, shear), w) in wjobs.iter().zip(waves) {
        let mode = if shear { "shear c_S" } else { "longitudinal c_L" };
        let key = if shear { "cS" } else { "cL" };
        if let Ok(e) = w.rel_err() {
            rep.metric(format!("{}_{key}_rel_err_{}", nu_key(nu), corr_key(c)), e);
        }
        t.push(vec![
            nu.into(),
            c.name().into(),
            mode.into(),
            w.c_exact.into(),
            Cell::from(w.c_measured.clone()),
            Cell::from(w.rel_err()),
            w.dt.into(),
            w.steps.into(),
        ]);
        rows.push(vec![
            fmt_num(nu),
            c.name().to_owned(),
            mode.to_owned(),
            fmt_num(w.c_exact),
            w.c_measured
                .as_ref()
                .map_or_else(|e| format!("failed: {e}"), |v| fmt_num(*v)),
            w.rel_err().map_or_else(|_| "failed".into(), fmt_num),
            fmt_num(w.dt),
            w.steps.to_string(),
        ]);
    }
    rep.table(t);
    rows
}

/// The finding: unstable block runs, the time step's fall with c_L, the fpm wave-speed errors.
fn finding(
    plan: &Plan,
    (jobs, stats): (&[BlockJob], &[RunStats]),
    (wjobs, waves): (&[WaveJob], &[Wave]),
) -> String {
    let unstable: Vec<String> = jobs
        .iter()
        .zip(stats)
        .filter(|(_, st)| !st.survived())
        .map(|(&(nu, c, s), st)| format!("nu {nu} {} / {}: {}", c.name(), smooth_key(s), st.outcome()))
        .collect();
    let err_of = |nu: f64, shear: bool| -> String {
        wjobs
            .iter()
            .zip(waves)
            .find(|(j, _)| j.0 == nu && j.1 == Correction::Fpm && j.2 == shear)
            .map_or_else(
                || "missing".into(),
                |(_, w)| w.rel_err().map_or_else(|e| format!("failed ({e})"), fmt_num),
            )
    };
    let dt_of = |nu: f64| {
        jobs.iter()
            .zip(stats)
            .find(|(j, _)| j.0 == nu)
            .map_or(0.0, |(_, st)| st.dt_first)
    };
    format!(
        "**Near-incompressible**: {} of {} block runs unstable{}. The time step falls with c_L \
         (nu 0.45: {} s, 0.499: {} s, where c_L = {} c_S), so a shear transit costs {} x \
         more steps at nu = 0.499 than at 0.45. Wave speeds (fpm, {} ppw): c_L error {} / {} / {} and c_S error {} / {} / \
         {} at nu = 0.45 / 0.49 / 0.499: the dispersion error of the resolution, not degraded \
         by the stiffness.",
        unstable.len(),
        jobs.len(),
        if unstable.is_empty() {
            String::new()
        } else {
            format!(" ({})", unstable.join("; "))
        },
        fmt_num(dt_of(NUS[0])),
        fmt_num(dt_of(NUS[2])),
        fmt_num(speeds(NUS[2]).0 / speeds(NUS[2]).1),
        fmt_num(dt_of(NUS[0]) / dt_of(NUS[2]).max(f64::MIN_POSITIVE)),
        plan.ppw,
        err_of(NUS[0], false),
        err_of(NUS[1], false),
        err_of(NUS[2], false),
        err_of(NUS[0], true),
        err_of(NUS[1], true),
        err_of(NUS[2], true),
    )
}
