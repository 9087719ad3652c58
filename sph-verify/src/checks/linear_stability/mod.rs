//! Check `linear_stability`: eigenvalues of the linearised elastic SPH system on small periodic,
//! pre-stressed lattices (METHOD.md §10.1, §15.4): spurious zero-energy modes, negative eigenvalues (tensile
//! instability) per variant and pre-stress, and the discrete dispersion relation against the
//! continuum. The study is [`run`]; this check reports it on its own
//! (the coming `stability` check assembles it with other parts).
//!
//! The numerics (the linearised model, its stiffness and spectrum, the Bloch symbol, the mode
//! projection) are [`sph_core::linear_stability`]. Here: the study's single analyses
//! (`cases.rs`), its plan per tier and its results (`study.rs`), the headline metrics and
//! acceptance criteria (`acceptance.rs`), the report section (`report.rs`, `tables.rs`,
//! `plots.rs`), and [`run`], which runs the study and assembles them.

use std::collections::BTreeMap;

use crate::check::{Check, CheckContext, CheckError, CheckReport, Plot, Table, Tier};
use crate::progress;

mod acceptance;
mod cases;
mod plots;
mod report;
mod study;
mod tables;

pub use cases::{bloch_box, run_bloch, run_case, BlochResult, BlochSpec, CaseResult, CaseSpec, CurvePoint};
pub use study::{ALPHA_SWEEP, ETAS};

use acceptance::{acceptance, metrics};
use plots::plots;
use report::markdown;
use study::{bloch_list, case_list, plan, Study};
use tables::tables;

/// The check.
pub struct LinearStability;

impl Check for LinearStability {
    fn name(&self) -> &'static str {
        "linear_stability"
    }

    fn description(&self) -> &'static str {
        "linear stability of the discrete operator: zero modes, tensile instability, dispersion (faer)"
    }

    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
        let r = run(ctx.tier, ctx.progress).map_err(CheckError::Other)?;
        let mut rep = CheckReport::new(self.name(), ctx.tier);
        rep.verdict(r.pass, r.verdict.clone());
        r.append_to(&mut rep);
        Ok(rep)
    }
}

/// What [`run`] produces, to be dropped into a [`CheckReport`] (see
/// [`LinearStabilityResult::append_to`]).
#[derive(Clone, Debug, Default)]
pub struct LinearStabilityResult {
    /// Whether the acceptance criteria hold (see the report's "Acceptance" section).
    pub pass: bool,
    /// One line with the headline numbers.
    pub verdict: String,
    /// Headline metrics.
    pub metrics: BTreeMap<String, f64>,
    /// The Markdown section (starts with a `##` heading).
    pub markdown: String,
    /// CSV tables (names prefixed `linear_stability_`).
    pub tables: Vec<Table>,
    /// SVG plots (names prefixed `linear_stability_`).
    pub plots: Vec<Plot>,
    /// Things the reader should know (e.g. failed eigen-solutions).
    pub warnings: Vec<String>,
}

impl LinearStabilityResult {
    /// Add metrics, Markdown, tables, plots and warnings to `rep` (the verdict and pass flag
    /// are left to the caller).
    pub fn append_to(&self, rep: &mut CheckReport) {
        for (k, v) in &self.metrics {
            rep.metric(k.clone(), *v);
        }
        rep.md(&self.markdown);
        for t in &self.tables {
            rep.table(t.clone());
        }
        for p in &self.plots {
            rep.plots.push(p.clone());
        }
        for w in &self.warnings {
            rep.warn(w.clone());
        }
    }
}

/// Run the linear-stability study at `tier` (quick: 1D and 2D 8x8 lattices; standard: also
/// 12x12, a 3D 6^3 lattice and the hourglass-coefficient sweep; full: also 16x16 and 3D 8^3).
pub fn run(tier: Tier, progress: bool) -> Result<LinearStabilityResult, String> {
    let plan = plan(tier);
    let cases = case_list(&plan);
    let blochs = bloch_list(&plan);
    let bar = progress::bar((cases.len() + blochs.len()) as u64, "linear stability", progress);
    let mut warnings = Vec::new();
    let mut case_results = Vec::with_capacity(cases.len());
    for c in &cases {
        match run_case(c) {
            Ok(r) => case_results.push(r),
            Err(e) => warnings.push(format!("{}: {e}", c.label())),
        }
        bar.inc(1);
    }
    let mut bloch_results = Vec::with_capacity(blochs.len());
    for b in &blochs {
        match run_bloch(b) {
            Ok(r) => bloch_results.push(r),
            Err(e) => warnings.push(format!(
                "Bloch {}D h={}dx {} {}: {e}",
                b.dim,
                b.eta,
                b.variant.name(),
                b.prestress.name()
            )),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let study = Study {
        cases: case_results,
        blochs: bloch_results,
    };
    let mut out = LinearStabilityResult {
        warnings,
        ..Default::default()
    };
    metrics(&study, &mut out.metrics);
    let (pass, verdict, acceptance) = acceptance(&study, &out.metrics);
    out.pass = pass && out.warnings.is_empty();
    out.verdict = verdict;
    out.markdown = markdown(&study, &out.metrics, &acceptance, tier);
    out.tables = tables(&study);
    out.plots = plots(&study).map_err(|e| e.to_string())?;
    Ok(out)
}
