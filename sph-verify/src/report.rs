//! Writing check reports and the report index.
//!
//! Layout under an output root (default `reports/`):
//!
//! ```text
//! reports/index.md                 one line per check: result, verdict, tier, date, wall time
//! reports/<check>/report.md        title, tier, result, verdict, body, metrics, links
//! reports/<check>/metrics.json     {"check", "metrics", "pass", "tier"} (pretty, keys sorted)
//! reports/<check>/<table>.csv      each table
//! reports/<check>/<plot>.svg       each plot
//! reports/<check>/<extra file>     each extra file
//! ```
//!
//! [`write_report`] builds the folder as `.tmp-<check>-<pid>/` and only then replaces the
//! old `<check>/`, so a crash or an error never leaves a half-written report and never
//! destroys the previous good one. A check that fails with an error writes no report at all;
//! its [`IndexEntry`] says FAILED and why.

use std::collections::BTreeMap;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::check::{is_safe_name, CheckReport, Tier};

// Re-exported so that `crate::report::{fmt_num, fmt_seconds, md_table}` stays the path the
// checks use.
pub use crate::format::{fmt_num, fmt_seconds, md_table};

use crate::format::md_cell;

/// The current UTC time as `YYYY-MM-DD HH:MM:SS UTC`.
pub fn utc_now_string() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    utc_string(secs)
}

fn utc_string(unix_secs: i64) -> String {
    let days = unix_secs.div_euclid(86_400);
    let rem = unix_secs.rem_euclid(86_400);
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

/// Days since 1970-01-01 to (year, month, day), proleptic Gregorian (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m as u32, d as u32)
}

/// The content of a `metrics.json`. Field order = key order in the file (sorted).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsFile {
    /// The check's name.
    pub check: String,
    /// Headline metrics (finite numbers only).
    pub metrics: BTreeMap<String, f64>,
    /// Whether it passed.
    pub pass: bool,
    /// True if the verdict is a smoke test only ([`CheckReport::smoke`]); absent = false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub smoke: bool,
    /// The tier it ran at.
    pub tier: Tier,
}

impl MetricsFile {
    /// Read and parse a metrics.json.
    pub fn read(path: &Path) -> io::Result<Self> {
        let text = fs::read_to_string(path)?;
        serde_json::from_str(&text)
            .map_err(|e| io::Error::new(io::ErrorKind::InvalidData, format!("{}: {e}", path.display())))
    }
}

/// The metrics.json text of a (sanitized) report: pretty, keys sorted, trailing newline.
pub fn metrics_json(report: &CheckReport) -> String {
    let file = MetricsFile {
        check: report.check.clone(),
        metrics: report
            .metrics
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(k, v)| (k.clone(), *v))
            .collect(),
        pass: report.pass,
        smoke: report.smoke,
        tier: report.tier,
    };
    // Serialising finite f64s, strings and bools cannot fail.
    let mut s = serde_json::to_string_pretty(&file).unwrap_or_default();
    s.push('\n');
    s
}

const REPORT_MARKER: &str = "<!-- sph-verify report v1 -->";

/// Render report.md of a (sanitized) report. `warnings` are shown at the top (the report's
/// own warnings plus those from writing its tables).
pub fn render_report_md(report: &CheckReport, generated: &str, warnings: &[String]) -> String {
    let mut md = String::new();
    md.push_str(&format!("# {}\n\n{REPORT_MARKER}\n\n", report.check));
    md.push_str(&format!("- **Tier:** {}\n", report.tier));
    md.push_str(&format!(
        "- **Result:** {}\n",
        Status::of(report.pass, report.smoke).describe()
    ));
    md.push_str(&format!("- **Verdict:** {}\n", report.verdict));
    if let Some(n) = report.energy_norm {
        md.push_str(&format!(
            "- **Energy error:** `{}` ({})\n",
            n.formula(),
            n.describe()
        ));
    }
    if let Some(t) = report.wall_seconds {
        md.push_str(&format!("- **Wall time:** {}\n", fmt_seconds(t)));
    }
    md.push_str(&format!("- **Generated:** {generated}\n\n"));

    if !warnings.is_empty() {
        md.push_str("## Warnings\n\n");
        for w in warnings {
            md.push_str(&format!("- {}\n", md_cell(w)));
        }
        md.push('\n');
    }

    if !report.markdown.trim().is_empty() {
        md.push_str(report.markdown.trim_end());
        md.push_str("\n\n");
    }

    md.push_str("## Metrics\n\n");
    if report.metrics.is_empty() {
        md.push_str("(none)\n\n");
    } else {
        let rows: Vec<Vec<String>> = report
            .metrics
            .iter()
            .map(|(k, v)| vec![format!("`{k}`"), fmt_num(*v)])
            .collect();
        md.push_str(&md_table(&["metric", "value"], &rows));
        md.push_str("\nFull precision: [metrics.json](metrics.json).\n\n");
    }

    if !report.tables.is_empty() {
        md.push_str("## Tables\n\n");
        for t in &report.tables {
            md.push_str(&format!(
                "- [{0}.csv]({0}.csv) ({1} rows: {2})\n",
                t.name,
                t.rows.len(),
                t.header.join(", ")
            ));
        }
        md.push('\n');
    }
    if !report.plots.is_empty() {
        md.push_str("## Plots\n\n");
        for p in &report.plots {
            md.push_str(&format!("### {0}\n\n![{0}]({0}.svg)\n\n", p.name));
        }
    }
    if !report.extra_files.is_empty() {
        md.push_str("## Other files\n\n");
        for (name, bytes) in &report.extra_files {
            md.push_str(&format!("- [{name}]({name}) ({} bytes)\n", bytes.len()));
        }
        md.push('\n');
    }
    md
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// The output file names of a report, checked for safety and uniqueness.
fn output_names(report: &CheckReport) -> io::Result<()> {
    if !is_safe_name(&report.check) {
        return Err(invalid(format!(
            "check name `{}` is not a safe folder name ([A-Za-z0-9_.-], not starting with `.`)",
            report.check
        )));
    }
    let mut seen: Vec<String> = vec!["report.md".into(), "metrics.json".into()];
    let mut add = |kind: &str, stem: &str, file: String| -> io::Result<()> {
        if !is_safe_name(stem) {
            return Err(invalid(format!(
                "{kind} name `{stem}` of check `{}` is not a safe file name",
                report.check
            )));
        }
        if seen.contains(&file) {
            return Err(invalid(format!(
                "check `{}` writes `{file}` twice (or a reserved name)",
                report.check
            )));
        }
        seen.push(file);
        Ok(())
    };
    for t in &report.tables {
        add("table", &t.name, format!("{}.csv", t.name))?;
    }
    for p in &report.plots {
        add("plot", &p.name, format!("{}.svg", p.name))?;
    }
    for (name, _) in &report.extra_files {
        add("extra file", name, name.clone())?;
    }
    Ok(())
}

fn write_file(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Tokens that must not appear in a report body (write numbers with [`fmt_num`]).
fn body_has_non_finite(md: &str) -> bool {
    md.split(|c: char| c.is_whitespace() || matches!(c, '|' | ',' | ';' | '(' | ')' | '='))
        .any(|t| matches!(t, "NaN" | "nan" | "inf" | "-inf" | "+inf" | "-NaN"))
}

/// Write a report atomically to `out_root/<check>/` and return that path.
///
/// The report is sanitized first (non-finite metrics rejected, `pass = false`; see
/// [`CheckReport::sanitize`]); failed table cells become warnings. All files are written into
/// `out_root/.tmp-<check>-<pid>/`, which then replaces `out_root/<check>/`; the previous
/// folder is removed only after the new one is complete and in place. On error nothing
/// under `out_root/<check>/` changes. Invalid or duplicate names are an `InvalidInput` error.
pub fn write_report(out_root: &Path, report: &CheckReport) -> io::Result<PathBuf> {
    let mut report = report.clone();
    report.sanitize();
    output_names(&report)?;
    fs::create_dir_all(out_root)?;

    let pid = std::process::id();
    let tmp = out_root.join(format!(".tmp-{}-{pid}", report.check));
    if tmp.exists() {
        fs::remove_dir_all(&tmp)?;
    }
    fs::create_dir(&tmp)?;
    let filled = fill_report_dir(&tmp, &report);
    if let Err(e) = filled {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }

    let dest = out_root.join(&report.check);
    if dest.exists() {
        let old = out_root.join(format!(".old-{}-{pid}", report.check));
        if old.exists() {
            fs::remove_dir_all(&old)?;
        }
        if let Err(e) = fs::rename(&dest, &old) {
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
        if let Err(e) = fs::rename(&tmp, &dest) {
            let _ = fs::rename(&old, &dest);
            let _ = fs::remove_dir_all(&tmp);
            return Err(e);
        }
        fs::remove_dir_all(&old)?;
    } else if let Err(e) = fs::rename(&tmp, &dest) {
        let _ = fs::remove_dir_all(&tmp);
        return Err(e);
    }
    Ok(dest)
}

fn fill_report_dir(dir: &Path, report: &CheckReport) -> io::Result<()> {
    let mut warnings = report.warnings.clone();
    for t in &report.tables {
        let (csv, w) = t.to_csv();
        warnings.extend(w);
        write_file(&dir.join(format!("{}.csv", t.name)), csv.as_bytes())?;
    }
    for p in &report.plots {
        if !p.svg.contains("<svg") {
            warnings.push(format!("plot `{}` does not look like an SVG document", p.name));
        }
        write_file(&dir.join(format!("{}.svg", p.name)), p.svg.as_bytes())?;
    }
    for (name, bytes) in &report.extra_files {
        write_file(&dir.join(name), bytes)?;
    }
    if body_has_non_finite(&report.markdown) {
        warnings.push(
            "the report body contains a non-finite number (NaN/inf); format numbers with \
             report::fmt_num"
                .to_owned(),
        );
    }
    write_file(&dir.join("metrics.json"), metrics_json(report).as_bytes())?;
    let md = render_report_md(report, &utc_now_string(), &warnings);
    write_file(&dir.join("report.md"), md.as_bytes())
}

/// The outcome of one check, as shown in the index.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// A report with `pass = true`.
    Pass,
    /// A report with `pass = true` whose verdict is a smoke test only
    /// ([`CheckReport::smoke`]).
    Smoke,
    /// A report with `pass = false`.
    Fail,
    /// No report: the check returned an error (or its report could not be written).
    Error(String),
}

impl Status {
    /// The status of a report: `Smoke` for a passed smoke test, else `Pass` or `Fail` (a
    /// failed smoke test is a failure).
    pub fn of(pass: bool, smoke: bool) -> Self {
        match (pass, smoke) {
            (true, false) => Status::Pass,
            (true, true) => Status::Smoke,
            (false, _) => Status::Fail,
        }
    }

    /// The label with what it means, for the `Result` line of report.md.
    pub fn describe(&self) -> String {
        match self {
            Status::Smoke => "SMOKE (a smoke test at this tier: the runs complete and conserve \
                              energy; the physical targets are judged at a higher tier)"
                .to_owned(),
            s => s.label().to_owned(),
        }
    }

    /// `PASS`, `SMOKE`, `FAIL` or `FAILED` (error).
    pub fn label(&self) -> &'static str {
        match self {
            Status::Pass => "PASS",
            Status::Smoke => "SMOKE",
            Status::Fail => "FAIL",
            Status::Error(_) => "FAILED",
        }
    }
    /// `Pass` and a passed smoke test are ok (the exit code is 0).
    pub fn is_pass(&self) -> bool {
        matches!(self, Status::Pass | Status::Smoke)
    }
}

/// One line of `index.md`.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexEntry {
    /// The check's name (its report is `<check>/report.md`).
    pub check: String,
    /// The tier it ran at.
    pub tier: Tier,
    /// The outcome.
    pub status: Status,
    /// The one-line verdict (for an error: empty; the reason is in `status`).
    pub verdict: String,
    /// Wall time in seconds, if known.
    pub wall_seconds: Option<f64>,
    /// When this result was produced.
    pub date: String,
    /// True if the check was not run this time and the entry was read back from its
    /// existing report ([`read_index_entry`]).
    pub carried_over: bool,
}

impl IndexEntry {
    /// The entry of a report produced now.
    pub fn from_report(report: &CheckReport) -> Self {
        let mut r = report.clone();
        r.sanitize();
        IndexEntry {
            check: r.check,
            tier: r.tier,
            status: Status::of(r.pass, r.smoke),
            verdict: r.verdict,
            wall_seconds: r.wall_seconds,
            date: utc_now_string(),
            carried_over: false,
        }
    }

    /// The entry of a check that failed with an error now.
    pub fn from_error(check: &str, tier: Tier, error: &str, wall_seconds: Option<f64>) -> Self {
        IndexEntry {
            check: check.to_owned(),
            tier,
            status: Status::Error(error.split_whitespace().collect::<Vec<_>>().join(" ")),
            verdict: String::new(),
            wall_seconds,
            date: utc_now_string(),
            carried_over: false,
        }
    }
}

/// Fields of the header list of a report.md written by [`write_report`].
fn report_md_field(md: &str, field: &str) -> Option<String> {
    let prefix = format!("- **{field}:** ");
    md.lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .map(|s| s.trim().to_owned())
}

/// Read the index entry of an existing report `out_root/<check>/`: pass and tier from its
/// metrics.json, verdict, wall time and date from its report.md. `None` if there is no
/// readable metrics.json for that check. The entry is marked `carried_over`.
pub fn read_index_entry(out_root: &Path, check: &str) -> Option<IndexEntry> {
    let dir = out_root.join(check);
    let m = MetricsFile::read(&dir.join("metrics.json")).ok()?;
    if m.check != check {
        return None;
    }
    let md = fs::read_to_string(dir.join("report.md")).unwrap_or_default();
    let wall_seconds = report_md_field(&md, "Wall time")
        .and_then(|s| s.trim_end_matches('s').trim().parse::<f64>().ok())
        .filter(|t| t.is_finite());
    Some(IndexEntry {
        check: m.check,
        tier: m.tier,
        status: Status::of(m.pass, m.smoke),
        verdict: report_md_field(&md, "Verdict").unwrap_or_else(|| "(unknown)".into()),
        wall_seconds,
        date: report_md_field(&md, "Generated").unwrap_or_else(|| "(unknown)".into()),
        carried_over: true,
    })
}

/// What is known about the machine, for the index.
#[derive(Clone, Debug, PartialEq)]
pub struct MachineInfo {
    /// Logical CPUs available to this process.
    pub nproc: usize,
    /// Threads of rayon's global pool.
    pub rayon_threads: usize,
    /// `std::env::consts::OS`.
    pub os: &'static str,
    /// `std::env::consts::ARCH`.
    pub arch: &'static str,
    /// CPU model name from /proc/cpuinfo, if readable.
    pub cpu_model: Option<String>,
    /// `uname -a`-like line (kernel name, host, release, version, arch) from /proc, if
    /// readable.
    pub uname: Option<String>,
}

fn read_trim(path: &str) -> Option<String> {
    fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
}

/// Collect [`MachineInfo`].
pub fn machine_info() -> MachineInfo {
    let cpu_model = fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .filter_map(|l| l.split_once(':'))
            .find(|(k, _)| {
                let k = k.trim();
                k == "model name" || k == "Model" || k == "cpu model"
            })
            .map(|(_, v)| v.trim().to_owned())
    });
    let parts: Vec<String> = [
        "/proc/sys/kernel/ostype",
        "/proc/sys/kernel/hostname",
        "/proc/sys/kernel/osrelease",
        "/proc/sys/kernel/version",
    ]
    .iter()
    .filter_map(|p| read_trim(p))
    .collect();
    let uname = (!parts.is_empty()).then(|| format!("{} {}", parts.join(" "), std::env::consts::ARCH));
    MachineInfo {
        nproc: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        rayon_threads: rayon::current_num_threads(),
        os: std::env::consts::OS,
        arch: std::env::consts::ARCH,
        cpu_model,
        uname,
    }
}

/// Render index.md (see [`write_index`]); `generated` is the date line, `machine` the
/// machine description.
pub fn render_index_md(
    out_root: &Path,
    entries: &[IndexEntry],
    generated: &str,
    machine: &MachineInfo,
) -> String {
    let mut md = String::from("# sph-verify reports\n\n");
    let mut tiers: Vec<Tier> = entries.iter().map(|e| e.tier).collect();
    tiers.sort();
    tiers.dedup();
    let tiers = if tiers.is_empty() {
        "(none)".to_owned()
    } else {
        tiers.iter().map(|t| t.as_str()).collect::<Vec<_>>().join(", ")
    };
    let count = |f: &dyn Fn(&Status) -> bool| entries.iter().filter(|e| f(&e.status)).count();
    let n_pass = count(&|s| matches!(s, Status::Pass));
    let n_smoke = count(&|s| matches!(s, Status::Smoke));
    let n_fail = count(&|s| matches!(s, Status::Fail));
    let n_err = count(&|s| matches!(s, Status::Error(_)));
    let wall: f64 = entries
        .iter()
        .filter(|e| !e.carried_over)
        .filter_map(|e| e.wall_seconds)
        .sum();
    md.push_str(&format!("- **Generated:** {generated}\n"));
    md.push_str(&format!("- **Tier:** {tiers}\n"));
    md.push_str(&format!(
        "- **Result:** {n_pass} PASS, {n_smoke} SMOKE (smoke test passed, targets not judged \
         at this tier), {n_fail} FAIL, {n_err} FAILED (error) of {}\n",
        entries.len()
    ));
    md.push_str(&format!(
        "- **Wall time of the checks run now:** {}\n",
        fmt_seconds(wall)
    ));
    md.push_str(&format!(
        "- **Machine:** {} {}, {} logical CPUs (rayon threads: {}){}\n",
        machine.os,
        machine.arch,
        machine.nproc,
        machine.rayon_threads,
        machine
            .cpu_model
            .as_ref()
            .map(|m| format!(", CPU: {m}"))
            .unwrap_or_default()
    ));
    if let Some(u) = &machine.uname {
        md.push_str(&format!("- **System:** `{}`\n", u.replace('`', "'")));
    }
    md.push_str(&format!("- **sph-verify:** {}\n\n", env!("CARGO_PKG_VERSION")));

    if entries.is_empty() {
        md.push_str("No checks were run.\n");
        return md;
    }
    let mut rows = Vec::new();
    for e in entries {
        let has_report = out_root.join(&e.check).join("report.md").is_file();
        let link = format!("[{0}]({0}/report.md)", e.check);
        let (name, verdict) = match &e.status {
            Status::Error(why) => {
                let prev = if has_report {
                    let date = read_index_entry(out_root, &e.check)
                        .map(|p| format!(" of {}", p.date))
                        .unwrap_or_default();
                    format!(" (kept the [previous report]({}/report.md){date})", e.check)
                } else {
                    String::new()
                };
                (e.check.clone(), format!("FAILED: {why}{prev}"))
            }
            _ => (if has_report { link } else { e.check.clone() }, e.verdict.clone()),
        };
        let date = if e.carried_over {
            format!("{} (earlier run)", e.date)
        } else {
            e.date.clone()
        };
        rows.push(vec![
            name,
            format!("**{}**", e.status.label()),
            verdict,
            e.tier.to_string(),
            date,
            e.wall_seconds.map(fmt_seconds).unwrap_or_else(|| "-".into()),
        ]);
    }
    md.push_str(&md_table(
        &["check", "result", "verdict", "tier", "date", "wall time"],
        &rows,
    ));
    if entries.iter().any(|e| e.carried_over) {
        md.push_str(
            "\nEntries marked *(earlier run)* were not run this time; they are read back from \
             their existing `metrics.json` and `report.md`.\n",
        );
    }
    md
}

/// Write `out_root/index.md` (atomically: a temporary file renamed over it) and return its
/// path. One line per entry: the check (linked to its report when there is one), PASS / FAIL /
/// FAILED and why, the verdict, tier, date and wall time; above it the generation date, the
/// tiers, the total wall time of the entries run now and the machine.
pub fn write_index(out_root: &Path, entries: &[IndexEntry]) -> io::Result<PathBuf> {
    fs::create_dir_all(out_root)?;
    let md = render_index_md(out_root, entries, &utc_now_string(), &machine_info());
    let path = out_root.join("index.md");
    let tmp = out_root.join(format!(".index.md.tmp-{}", std::process::id()));
    write_file(&tmp, md.as_bytes())?;
    if let Err(e) = fs::rename(&tmp, &path) {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{run_check, unique_temp_dir, Cell, Check, CheckContext, CheckError, Table};

    /// A dummy check: passes with finite metrics, or fails/errs on demand.
    struct Dummy {
        nan_metric: bool,
        error: bool,
    }

    impl Check for Dummy {
        fn name(&self) -> &'static str {
            "dummy"
        }
        fn description(&self) -> &'static str {
            "a dummy check for the report tests"
        }
        fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
            if self.error {
                return Err(CheckError::Solver("step 3: negative density".into()));
            }
            let mut r = CheckReport::new(self.name(), ctx.tier);
            r.verdict(true, "order 2.0 as expected");
            r.metric("order", 2.0).metric("error_l2", 1.25e-13);
            if self.nan_metric {
                r.metric("bad", f64::NAN);
            }
            r.md("## Study\n\nSome text.");
            let mut t = Table::new("runs", &["n", "error", "note"]);
            t.push(vec![20usize.into(), 1e-3.into(), "ok".into()]);
            t.push(vec![40usize.into(), Cell::Num(f64::NAN), "diverged".into()]);
            r.table(t);
            let svg = crate::plot::loglog(
                "err",
                "n",
                "e",
                &[crate::plot::Series::new(
                    "fpm",
                    vec![(20.0, 1e-3), (40.0, 2.5e-4)],
                )],
            )?;
            r.plot("convergence", svg);
            r.file("notes.txt", b"hello".to_vec());
            Ok(r)
        }
    }

    fn run_dummy(root: &Path, d: &Dummy) -> Result<CheckReport, CheckError> {
        let ctx = CheckContext::new(Tier::Quick, root.join(".work-dummy"), false);
        let r = run_check(d, &ctx);
        let _ = fs::remove_dir_all(&ctx.out_dir);
        r
    }

    #[test]
    fn dates() {
        assert_eq!(utc_string(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_string(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc_string(1_767_225_599), "2025-12-31 23:59:59 UTC");
    }

    #[test]
    fn writes_a_complete_report() {
        let root = unique_temp_dir("report").unwrap();
        let r = run_dummy(
            &root,
            &Dummy {
                nan_metric: false,
                error: false,
            },
        )
        .unwrap();
        assert!(r.pass);
        let dir = write_report(&root, &r).unwrap();
        assert_eq!(dir, root.join("dummy"));
        for f in [
            "report.md",
            "metrics.json",
            "runs.csv",
            "convergence.svg",
            "notes.txt",
        ] {
            assert!(dir.join(f).is_file(), "{f} missing");
        }
        let json: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
        let obj = json.as_object().unwrap();
        let keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        assert_eq!(keys, ["check", "metrics", "pass", "tier"]);
        assert_eq!(json["check"], "dummy");
        assert_eq!(json["tier"], "quick");
        assert_eq!(json["pass"], true);
        assert_eq!(json["metrics"]["order"], 2.0);
        assert_eq!(json["metrics"]["error_l2"], 1.25e-13);
        assert_eq!(json["metrics"].as_object().unwrap().len(), 2);

        let csv = fs::read_to_string(dir.join("runs.csv")).unwrap();
        assert_eq!(csv, "n,error,note\n20,0.001,ok\n40,failed,diverged\n");
        let md = fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(md.starts_with("# dummy\n"));
        assert!(md.contains("- **Result:** PASS"));
        assert!(md.contains("- **Tier:** quick"));
        assert!(md.contains("![convergence](convergence.svg)"));
        assert!(md.contains("[runs.csv](runs.csv)"));
        assert!(md.contains("## Warnings"), "the failed cell is warned about");
        assert!(!md.contains("NaN"));
        // No temporary folders left behind.
        let leftovers: Vec<_> = fs::read_dir(&root)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");

        let entry = read_index_entry(&root, "dummy").unwrap();
        assert_eq!(entry.status, Status::Pass);
        assert_eq!(entry.verdict, "order 2.0 as expected");
        assert!(entry.wall_seconds.is_some());
        assert!(entry.carried_over);
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn nan_metric_is_rejected_and_fails_the_check() {
        let root = unique_temp_dir("report-nan").unwrap();
        let r = run_dummy(
            &root,
            &Dummy {
                nan_metric: true,
                error: false,
            },
        )
        .unwrap();
        assert!(!r.pass);
        // Also when the NaN is put into the map directly, behind the helpers' back.
        let mut raw = r.clone();
        raw.pass = true;
        raw.metrics.insert("sneaky".into(), f64::INFINITY);
        for rep in [&r, &raw] {
            let dir = write_report(&root, rep).unwrap();
            let text = fs::read_to_string(dir.join("metrics.json")).unwrap();
            assert!(!text.contains("NaN") && !text.contains("null") && !text.contains("inf"));
            let m: MetricsFile = serde_json::from_str(&text).unwrap();
            assert!(!m.pass);
            assert!(!m.metrics.contains_key("bad") && !m.metrics.contains_key("sneaky"));
            assert_eq!(m.metrics.len(), 2);
            let md = fs::read_to_string(dir.join("report.md")).unwrap();
            assert!(md.contains("- **Result:** FAIL"));
            assert!(md.contains("Rejected metric"));
            assert!(!md.contains("NaN"));
        }
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn failed_run_keeps_previous_good_report() {
        let root = unique_temp_dir("report-keep").unwrap();
        let good = run_dummy(
            &root,
            &Dummy {
                nan_metric: false,
                error: false,
            },
        )
        .unwrap();
        write_report(&root, &good).unwrap();
        let before = fs::read_to_string(root.join("dummy/report.md")).unwrap();

        let err = run_dummy(
            &root,
            &Dummy {
                nan_metric: false,
                error: true,
            },
        )
        .unwrap_err();
        let entry = IndexEntry::from_error("dummy", Tier::Quick, &err.to_string(), Some(0.1));
        // A report that cannot be written (bad plot name) must not touch the old one either.
        let mut broken = good.clone();
        broken.plot("../escape", "<svg></svg>");
        assert!(write_report(&root, &broken).is_err());

        let index = write_index(&root, &[entry]).unwrap();
        assert_eq!(fs::read_to_string(root.join("dummy/report.md")).unwrap(), before);
        let idx = fs::read_to_string(index).unwrap();
        assert!(idx.contains("**FAILED**"));
        assert!(idx.contains("negative density"));
        assert!(idx.contains("previous report"));
        assert!(idx.contains("logical CPUs"));
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn rewrite_replaces_old_report() {
        let root = unique_temp_dir("report-rewrite").unwrap();
        let mut r = CheckReport::new("dummy", Tier::Full);
        r.verdict(false, "first");
        r.plot("old", "<svg></svg>");
        write_report(&root, &r).unwrap();
        let mut r2 = CheckReport::new("dummy", Tier::Full);
        r2.verdict(true, "second");
        write_report(&root, &r2).unwrap();
        assert!(!root.join("dummy/old.svg").exists());
        let e = read_index_entry(&root, "dummy").unwrap();
        assert_eq!(e.verdict, "second");
        assert_eq!(e.status, Status::Pass);
        assert_eq!(e.tier, Tier::Full);
        fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn smoke_test_is_shown_as_smoke_never_as_pass() {
        let root = unique_temp_dir("report-smoke").unwrap();
        let mut r = CheckReport::new("dummy", Tier::Quick);
        r.verdict(true, "smoke test: runs complete").smoke_test();
        r.energy_norm(sph_core::diagnostics::EnergyNorm::InitialKinetic);
        write_report(&root, &r).unwrap();
        let md = fs::read_to_string(root.join("dummy/report.md")).unwrap();
        assert!(md.contains("- **Result:** SMOKE"), "{md}");
        assert!(!md.contains("- **Result:** PASS"));
        assert!(
            md.contains("- **Energy error:** `|E - E0| / K0`"),
            "the report names its energy norm"
        );
        let e = read_index_entry(&root, "dummy").unwrap();
        assert_eq!(e.status, Status::Smoke);
        assert!(e.status.is_pass(), "a passed smoke test does not fail the run");
        let index = render_index_md(&root, &[e], "now", &machine_info());
        assert!(index.contains("0 PASS, 1 SMOKE"), "{index}");
        assert!(index.contains("**SMOKE**"));
        // A failed smoke test is a failure.
        assert_eq!(Status::of(false, true), Status::Fail);
        fs::remove_dir_all(&root).unwrap();
    }
}
