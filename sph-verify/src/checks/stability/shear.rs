//! Extreme kernel anisotropy under sustained shear: a `paper-steel` block, periodic along x,
//! in simple shear `v_x = gamma_dot (y - y_c)`, kept going by two prescribed rows at the top
//! and at the bottom that move with the same linear field, up to a total shear `gamma`. The
//! tensor smoothing follows the deformation (`G = G0 F^-1`), so its aspect ratio grows like
//! `gamma^2` (10.9 at gamma = 3, 17.9 at gamma = 4) and its shortest principal length shrinks,
//! which shrinks the time step and the neighbour count across the short axis. Variants: tensor
//! without limiter, tensor with the limiter (`max_aspect_ratio = LIMIT`), constant scalar as
//! the reference; fpm and plain SPH. Measured: the largest aspect ratio reached, the limiter
//! count (particle-steps in which it acted), the smallest time step against the first, and
//! survival.

use std::fmt::Write as _;

use sph_core::material;
use sph_core::operator::Correction;
use sph_core::smoothing::AnisotropyLimiter;
use sph_core::{SmoothingModel, Vect};

use super::common::{self, corr_key, RunStats};
use crate::box_scene::BoxBody;
use crate::check::{CheckReport, Table, Tier};
use crate::plot::{self, Series};
use crate::report::{fmt_num, md_table};

/// Lattice spacing (m).
const DX: f64 = 1e-4;
/// Velocity of the top and bottom rows relative to the centre (m/s).
const V: f64 = 1000.0;
/// Limiter bound on the aspect ratio.
pub const LIMIT: f64 = 4.0;
/// Prescribed rows at the top and at the bottom.
const DRIVER_ROWS: usize = 2;

struct Plan {
    nx: usize,
    ny: usize,
    gamma: f64,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            nx: 24,
            ny: 16,
            gamma: 3.0,
        },
        Tier::Standard => Plan {
            nx: 32,
            ny: 20,
            gamma: 4.0,
        },
        Tier::Full => Plan {
            nx: 48,
            ny: 32,
            gamma: 4.0,
        },
    }
}

fn limited() -> SmoothingModel {
    SmoothingModel::TensorLimited(AnisotropyLimiter {
        max_aspect_ratio: Some(LIMIT),
        ..Default::default()
    })
}

fn variant_name(s: SmoothingModel) -> &'static str {
    match s {
        SmoothingModel::ConstantScalar => "scalar",
        SmoothingModel::Tensor => "unlimited",
        SmoothingModel::TensorLimited(_) => "limited",
        SmoothingModel::DensityScaled { .. } => "density_scaled",
    }
}

/// Aspect ratio of the tensor kernel `G = G0 F^-1` (isotropic `G0`) after homogeneous simple
/// shear `F = [[1, gamma], [0, 1]]`: the principal stretches satisfy
/// `lambda^2 = 1 + gamma^2/2 +- gamma sqrt(1 + gamma^2/4)` with `lambda_1 lambda_2 = 1`, so the
/// aspect ratio `lambda_1 / lambda_2 = lambda_1^2`.
pub fn homogeneous_shear_aspect(gamma: f64) -> f64 {
    1.0 + 0.5 * gamma * gamma + gamma * (1.0 + 0.25 * gamma * gamma).sqrt()
}

/// Largest kernel aspect ratio against the shear reached, every `HISTORY_EVERY` steps.
const HISTORY_EVERY: u64 = 10;

fn run_one(plan: &Plan, c: Correction, s: SmoothingModel) -> (RunStats, Vec<(f64, f64)>) {
    let mat = material::paper_steel();
    let h = plan.ny as f64 * DX;
    let yc = 0.5 * h;
    let gamma_dot = 2.0 * V / h;
    let band = DRIVER_ROWS as f64 * DX;
    let (w, zero) = (plan.nx as f64 * DX, vec![0.0; 2]);
    let built = common::scene(
        "shear",
        DX,
        vec![mat],
        vec![BoxBody::new("block", zero.clone(), vec![w, h], zero)],
    )
    .and_then(|mut scene| {
        scene.domain.periodic[0] = Some((0.0, w));
        common::build_variant(&mut scene, c, s, 0.3, |init| {
            common::set_velocity(init, 0, |x| Vect::<2>::new(gamma_dot * (x[1] - yc), 0.0));
            // The driver bands keep their initial velocity.
            let p = &init.particles;
            init.prescribed =
                p.x.iter()
                    .zip(&p.v)
                    .map(|(x, v)| (x[1] < band || x[1] > h - band).then_some(*v))
                    .collect();
        })
    });
    let mut solver = match built {
        Ok((s, _)) => s,
        Err(e) => {
            let st = RunStats {
                error: Some(format!("setup: {e}")),
                ..Default::default()
            };
            return (st, Vec::new());
        }
    };
    let t_end = plan.gamma / gamma_dot;
    let mut history = vec![(0.0, common::aspect_max(&solver.state.particles))];
    let st = common::drive(
        &mut solver,
        t_end,
        500_000,
        |_| None,
        |sv| {
            if sv.state.step % HISTORY_EVERY == 0 {
                history.push((sv.state.t * gamma_dot, common::aspect_max(&sv.state.particles)));
            }
        },
    );
    (st, history)
}

/// A shear run: correction and smoothing.
type Job = (Correction, SmoothingModel);

/// Run the shear part; returns its Markdown section.
pub fn run(tier: Tier, rep: &mut CheckReport, findings: &mut Vec<String>) -> String {
    let plan = plan(tier);
    let jobs = vec![
        (Correction::Fpm, SmoothingModel::ConstantScalar),
        (Correction::Fpm, SmoothingModel::Tensor),
        (Correction::Fpm, limited()),
        (Correction::None, SmoothingModel::Tensor),
        (Correction::None, limited()),
    ];
    let runs = common::run_parallel(&jobs, |_| 1.0, |&(c, s)| run_one(&plan, c, s));
    let outs: Vec<RunStats> = runs.iter().map(|r| r.0.clone()).collect();
    let mut md = intro(&plan);
    let rows = runs_table(rep, &plan, &jobs, &outs);
    aspect_plot(rep, &mut md, &plan, &jobs, &runs);
    findings.push(finding(&plan, &jobs, &outs));
    md.push_str(&md_table(
        &[
            "correction",
            "smoothing",
            "survived",
            "steps",
            "gamma reached",
            "max aspect",
            "limiter count",
            "dt_min / dt_first",
            "energy err",
            "outcome",
        ],
        &rows,
    ));
    md
}

/// The section's setup paragraph.
fn intro(plan: &Plan) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Extreme kernel anisotropy under sustained shear\n\npaper-steel block {}x{} \
         (dx = {} mm), periodic in x, simple shear v_x = gamma_dot (y - y_c) with gamma_dot = \
         2 x {V} m/s / H, {DRIVER_ROWS} prescribed rows top and bottom, to gamma = {}; cfl \
         0.3. Limiter: max aspect ratio {LIMIT}. Limiter count: particle-steps in which it \
         acted.\n",
        plan.nx,
        plan.ny,
        DX * 1e3,
        plan.gamma
    );
    md
}

/// `shear.csv` and the per-run metrics; returns the report's rows.
fn runs_table(rep: &mut CheckReport, plan: &Plan, jobs: &[Job], outs: &[RunStats]) -> Vec<Vec<String>> {
    let mut t = Table::new(
        "shear",
        &[
            "correction",
            "smoothing",
            "survived",
            "steps",
            "t_reached",
            "gamma_reached",
            "aspect_max",
            "limiter_count",
            "dt_first",
            "dt_min",
            "energy_budget_err",
            "outcome",
        ],
    );
    let gamma_dot = 2.0 * V / (plan.ny as f64 * DX);
    let mut rows = Vec::new();
    for (&(c, s), st) in jobs.iter().zip(outs) {
        let vn = variant_name(s);
        let suffix = if c == Correction::Fpm {
            String::new()
        } else {
            format!("_{}", corr_key(c))
        };
        if s != SmoothingModel::ConstantScalar {
            rep.metric(format!("shear_aspect_max_{vn}{suffix}"), st.aspect_max);
            rep.metric(
                format!("shear_survived_{vn}{suffix}"),
                common::flag(st.survived()),
            );
        }
        if matches!(s, SmoothingModel::TensorLimited(_)) {
            rep.metric(format!("shear_limiter_count{suffix}"), st.limited as f64);
        }
        t.push(vec![
            c.name().into(),
            vn.into(),
            (if st.survived() { "yes" } else { "no" }).into(),
            st.steps.into(),
            st.t.into(),
            (st.t * gamma_dot).into(),
            st.aspect_max.into(),
            st.limited.into(),
            st.dt_first.into(),
            st.dt_min.into(),
            st.if_survived(st.energy_err),
            st.outcome().into(),
        ]);
        rows.push(vec![
            c.name().to_owned(),
            vn.to_owned(),
            st.survived_text().to_owned(),
            st.steps.to_string(),
            fmt_num(st.t * gamma_dot),
            fmt_num(st.aspect_max),
            st.limited.to_string(),
            fmt_num(if st.dt_first > 0.0 {
                st.dt_min / st.dt_first
            } else {
                0.0
            }),
            st.md_if_survived(st.energy_err),
            st.outcome(),
        ]);
    }
    rep.table(t);
    rows
}

/// The largest aspect ratio against the shear, beside homogeneous simple shear's.
fn aspect_plot(
    rep: &mut CheckReport,
    md: &mut String,
    plan: &Plan,
    jobs: &[Job],
    runs: &[(RunStats, Vec<(f64, f64)>)],
) {
    let series: Vec<Series> = jobs
        .iter()
        .zip(runs)
        .filter(|(j, _)| j.1 != SmoothingModel::ConstantScalar)
        .map(|(&(c, s), r)| Series::new(format!("{} / {}", c.name(), variant_name(s)), r.1.clone()))
        .chain(std::iter::once(Series::reference(
            "homogeneous simple shear",
            (0..=40)
                .map(|k| {
                    let g = plan.gamma * k as f64 / 40.0;
                    (g, homogeneous_shear_aspect(g))
                })
                .collect(),
        )))
        .collect();
    if let Ok(svg) = plot::linear(
        "sustained shear: largest kernel aspect ratio",
        "shear gamma",
        "max aspect ratio",
        &series,
    ) {
        rep.plot("shear_aspect", svg);
        let _ = writeln!(md, "\n![shear_aspect](shear_aspect.svg)\n");
    }
}

/// The finding: per tensor variant its largest aspect ratio and whether it survived.
fn finding(plan: &Plan, jobs: &[Job], outs: &[RunStats]) -> String {
    let text: Vec<String> = jobs
        .iter()
        .zip(outs)
        .filter(|(j, _)| j.1 != SmoothingModel::ConstantScalar)
        .map(|(&(c, s), st)| {
            format!(
                "{} / {}: aspect {}, {}{}",
                c.name(),
                variant_name(s),
                fmt_num(st.aspect_max),
                if st.survived() { "survived" } else { "stopped" },
                if st.survived() {
                    format!(
                        ", dt_min / dt_first {}",
                        fmt_num(st.dt_min / st.dt_first.max(f64::MIN_POSITIVE))
                    )
                } else {
                    format!(" ({})", st.outcome())
                }
            )
        })
        .collect();
    let homogeneous = homogeneous_shear_aspect(plan.gamma);
    format!(
        "**Sustained shear to gamma = {}** (homogeneous simple shear would give aspect {}): {}.",
        plan.gamma,
        fmt_num(homogeneous),
        text.join("; ")
    )
}
