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
//! energy-budget error (at every output it reached) is below [`ENERGY_TOL`], and the Fig. 2/3
//! figures are written. A baseline run (constant scalar smoothing, or the `none` correction)
//! that stops on a solver guard is a finding (the paper claims scalar smoothing breaks down at
//! 800 m/s), listed in the report's failed-runs table and counted in
//! `runs_failed_baseline`, not a failure of the check. The paper's claims are reported
//! (yes / no / inconclusive), not required.

mod figures;
mod plan;
mod runs;
mod three_d;
pub mod width;

use figures::{marker_radius, pair_figure, particles_fig, particles_fig_coarse};
use plan::{jobs, plan};
use runs::{run_job, window};
use three_d::three_d_section;

use std::collections::BTreeMap;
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
/// an energy-budget error at or above [`ENERGY_TOL`], the Fig. 2/3 figures written. Baseline
/// failures do not enter.
fn pass_policy(runs: usize, method_failed: usize, energy_bad: usize, figures_ok: bool) -> bool {
    runs > 0 && method_failed == 0 && energy_bad == 0 && figures_ok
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

fn build_report(tier: Tier, plan: &Plan, runs: &[Outcome]) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("impact", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let speeds = [speed_800(), speed_200()];
    let failed: Vec<&Outcome> = runs.iter().filter(|r| r.error.is_some()).collect();
    let e_max = runs.iter().map(Outcome::energy_err_max).fold(0.0, f64::max);
    let e_bad: Vec<&Outcome> = runs.iter().filter(|r| r.energy_err_max() >= ENERGY_TOL).collect();

    // ---- time series CSV and the runs table ----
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
        let case = format!("cylinder-impact-{}-{}d-{}", j.speed.v, j.dim, j.variant());
        let hg: Cell = j.hourglass.map_or(Cell::Text("off".into()), Cell::Num);
        for s in &r.samples {
            let mut row: Vec<Cell> = vec![
                case.clone().into(),
                j.dim.into(),
                j.speed.v.into(),
                j.preset.into(),
                j.smoothing.name().into(),
                j.correction_name().into(),
                hg.clone(),
                (j.dx() * 1e6).into(),
                (s.t * 1e6).into(),
            ];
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
            let mut row: Vec<Cell> = vec![
                case.clone().into(),
                j.dim.into(),
                j.speed.v.into(),
                j.preset.into(),
                j.smoothing.name().into(),
                j.correction_name().into(),
                hg.clone(),
                (j.dx() * 1e6).into(),
                Cell::Failed(format!("run failed: {}", e.message)),
            ];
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
        rt.push(vec![
            j.dim.into(),
            j.speed.v.into(),
            j.variant().into(),
            j.preset.into(),
            j.smoothing.name().into(),
            j.correction_name().into(),
            hg,
            (j.dx() * 1e6).into(),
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
    }

    // ---- pass / verdict (the figures are checked at the end) ----
    let method_failed: Vec<&Outcome> = failed.iter().copied().filter(|r| r.job.is_method()).collect();
    let baseline_failed: Vec<&Outcome> = failed.iter().copied().filter(|r| !r.job.is_method()).collect();
    rep.metric("runs_total", runs.len() as f64);
    rep.metric("runs_failed", failed.len() as f64);
    rep.metric("runs_failed_method", method_failed.len() as f64);
    rep.metric("runs_failed_baseline", baseline_failed.len() as f64);
    rep.metric(
        "runs_baseline",
        runs.iter().filter(|r| !r.job.is_method()).count() as f64,
    );
    rep.metric("energy_err_max", e_max);
    rep.metric("hourglass_alpha", HOURGLASS_ALPHA);

    let mut md = String::new();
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
         is below {ENERGY_TOL:e}, and (3) the Fig. 2 and Fig. 3 figures are written. A \
         baseline run (constant scalar smoothing, or the `none` correction) that stops on a \
         solver guard is a *finding*, not a failure of the check: the paper's claim is that \
         scalar smoothing breaks down at 800 m/s. Such runs are listed in the failed-runs \
         table below (step, time, particle, cause), show \"failed\" and the guard message in \
         every table and CSV, and are counted in `runs_failed_baseline` (of `runs_baseline`). \
         This run: {} of {} tensor/fpm runs failed, {} of {} baseline runs failed, largest \
         energy error {}.\n",
        method_failed.len(),
        runs.iter().filter(|r| r.job.is_method()).count(),
        baseline_failed.len(),
        runs.iter().filter(|r| !r.job.is_method()).count(),
        fmt_num(e_max)
    );
    md.push_str("## Failed runs\n\n");
    if failed.is_empty() {
        md.push_str("None: every run reached its end time.\n\n");
    } else {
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
    for s in &speeds {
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
        plan.n800
            .iter()
            .map(|n| fmt_num(76.0 / *n as f64))
            .collect::<Vec<_>>()
            .join(", "),
        plan.n200,
        plan.n200
            .iter()
            .map(|n| fmt_num(76.0 / *n as f64))
            .collect::<Vec<_>>()
            .join(", "),
        plan.variant_n800,
        plan.material_n800,
        plan.variant_n200
    );
    {
        let full = self::plan(Tier::Full);
        let seq = |ns: &[usize]| {
            format!(
                "N = {:?} (dx = {} um)",
                ns,
                ns.iter()
                    .map(|n| fmt_num(76.0 / *n as f64))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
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

    // ---- comparison tables and claims ----
    let main_at = |v: u32, sm: SmoothingKind, n: usize| -> Option<&Outcome> {
        runs.iter().find(|r| {
            r.job.dim == 2 && r.job.speed.v == v && r.job.smoothing == sm && r.job.n == n && r.job.is_main()
        })
    };
    let mut claims: Vec<Vec<String>> = Vec::new();
    let mut figures: Vec<(String, String)> = Vec::new();
    for s in &speeds {
        let ns = if s.v == 800 { &plan.n800 } else { &plan.n200 };
        let finest = *ns.iter().max().unwrap_or(&1);
        let dx_um = 76.0 / finest as f64;
        let _ = writeln!(
            md,
            "## {} m/s at t = {} us, dx = {} um\n",
            s.v,
            fmt_num(s.fig_t * 1e6),
            fmt_num(dx_um)
        );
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

        // Headline metrics and claims from the main scalar/tensor pair.
        let sc = main_at(s.v, SmoothingKind::ConstantScalar, finest);
        let te = main_at(s.v, SmoothingKind::Tensor, finest);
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
        // The claims compare the finest resolution at which both runs reached the figure time
        // (a run that failed at the finest one has no value there to compare).
        let pair_at = |n: usize| {
            let a = main_at(s.v, SmoothingKind::ConstantScalar, n).and_then(|r| r.at(s.fig_t))?;
            let b = main_at(s.v, SmoothingKind::Tensor, n).and_then(|r| r.at(s.fig_t))?;
            Some((&a.m, &b.m))
        };
        let claim_n = ns.iter().copied().filter(|&n| pair_at(n).is_some()).max();
        let pair = claim_n.and_then(pair_at);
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
                    fmt_num(dx_um)
                )
            }
            _ => String::new(),
        };
        if let Some(n) = claim_n {
            rep.metric(format!("{}_claims_dx_um", s.key()), 76.0 / n as f64);
        }
        // Does the comparison hold at every resolution?
        let every_dx = |name: &str, better: &dyn Fn(f64, f64) -> bool| -> String {
            let mut k = 0;
            let mut tot = 0;
            for &n in ns {
                let a = main_at(s.v, SmoothingKind::ConstantScalar, n).and_then(|r| r.at(s.fig_t));
                let b = main_at(s.v, SmoothingKind::Tensor, n).and_then(|r| r.at(s.fig_t));
                if let (Some(a), Some(b)) = (a, b) {
                    tot += 1;
                    if better(metric(&a.m, name), metric(&b.m, name)) {
                        k += 1;
                    }
                }
            }
            format!("{k}/{tot}")
        };
        if let Some((a, b)) = pair {
            let f = |x: f64| fmt_num(x);
            if s.v == 800 {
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
                for (claim, name, x, y, verdict, extra) in items {
                    claims.push(vec![
                        format!("800 m/s, tensor: {claim}"),
                        format!("`{name}`"),
                        f(x),
                        f(y),
                        verdict,
                        format!(
                            "{claim_at}{extra}; tensor lower at {} resolutions",
                            every_dx(name, &lt)
                        ),
                    ]);
                }
            } else {
                for name in [
                    "bar_length_um",
                    "mushroom_width_um",
                    "crater_depth_um",
                    "mixing_fraction",
                    "symmetry_rms",
                    "smoothness",
                ] {
                    let (x, y) = (metric(a, name), metric(b, name));
                    let d = rel_diff(x, y);
                    let close = |x: f64, y: f64| rel_diff(x, y) <= 0.1;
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
                    claims.push(vec![
                        "200 m/s: similar results".to_owned(),
                        format!("`{name}`"),
                        f(x),
                        f(y),
                        verdict.to_owned(),
                        format!(
                            "{claim_at}relative difference {}; within 10 % at {} resolutions",
                            f(d),
                            every_dx(name, &close)
                        ),
                    ]);
                }
            }
        } else {
            claims.push(vec![
                format!("{} m/s claims", s.v),
                "-".into(),
                "-".into(),
                "-".into(),
                "inconclusive (a run failed)".into(),
                "see the runs table".into(),
            ]);
        }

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

    // Robustness at 800 m/s: which runs (any resolution, any material) completed?
    {
        let done = |sm: SmoothingKind| -> (usize, usize, Vec<String>) {
            let rs: Vec<&Outcome> = runs
                .iter()
                .filter(|r| {
                    r.job.speed.v == 800 && r.job.smoothing == sm && r.job.correction == Correction::Fpm
                })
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
        claims.push(vec![
            "800 m/s, tensor: no numerical fracture (robustness)".to_owned(),
            "`runs_completed`".to_owned(),
            format!("{sa}/{sn}"),
            format!("{ta}/{tn}"),
            verdict.to_owned(),
            if sbad.is_empty() && tbad.is_empty() {
                "all fpm runs at 800 m/s, every material, resolution and dimension, to 0.05 us; none failed".to_owned()
            } else {
                format!(
                    "all fpm runs at 800 m/s, every material, resolution and dimension, to 0.05 us; failed: {}",
                    sbad.iter().chain(&tbad).cloned().collect::<Vec<_>>().join("; ")
                )
            },
        ]);
    }

    // ---- claims ----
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
        &claims,
    ));
    md.push('\n');
    let held: Vec<&Vec<String>> = claims.iter().filter(|c| c[4].starts_with("yes")).collect();
    let not_held: Vec<&Vec<String>> = claims.iter().filter(|c| !c[4].starts_with("yes")).collect();
    let _ = writeln!(
        md,
        "**Summary:** {} of {} claim rows supported. Not supported or inconclusive: {}.\n",
        held.len(),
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
    for c in &claims {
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

    // ---- hourglass ----
    let hg = runs.iter().find(|r| r.job.hourglass.is_some());
    let te_hg_ref = hg.and_then(|h| main_at(800, SmoothingKind::Tensor, h.job.n));
    md.push_str("## Hourglass control (800 m/s, tensor)\n\n");
    if let (Some(h), Some(t)) = (hg, te_hg_ref) {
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
            let rad = marker_radius(800, h.job.dx() * 1e6, 560, 520);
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
            let svg = plot::panels(
                &format!("800 m/s tensor: without (left) and with (right) hourglass control, alpha = {HOURGLASS_ALPHA}"),
                &[
                    (&pa, "tensor, pressure"),
                    (&pb, "tensor + hourglass, pressure"),
                    (&ea, "tensor, body"),
                    (&eb, "tensor + hourglass, body"),
                ],
                2,
            );
            figures.push(("hourglass_v800".into(), svg));
        }
    } else {
        md.push_str("(the hourglass run or its reference is missing)\n\n");
    }

    // ---- baseline figure: plain SPH at 800 ----
    {
        let none_sc = runs.iter().find(|r| {
            r.job.dim == 2
                && r.job.speed.v == 800
                && r.job.correction == Correction::None
                && r.job.smoothing == SmoothingKind::ConstantScalar
        });
        let none_te = runs.iter().find(|r| {
            r.job.dim == 2
                && r.job.speed.v == 800
                && r.job.correction == Correction::None
                && r.job.smoothing == SmoothingKind::Tensor
        });
        if let (Some(a), Some(b)) = (
            none_sc.and_then(|r| r.snapshot.as_ref()),
            none_te.and_then(|r| r.snapshot.as_ref()),
        ) {
            let n = none_sc.map_or(1, |r| r.job.n);
            let rad = marker_radius(800, 76.0 / n as f64, 560, 520);
            let ti = format!("800 m/s, t = {} us, body", fmt_num(a.t * 1e6));
            let pa = particles_fig(&ti, a, &a.body, ColourMode::Categorical, (560, 520), rad);
            let pb = particles_fig(&ti, b, &b.body, ColourMode::Categorical, (560, 520), rad);
            figures.push((
                "baseline_none_v800".into(),
                plot::side_by_side(
                    &pa,
                    &pb,
                    "plain SPH (none), scalar h",
                    "plain SPH (none), tensor h",
                ),
            ));
        }
    }

    // ---- other materials summary ----
    md.push_str("## Printed yield (1.2 MPa) and Mie-Grueneisen steel (Y0 = 0.34 GPa)\n\n");
    {
        let mut rows = Vec::new();
        for r in runs.iter().filter(|r| {
            r.job.dim == 2 && (r.job.preset != "paper-steel" || r.job.correction != Correction::Fpm)
        }) {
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

    // ---- 3D ----
    three_d_section(&mut md, &mut rep, &mut figures, plan, runs);

    // ---- figures in the body ----
    md.push_str("## Figures\n\n");
    for (name, _) in &figures {
        let _ = writeln!(md, "![{name}]({name}.svg)\n");
    }
    for (name, svg) in figures {
        rep.plot(name, svg);
    }

    // ---- plots against resolution ----
    // One series per (speed, dimension, smoothing) of the main study, x = dx or wall time.
    let series_by = |x: &dyn Fn(&Outcome) -> f64, f: &dyn Fn(&Outcome) -> Option<f64>| -> Vec<Series> {
        let mut out = Vec::new();
        for dim in [2, 3] {
            for s in &speeds {
                for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
                    let pts: Vec<(f64, f64)> = runs
                        .iter()
                        .filter(|r| {
                            r.job.dim == dim
                                && r.job.speed.v == s.v
                                && r.job.smoothing == sm
                                && r.job.is_main()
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
    };
    let main_series = |f: &dyn Fn(&Outcome) -> Option<f64>| series_by(&|r: &Outcome| r.job.dx() * 1e6, f);
    let wall_series = |f: &dyn Fn(&Outcome) -> Option<f64>| series_by(&|r: &Outcome| r.wall.max(1e-3), f);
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

    rep.md(md);
    rep.table(ts);
    rep.table(rt);
    let mut metrics_extra: BTreeMap<String, f64> = BTreeMap::new();
    metrics_extra.insert("held".into(), held.len() as f64);
    metrics_extra.insert("claims".into(), claims.len() as f64);
    for (k, v) in metrics_extra {
        rep.metric(format!("claims_{k}"), v);
    }
    let figures_ok = ["fig3_v800", "fig2_v200"]
        .iter()
        .all(|f| rep.plots.iter().any(|p| p.name == *f));
    let pass = pass_policy(runs.len(), method_failed.len(), e_bad.len(), figures_ok);
    rep.metric("figures_written", if figures_ok { 1.0 } else { 0.0 });
    let base = format!(
        "tensor/fpm runs failed: {}/{}; baseline (scalar / none) runs failed: {}/{}{}; energy \
         error max {} (bound {ENERGY_TOL:e}); figures {}; paper claims supported: {}/{}",
        method_failed.len(),
        runs.iter().filter(|r| r.job.is_method()).count(),
        baseline_failed.len(),
        runs.iter().filter(|r| !r.job.is_method()).count(),
        if baseline_failed.is_empty() {
            String::new()
        } else {
            format!(" ({})", run_list(&baseline_failed))
        },
        fmt_num(e_max),
        if figures_ok { "written" } else { "missing" },
        held.len(),
        claims.len()
    );
    let verdict = if !method_failed.is_empty() {
        format!(
            "FAIL: tensor/fpm run(s) failed ({}); {base}",
            run_list(&method_failed)
        )
    } else if !e_bad.is_empty() {
        format!(
            "FAIL: energy error above the bound in {} run(s); {base}",
            e_bad.len()
        )
    } else {
        base
    };
    rep.verdict(pass, verdict);
    if tier != Tier::Full {
        // Below the full tier the verdict rests on completion and the energy budget only; the
        // geometry metrics are too coarse to judge (issue: convergence rule pending).
        rep.smoke_test();
    }
    Ok(rep)
}

#[cfg(test)]
mod tests;
