//! Impact speeds from 200 m/s to 6 km/s, 2D plane strain, `paper-steel` (linear EOS,
//! K = 466.7 GPa, G = 70 GPa, Y = 1.2 GPa) with the settings of the `impact` check: bulk
//! viscosity (linear 0.5, quadratic 1.0), continuum contact, cfl 0.3, h = 1.3 dx.
//!
//! * **blocks**: a steel block `n x n/2` moving down onto a steel block `n x n/2` at rest;
//! * **disk**: a steel disk of radius `n/4 dx` into a plate `2n x n/2`.
//!
//! Each run lasts three longitudinal transits of the target's thickness, `3 H / c_L` (at
//! 6 km/s the projectile travels about twice its own depth into the target by then). Per run:
//! survived (or the guard that tripped: step, time, particle, cause), the largest energy-budget
//! error `|E(t) - E(0)| / KE(0)`, the largest density ratio `rho / rho0` and the largest kernel
//! aspect ratio seen at any step. The linear EOS is not a shock EOS: at km/s speeds the
//! numbers describe the numerics, not steel.

use std::fmt::Write as _;

use sph_core::material;
use sph_core::operator::Correction;
use sph_core::solver::Viscosity;
use sph_core::SmoothingModel;

use super::common::{self, corr_key, smooth_key, RunStats};
use crate::box_scene::BoxBody;
use crate::check::{CheckReport, Table, Tier};
use crate::plot::{self, Series};
use crate::report::{fmt_num, md_table};

/// Impact speeds (m/s).
pub const SPEEDS: [u32; 5] = [200, 1000, 2000, 4000, 6000];
/// Lattice spacing (m), as in the paper's impacts.
const DX: f64 = 2e-6;
/// Longitudinal speed of paper-steel (m/s).
const C_L: f64 = 8435.0;

/// The two impact geometries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// Block on block.
    Blocks,
    /// Disk into a plate.
    Disk,
}

impl Geometry {
    fn name(self) -> &'static str {
        match self {
            Geometry::Blocks => "blocks",
            Geometry::Disk => "disk",
        }
    }
    /// Metric prefix: `v6000` for the blocks (the headline), `disk_v6000` for the disk.
    fn key(self, v: u32) -> String {
        match self {
            Geometry::Blocks => format!("v{v}"),
            Geometry::Disk => format!("disk_v{v}"),
        }
    }
}

fn n_of(tier: Tier) -> usize {
    match tier {
        Tier::Quick => 20,
        Tier::Standard => 32,
        Tier::Full => 64,
    }
}

fn run_one(n: usize, geo: Geometry, v: u32, c: Correction, s: SmoothingModel) -> (usize, RunStats) {
    let h = (n / 2) as f64 * DX;
    let vel = vec![0.0, -(v as f64)];
    let zero = vec![0.0; 2];
    // Projectile first (body 0), then the target (body 1) below it.
    let bodies = match geo {
        Geometry::Blocks => vec![
            BoxBody::new("projectile", vec![0.0, h], vec![n as f64 * DX, 2.0 * h], vel),
            BoxBody::new("target", zero.clone(), vec![n as f64 * DX, h], zero),
        ],
        Geometry::Disk => {
            let r = (n / 4) as f64 * DX;
            vec![
                BoxBody::disk("projectile", vec![n as f64 * DX, h + r], r, vel),
                BoxBody::new("target", zero.clone(), vec![(2 * n) as f64 * DX, h], zero),
            ]
        }
    };
    let built =
        common::scene("hypervelocity", DX, vec![material::paper_steel()], bodies).and_then(|mut scene| {
            scene.viscosity = Some(Viscosity {
                linear: 0.5,
                quadratic: 1.0,
            });
            common::build_variant(&mut scene, c, s, 0.3, |_| {})
        });
    let mut solver = match built {
        Ok((s, _)) => s,
        Err(e) => {
            return (
                0,
                RunStats {
                    error: Some(format!("setup: {e}")),
                    ..Default::default()
                },
            )
        }
    };
    let np = solver.len();
    let t_end = 3.0 * h / C_L;
    (np, common::drive(&mut solver, t_end, 200_000, |_| None, |_| {}))
}

/// One impact run: geometry, speed, correction, smoothing.
type Job = (Geometry, u32, Correction, SmoothingModel);
/// A run's particle count and statistics.
type Out = (usize, RunStats);

/// Run the impact-speed part; returns its Markdown section.
pub fn run(tier: Tier, rep: &mut CheckReport, findings: &mut Vec<String>) -> String {
    let n = n_of(tier);
    let mut jobs = Vec::new();
    for geo in [Geometry::Blocks, Geometry::Disk] {
        for v in SPEEDS {
            for (c, s) in common::all_variants() {
                jobs.push((geo, v, c, s));
            }
        }
    }
    let outs = common::run_parallel(
        &jobs,
        |j| f64::from(j.1) + C_L,
        |&(g, v, c, s)| run_one(n, g, v, c, s),
    );
    let mut md = intro(n);
    let (t, rows, failed) = runs_table(rep, &jobs, &outs);
    rep.metric("impact_runs_failed", failed as f64);
    findings.push(finding(&jobs, &outs, failed));
    rep.metric("impact_runs", jobs.len() as f64);
    rep.table(t);
    md.push_str(&md_table(
        &[
            "geometry",
            "speed (m/s)",
            "correction",
            "smoothing",
            "survived",
            "steps",
            "energy err",
            "max rho/rho0",
            "max aspect",
            "outcome",
        ],
        &rows,
    ));
    md.push_str(&survival_map(&jobs, &outs));
    figures(rep, &mut md, &jobs, &outs);
    md
}

/// The section's setup paragraph.
fn intro(n: usize) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Impact speeds 200 m/s to 6 km/s\n\npaper-steel (linear EOS, Y = 1.2 GPa), \
         viscosity 0.5 / 1.0, continuum contact, cfl 0.3, dx = {} um. Blocks: {n}x{h} on \
         {n}x{h}. Disk: radius {r} dx into a {w}x{h} plate. Each run to 3 H / c_L (H = {h} dx, \
         the target thickness). Energy error: largest |E - E0| / KE0 of the budget (failed for a \
         run that stopped); rho ratio and aspect ratio: largest over all particles and steps \
         (for a run that stopped: up to its last good step, which makes them the values that \
         preceded the failure); failed runs show the guard that stopped them.\n",
        DX * 1e6,
        h = n / 2,
        r = n / 4,
        w = 2 * n
    );
    md
}

/// `impact_speeds.csv`, the report's rows and the number of failed runs; the per-run metrics.
fn runs_table(rep: &mut CheckReport, jobs: &[Job], outs: &[Out]) -> (Table, Vec<Vec<String>>, usize) {
    let mut t = Table::new(
        "impact_speeds",
        &[
            "geometry",
            "speed",
            "correction",
            "smoothing",
            "particles",
            "survived",
            "steps",
            "t_reached",
            "energy_budget_err",
            "rho_ratio_max",
            "aspect_max",
            "eps_p_max",
            "outcome",
        ],
    );
    let mut rows = Vec::new();
    let mut failed = 0usize;
    for (&(g, v, c, s), (np, st)) in jobs.iter().zip(outs) {
        let key = g.key(v);
        let var = format!("{}_{}", corr_key(c), smooth_key(s));
        rep.metric(format!("{key}_survived_{var}"), common::flag(st.survived()));
        if !st.survived() {
            failed += 1;
        }
        if c == Correction::Fpm && s == SmoothingModel::Tensor && st.survived() {
            rep.metric(format!("{key}_rho_ratio_max_{var}"), st.rho_ratio_max);
            rep.metric(format!("{key}_aspect_max_{var}"), st.aspect_max);
        }
        t.push(vec![
            g.name().into(),
            v.into(),
            c.name().into(),
            smooth_key(s).into(),
            (*np).into(),
            (if st.survived() { "yes" } else { "no" }).into(),
            st.steps.into(),
            st.t.into(),
            st.if_survived(st.energy_err),
            st.rho_ratio_max.into(),
            st.aspect_max.into(),
            st.eps_p_max.into(),
            st.outcome().into(),
        ]);
        // Values up to the failure are shown in the Markdown table (marked by the outcome
        // column); the CSV marks them failed.
        rows.push(vec![
            g.name().to_owned(),
            v.to_string(),
            c.name().to_owned(),
            smooth_key(s).to_owned(),
            st.survived_text().to_owned(),
            st.steps.to_string(),
            st.md_if_survived(st.energy_err),
            fmt_num(st.rho_ratio_max),
            fmt_num(st.aspect_max),
            st.outcome(),
        ]);
    }
    (t, rows, failed)
}

/// The finding: the failed runs, the largest aspect ratio and energy error of a surviving run.
fn finding(jobs: &[Job], outs: &[Out], failed: usize) -> String {
    let list: Vec<String> = jobs
        .iter()
        .zip(outs)
        .filter(|(_, o)| !o.1.survived())
        .map(|(&(g, v, c, s), o)| {
            format!(
                "{} {v} m/s {} / {}: {}",
                g.name(),
                c.name(),
                smooth_key(s),
                o.1.outcome()
            )
        })
        .collect();
    let worst_aspect = jobs
        .iter()
        .zip(outs)
        .filter(|(_, o)| o.1.survived())
        .max_by(|a, b| a.1 .1.aspect_max.total_cmp(&b.1 .1.aspect_max))
        .map(|(&(g, v, c, s), o)| {
            format!(
                "{} at {} ({} {v} m/s {} / {})",
                fmt_num(o.1.aspect_max),
                fmt_num(o.1.rho_ratio_max),
                g.name(),
                c.name(),
                smooth_key(s)
            )
        })
        .unwrap_or_default();
    format!(
        "**Impacts 200 m/s - 6 km/s**: {failed} of {} runs did not survive{}. Largest kernel \
         aspect ratio of a surviving run, with its largest rho/rho0: {worst_aspect}. Largest \
         energy-budget error of a surviving run: {}.",
        jobs.len(),
        if list.is_empty() {
            String::new()
        } else {
            format!(": {}", list.join("; "))
        },
        fmt_num(
            outs.iter()
                .filter(|o| o.1.survived())
                .map(|o| o.1.energy_err)
                .fold(0.0, f64::max)
        )
    )
}

/// The survival map: speeds against variants, per geometry.
fn survival_map(jobs: &[Job], outs: &[Out]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "\nSurvival map (yes = reached 3 H / c_L):\n");
    let mut header = vec!["geometry".to_owned(), "variant".to_owned()];
    header.extend(SPEEDS.iter().map(|v| format!("{v} m/s")));
    let mut map_rows = Vec::new();
    for g in [Geometry::Blocks, Geometry::Disk] {
        for (c, s) in common::all_variants() {
            let mut row = vec![g.name().to_owned(), format!("{} / {}", c.name(), smooth_key(s))];
            for v in SPEEDS {
                let k = jobs
                    .iter()
                    .position(|j| *j == (g, v, c, s))
                    .map(|k| outs[k].1.survived_text().to_owned())
                    .unwrap_or_default();
                row.push(k);
            }
            map_rows.push(row);
        }
    }
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    md.push_str(&md_table(&hdr, &map_rows));
    md
}

/// Largest aspect ratio and density ratio against speed, per geometry; a failed run has no
/// point (the plot counts the skipped points in its caption).
fn figures(rep: &mut CheckReport, md: &mut String, jobs: &[Job], outs: &[Out]) {
    for g in [Geometry::Blocks, Geometry::Disk] {
        let mut aspect = Vec::new();
        let mut rho = Vec::new();
        for (c, s) in common::all_variants() {
            let label = format!("{} / {}", c.name(), smooth_key(s));
            let pts = |f: &dyn Fn(&RunStats) -> f64| -> Vec<(f64, f64)> {
                SPEEDS
                    .iter()
                    .filter_map(|&v| {
                        let k = jobs.iter().position(|j| *j == (g, v, c, s))?;
                        let st = &outs[k].1;
                        Some((f64::from(v), if st.survived() { f(st) } else { f64::NAN }))
                    })
                    .collect()
            };
            aspect.push(Series::new(label.clone(), pts(&|st| st.aspect_max)));
            rho.push(Series::new(label, pts(&|st| st.rho_ratio_max)));
        }
        let an = format!("impact_{}_aspect", g.name());
        let rn = format!("impact_{}_density", g.name());
        if let Ok(svg) = plot::loglog(
            &format!("{}: largest kernel aspect ratio (failed runs omitted)", g.name()),
            "impact speed (m/s)",
            "max aspect ratio",
            &aspect,
        ) {
            rep.plot(&an, svg);
            let _ = writeln!(md, "\n![{an}]({an}.svg)\n");
        }
        if let Ok(svg) = plot::linear(
            &format!("{}: largest density ratio (failed runs omitted)", g.name()),
            "impact speed (m/s)",
            "max rho / rho0",
            &rho,
        ) {
            rep.plot(&rn, svg);
            let _ = writeln!(md, "![{rn}]({rn}.svg)\n");
        }
    }
}
