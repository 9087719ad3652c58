//! Check `impact`: the paper's cylinder-on-substrate impacts (Cherepanov & Gerasimov, Fig. 2
//! and 3) in 2D plane strain and in 3D, constant scalar against tensor smoothing, quantified
//! with [`crate::impact_metrics::impact_metrics`] (METHOD.md §15.6).
//!
//! The scenes are the case files `cases/cylinder-impact-{800,200}-{2d,3d}-tensor.toml`
//! (compiled in), with the resolution, smoothing, correction, material, hourglass control and
//! (for the width study) substrate width varied here. `dx` is always `76 um / N` so that the
//! lattice is symmetric about the impact axis; the substrate thickness is rounded to a whole
//! number of rows (64 um exactly at dx = 4 and 2 um).
//!
//! **Pass criterion** (`pass_policy`): the method under test is tensor smoothing with the
//! `fpm` correction, so the check passes when every tensor/fpm run (every speed, dimension,
//! material, resolution, with or without hourglass control) reaches its end time, every run's
//! energy-budget error (at every output it reached) is below [`ENERGY_TOL`], the Fig. 2/3
//! figures are written, and, at the full tier, the tensor's geometry has converged: crater
//! depth, bar length and mushroom width of the main 2D runs change by at most
//! `convergence::CONV_TOL` between the two finest resolutions (module `convergence`). Below
//! the full tier the verdict is labelled a smoke test. A baseline run (constant scalar smoothing, or the `none` correction)
//! that stops on a solver guard is a finding (the paper claims scalar smoothing breaks down at
//! 800 m/s), listed in the report's failed-runs table and counted in
//! `runs_failed_baseline`, not a failure of the check. The paper's claims are reported
//! (yes / no / inconclusive), not required.

mod convergence;
mod figures;
mod plan;
mod report;
mod runs;
mod three_d;
pub mod width;

use figures::{marker_radius, pair_figure, particles_fig, particles_fig_coarse};
use plan::{jobs, plan};
use report::build_report;
use runs::{run_job, window};
use three_d::three_d_section;

use std::fmt::Write as _;
use std::time::Instant;

use crate::impact_metrics::{impact_metrics, ImpactGeometry, ImpactMetrics};
use sph_core::diagnostics::EnergyNorm;
use sph_core::diagnostics::SimulationError;
use sph_core::geometry::Shape;
use sph_core::material;
use sph_core::operator::Correction;
use sph_core::run::{build_solver, solver_config, RunError};
use sph_core::scene::{Scene, SmoothingKind};
use sph_core::smoothing;
use sph_core::solver::State;
use sph_core::Vect;

use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{self, ColourMode, ParticleFrame, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

/// Energy-budget error bound: `|E(t) - E(0)| / KE(0)` at every output, every run.
pub const ENERGY_TOL: f64 = 1e-8;
/// Hourglass-control coefficient of the hourglass runs.
pub const HOURGLASS_ALPHA: f64 = 0.1;
/// Bar half-width (the paper's cylinder radius), m.
const BAR_RADIUS: f64 = 38e-6;
/// Substrate thickness, m.
const SUBSTRATE_THICKNESS: f64 = 64e-6;
/// Longitudinal wave speed of the paper's steel, m/s.
const C_L: f64 = 8435.0;

const CASE_800: &str = include_str!("../../../cases/cylinder-impact-800-2d-tensor.toml");
const CASE_200: &str = include_str!("../../../cases/cylinder-impact-200-2d-tensor.toml");
const CASE_800_3D: &str = include_str!("../../../cases/cylinder-impact-800-3d-tensor.toml");
const CASE_200_3D: &str = include_str!("../../../cases/cylinder-impact-200-3d-tensor.toml");
/// Substrate half-width of the 3D 800 m/s runs (the 800 m/s 3D case files' plate), m.
const HALF_WIDTH_3D_800: f64 = 0.304e-3;
/// Substrate half-width of the 3D 200 m/s runs, m: the narrowest plate that check
/// `impact_width` finds within 1 % of an edge-free ±2.4 mm plate at every output (crater, bar
/// length, mushroom; 3D, dx = 15.2 um, both smoothings). The 3D 200 m/s case files carry the
/// edge-free plate itself, which is too large for this check's finer runs.
const HALF_WIDTH_3D_200: f64 = 0.6e-3;
/// The narrower substrate of the 3D width study (200 m/s): the 800 m/s plate, about half, m.
const HALF_WIDTH_3D_NARROW: f64 = 0.304e-3;

/// Substrate half-width of the 3D runs at impact speed `v` (m/s), m.
fn half_width_3d(v: u32) -> f64 {
    if v == 800 {
        HALF_WIDTH_3D_800
    } else {
        HALF_WIDTH_3D_200
    }
}

/// The check.
pub struct Impact;

/// One impact speed and its settings.
#[derive(Clone, Debug)]
struct Speed {
    v: u32,
    /// The paper's figure time.
    fig_t: f64,
    /// Output times (the last one is the end).
    outputs: Vec<f64>,
    /// Substrate half-width, m.
    half_width: f64,
    /// Why that width.
    width_reason: String,
}

impl Speed {
    fn key(&self) -> String {
        format!("v{}", self.v)
    }
}

fn speed_800() -> Speed {
    let end = 0.05e-6;
    let hw = 0.46e-3;
    Speed {
        v: 800,
        fig_t: 0.03e-6,
        outputs: vec![0.01e-6, 0.02e-6, 0.03e-6, 0.04e-6, end],
        half_width: hw,
        width_reason: format!(
            "±{:.2} mm ≥ 38 um + c_L t_end = {:.2} mm: the longitudinal wave has not yet \
             reached the lateral edges at the last output (t = {} us), so nothing from the \
             edges can act on the crater",
            hw * 1e3,
            (BAR_RADIUS + C_L * end) * 1e3,
            fmt_num(end * 1e6)
        ),
    }
}

fn speed_200() -> Speed {
    let hw = 2.4e-3;
    let fig = 0.55e-6;
    Speed {
        v: 200,
        fig_t: fig,
        outputs: vec![0.1e-6, 0.2e-6, 0.3e-6, 0.4e-6, 0.5e-6, fig],
        half_width: hw,
        width_reason: format!(
            "±{:.1} mm (the case file's 4.8 mm plate): a wave leaving the impact zone at \
             |x| = 38 um, reflected at a lateral edge, is back at the crater after \
             2 (W/2 - 38 um) / c_L = {:.3} us > {} us, the last output. (The stricter \
             one-way criterion ±(38 um + c_L t) = ±{:.2} mm would keep the edges from ever \
             being reached; the reflected wave, not the incident one, is what could alter the \
             crater, so the round trip is the right bound. It costs half the particles.)",
            hw * 1e3,
            2.0 * (hw - BAR_RADIUS) / C_L * 1e6,
            fig * 1e6,
            (BAR_RADIUS + C_L * fig) * 1e3
        ),
    }
}

/// What a run varies.
#[derive(Clone, Debug)]
struct Job {
    speed: Speed,
    /// 2 (plane strain) or 3.
    dim: usize,
    /// Substrate half-width in place of the speed's (the width study), m.
    half_width: Option<f64>,
    /// `dx = 76 um / n`.
    n: usize,
    preset: &'static str,
    smoothing: SmoothingKind,
    correction: Correction,
    hourglass: Option<f64>,
}

impl Job {
    fn dx(&self) -> f64 {
        2.0 * BAR_RADIUS / self.n as f64
    }
    fn smoothing_name(&self) -> &'static str {
        match self.smoothing {
            SmoothingKind::ConstantScalar => "scalar",
            SmoothingKind::Tensor => "tensor",
            other => other.name(),
        }
    }
    fn correction_name(&self) -> &'static str {
        match self.correction {
            Correction::Fpm => "fpm",
            Correction::GradientOnly => "gradient-only",
            Correction::None => "none",
        }
    }
    /// A short label: smoothing, then the variants that differ from the main study.
    fn variant(&self) -> String {
        let mut s = self.smoothing_name().to_owned();
        if self.correction != Correction::Fpm {
            s.push_str(&format!("+{}", self.correction_name()));
        }
        if self.hourglass.is_some() {
            s.push_str("+hg");
        }
        if self.preset != "paper-steel" {
            s.push_str(&format!("@{}", self.preset));
        }
        if let Some(hw) = self.half_width {
            s.push_str(&format!("@hw{}mm", fmt_num(hw * 1e3)));
        }
        s
    }
    /// The variant with its dimension, for tables that mix 2D and 3D.
    fn label(&self) -> String {
        format!("{}d {}", self.dim, self.variant())
    }
    fn is_main(&self) -> bool {
        self.correction == Correction::Fpm
            && self.hourglass.is_none()
            && self.preset == "paper-steel"
            && self.half_width.is_none()
    }
    /// The method under test: tensor smoothing with the fpm correction. Its runs must complete.
    fn is_method(&self) -> bool {
        self.smoothing == SmoothingKind::Tensor && self.correction == Correction::Fpm
    }
    /// Substrate half-width, m.
    fn substrate_half_width(&self) -> f64 {
        self.half_width.unwrap_or(if self.dim == 3 {
            half_width_3d(self.speed.v)
        } else {
            self.speed.half_width
        })
    }
}

/// Why a run stopped early: the solver guard's report, or a setup error.
#[derive(Clone, Debug)]
struct Failure {
    /// Step, time (s) and particle id of a solver guard (`None` for setup errors, and the
    /// particle for guards that concern the whole state, e.g. a collapsed time step).
    step: Option<u64>,
    time: Option<f64>,
    particle: Option<u32>,
    /// The cause, as the guard states it.
    cause: String,
    /// The whole message.
    message: String,
}

/// Metrics at one output time.
#[derive(Clone, Debug)]
struct Sample {
    t: f64,
    m: ImpactMetrics,
    energy_err: f64,
    steps: u64,
    wall: f64,
    eps_p_max: f64,
}

/// Particle positions and fields at the figure time (only the window near the impact).
#[derive(Clone, Debug, Default)]
struct Snapshot {
    t: f64,
    /// True if the run failed before the figure time and this is its last good state (the
    /// last state that passed every guard; pressure is then not available, NaN).
    last_good: bool,
    /// Dimension of the run (the vertical axis is `y` in 2D, `z` in 3D).
    dim: usize,
    xy: Vec<(f64, f64)>,
    body: Vec<f64>,
    eps_p: Vec<f64>,
    pressure: Vec<f64>,
}

#[derive(Clone, Debug)]
struct Outcome {
    job: Job,
    particles: usize,
    samples: Vec<Sample>,
    snapshot: Option<Snapshot>,
    wall: f64,
    steps: u64,
    error: Option<Failure>,
}

impl Outcome {
    fn at(&self, t: f64) -> Option<&Sample> {
        self.samples.iter().find(|s| (s.t - t).abs() <= 1e-6 * t)
    }
    fn energy_err_max(&self) -> f64 {
        self.samples.iter().map(|s| s.energy_err).fold(0.0, f64::max)
    }
}

/// The runs of a tier.
struct Plan {
    n800: Vec<usize>,
    n200: Vec<usize>,
    /// Resolution of the 800 m/s variants (none, hourglass).
    variant_n800: usize,
    /// Resolution of the 800 m/s material variants (printed yield, Mie-Grueneisen).
    material_n800: usize,
    /// Resolution of the 200 m/s variants.
    variant_n200: usize,
    /// 3D resolutions at 800 m/s; the first is also that of the 3D baseline (`none`).
    n3d800: Vec<usize>,
    /// 3D resolutions at 200 m/s; the first is also that of the width study (tensor).
    n3d200: Vec<usize>,
}

impl Check for Impact {
    fn name(&self) -> &'static str {
        "impact"
    }

    fn description(&self) -> &'static str {
        "the paper's steel bar on a 64 um steel plate at 200 and 800 m/s (2D plane strain and \
         3D): constant scalar against tensor smoothing (fpm; plain SPH baseline; hourglass control; \
         printed 1.2 MPa yield; Mie-Grueneisen steel), impact metrics against resolution, \
         figures like the paper's Fig. 2 and 3"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = progress::bar(jobs.len() as u64, "impact", ctx.progress);
        let mut runs = Vec::new();
        for job in &jobs {
            pb.set_message(format!("v{} {} N={}", job.speed.v, job.label(), job.n));
            runs.push(run_job(job));
            pb.inc(1);
        }
        pb.finish_and_clear();
        build_report(ctx.tier, &plan, &runs)
    }
}

/// The metrics, as (column name, unit scale, accessor). Lengths in um.
type Getter = fn(&ImpactMetrics) -> f64;
const METRICS: &[(&str, Getter)] = &[
    ("mixing_fraction", |m| m.mixing_fraction),
    ("mixing_depth", |m| m.mixing_depth),
    ("fragments", |m| m.fragments as f64),
    ("debris_particles", |m| m.debris_particles as f64),
    ("undersupported", |m| m.undersupported as f64),
    ("clustering_fraction", |m| m.clustering_fraction),
    ("min_spacing", |m| m.min_spacing),
    ("symmetry_rms", |m| m.symmetry_rms),
    ("symmetry_max", |m| m.symmetry_max),
    ("smoothness", |m| m.smoothness),
    ("aspect_max", |m| m.aspect_max),
    ("crater_depth_um", |m| m.crater_depth * 1e6),
    ("bar_length_um", |m| m.bar_length * 1e6),
    ("mushroom_width_um", |m| m.mushroom_width * 1e6),
];

fn metric(m: &ImpactMetrics, name: &str) -> f64 {
    METRICS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(f64::NAN, |(_, g)| g(m))
}

/// A verdict on a "lower is better for tensor" claim: yes if the tensor's value is below 0.8
/// of the scalar's, no (opposite) above 1.25 of it, no if both are at most `floor`, else
/// inconclusive (also used by check `impact_rz`).
pub(crate) fn lower_verdict(scalar: f64, tensor: f64, floor: f64) -> &'static str {
    if scalar.max(tensor) <= floor {
        "no (neither shows it)"
    } else if tensor < 0.8 * scalar {
        "yes"
    } else if tensor > 1.25 * scalar {
        "no (opposite)"
    } else {
        "inconclusive"
    }
}

/// `|a - b| / max(|a|, |b|)`, 0 when both are 0.
pub(crate) fn rel_diff(a: f64, b: f64) -> f64 {
    let s = a.abs().max(b.abs());
    if s == 0.0 {
        0.0
    } else {
        (a - b).abs() / s
    }
}

/// The pass criterion (module docs): at least one run, no tensor/fpm run failed, no run with
/// an energy-budget error at or above [`ENERGY_TOL`], the Fig. 2/3 figures written, and every
/// required convergence criterion met (`converged`; there are none below the full tier).
/// Baseline failures do not enter.
fn pass_policy(
    runs: usize,
    method_failed: usize,
    energy_bad: usize,
    figures_ok: bool,
    converged: bool,
) -> bool {
    runs > 0 && method_failed == 0 && energy_bad == 0 && figures_ok && converged
}

/// `v<speed> <label> dx=<um>` of each run, comma-separated (the verdict's run lists).
fn run_list(runs: &[&Outcome]) -> String {
    runs.iter()
        .map(|r| {
            format!(
                "v{} {} dx={}",
                r.job.speed.v,
                r.job.label(),
                fmt_num(r.job.dx() * 1e6)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests;
