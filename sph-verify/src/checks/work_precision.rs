//! Check `work_precision`: what each smoothing model, limiter cap, Courant number, `h/dx` and
//! the stabilisation buy, as error against run time (METHOD.md §15.12).
//!
//! Two problems, both axisymmetric (RZ, METHOD.md §16), the geometry they have:
//!
//! - `taylor_rz`: the copper Taylor anvil of check `taylor_rz` (same scene and measurements);
//!   the error of a run is the larger of its length and radius errors against the centres of
//!   the converged finite-element band (21.45 mm, 7.20 mm).
//! - `impact800_rz`: the paper's 800 m/s cylinder-on-plate impact of check `impact_rz`; the
//!   error is the largest relative error of crater depth, bar length and mushroom width
//!   against a reference from the baseline's own refinement (the Richardson estimate of its
//!   three finest levels where they are monotone, its finest level otherwise), so the
//!   baseline is judged against itself there and the other settings against it.
//!
//! Each *setting* ([`Config`]) is one point of the design space: smoothing model (constant
//! scalar, density-scaled, the paper's tensor, the tensor with the aspect-ratio limiter at
//! caps 2, 4, 8, 16), Courant number, `h/dx`, stabilisation (hourglass control with the
//! renewed reference, `alpha` = [`STAB_ALPHA`], reset strain [`STAB_RESET_STRAIN`]). The axes
//! are varied one at a time from the baseline (constant scalar, CFL 0.3, `h/dx` 1.3, no
//! stabilisation: the case files' settings), not as a full product, and each setting runs a
//! ladder of resolutions, so it draws a curve of error against cost.
//!
//! Cost is the CPU time of the run's thread ([`crate::parallel::thread_cpu_seconds`]), so
//! that runs side by side on a shared machine are comparable; wall time and steps are in the
//! runs table. The Pareto front of a problem is the set of runs no other run beats in both
//! error and cost. The recommended setting is the one whose error at the baseline's finest
//! cost (interpolated along its own ladder, log-log) is closest to the best setting's at that
//! cost, taken as the worst ratio over the two problems.
//!
//! The study is declarative ([`plan`] per tier, one typed [`Row`] per [`Job`], criteria
//! required or findings, the report generated from the rows). **Pass** (Standard, Full):
//! every completed run keeps the energy budget to round-off, every baseline run completes,
//! and the baseline's finest Taylor run is within [`BASELINE_TAYLOR_TOL`] of the FE band
//! centres. The rankings are findings: they are what the study measures, not a target. The
//! quick tier is a smoke test.

mod report;

use sph_core::scene::{Scene, SmoothingKind};
use sph_core::smoothing::AnisotropyLimiter;

use crate::check::{Check, CheckContext, CheckError, CheckReport, Tier};
use crate::checks::taylor_anvil::{LENGTH_REF_MM, RADIUS_REF_MM};
use crate::checks::{impact_rz, taylor_rz};
use crate::study::Refinement;

pub use crate::checks::taylor_rz::{STAB_ALPHA, STAB_RESET_STRAIN};

/// Energy-budget bound `|E - E0| / K0` of every completed run (round-off).
pub const ENERGY_TOL: f64 = 1e-12;
/// Required at Standard and Full: the baseline's finest Taylor run within this of the FE band
/// centres (length and radius; the radius target of check `taylor_rz`).
pub const BASELINE_TAYLOR_TOL: f64 = 0.03;
/// The cost budget of the recommendation: this multiple of the baseline's finest CPU time.
pub const BUDGET_FACTOR: f64 = 1.0;

/// The check.
pub struct WorkPrecision;

/// A problem of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Problem {
    /// The RZ Taylor anvil against the FE band centres.
    Taylor,
    /// The RZ 800 m/s impact against the baseline's extrapolation.
    Impact800,
}

impl Problem {
    /// Name in tables and metrics.
    pub fn name(self) -> &'static str {
        match self {
            Problem::Taylor => "taylor_rz",
            Problem::Impact800 => "impact800_rz",
        }
    }

    /// The quantities measured, in [`Row::values`] order.
    pub fn quantities(self) -> &'static [&'static str] {
        match self {
            Problem::Taylor => &["length", "radius"],
            Problem::Impact800 => &["crater_depth", "bar_length", "mushroom_width"],
        }
    }

    /// The unit the quantities are shown in, and metres per unit.
    pub fn unit(self) -> (&'static str, f64) {
        match self {
            Problem::Taylor => ("mm", 1e-3),
            Problem::Impact800 => ("um", 1e-6),
        }
    }

    /// The resolution: `R0 / dx` (Taylor, R0 = 3.2 mm) or bar radius over dx (impact, 38 um).
    pub fn resolution_label(self) -> &'static str {
        match self {
            Problem::Taylor => "R0/dx",
            Problem::Impact800 => "Rbar/dx",
        }
    }
}

/// The baseline's Courant number and `h/dx` (those of the case files).
pub const BASE_CFL: f64 = 0.3;
/// See [`BASE_CFL`].
pub const BASE_H_OVER_DX: f64 = 1.3;

/// One setting of the design space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// Smoothing model.
    pub smoothing: SmoothingKind,
    /// Aspect-ratio cap (only with `TensorLimited`).
    pub cap: Option<f64>,
    /// Courant number.
    pub cfl: f64,
    /// Initial `h / dx`.
    pub h_over_dx: f64,
    /// Hourglass control with the renewed reference.
    pub stabilised: bool,
}

impl Config {
    /// The baseline: constant scalar, CFL 0.3, `h/dx` 1.3, no stabilisation.
    pub const BASELINE: Config = Config {
        smoothing: SmoothingKind::ConstantScalar,
        cap: None,
        cfl: BASE_CFL,
        h_over_dx: BASE_H_OVER_DX,
        stabilised: false,
    };

    /// The baseline with another smoothing model.
    pub fn smoothing(smoothing: SmoothingKind) -> Config {
        Config {
            smoothing,
            ..Config::BASELINE
        }
    }

    /// The limited tensor at `cap`.
    pub fn limited(cap: f64) -> Config {
        Config {
            smoothing: SmoothingKind::TensorLimited,
            cap: Some(cap),
            ..Config::BASELINE
        }
    }

    /// Name in tables and metrics, e.g. `scalar`, `tensor`, `limited_4`, `scalar_cfl60`,
    /// `scalar_h105`, `scalar_hg`: the model, then each axis that differs from the baseline.
    pub fn name(&self) -> String {
        let mut s = match self.smoothing {
            SmoothingKind::ConstantScalar => "scalar".to_string(),
            SmoothingKind::DensityScaled => "density_scaled".to_string(),
            SmoothingKind::Tensor => "tensor".to_string(),
            SmoothingKind::TensorLimited => format!("limited_{}", self.cap.unwrap_or(0.0)),
        };
        if self.cfl != BASE_CFL {
            s.push_str(&format!("_cfl{:.0}", 100.0 * self.cfl));
        }
        if self.h_over_dx != BASE_H_OVER_DX {
            s.push_str(&format!("_h{:.0}", 100.0 * self.h_over_dx));
        }
        if self.stabilised {
            s.push_str("_hg");
        }
        s
    }

    /// True for the settings that vary the model only (the first plot of each problem); the
    /// others vary CFL, `h/dx` or the stabilisation.
    pub fn is_model_axis(&self) -> bool {
        self.cfl == BASE_CFL && self.h_over_dx == BASE_H_OVER_DX && !self.stabilised
    }

    fn apply(&self, s: &mut Scene) {
        s.discretisation.smoothing = self.smoothing;
        s.discretisation.limiter = self.cap.map(|c| AnisotropyLimiter {
            max_aspect_ratio: Some(c),
            ..Default::default()
        });
        s.discretisation.h_over_dx = self.h_over_dx;
        s.time.cfl = self.cfl;
        if self.stabilised {
            s.hourglass = Some(STAB_ALPHA);
            s.hourglass_reset_strain = Some(STAB_RESET_STRAIN);
        } else {
            s.hourglass = None;
            s.hourglass_reset_strain = None;
        }
    }

    /// Relative cost of a run at the same resolution (for scheduling the dearest first).
    fn cost_factor(&self) -> f64 {
        let model = match (self.smoothing, self.cap) {
            (SmoothingKind::Tensor, _) => 15.0,
            (SmoothingKind::TensorLimited, Some(c)) => c,
            _ => 1.0,
        };
        model
            * (BASE_CFL / self.cfl)
            * (self.h_over_dx / BASE_H_OVER_DX).powi(2)
            * if self.stabilised { 2.0 } else { 1.0 }
    }
}

/// One run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Job {
    /// The problem.
    pub problem: Problem,
    /// The setting.
    pub config: Config,
    /// Resolution ([`Problem::resolution_label`]).
    pub n: usize,
}

impl Job {
    fn cost(&self) -> f64 {
        let n = self.n as f64;
        n * n * n * self.config.cost_factor()
    }
}

/// The result of one run.
#[derive(Clone, Debug, Default)]
pub struct Row {
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// Wall time, s.
    pub wall: f64,
    /// CPU time of the run's thread, s (the cost axis).
    pub cpu: f64,
    /// The measured quantities ([`Problem::quantities`]), m.
    pub values: Vec<f64>,
    /// Largest `|E - E0| / K0` over the outputs reached.
    pub energy_err: f64,
    /// Largest kernel aspect ratio.
    pub aspect_max: f64,
    /// Largest equivalent plastic strain at the last output reached.
    pub eps_p_max: f64,
    /// Impact only: fraction of particles most of whose neighbours belong to the other body
    /// ([`crate::impact_metrics::ImpactMetrics::mixing_fraction`]).
    pub mixing: Option<f64>,
    /// Impact only: fraction of neighbour pairs closer than `0.3 dx`
    /// ([`crate::impact_metrics::ImpactMetrics::clustering_fraction`]).
    pub clustering: Option<f64>,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
}

/// The jobs of a tier: per problem, the settings and their resolution ladders.
pub struct Plan {
    /// `(problem, setting, resolutions)`; each ladder halves dx.
    pub ladders: Vec<(Problem, Config, Vec<usize>)>,
    /// Whether the targets are judged (Standard, Full); the quick tier is a smoke test.
    pub validate: bool,
}

/// The settings of the study at Standard and Full: the model axis, then CFL, `h/dx` and the
/// stabilisation varied from the baseline (and the stabilisation on the tensor).
fn settings() -> Vec<Config> {
    use SmoothingKind::*;
    let mut v = vec![
        Config::BASELINE,
        Config::smoothing(DensityScaled),
        Config::smoothing(Tensor),
    ];
    v.extend([2.0, 4.0, 8.0, 16.0].map(Config::limited));
    for cfl in [0.45, 0.6, 0.9] {
        v.push(Config {
            cfl,
            ..Config::BASELINE
        });
    }
    for h_over_dx in [1.05, 1.6] {
        v.push(Config {
            h_over_dx,
            ..Config::BASELINE
        });
    }
    v.push(Config {
        stabilised: true,
        ..Config::BASELINE
    });
    v.push(Config {
        stabilised: true,
        ..Config::limited(4.0)
    });
    v
}

/// The plan of a tier. Costs (one core, measured in `taylor_rz` and `impact_rz`): the
/// constant-scalar Taylor run takes 1, 8, 70 and 870 s at R0/dx = 8, 16, 32, 64, the tensor 11
/// and 240 s at 8 and 16; the 800 m/s scalar impact 1, 10, 62 and 730 s at N = 8, 16, 32, 64,
/// the tensor 2, 24 and 455 s at 8, 16, 32. So the tensor and the high caps stop one level
/// before the others.
pub fn plan(tier: Tier) -> Plan {
    use SmoothingKind::*;
    let heavy = |c: &Config| {
        c.smoothing == Tensor || c.cap.is_some_and(|cap| cap >= 16.0) || (c.stabilised && c.cap.is_some())
    };
    let mut ladders = Vec::new();
    match tier {
        Tier::Quick => {
            for c in [Config::BASELINE, Config::smoothing(Tensor), Config::limited(4.0)] {
                ladders.push((Problem::Taylor, c, vec![4]));
                ladders.push((Problem::Impact800, c, vec![4]));
            }
            ladders.push((
                Problem::Taylor,
                Config {
                    stabilised: true,
                    ..Config::BASELINE
                },
                vec![4],
            ));
        }
        Tier::Standard => {
            for c in settings() {
                let t = if heavy(&c) { vec![4, 8] } else { vec![4, 8, 16] };
                let i = if c == Config::BASELINE {
                    vec![4, 8, 16, 32]
                } else if heavy(&c) {
                    vec![4, 8]
                } else {
                    vec![4, 8, 16]
                };
                ladders.push((Problem::Taylor, c, t));
                ladders.push((Problem::Impact800, c, i));
            }
        }
        Tier::Full => {
            for c in settings() {
                let t = if c == Config::BASELINE {
                    vec![4, 8, 16, 32, 64]
                } else if heavy(&c) {
                    vec![4, 8, 16]
                } else {
                    vec![4, 8, 16, 32]
                };
                let i = if c == Config::BASELINE {
                    vec![4, 8, 16, 32, 64]
                } else if heavy(&c) {
                    vec![4, 8, 16]
                } else {
                    vec![4, 8, 16, 32]
                };
                ladders.push((Problem::Taylor, c, t));
                ladders.push((Problem::Impact800, c, i));
            }
        }
    }
    Plan {
        ladders,
        validate: tier != Tier::Quick,
    }
}

fn jobs(plan: &Plan) -> Vec<Job> {
    plan.ladders
        .iter()
        .flat_map(|(problem, config, ns)| {
            ns.iter().map(move |&n| Job {
                problem: *problem,
                config: *config,
                n,
            })
        })
        .collect()
}

/// The scene of a job: the problem's case scene at its resolution, with the setting applied.
pub fn scene_of(job: &Job) -> Result<Scene, String> {
    let mut s = match job.problem {
        Problem::Taylor => taylor_rz::scene_of(&taylor_rz::Job {
            geom: taylor_rz::Geom::Rz,
            smoothing: SmoothingKind::ConstantScalar,
            n: job.n,
            stab: taylor_rz::Stab::Off,
        })?,
        Problem::Impact800 => impact_rz::scene_of(&impact_job(job))?,
    };
    job.config.apply(&mut s);
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

fn impact_job(job: &Job) -> impact_rz::Job {
    impact_rz::Job {
        v: 800,
        smoothing: SmoothingKind::ConstantScalar,
        n: job.n,
    }
}

/// Run one job (errors become the row's `error`).
pub fn run_job(job: &Job) -> Row {
    let start = std::time::Instant::now();
    let cpu0 = crate::parallel::thread_cpu_seconds();
    let mut row = match scene_of(job) {
        Err(e) => Row {
            error: Some(format!("scene: {e}")),
            ..Default::default()
        },
        Ok(scene) => match job.problem {
            Problem::Taylor => {
                let mut r = taylor_rz::Row::default();
                taylor_rz::run_dim::<2>(&scene, scene.discretisation.dx, &mut r);
                Row {
                    particles: r.particles,
                    steps: r.steps,
                    values: vec![r.length, r.radius],
                    energy_err: r.energy_err,
                    aspect_max: r.aspect_max,
                    eps_p_max: r.eps_p_max,
                    error: r.error,
                    ..Default::default()
                }
            }
            Problem::Impact800 => {
                let mut r = impact_rz::Row {
                    dt_min: f64::INFINITY,
                    ..Default::default()
                };
                impact_rz::run_scene(&scene, &impact_job(job), &mut r);
                let ok = r.error.is_none();
                Row {
                    particles: r.particles,
                    steps: r.steps,
                    values: vec![r.m.crater_depth, r.m.bar_length, r.m.mushroom_width],
                    energy_err: r.energy_err,
                    aspect_max: r.aspect_max,
                    eps_p_max: r.eps_p_max,
                    mixing: ok.then_some(r.m.mixing_fraction),
                    clustering: ok.then_some(r.m.clustering_fraction),
                    error: r.error,
                    ..Default::default()
                }
            }
        },
    };
    row.wall = start.elapsed().as_secs_f64();
    row.cpu = match (cpu0, crate::parallel::thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => row.wall,
    };
    row
}

/// The reference of a problem's quantities.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// One value per quantity ([`Problem::quantities`] order), m.
    pub values: Vec<f64>,
    /// How it was obtained.
    pub how: &'static str,
    /// The baseline's level that *is* the reference for some quantity (its finest, where the
    /// Richardson estimate does not exist): that run is the yardstick, not a point of the
    /// study (its error would be zero by construction), so it is left out of the curves.
    pub reference_level: Option<usize>,
}

/// The reference of a problem; `None` if the baseline's ladder did not complete.
pub fn reference(problem: Problem, runs: &[(Job, Row)]) -> Option<Reference> {
    match problem {
        Problem::Taylor => Some(Reference {
            values: vec![LENGTH_REF_MM * 1e-3, RADIUS_REF_MM * 1e-3],
            how: "FE band centres",
            reference_level: None,
        }),
        Problem::Impact800 => {
            let base = ladder(problem, &Config::BASELINE, runs);
            if base.is_empty() || base.iter().any(|(_, r)| r.error.is_some()) {
                return None;
            }
            let finest = base[base.len() - 1].0;
            let mut reference_level = None;
            let values = (0..problem.quantities().len())
                .map(|q| {
                    let seq: Vec<f64> = base.iter().map(|(_, r)| r.values[q]).collect();
                    match Refinement::of(&seq, 2.0).and_then(|r| r.extrapolated) {
                        Some(e) => e,
                        None => {
                            reference_level = Some(finest);
                            seq[seq.len() - 1]
                        }
                    }
                })
                .collect();
            Some(Reference {
                values,
                how: if reference_level.is_some() {
                    "the baseline's Richardson estimate where its three finest levels are monotone with an order in [0.5, 4], else its finest level (then left out of the study's points)"
                } else {
                    "the baseline's Richardson estimate"
                },
                reference_level,
            })
        }
    }
}

/// The runs of one setting of a problem with their resolution, coarsest first.
fn ladder<'a>(problem: Problem, config: &Config, runs: &'a [(Job, Row)]) -> Vec<(usize, &'a Row)> {
    let mut v: Vec<(usize, &Row)> = runs
        .iter()
        .filter(|(j, _)| j.problem == problem && j.config == *config)
        .map(|(j, r)| (j.n, r))
        .collect();
    v.sort_by_key(|(n, _)| *n);
    v
}

/// The error of a completed run: the largest relative error of its quantities.
pub fn run_error(row: &Row, reference: &[f64]) -> Option<f64> {
    if row.error.is_some() || row.values.len() != reference.len() {
        return None;
    }
    let e = row
        .values
        .iter()
        .zip(reference)
        .map(|(v, r)| ((v - r) / r).abs())
        .fold(0.0, f64::max);
    e.is_finite().then_some(e)
}

/// Indices into `points` (cost, error) of the Pareto front: no other point has both a lower
/// or equal cost and a lower or equal error with one of them strictly lower. Sorted by cost.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The error of a ladder at cost `budget`: interpolation between the two runs around it
/// (runs sorted by cost), linear in `log cost` and in `log error` (in the error itself where
/// one of the two is zero); the error of the dearest run where the whole ladder is cheaper
/// (a finer run would only help); `None` where even its cheapest run costs more.
pub fn error_at(points: &[(f64, f64)], budget: f64) -> Option<f64> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(c, e)| *c > 0.0 && *e >= 0.0)
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let first = p.first()?;
    if budget < first.0 {
        return None;
    }
    for w in p.windows(2) {
        let ((c0, e0), (c1, e1)) = (w[0], w[1]);
        if budget <= c1 {
            let t = if c1 > c0 {
                (budget.ln() - c0.ln()) / (c1.ln() - c0.ln())
            } else {
                1.0
            };
            return Some(if e0 > 0.0 && e1 > 0.0 {
                (e0.ln() + t * (e1.ln() - e0.ln())).exp()
            } else {
                e0 + t * (e1 - e0)
            });
        }
    }
    p.last().map(|&(_, e)| e)
}

impl Check for WorkPrecision {
    fn name(&self) -> &'static str {
        "work_precision"
    }

    fn description(&self) -> &'static str {
        "Error against CPU time for every smoothing model, limiter cap, CFL number, h/dx and \
         the stabilisation, on the RZ Taylor anvil and the RZ 800 m/s impact; Pareto front, \
         recommended setting and the tensor's cost against the scalar's"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = crate::progress::bar(jobs.len() as u64, "work_precision", ctx.progress);
        let rows = crate::parallel::run_parallel(&jobs, Job::cost, |j| {
            let r = run_job(j);
            pb.inc(1);
            r
        });
        pb.finish_and_clear();
        let runs: Vec<(Job, Row)> = jobs.into_iter().zip(rows).collect();
        Ok(report::report(ctx.tier, &plan, &runs))
    }
}

#[cfg(test)]
mod tests;
