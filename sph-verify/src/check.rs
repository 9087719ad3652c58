//! The check abstraction of the verification harness.
//!
//! A *check* is one canonical verification study (a consistency study, a wave-speed study,
//! an impact comparison, ...). It implements [`Check`], runs at a [`Tier`] and returns a
//! [`CheckReport`]: a one-line verdict, headline metrics, a Markdown body, CSV tables, SVG
//! plots and optional extra files. [`crate::report::write_report`] writes the report to disk
//! atomically; the `sph-verify` binary runs the checks of [`crate::checks::registry`].
//!
//! Adding a check:
//! 1. create `src/checks/<name>.rs` with a unit struct implementing [`Check`];
//! 2. add `pub mod <name>;` and one `Box::new(<name>::TheCheck),` line to
//!    `src/checks/mod.rs`;
//! 3. test its quick tier with [`run_in_temp_dir`] (`cargo test` runs the quick tier).
//!
//! Names (of checks, tables, plots and extra files) become file names: use
//! `[A-Za-z0-9_.-]`, not starting with a dot (see [`is_safe_name`]).

use std::collections::BTreeMap;
use std::fmt;
use std::io;
use std::panic::{self, AssertUnwindSafe};
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

/// How long a check may take.
///
/// * `Quick`: what `cargo test` runs; seconds per check.
/// * `Standard`: the default of `sph-verify run`; minutes on 2 cores.
/// * `Full`: long studies (finest resolutions, all variants).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Tier {
    /// Seconds: what `cargo test` runs.
    Quick,
    /// Minutes on 2 cores: the default of `sph-verify run`.
    #[default]
    Standard,
    /// Long studies.
    Full,
}

impl Tier {
    /// All tiers, shortest first.
    pub const ALL: [Tier; 3] = [Tier::Quick, Tier::Standard, Tier::Full];

    /// The lowercase name (`quick`, `standard`, `full`), as in metrics.json and on the CLI.
    pub fn as_str(self) -> &'static str {
        match self {
            Tier::Quick => "quick",
            Tier::Standard => "standard",
            Tier::Full => "full",
        }
    }
}

impl fmt::Display for Tier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Tier {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "quick" => Ok(Tier::Quick),
            "standard" => Ok(Tier::Standard),
            "full" => Ok(Tier::Full),
            other => Err(format!(
                "unknown tier `{other}` (expected quick, standard or full)"
            )),
        }
    }
}

/// What a check gets when it runs.
#[derive(Clone, Debug)]
pub struct CheckContext {
    /// The tier to run at.
    pub tier: Tier,
    /// This check's own scratch folder (exists when `run` is called; removed afterwards by
    /// the runner). Files meant for the report go into [`CheckReport`] instead.
    pub out_dir: PathBuf,
    /// Whether the check may show progress bars (see [`crate::progress::bar`], which also
    /// hides them when stderr is not a terminal or `CI=true`).
    pub progress: bool,
}

impl CheckContext {
    /// A context; does not create `out_dir`.
    pub fn new(tier: Tier, out_dir: impl Into<PathBuf>, progress: bool) -> Self {
        CheckContext {
            tier,
            out_dir: out_dir.into(),
            progress,
        }
    }
}

/// Why a check could not produce a report (a report with `pass = false` is *not* an error).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The study could not be set up (bad scene, bad parameters).
    #[error("setup failed: {0}")]
    Setup(String),
    /// The solver stopped (instability, singular system, ...).
    #[error("solver failed: {0}")]
    Solver(String),
    /// The check panicked (caught by [`run_check`]).
    #[error("check panicked: {0}")]
    Panic(String),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// File-system error.
    #[error("I/O error: {0}")]
    Io(#[from] io::Error),
    /// Anything else.
    #[error("{0}")]
    Other(String),
}

impl From<String> for CheckError {
    fn from(s: String) -> Self {
        CheckError::Other(s)
    }
}

impl From<&str> for CheckError {
    fn from(s: &str) -> Self {
        CheckError::Other(s.to_owned())
    }
}

/// One verification check. Checks must be `Sync` (the registry is shared); keep state in
/// `run`.
pub trait Check: Sync {
    /// Short unique name, used as folder name and on the CLI (`[A-Za-z0-9_.-]`, e.g.
    /// `c1-consistency`).
    fn name(&self) -> &'static str;
    /// One line for `sph-verify list`.
    fn description(&self) -> &'static str;
    /// Run the study at `ctx.tier`.
    fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError>;
}

/// One cell of a [`Table`].
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A real number; a non-finite one is written as `failed` and warned about.
    Num(f64),
    /// An integer.
    Int(i64),
    /// Free text.
    Text(String),
    /// A value that could not be computed; written as `failed`, the reason goes to the
    /// report's warnings.
    Failed(String),
}

impl From<f64> for Cell {
    fn from(x: f64) -> Self {
        Cell::Num(x)
    }
}
impl From<f32> for Cell {
    fn from(x: f32) -> Self {
        Cell::Num(x as f64)
    }
}
impl From<i64> for Cell {
    fn from(x: i64) -> Self {
        Cell::Int(x)
    }
}
impl From<i32> for Cell {
    fn from(x: i32) -> Self {
        Cell::Int(x as i64)
    }
}
impl From<u32> for Cell {
    fn from(x: u32) -> Self {
        Cell::Int(x as i64)
    }
}
impl From<usize> for Cell {
    fn from(x: usize) -> Self {
        Cell::Int(i64::try_from(x).unwrap_or(i64::MAX))
    }
}
impl From<u64> for Cell {
    fn from(x: u64) -> Self {
        Cell::Int(i64::try_from(x).unwrap_or(i64::MAX))
    }
}
impl From<&str> for Cell {
    fn from(s: &str) -> Self {
        Cell::Text(s.to_owned())
    }
}
impl From<String> for Cell {
    fn from(s: String) -> Self {
        Cell::Text(s)
    }
}
impl<T: Into<Cell>, E: fmt::Display> From<Result<T, E>> for Cell {
    /// `Ok(v)` is the value, `Err(e)` a [`Cell::Failed`] with `e` as the reason.
    fn from(r: Result<T, E>) -> Self {
        match r {
            Ok(v) => v.into(),
            Err(e) => Cell::Failed(e.to_string()),
        }
    }
}

impl Cell {
    /// The CSV text of this cell: numbers in full (round-trip) precision, `failed` for
    /// non-finite numbers and [`Cell::Failed`].
    pub fn csv_text(&self) -> String {
        match self {
            Cell::Num(x) => csv_num(*x),
            Cell::Int(i) => i.to_string(),
            Cell::Text(s) => s.clone(),
            Cell::Failed(_) => "failed".to_owned(),
        }
    }

    /// Why this cell is written as `failed`, if it is.
    pub fn failure(&self) -> Option<String> {
        match self {
            Cell::Num(x) if !x.is_finite() => Some(describe_non_finite(*x).to_owned()),
            Cell::Failed(reason) => Some(reason.clone()),
            _ => None,
        }
    }
}

/// Words for a non-finite number, so that no `NaN`/`inf` token ends up in a report.
pub fn describe_non_finite(x: f64) -> &'static str {
    if x.is_nan() {
        "not a number"
    } else if x > 0.0 {
        "+infinite"
    } else if x < 0.0 {
        "-infinite"
    } else {
        "finite"
    }
}

/// A full-precision (round-trip) number for CSV; scientific notation for very small or large
/// magnitudes; `failed` if not finite.
pub fn csv_num(x: f64) -> String {
    if !x.is_finite() {
        return "failed".to_owned();
    }
    let a = x.abs();
    if x == 0.0 {
        "0".to_owned()
    } else if !(1e-4..1e15).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A named CSV table (written as `<name>.csv`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// File stem.
    pub name: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows; each should have `header.len()` cells (a mismatch is written but warned about).
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with the given column names.
    pub fn new(name: impl Into<String>, header: &[&str]) -> Self {
        Table {
            name: name.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row.
    pub fn push(&mut self, row: Vec<Cell>) {
        self.rows.push(row);
    }

    /// The CSV text and the warnings (failed cells, ragged rows) it produced.
    pub fn to_csv(&self) -> (String, Vec<String>) {
        let mut warnings = Vec::new();
        let mut w = csv::WriterBuilder::new().flexible(true).from_writer(Vec::new());
        // Writing into a Vec cannot fail except for invalid input, which csv quotes instead.
        let _ = w.write_record(&self.header);
        for (r, row) in self.rows.iter().enumerate() {
            if row.len() != self.header.len() {
                warnings.push(format!(
                    "table `{}` row {}: {} cells, header has {}",
                    self.name,
                    r + 1,
                    row.len(),
                    self.header.len()
                ));
            }
            // One warning per row with failed cells (a failed run fails every cell of its
            // row): the columns, and each distinct reason once.
            let mut cols: Vec<&str> = Vec::new();
            let mut reasons: Vec<String> = Vec::new();
            for (c, cell) in row.iter().enumerate() {
                if let Some(why) = cell.failure() {
                    cols.push(self.header.get(c).map(String::as_str).unwrap_or("?"));
                    if !reasons.contains(&why) {
                        reasons.push(why);
                    }
                }
            }
            if !cols.is_empty() {
                const SHOWN: usize = 3;
                let mut list = cols[..cols.len().min(SHOWN)]
                    .iter()
                    .map(|c| format!("`{c}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                if cols.len() > SHOWN {
                    list.push_str(&format!(" and {} more", cols.len() - SHOWN));
                }
                warnings.push(format!(
                    "table `{}` row {}: {} failed ({})",
                    self.name,
                    r + 1,
                    list,
                    reasons.join("; ")
                ));
            }
            let _ = w.write_record(row.iter().map(Cell::csv_text));
        }
        let bytes = w.into_inner().unwrap_or_default();
        (String::from_utf8_lossy(&bytes).into_owned(), warnings)
    }
}

/// A named SVG plot (written as `<name>.svg`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plot {
    /// File stem; also the image's alt text.
    pub name: String,
    /// The SVG document (see [`crate::plot`]).
    pub svg: String,
}

impl Plot {
    /// A plot.
    pub fn new(name: impl Into<String>, svg: impl Into<String>) -> Self {
        Plot {
            name: name.into(),
            svg: svg.into(),
        }
    }
}

/// What a check produces. Build it with [`CheckReport::new`] and the helper methods, or as a
/// struct literal with `..Default::default()`.
///
/// Invariants enforced by [`CheckReport::sanitize`] (called by the runner and by
/// [`crate::report::write_report`]): metrics are finite (a non-finite metric is removed,
/// noted in the markdown and in `warnings`, and sets `pass = false`); the verdict is one
/// line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// The check's name (= [`Check::name`]).
    pub check: String,
    /// The tier it ran at.
    pub tier: Tier,
    /// Whether the check passed its acceptance criteria.
    pub pass: bool,
    /// True if the verdict at this tier is a smoke test: it judges only that the runs complete
    /// and conserve energy, not the physical targets (which need the resolution of a higher
    /// tier). Shown as `SMOKE`, never as `PASS`, in report.md and the index.
    pub smoke: bool,
    /// How the energy-budget errors of this report are normalised (shown in report.md's
    /// header), if it has any.
    pub energy_norm: Option<sph_core::diagnostics::EnergyNorm>,
    /// One line summarising the result (numbers included).
    pub verdict: String,
    /// Headline metrics (written to metrics.json; snapshot these with insta).
    pub metrics: BTreeMap<String, f64>,
    /// The report body (Markdown; use [`crate::format::md_table`] and
    /// [`crate::format::fmt_num`]).
    pub markdown: String,
    /// CSV tables.
    pub tables: Vec<Table>,
    /// SVG plots.
    pub plots: Vec<Plot>,
    /// Other files: (file name, bytes).
    pub extra_files: Vec<(String, Vec<u8>)>,
    /// Problems worth telling the reader (failed table cells, rejected metrics, ...); listed
    /// at the top of report.md.
    pub warnings: Vec<String>,
    /// Wall time of the run in seconds; filled in by the runner ([`run_check`]).
    pub wall_seconds: Option<f64>,
}

impl CheckReport {
    /// An empty report (`pass = false`, no verdict yet).
    pub fn new(check: impl Into<String>, tier: Tier) -> Self {
        CheckReport {
            check: check.into(),
            tier,
            ..Default::default()
        }
    }

    /// Mark the verdict as a smoke test ([`CheckReport::smoke`]).
    pub fn smoke_test(&mut self) -> &mut Self {
        self.smoke = true;
        self
    }

    /// Name the normalisation of the report's energy-budget errors
    /// ([`CheckReport::energy_norm`]).
    pub fn energy_norm(&mut self, norm: sph_core::diagnostics::EnergyNorm) -> &mut Self {
        self.energy_norm = Some(norm);
        self
    }

    /// Set the pass flag and the one-line verdict.
    pub fn verdict(&mut self, pass: bool, verdict: impl Into<String>) -> &mut Self {
        self.pass = pass;
        self.verdict = verdict.into();
        self
    }

    /// Record a headline metric. A non-finite value is rejected at once (see
    /// [`CheckReport::sanitize`]).
    pub fn metric(&mut self, name: impl Into<String>, value: f64) -> &mut Self {
        let name = name.into();
        if value.is_finite() {
            self.metrics.insert(name, value);
        } else {
            self.reject_metric(&name, value);
        }
        self
    }

    /// Append Markdown to the body (a newline is added).
    pub fn md(&mut self, text: impl AsRef<str>) -> &mut Self {
        self.markdown.push_str(text.as_ref());
        if !self.markdown.ends_with('\n') {
            self.markdown.push('\n');
        }
        self
    }

    /// One metric per measured criterion (its name, its value), as the declarative studies
    /// ([`crate::study`]) report them; an unmeasured criterion has none.
    pub fn criteria_metrics(&mut self, criteria: &[crate::study::Criterion]) -> &mut Self {
        for c in criteria {
            if let Some(v) = c.value {
                self.metric(c.name.clone(), v);
            }
        }
        self
    }

    /// The `## Criteria` section: the heading and [`crate::study::criteria_table`].
    pub fn criteria_section(&mut self, criteria: &[crate::study::Criterion]) -> &mut Self {
        self.md("## Criteria\n");
        self.md(crate::study::criteria_table(criteria))
    }

    /// The run counts every study reports: metrics `runs_total` and `runs_failed`.
    pub fn run_counts(&mut self, total: usize, failed: usize) -> &mut Self {
        self.metric("runs_total", total as f64);
        self.metric("runs_failed", failed as f64)
    }

    /// Add a table.
    pub fn table(&mut self, table: Table) -> &mut Self {
        self.tables.push(table);
        self
    }

    /// Add a plot.
    pub fn plot(&mut self, name: impl Into<String>, svg: impl Into<String>) -> &mut Self {
        self.plots.push(Plot::new(name, svg));
        self
    }

    /// Add the plot `name` if it was drawn, or else a warning naming it and the drawing error
    /// (a report never stops for a figure).
    pub fn plot_or_warn(&mut self, name: &str, svg: Result<String, crate::plot::PlotError>) -> &mut Self {
        match svg {
            Ok(svg) => self.plot(name, svg),
            Err(e) => self.warn(format!("plot {name}: {e}")),
        }
    }

    /// Add an extra file.
    pub fn file(&mut self, name: impl Into<String>, bytes: impl Into<Vec<u8>>) -> &mut Self {
        self.extra_files.push((name.into(), bytes.into()));
        self
    }

    /// Add a warning.
    pub fn warn(&mut self, msg: impl Into<String>) -> &mut Self {
        self.warnings.push(msg.into());
        self
    }

    fn reject_metric(&mut self, name: &str, value: f64) {
        self.pass = false;
        let msg = format!(
            "metric `{name}` was not finite ({}); it is omitted from metrics.json and the \
             check is marked as failed",
            describe_non_finite(value)
        );
        if !self.markdown.is_empty() && !self.markdown.ends_with('\n') {
            self.markdown.push('\n');
        }
        self.markdown
            .push_str(&format!("\n> **Rejected metric:** {msg}.\n"));
        self.warnings.push(msg);
    }

    /// Enforce the invariants: remove non-finite metrics (each sets `pass = false` and adds a
    /// note to the markdown and the warnings), make the verdict one line, drop a non-finite
    /// wall time. Idempotent.
    pub fn sanitize(&mut self) {
        let bad: Vec<(String, f64)> = self
            .metrics
            .iter()
            .filter(|(_, v)| !v.is_finite())
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        for (name, value) in bad {
            self.metrics.remove(&name);
            self.reject_metric(&name, value);
        }
        let one_line = self.verdict.split_whitespace().collect::<Vec<_>>().join(" ");
        self.verdict = if one_line.is_empty() {
            "(no verdict)".to_owned()
        } else {
            one_line
        };
        if self.wall_seconds.is_some_and(|t| !t.is_finite()) {
            self.wall_seconds = None;
        }
    }
}

/// Whether `name` is safe as a file or folder name: 1..=100 characters from
/// `[A-Za-z0-9_.-]`, not starting with `.`.
pub fn is_safe_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// The names of the checks in a registry, in order.
pub fn check_names(registry: &[Box<dyn Check>]) -> Vec<&'static str> {
    registry.iter().map(|c| c.name()).collect()
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_owned()
    }
}

/// Run a check: creates `ctx.out_dir`, catches a panic (as [`CheckError::Panic`]), fills in
/// the wall time, the check name and the tier if the check left them empty, and sanitizes the
/// report. Does not remove `ctx.out_dir` and writes nothing else.
pub fn run_check(check: &dyn Check, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
    std::fs::create_dir_all(&ctx.out_dir)?;
    let start = std::time::Instant::now();
    let result = panic::catch_unwind(AssertUnwindSafe(|| check.run(ctx)));
    let secs = start.elapsed().as_secs_f64();
    let mut report = match result {
        Ok(r) => r?,
        Err(payload) => return Err(CheckError::Panic(panic_message(payload.as_ref()))),
    };
    if report.check.is_empty() {
        report.check = check.name().to_owned();
    }
    if report.check != check.name() {
        report.warnings.push(format!(
            "report named `{}` by check `{}`; renamed",
            report.check,
            check.name()
        ));
        report.check = check.name().to_owned();
    }
    if report.tier != ctx.tier {
        report.warnings.push(format!(
            "check reported tier `{}` but ran at `{}`",
            report.tier, ctx.tier
        ));
        report.tier = ctx.tier;
    }
    report.wall_seconds = Some(secs);
    report.sanitize();
    Ok(report)
}

/// A fresh, unique, existing folder under [`std::env::temp_dir`] (for tests and scratch
/// space): `sph-verify-<tag>-<pid>-<nanos>-<counter>`.
pub fn unique_temp_dir(tag: &str) -> io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let tag: String = tag
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let dir = std::env::temp_dir().join(format!("sph-verify-{tag}-{}-{nanos}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// Run a check in a fresh temporary scratch folder (removed afterwards), e.g. from a test:
/// `let r = run_in_temp_dir(&MyCheck, Tier::Quick).unwrap(); assert!(r.pass, "{}", r.verdict);`.
/// Progress bars are off.
pub fn run_in_temp_dir(check: &dyn Check, tier: Tier) -> Result<CheckReport, CheckError> {
    let dir = unique_temp_dir(check.name())?;
    let ctx = CheckContext::new(tier, &dir, false);
    let result = run_check(check, &ctx);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_names_are_unique_and_safe() {
        let reg = crate::checks::registry();
        let names = check_names(&reg);
        for (i, n) in names.iter().enumerate() {
            assert!(is_safe_name(n), "check name `{n}` is not a safe file name");
            assert!(!names[..i].contains(n), "check name `{n}` is registered twice");
        }
    }

    #[test]
    fn tier_round_trips() {
        for t in Tier::ALL {
            assert_eq!(t.as_str().parse::<Tier>().unwrap(), t);
            assert_eq!(serde_json::to_string(&t).unwrap(), format!("\"{}\"", t.as_str()));
        }
        assert!("medium".parse::<Tier>().is_err());
        assert_eq!(Tier::default(), Tier::Standard);
    }

    #[test]
    fn csv_never_writes_non_finite() {
        let mut t = Table::new("t", &["a", "b", "c"]);
        t.push(vec![
            Cell::Num(f64::NAN),
            Cell::Num(f64::INFINITY),
            Cell::Failed("diverged".into()),
        ]);
        t.push(vec![1.5e-13.into(), 42usize.into(), "x,y".into()]);
        let (csv, warnings) = t.to_csv();
        assert!(!csv.to_lowercase().contains("nan"));
        assert!(!csv.to_lowercase().contains("inf"));
        assert!(csv.contains("failed,failed,failed"));
        assert!(csv.contains("1.5e-13,42,\"x,y\""));
        // One warning for the row, naming its three failed columns and each reason once.
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("row 1: `a`, `b`, `c` failed"),
            "{}",
            warnings[0]
        );
        assert!(warnings[0].contains("diverged"));
    }

    #[test]
    fn a_failed_run_row_gives_one_warning_not_one_per_cell() {
        let header: Vec<String> = (0..21).map(|k| format!("c{k}")).collect();
        let names: Vec<&str> = header.iter().map(String::as_str).collect();
        let mut t = Table::new("series", &names);
        let mut row = vec![Cell::Failed("run failed: solver: step 715".into())];
        row.extend((1..21).map(|_| Cell::Failed("run failed".into())));
        t.push(row);
        t.push((0..21).map(|k| Cell::from(k as f64)).collect());
        let (_, warnings) = t.to_csv();
        assert_eq!(warnings.len(), 1);
        assert_eq!(
            warnings[0],
            "table `series` row 1: `c0`, `c1`, `c2` and 18 more failed (run failed: solver: step 715; \
             run failed)"
        );
    }

    #[test]
    fn sanitize_rejects_non_finite_metrics() {
        let mut r = CheckReport::new("x", Tier::Quick);
        r.verdict(true, "fine\nreally");
        r.metrics.insert("a".into(), 1.0);
        r.metrics.insert("b".into(), f64::NAN);
        r.sanitize();
        assert!(!r.pass);
        assert_eq!(r.verdict, "fine really");
        assert!(!r.metrics.contains_key("b"));
        assert!(r.markdown.contains("`b`"));
        let before = r.clone();
        r.sanitize();
        assert_eq!(r, before);
    }

    struct Panicky;
    impl Check for Panicky {
        fn name(&self) -> &'static str {
            "panicky"
        }
        fn description(&self) -> &'static str {
            "panics"
        }
        fn run(&self, _: &CheckContext) -> Result<CheckReport, CheckError> {
            panic!("boom")
        }
    }

    #[test]
    fn run_check_catches_panics() {
        let r = run_in_temp_dir(&Panicky, Tier::Quick);
        match r {
            Err(CheckError::Panic(m)) => assert!(m.contains("boom")),
            other => panic!("expected a panic error, got {other:?}"),
        }
    }
}
