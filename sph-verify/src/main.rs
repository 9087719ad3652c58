//! `sph-verify`: run the verification checks of sph-core and write their reports.
//!
//! ```text
//! sph-verify list                                   the checks and what they do
//! sph-verify run [NAMES...] [--tier T] [--out DIR] [--force]
//!                                                   run checks (all by default), write reports
//! sph-verify scene FILE.toml [--out DIR] [--max-wall SECONDS] [--restart CHECKPOINT]
//!                                                   run a user scene (or continue it)
//! ```
//!
//! `run` writes `DIR/<check>/` per check (atomically, see `sph_verify::report`) and
//! `DIR/index.md`. When only some checks are named, the index keeps the entries of the other
//! registered checks, read back from their existing `DIR/<check>/metrics.json` and
//! `report.md` (marked "earlier run"). `run` refuses, before running anything, to replace a
//! report of a higher tier than the one asked for (such as the committed full-tier reports
//! by a standard run) unless `--force` is given; its default `--out` is `runs/reports`, outside
//! the committed `reports/`. Exit code: 0 if every check run passed, 1 if
//! any failed or errored, 2 for usage errors (such as an unknown check name or a refused
//! replacement). `scene` exits with 130 when stopped by SIGINT or SIGTERM (after its
//! current step, with its results so far written; a second signal exits at once).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};

use sph_verify::check::{check_names, run_check, Check, CheckContext, Tier};
use sph_verify::report::{
    fmt_seconds, read_index_entry, write_index, write_report, IndexEntry, MetricsFile, Status,
};

#[derive(Debug, Parser)]
#[command(
    name = "sph-verify",
    version,
    about = "Verification checks and reports for sph-core",
    long_about = "Runs the canonical verification checks of sph-core and writes Markdown reports, \
                  CSV tables and SVG plots (one folder per check plus an index.md)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the registered checks with their descriptions.
    List,
    /// Run checks (all registered ones if no names are given) and write their reports.
    ///
    /// Each check's report goes to DIR/<check>/ (replaced only once the new report is
    /// complete; a check that errors keeps its previous report; a report of a higher tier
    /// is replaced only with --force). DIR/index.md lists every
    /// registered check that has a result: when names are given, the entries of the other
    /// checks are read back from their existing DIR/<check>/metrics.json and report.md.
    /// Exit code 0 if all checks run passed, 1 otherwise, 2 for usage errors.
    Run {
        /// Names of the checks to run (see `sph-verify list`); default: all.
        names: Vec<String>,
        /// How long the checks may take: quick (seconds, what `cargo test` runs), standard
        /// (minutes), full (long).
        #[arg(long, value_enum, default_value_t = Tier::Standard)]
        tier: Tier,
        /// Output folder of the reports. The default is outside the committed `reports/`
        /// (git-ignored); regenerate those with `--out reports` at their tier.
        #[arg(long, default_value = "runs/reports")]
        out: PathBuf,
        /// Replace existing reports even when they were run at a higher tier (by default
        /// that is refused, so that a quick or standard run does not overwrite the committed
        /// full-tier reports).
        #[arg(long)]
        force: bool,
        /// Do not show progress bars (they are also hidden when stderr is not a terminal or
        /// CI=true).
        #[arg(long)]
        no_progress: bool,
    },
    /// Run the scene described by a TOML file (see cases/).
    ///
    /// Results go to OUT/<scene>/ when the run completes and to OUT/<scene>.failed/ when it
    /// fails or is interrupted (never replacing a completed result). SIGINT or SIGTERM
    /// finishes the current step, writes the results so far and exits with 130.
    Scene {
        /// The scene file.
        file: PathBuf,
        /// Output folder of the run.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        /// Do not show progress (a bar on a terminal, else a log line every few seconds).
        #[arg(long)]
        no_progress: bool,
        /// Print the plan (the physics packages the step calls and the fields they register)
        /// and exit without running.
        #[arg(long)]
        plan: bool,
        /// Stop the run between two steps after this many seconds of wall-clock time: the
        /// results so far go to OUT/<scene>.failed/ and the command fails, naming the limit
        /// (and writes `checkpoint.bin` there for `--restart`).
        #[arg(long, value_name = "SECONDS")]
        max_wall: Option<f64>,
        /// Continue the run from a checkpoint of this scene (`checkpoint.bin`, written with
        /// `[output] checkpoint_every`, on SIGINT/SIGTERM and at `--max-wall`) to the end time.
        #[arg(long, value_name = "CHECKPOINT")]
        restart: Option<PathBuf>,
    },
}

/// A failure of a command: usage errors exit with 2, others with 1.
#[derive(Debug)]
enum CliError {
    Usage(String),
    Failed(String),
}

impl CliError {
    fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
    fn message(&self) -> &str {
        match self {
            CliError::Usage(m) | CliError::Failed(m) => m,
        }
    }
}

/// Print panics as one `error:` line (no backtrace). A panic inside a check is also caught
/// by `run_check` and reported as that check's failure.
fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_owned());
        let at = info
            .location()
            .map(|l| format!(" (at {}:{})", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("error: panic: {msg}{at}");
    }));
}

/// Set by SIGINT or SIGTERM during `scene`: the run stops after its current step.
static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// On the first SIGINT/SIGTERM, ask the run to stop after its current step; on a second one,
/// exit at once (the user insists).
fn install_interrupt_handler() {
    let r = ctrlc::set_handler(|| {
        if INTERRUPT.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!(
            "interrupted: finishing the current step and writing the results so far (again to quit at once)"
        );
    });
    if let Err(e) = r {
        eprintln!(
            "warning: cannot handle SIGINT/SIGTERM ({e}); an interrupted run will keep only its time series"
        );
    }
}

/// Run `f` on this process's ranks: under `mpirun` (built with the `mpi` feature) the MPI
/// world, otherwise one rank.
fn with_ranks(f: impl FnOnce(&dyn sph_core::decomp::Comm) -> Result<(), String>) -> Result<(), String> {
    #[cfg(feature = "mpi")]
    {
        // Launched by mpirun (Open MPI or MPICH): join the world, even of one rank.
        let launched = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"]
            .iter()
            .any(|v| std::env::var_os(v).is_some());
        if launched {
            let comm = sph_core::decomp::MpiComm::init().map_err(|e| format!("MPI: {e}"))?;
            return f(&comm);
        }
    }
    f(&sph_core::decomp::SelfComm)
}

fn main() -> ExitCode {
    install_panic_hook();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::List => {
            cmd_list(&sph_verify::checks::registry(), &mut std::io::stdout());
            Ok(true)
        }
        Command::Run {
            names,
            tier,
            out,
            force,
            no_progress,
        } => cmd_run(
            &sph_verify::checks::registry(),
            &names,
            RunOptions {
                tier,
                force,
                progress: !no_progress,
            },
            &out,
            &mut std::io::stdout(),
        ),
        Command::Scene { file, plan: true, .. } => sph_verify::scene_cmd::plan_text(&file)
            .map(|text| {
                print!("{text}");
                true
            })
            .map_err(CliError::Failed),
        Command::Scene {
            file,
            out,
            no_progress,
            plan: false,
            max_wall,
            restart,
        } => {
            install_interrupt_handler();
            with_ranks(|comm| {
                sph_verify::scene_cmd::run_scene_on(
                    comm,
                    &file,
                    &out,
                    !no_progress && comm.rank() == 0,
                    &INTERRUPT,
                    max_wall,
                    restart.as_deref(),
                )
            })
            .map(|()| true)
            .map_err(CliError::Failed)
        }
    };
    if INTERRUPT.load(Ordering::Relaxed) && result.is_err() {
        if let Err(e) = &result {
            eprintln!("error: {}", e.message());
        }
        return ExitCode::from(130);
    }
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}

fn cmd_list(registry: &[Box<dyn Check>], out: &mut dyn Write) {
    if registry.is_empty() {
        let _ = writeln!(out, "(no checks are registered)");
        return;
    }
    let w = registry.iter().map(|c| c.name().len()).max().unwrap_or(0);
    for c in registry {
        let _ = writeln!(out, "{:w$}  {}", c.name(), c.description());
    }
}

/// The checks to run, in registry order; unknown names are a usage error.
fn select<'r>(registry: &'r [Box<dyn Check>], names: &[String]) -> Result<Vec<&'r dyn Check>, CliError> {
    let valid = check_names(registry);
    let unknown: Vec<&str> = names
        .iter()
        .map(String::as_str)
        .filter(|n| !valid.contains(n))
        .collect();
    if !unknown.is_empty() {
        let list = if valid.is_empty() {
            "none are registered".to_owned()
        } else {
            format!("valid names: {}", valid.join(", "))
        };
        return Err(CliError::Usage(format!(
            "unknown check{} {}; {list}",
            if unknown.len() == 1 { "" } else { "s" },
            unknown
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok(registry
        .iter()
        .filter(|c| names.is_empty() || names.iter().any(|n| n == c.name()))
        .map(|c| c.as_ref())
        .collect())
}

/// How `run` runs its checks.
#[derive(Clone, Copy, Debug)]
struct RunOptions {
    tier: Tier,
    /// Replace reports of a higher tier.
    force: bool,
    progress: bool,
}

/// The selected checks whose existing report in `out_root` was run at a higher tier than
/// `tier`, with that tier (read from its metrics.json).
fn higher_tier_reports(selected: &[&dyn Check], out_root: &Path, tier: Tier) -> Vec<(String, Tier)> {
    selected
        .iter()
        .filter_map(|c| {
            let m = MetricsFile::read(&out_root.join(c.name()).join("metrics.json")).ok()?;
            (m.tier > tier).then(|| (c.name().to_owned(), m.tier))
        })
        .collect()
}

/// Run the selected checks, write their reports and the index. `Ok(true)` if all passed.
fn cmd_run(
    registry: &[Box<dyn Check>],
    names: &[String],
    opts: RunOptions,
    out_root: &Path,
    out: &mut dyn Write,
) -> Result<bool, CliError> {
    let RunOptions {
        tier,
        force,
        progress,
    } = opts;
    let selected = select(registry, names)?;
    let higher = higher_tier_reports(&selected, out_root, tier);
    if !force && !higher.is_empty() {
        let list: Vec<String> = higher
            .iter()
            .map(|(n, t)| format!("{} ({t})", out_root.join(n).display()))
            .collect();
        return Err(CliError::Usage(format!(
            "refusing to replace report{} of a higher tier than {tier}: {}; run at that tier, \
             choose another --out, or pass --force",
            if higher.len() == 1 { "" } else { "s" },
            list.join(", ")
        )));
    }
    std::fs::create_dir_all(out_root)
        .map_err(|e| CliError::Failed(format!("cannot create {}: {e}", out_root.display())))?;
    if selected.is_empty() {
        eprintln!("note: no checks are registered");
    }
    let width = selected.iter().map(|c| c.name().len()).max().unwrap_or(0);
    let pid = std::process::id();
    let mut ran: Vec<IndexEntry> = Vec::new();
    for check in &selected {
        let name = check.name();
        let ctx = CheckContext::new(tier, out_root.join(format!(".work-{name}-{pid}")), progress);
        let start = std::time::Instant::now();
        let result = run_check(*check, &ctx);
        let secs = start.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&ctx.out_dir);
        let entry = match result {
            Ok(report) => match write_report(out_root, &report) {
                Ok(_) => IndexEntry::from_report(&report),
                Err(e) => IndexEntry::from_error(
                    name,
                    tier,
                    &format!("could not write the report: {e}"),
                    Some(secs),
                ),
            },
            Err(e) => IndexEntry::from_error(name, tier, &e.to_string(), Some(secs)),
        };
        let text = match &entry.status {
            Status::Error(why) => {
                eprintln!("error: check `{name}` failed: {why}");
                format!("error: {why}")
            }
            _ => entry.verdict.clone(),
        };
        let _ = writeln!(
            out,
            "{name:width$}  {:6}  {text}  ({})",
            entry.status.label(),
            fmt_seconds(entry.wall_seconds.unwrap_or(secs))
        );
        let _ = out.flush();
        ran.push(entry);
    }

    // The index: every registered check, with this run's result or its earlier report.
    let entries: Vec<IndexEntry> = registry
        .iter()
        .filter_map(|c| {
            ran.iter()
                .find(|e| e.check == c.name())
                .cloned()
                .or_else(|| read_index_entry(out_root, c.name()))
        })
        .collect();
    let index = write_index(out_root, &entries)
        .map_err(|e| CliError::Failed(format!("cannot write the index in {}: {e}", out_root.display())))?;
    let n_pass = ran.iter().filter(|e| e.status.is_pass()).count();
    let n_smoke = ran.iter().filter(|e| e.status == Status::Smoke).count();
    let smoke = if n_smoke > 0 {
        format!(" ({n_smoke} of them smoke tests only)")
    } else {
        String::new()
    };
    let _ = writeln!(
        out,
        "{n_pass}/{} passed{smoke}; index: {}",
        ran.len(),
        index.display()
    );
    Ok(n_pass == ran.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_verify::check::{unique_temp_dir, CheckError, CheckReport};

    fn quick() -> RunOptions {
        RunOptions {
            tier: Tier::Quick,
            force: false,
            progress: false,
        }
    }

    struct Fake {
        name: &'static str,
        pass: bool,
        error: bool,
    }

    impl Check for Fake {
        fn name(&self) -> &'static str {
            self.name
        }
        fn description(&self) -> &'static str {
            "a fake check"
        }
        fn run(&self, ctx: &CheckContext) -> Result<CheckReport, CheckError> {
            assert!(ctx.out_dir.is_dir(), "scratch folder exists during the run");
            if self.error {
                return Err(CheckError::Solver("diverged at step 7".into()));
            }
            let mut r = CheckReport::new(self.name, ctx.tier);
            r.verdict(self.pass, format!("{} verdict", self.name));
            r.metric("x", 1.0);
            Ok(r)
        }
    }

    fn registry(a_pass: bool, b_error: bool) -> Vec<Box<dyn Check>> {
        vec![
            Box::new(Fake {
                name: "alpha",
                pass: a_pass,
                error: false,
            }),
            Box::new(Fake {
                name: "beta",
                pass: true,
                error: b_error,
            }),
        ]
    }

    #[test]
    fn list_prints_names_and_descriptions() {
        let mut out = Vec::new();
        cmd_list(&registry(true, false), &mut out);
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("alpha  a fake check") && s.contains("beta"));
    }

    #[test]
    fn unknown_names_are_a_usage_error() {
        let root = unique_temp_dir("cli-unknown").unwrap();
        let err = cmd_run(
            &registry(true, false),
            &["gamma".into()],
            quick(),
            &root,
            &mut Vec::new(),
        )
        .unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.message().contains("`gamma`") && err.message().contains("alpha, beta"));
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn run_all_then_some_merges_the_index() {
        let root = unique_temp_dir("cli-run").unwrap();
        let mut out = Vec::new();
        assert!(cmd_run(&registry(true, false), &[], quick(), &root, &mut out).unwrap());
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("alpha") && s.contains("PASS") && s.contains("2/2 passed"));
        assert!(root.join("alpha/metrics.json").is_file());
        assert!(root.join("beta/report.md").is_file());

        // Only beta, which now errors: exit status false, its old report stays, alpha is kept
        // in the index from its metrics.json.
        let before = std::fs::read_to_string(root.join("beta/report.md")).unwrap();
        let mut out = Vec::new();
        assert!(!cmd_run(&registry(true, true), &["beta".into()], quick(), &root, &mut out).unwrap());
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("FAILED") && s.contains("diverged at step 7"));
        assert_eq!(
            std::fs::read_to_string(root.join("beta/report.md")).unwrap(),
            before
        );
        let index = std::fs::read_to_string(root.join("index.md")).unwrap();
        assert!(index.contains("[alpha](alpha/report.md)"));
        assert!(index.contains("alpha verdict"));
        assert!(index.contains("earlier run"));
        assert!(index.contains("FAILED: solver failed: diverged at step 7"));

        // A failing (not erroring) check: exit status false, pass false in metrics.json.
        assert!(!cmd_run(
            &registry(false, false),
            &["alpha".into()],
            quick(),
            &root,
            &mut Vec::new()
        )
        .unwrap());
        let m = MetricsFile::read(&root.join("alpha/metrics.json")).unwrap();
        assert!(!m.pass);
        let leftovers: Vec<_> = std::fs::read_dir(&root)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A lower-tier run refuses, before running anything, to replace a report of a higher
    /// tier (the committed full-tier reports); `--force` replaces it; the same or a higher
    /// tier replaces it without asking.
    #[test]
    fn lower_tier_run_refuses_to_replace_a_higher_tier_report() {
        let root = unique_temp_dir("cli-tier").unwrap();
        let at = |tier, force| RunOptions {
            tier,
            force,
            progress: false,
        };
        let reg = registry(true, false);
        assert!(cmd_run(
            &reg,
            &["alpha".into()],
            at(Tier::Full, false),
            &root,
            &mut Vec::new()
        )
        .unwrap());
        let full = std::fs::read_to_string(root.join("alpha/metrics.json")).unwrap();

        let err = cmd_run(&reg, &[], at(Tier::Standard, false), &root, &mut Vec::new()).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        let alpha = root.join("alpha").display().to_string();
        assert!(
            err.message().contains(&format!("{alpha} (full)")),
            "{}",
            err.message()
        );
        assert!(err.message().contains("--force"), "{}", err.message());
        assert_eq!(
            std::fs::read_to_string(root.join("alpha/metrics.json")).unwrap(),
            full
        );
        assert!(!root.join("beta").exists(), "nothing ran");

        assert!(cmd_run(
            &reg,
            &["alpha".into()],
            at(Tier::Full, false),
            &root,
            &mut Vec::new()
        )
        .unwrap());
        assert!(cmd_run(&reg, &[], at(Tier::Quick, true), &root, &mut Vec::new()).unwrap());
        let m = MetricsFile::read(&root.join("alpha/metrics.json")).unwrap();
        assert_eq!(m.tier, Tier::Quick);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
