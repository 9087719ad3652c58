//! Check `impact_width`: how wide the free-standing substrate of the 200 m/s impact must be for
//! its lateral edges not to influence the crater by the paper's figure time (0.55 us), in 2D
//! plane strain and in 3D; and the 3D 200 m/s result, scalar beside tensor, on the widest plate.
//!
//! The runs are those of check `impact` (same case files, lattice, material `paper-steel`,
//! `fpm` correction, outputs every 0.1 us and at 0.55 us), with only the substrate half-width
//! varied: `0.15 mm x 2^k`. The argument the `impact` check uses for its 2D plate is the round
//! trip of the longitudinal wave: a wave leaving the impact zone at `|x| = 38 um`, reflected at
//! an edge, is back at the crater after `2 (W/2 - 38 um) / c_L`; a plate for which that is
//! later than the figure time cannot feel its edges. The widest 2D plate here (±4.8 mm) is
//! beyond even the one-way bound (the incident wave never reaches its edges by 0.55 us), so it
//! is the reference for an unbounded plate; in 3D the widest the full tier affords (±2.4 mm,
//! about 400 000 particles at dx = 15.2 um) is the round-trip bound itself.
//!
//! Metrics compared with the widest plate of the same dimension, resolution and smoothing:
//! crater depth, bar length and mushroom width ([`crate::impact_metrics::ImpactMetrics`]), their
//! relative change `|m(W) - m(W_max)| / |m(W_max)|` at every output, and the largest of those.
//!
//! **Pass**: every run completes with an energy-budget error below [`super::ENERGY_TOL`], and in
//! 2D the plate at the round-trip bound (the narrowest whose round trip is later than 0.55 us,
//! ±2.4 mm, the `impact` check's 2D plate) agrees with the unbounded reference to within
//! [`BOUND_TOL`] in all three metrics at every output, for both smoothings. The 3D sequence
//! is reported (how fast the edge effect decays; the smallest width within [`BOUND_TOL`] of
//! the widest), not required: its widest plate is the bound, with nothing wider to test it
//! (its runs must still complete).
//!
//! Metric names carry the dimension for both (`v200_2d_<smoothing>_...`,
//! `v200_3d_<smoothing>_...`), where check `impact` leaves it out for 2D.

use std::fmt::Write as _;

use sph_core::operator::Correction;
use sph_core::scene::SmoothingKind;

use super::{metric, rel_diff, run_job, speed_200, Job, Outcome, BAR_RADIUS, C_L, ENERGY_TOL, METRICS};
use crate::check::{Cell, Check, CheckContext, CheckError, CheckReport, Table, Tier};
use crate::plot::{self, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

/// Largest relative change of crater depth, bar length and mushroom width allowed between
/// the round-trip-bound plate and the unbounded reference (2D, every output).
pub const BOUND_TOL: f64 = 0.01;
/// The narrowest half-width (m); the sequence doubles it.
const HW0: f64 = 0.15e-3;
/// The metrics compared across widths.
const COMPARED: [&str; 3] = ["crater_depth_um", "bar_length_um", "mushroom_width_um"];

/// The check.
pub struct ImpactWidth;

/// One width sequence: dimension, `dx = 76 um / n`, number of widths `0.15 mm x 2^k`.
#[derive(Clone, Copy, Debug)]
struct Sequence {
    dim: usize,
    n: usize,
    widths: usize,
}

impl Sequence {
    fn half_widths(&self) -> Vec<f64> {
        (0..self.widths).map(|k| HW0 * f64::from(1u32 << k)).collect()
    }
}

fn plan(tier: Tier) -> Vec<Sequence> {
    let s = |dim, n, widths| Sequence { dim, n, widths };
    match tier {
        Tier::Quick => vec![s(2, 5, 6)],
        Tier::Standard => vec![s(2, 10, 6), s(3, 5, 3)],
        Tier::Full => vec![s(2, 19, 6), s(3, 5, 5)],
    }
}

/// Round trip of the longitudinal wave from the bar's edge to the plate's edge and back (s).
fn round_trip(hw: f64) -> f64 {
    2.0 * (hw - BAR_RADIUS) / C_L
}

fn jobs(plan: &[Sequence]) -> Vec<Job> {
    let mut v = Vec::new();
    for s in plan {
        for hw in s.half_widths() {
            for smoothing in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
                v.push(Job {
                    speed: speed_200(),
                    dim: s.dim,
                    half_width: Some(hw),
                    n: s.n,
                    preset: "paper-steel",
                    smoothing,
                    correction: Correction::Fpm,
                    hourglass: None,
                });
            }
        }
    }
    v
}

impl Check for ImpactWidth {
    fn name(&self) -> &'static str {
        "impact_width"
    }

    fn description(&self) -> &'static str {
        "substrate-width study of the 200 m/s impact (2D and 3D): crater depth, bar length and \
         mushroom width against the plate's half-width, 0.15 mm doubled up to the round-trip \
         bound and beyond; the 3D result, scalar beside tensor, on the widest plate"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let plan = plan(ctx.tier);
        let jobs = jobs(&plan);
        let pb = progress::bar(jobs.len() as u64, "impact_width", ctx.progress);
        let mut runs = Vec::new();
        for job in &jobs {
            pb.set_message(format!("{} N={}", job.label(), job.n));
            runs.push(run_job(job));
            pb.inc(1);
        }
        pb.finish_and_clear();
        build_report(ctx.tier, &plan, &runs)
    }
}

fn hw_of(r: &Outcome) -> f64 {
    r.job.half_width.unwrap_or(0.0)
}

/// `|a - b| / |b|`; 0 when both are 0, and 1 (all of it) when only the reference is 0, so that
/// the change is always finite.
fn rel_change(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else if b == 0.0 {
        1.0
    } else {
        (a - b).abs() / b.abs()
    }
}

/// Largest relative change of `name` against `reference` over the outputs both reached, and
/// the change at the figure time (`None` if either run lacks it).
fn changes(r: &Outcome, reference: &Outcome, name: &str, fig_t: f64) -> (Option<f64>, Option<f64>) {
    let mut max: Option<f64> = None;
    for s in &r.samples {
        if s.t <= 0.0 {
            continue;
        }
        if let Some(q) = reference.at(s.t) {
            let c = rel_change(metric(&s.m, name), metric(&q.m, name));
            max = Some(max.map_or(c, |m: f64| m.max(c)));
        }
    }
    let at_fig = r
        .at(fig_t)
        .zip(reference.at(fig_t))
        .map(|(a, b)| rel_change(metric(&a.m, name), metric(&b.m, name)));
    (max, at_fig)
}

/// What the report's sections accumulate: the report, its text and tables, the 2D round-trip
/// comparison and the figures' points.
struct Acc {
    rep: CheckReport,
    md: String,
    table: Table,
    ts: Table,
    bound_ok: bool,
    bound_lines: Vec<String>,
    crater_pts: Vec<Series>,
    change_pts: Vec<Series>,
}

/// The report: intro, one section per sequence, the round-trip bound, figures and verdict.
fn build_report(tier: Tier, plan: &[Sequence], runs: &[Outcome]) -> Result<CheckReport, CheckError> {
    let mut rep = CheckReport::new("impact_width", tier);
    rep.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
    let fig_t = speed_200().fig_t;
    let mut acc = Acc {
        rep,
        md: intro(plan, fig_t),
        table: runs_table(),
        ts: timeseries_table(),
        bound_ok: true,
        bound_lines: Vec::new(),
        crater_pts: Vec::new(),
        change_pts: Vec::new(),
    };
    for seq in plan {
        sequence_section(&mut acc, seq, runs, fig_t);
    }
    figures(&mut acc)?;
    Ok(finish(acc, runs))
}

/// The report's first two paragraphs: what is varied and why, what is compared, what passes.
fn intro(plan: &[Sequence], fig_t: f64) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "The paper's steel bar (radius 38 um) on the 64 um steel plate at 200 m/s, paper-steel, \
         fpm, the runs of check `impact` with only the plate's half-width W/2 varied: 0.15 mm \
         doubled. Why: the figure time is long (0.55 us) against the wave transit across a \
         narrow plate, and a ±2.4 mm plate has about 400 000 particles at dx = 15.2 um, too \
         many for the finer 3D runs of `impact` (its 3D 200 m/s plate, ±0.6 mm, is the \
         narrowest this check finds sufficient; it was ±0.304 mm before). A wave leaving the impact zone at |x| = 38 um \
         and reflected at an edge is back at the crater after the round trip 2 (W/2 - 38 um) / \
         c_L (c_L = {C_L} m/s); if that is later than the figure time, the edges cannot act on \
         the crater before it. The widest 2D plate (±4.8 mm) is beyond even the one-way bound \
         38 um + c_L t = {} mm, so it stands for an unbounded plate; {}.\n",
        fmt_num((BAR_RADIUS + C_L * fig_t) * 1e3),
        widest_3d_note(plan, fig_t)
    );
    let _ = writeln!(
        md,
        "**Compared** with the widest plate of the same sequence and smoothing: crater depth \
         (largest downward displacement of the plate's top-layer particles under the bar), bar \
         length and mushroom width (definitions as in `impact`), as |m(W) - m(W_max)| / \
         |m(W_max)| at every output (0.1 to 0.5 us and 0.55 us) and its largest value. \
         **Pass** = every run completes with energy-budget error below {ENERGY_TOL:e}, and in 2D \
         the round-trip-bound plate (±2.4 mm, the `impact` check's 2D plate) within {} % of the \
         unbounded reference in all three metrics at every output, both smoothings. The 3D \
         sequence is reported, not required.\n",
        fmt_num(100.0 * BOUND_TOL)
    );
    md
}

/// What the widest 3D plate of the tier is against the round-trip bound (the intro's last clause).
fn widest_3d_note(plan: &[Sequence], fig_t: f64) -> String {
    match plan.iter().find(|s| s.dim == 3) {
        None => "no 3D runs at this tier".to_owned(),
        Some(s) => {
            let w = s.half_widths().last().copied().unwrap_or(HW0);
            if round_trip(w) > fig_t {
                "the widest 3D plate is the round-trip bound itself".to_owned()
            } else {
                format!(
                    "the widest 3D plate at this tier (±{} mm) is below the round-trip \
                     bound, so the 3D sequence shows the trend only",
                    fmt_num(w * 1e3)
                )
            }
        }
    }
}

/// The empty `runs.csv`: one row per run.
fn runs_table() -> Table {
    Table::new(
        "runs",
        &[
            "dim",
            "dx_um",
            "smoothing",
            "half_width_mm",
            "round_trip_us",
            "particles",
            "steps",
            "wall_seconds",
            "energy_err_max",
            "crater_depth_um",
            "bar_length_um",
            "mushroom_width_um",
            "crater_change_max",
            "bar_length_change_max",
            "mushroom_width_change_max",
            "status",
        ],
    )
}

/// The empty `timeseries.csv`: the three metrics at every output of every run.
fn timeseries_table() -> Table {
    Table::new(
        "timeseries",
        &[
            "dim",
            "dx_um",
            "smoothing",
            "half_width_mm",
            "t_us",
            "crater_depth_um",
            "bar_length_um",
            "mushroom_width_um",
            "energy_err",
        ],
    )
}

/// One sequence's section: a width table per smoothing, then scalar beside tensor on the widest.
fn sequence_section(acc: &mut Acc, seq: &Sequence, runs: &[Outcome], fig_t: f64) {
    let dx_um = 76.0 / seq.n as f64;
    let hws = seq.half_widths();
    let w_max = *hws.last().unwrap_or(&HW0);
    // The round-trip bound: the narrowest plate whose round trip is later than the figure
    // time (compared in 2D with the widest).
    let bound = hws.iter().copied().find(|&w| round_trip(w) > fig_t);
    let _ = writeln!(acc.md, "## {}D, dx = {} um\n", seq.dim, fmt_num(dx_um));
    for sm in [SmoothingKind::ConstantScalar, SmoothingKind::Tensor] {
        let of_seq: Vec<&Outcome> = runs
            .iter()
            .filter(|r| r.job.dim == seq.dim && r.job.n == seq.n && r.job.smoothing == sm)
            .collect();
        let s = SmoothingSeq {
            seq,
            dx_um,
            w_max,
            bound,
            fig_t,
            sm_name: of_seq.first().map_or("?", |r| r.job.smoothing_name()),
            reference: of_seq
                .iter()
                .copied()
                .find(|r| hw_of(r) == w_max && r.error.is_none()),
        };
        smoothing_section(acc, &s, &of_seq);
    }
    widest_comparison(acc, seq, runs, w_max, fig_t);
}

/// One smoothing of one sequence: what every run of it is compared with.
struct SmoothingSeq<'a> {
    seq: &'a Sequence,
    dx_um: f64,
    /// The widest half-width (m).
    w_max: f64,
    /// The round-trip-bound half-width (m), if the sequence reaches it.
    bound: Option<f64>,
    fig_t: f64,
    sm_name: &'static str,
    /// The widest plate's run, if it completed.
    reference: Option<&'a Outcome>,
}

impl SmoothingSeq<'_> {
    /// The metrics' key prefix, `v200_<dim>d_<smoothing>`.
    fn key(&self) -> String {
        format!("v200_{}d_{}", self.seq.dim, self.sm_name)
    }
}

/// One run's comparison with the widest plate: per compared metric, the largest change and
/// the change at the figure time.
struct RunChanges<'a> {
    r: &'a Outcome,
    hw: f64,
    ch: Vec<(Option<f64>, Option<f64>)>,
    complete: bool,
}

impl RunChanges<'_> {
    /// True if the run and its reference completed and every metric is within [`BOUND_TOL`].
    fn within_tol(&self) -> bool {
        self.complete && self.ch.iter().all(|c| c.0.is_some_and(|x| x <= BOUND_TOL))
    }
    /// The value of metric `n` at the figure time, if the run reached it.
    fn val(&self, n: &str, fig_t: f64) -> Option<f64> {
        self.r.at(fig_t).map(|s| metric(&s.m, n))
    }
}

/// A smoothing's width table, its smallest sufficient width and its figures' points.
fn smoothing_section(acc: &mut Acc, s: &SmoothingSeq, of_seq: &[&Outcome]) {
    let mut rows = Vec::new();
    let mut cpts = Vec::new();
    let mut dpts = Vec::new();
    // Smallest width below the widest from which every wider plate is within BOUND_TOL
    // of the widest (walking from the widest down; the jobs are in increasing width, and
    // the widths are 0.15 mm x 2^k, so the equality tests on them are exact).
    let mut sufficient: Option<f64> = None;
    let mut still_ok = true;
    for r in of_seq.iter().rev() {
        let rc = RunChanges {
            r,
            hw: hw_of(r),
            ch: COMPARED
                .iter()
                .map(|n| s.reference.map_or((None, None), |q| changes(r, q, n, s.fig_t)))
                .collect(),
            complete: r.error.is_none() && s.reference.is_some(),
        };
        still_ok &= rc.within_tol();
        if still_ok && rc.hw < s.w_max {
            sufficient = Some(rc.hw);
        }
        if let Some(c) = rc.val("crater_depth_um", s.fig_t) {
            cpts.push((rc.hw * 1e3, c));
        }
        if rc.hw < s.w_max {
            if let Some(c) = rc.ch[0].0 {
                dpts.push((rc.hw * 1e3, c));
            }
        }
        let status = r
            .error
            .as_ref()
            .map_or("ok".to_owned(), |e| format!("failed: {}", e.message));
        push_csv_rows(acc, s, &rc, &status);
        rows.push(md_row(s, &rc, status));
        run_metrics(acc, s, &rc);
    }
    rows.reverse();
    width_table(acc, s, &rows, sufficient);
    cpts.sort_by(|a, b| a.0.total_cmp(&b.0));
    dpts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let label = format!("{}D {} dx={}", s.seq.dim, s.sm_name, fmt_num(s.dx_um));
    acc.crater_pts.push(Series::new(label.clone(), cpts));
    acc.change_pts.push(Series::new(label, dpts));
}

/// A run's row of `runs.csv` and its rows of `timeseries.csv`.
fn push_csv_rows(acc: &mut Acc, s: &SmoothingSeq, rc: &RunChanges, status: &str) {
    let (r, hw, ch) = (rc.r, rc.hw, &rc.ch);
    let opt = |x: Option<f64>| x.map_or(Cell::Failed("no data".into()), Cell::Num);
    acc.table.push(vec![
        s.seq.dim.into(),
        s.dx_um.into(),
        s.sm_name.into(),
        (hw * 1e3).into(),
        (round_trip(hw) * 1e6).into(),
        r.particles.into(),
        r.steps.into(),
        r.wall.into(),
        r.energy_err_max().into(),
        opt(rc.val("crater_depth_um", s.fig_t)),
        opt(rc.val("bar_length_um", s.fig_t)),
        opt(rc.val("mushroom_width_um", s.fig_t)),
        opt(ch[0].0),
        opt(ch[1].0),
        opt(ch[2].0),
        status.to_owned().into(),
    ]);
    for smp in &r.samples {
        acc.ts.push(vec![
            s.seq.dim.into(),
            s.dx_um.into(),
            s.sm_name.into(),
            (hw * 1e3).into(),
            (smp.t * 1e6).into(),
            metric(&smp.m, "crater_depth_um").into(),
            metric(&smp.m, "bar_length_um").into(),
            metric(&smp.m, "mushroom_width_um").into(),
            smp.energy_err.into(),
        ]);
    }
}

/// A percentage for the report, `-` when missing.
fn pct(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), |x| fmt_num(100.0 * x))
}

/// A run's row of the report's width table.
fn md_row(s: &SmoothingSeq, rc: &RunChanges, status: String) -> Vec<String> {
    let f = |x: Option<f64>| x.map_or("-".to_owned(), fmt_num);
    let (r, hw, ch) = (rc.r, rc.hw, &rc.ch);
    vec![
        fmt_num(hw * 1e3),
        fmt_num(round_trip(hw) * 1e6),
        r.particles.to_string(),
        fmt_num(r.wall),
        f(rc.val("crater_depth_um", s.fig_t)),
        f(rc.val("bar_length_um", s.fig_t)),
        f(rc.val("mushroom_width_um", s.fig_t)),
        pct(ch[0].1),
        pct(ch[0].0),
        pct(ch[1].0),
        pct(ch[2].0),
        status,
    ]
}

/// A run's metrics: the 2D round-trip-bound comparison (and its line) and the half-widest change.
fn run_metrics(acc: &mut Acc, s: &SmoothingSeq, rc: &RunChanges) {
    let (hw, ch) = (rc.hw, &rc.ch);
    if s.seq.dim == 2 && s.bound == Some(hw) && hw < s.w_max {
        let ok = rc.within_tol();
        acc.bound_ok &= ok;
        acc.bound_lines.push(format!(
            "2D {}: ±{} mm against ±{} mm: largest change {} % (crater), {} % \
             (bar length), {} % (mushroom): {}",
            s.sm_name,
            fmt_num(hw * 1e3),
            fmt_num(s.w_max * 1e3),
            pct(ch[0].0),
            pct(ch[1].0),
            pct(ch[2].0),
            if ok {
                "within tolerance"
            } else {
                "NOT within tolerance"
            }
        ));
        if rc.complete && ch.iter().all(|c| c.0.is_some()) {
            let worst = ch.iter().filter_map(|c| c.0).fold(0.0f64, f64::max);
            acc.rep.metric(format!("{}_bound_change_max", s.key()), worst);
        }
    }
    if hw == s.w_max / 2.0 {
        if let Some(c) = ch[0].0 {
            acc.rep
                .metric(format!("{}_half_widest_crater_change_max", s.key()), c);
        }
    }
}

/// A smoothing's width table in the report and its smallest sufficient width.
fn width_table(acc: &mut Acc, s: &SmoothingSeq, rows: &[Vec<String>], sufficient: Option<f64>) {
    let _ = writeln!(acc.md, "**{}** smoothing:\n", s.sm_name);
    acc.md.push_str(&md_table(
        &[
            "half-width mm",
            "round trip us",
            "particles",
            "wall s",
            "crater um (0.55 us)",
            "bar length um",
            "mushroom um",
            "crater change % (0.55 us)",
            "crater change % (max)",
            "bar length change % (max)",
            "mushroom change % (max)",
            "status",
        ],
        rows,
    ));
    let _ = writeln!(
        acc.md,
        "\nSmallest half-width from which every wider plate is within {} % of the widest \
         in all three metrics at every output: {}.\n",
        fmt_num(100.0 * BOUND_TOL),
        match (s.reference, sufficient) {
            (None, _) => "no reference (the widest run failed)".to_owned(),
            (Some(_), None) => "none below the widest".to_owned(),
            (Some(_), Some(w)) => format!("±{} mm", fmt_num(w * 1e3)),
        }
    );
    if let Some(w) = sufficient {
        acc.rep
            .metric(format!("{}_sufficient_half_width_mm", s.key()), w * 1e3);
    }
}

/// Scalar beside tensor on the widest plate: every impact metric at the figure time.
fn widest_comparison(acc: &mut Acc, seq: &Sequence, runs: &[Outcome], w_max: f64, fig_t: f64) {
    let at_widest = |sm: SmoothingKind| {
        runs.iter()
            .find(|r| r.job.dim == seq.dim && r.job.n == seq.n && r.job.smoothing == sm && hw_of(r) == w_max)
            .and_then(|r| r.at(fig_t))
    };
    let (Some(a), Some(b)) = (
        at_widest(SmoothingKind::ConstantScalar),
        at_widest(SmoothingKind::Tensor),
    ) else {
        return;
    };
    let _ = writeln!(
        acc.md,
        "Scalar beside tensor on the widest plate (±{} mm) at 0.55 us, every impact \
         metric (definitions in the `impact` report):\n",
        fmt_num(w_max * 1e3)
    );
    let rows: Vec<Vec<String>> = METRICS
        .iter()
        .map(|(n, g)| {
            vec![
                (*n).to_owned(),
                fmt_num(g(&a.m)),
                fmt_num(g(&b.m)),
                fmt_num(rel_diff(g(&a.m), g(&b.m))),
            ]
        })
        .collect();
    acc.md.push_str(&md_table(
        &["metric", "scalar", "tensor", "|difference| / max"],
        &rows,
    ));
    acc.md.push('\n');
    for (n, g) in METRICS {
        for (sm, s) in [("scalar", a), ("tensor", b)] {
            acc.rep
                .metric(format!("v200_{}d_{sm}_widest_{n}", seq.dim), g(&s.m));
        }
    }
}

/// The round-trip bound's lines, the two figures and the list of tables.
fn figures(acc: &mut Acc) -> Result<(), CheckError> {
    acc.md.push_str("## Round-trip bound (2D)\n\n");
    for l in &acc.bound_lines {
        let _ = writeln!(acc.md, "* {l}");
    }
    acc.md.push('\n');
    acc.rep.plot(
        "crater_vs_width",
        plot::linear(
            "crater depth at 0.55 us against the plate's half-width",
            "half-width (mm)",
            "crater depth (um)",
            &acc.crater_pts,
        )?,
    );
    acc.rep.plot(
        "crater_change_vs_width",
        plot::loglog(
            "largest relative change of the crater depth against the widest plate",
            "half-width (mm)",
            "|crater - crater(widest)| / crater(widest)",
            &acc.change_pts,
        )?,
    );
    acc.md
        .push_str("## Figures\n\n![crater_vs_width](crater_vs_width.svg)\n\n");
    acc.md
        .push_str("![crater_change_vs_width](crater_change_vs_width.svg)\n\n");
    acc.md.push_str(
        "Tables: `runs.csv` (one row per run: width, round trip, cost, metrics at 0.55 us, \
         largest changes against the widest plate), `timeseries.csv` (the three metrics at \
         every output).\n",
    );
    Ok(())
}

/// The report with its text, tables, summary metrics and verdict.
fn finish(acc: Acc, runs: &[Outcome]) -> CheckReport {
    let Acc {
        mut rep,
        md,
        table,
        ts,
        bound_ok,
        bound_lines,
        ..
    } = acc;
    let failed = runs.iter().filter(|r| r.error.is_some()).count();
    let e_max = runs.iter().map(Outcome::energy_err_max).fold(0.0, f64::max);
    rep.md(md);
    rep.table(table);
    rep.table(ts);
    rep.run_counts(runs.len(), failed);
    rep.metric("energy_err_max", e_max);
    let bound_ok = bound_ok && !bound_lines.is_empty();
    rep.metric("bound_within_tol", if bound_ok { 1.0 } else { 0.0 });
    let energy_ok = e_max < ENERGY_TOL;
    let pass = !runs.is_empty() && failed == 0 && energy_ok && bound_ok;
    rep.verdict(
        pass,
        format!(
            "{} of {} runs completed, energy error max {}; {}",
            runs.len() - failed,
            runs.len(),
            fmt_num(e_max),
            if bound_lines.is_empty() {
                "no 2D round-trip comparison".to_owned()
            } else {
                bound_lines.join("; ")
            }
        ),
    );
    rep
}
