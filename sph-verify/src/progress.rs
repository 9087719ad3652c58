//! Progress bars for long checks (indicatif, drawn on stderr).
//!
//! Bars are hidden when not requested, when stderr is not a terminal, or when `CI` is set to
//! something other than `false`/`0`, so logs and test output stay clean. A hidden bar accepts
//! all calls and draws nothing.
//!
//! A scene run reports its progress with [`RunProgress`]: a bar on a terminal, or a plain
//! log line every few seconds when stderr is not a terminal (batch logs, CI), each with the
//! step, simulated time, time step and an ETA from the recent simulated-time rate.

use std::collections::VecDeque;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// Whether bars would be drawn: `requested`, stderr is a terminal and not under CI.
pub fn enabled(requested: bool) -> bool {
    requested && !under_ci() && std::io::stderr().is_terminal()
}

fn under_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| {
        let v = v.to_string_lossy().trim().to_ascii_lowercase();
        !(v.is_empty() || v == "false" || v == "0")
    })
}

/// A progress bar of `len` steps labelled `msg`, with a steady tick (so it moves during long
/// steps). Hidden unless [`enabled`]`(enabled)`. Call `inc(1)` per step and `finish_and_clear()`
/// at the end.
pub fn bar(len: u64, msg: &str, enabled: bool) -> ProgressBar {
    if !self::enabled(enabled) {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template(
        "{spinner} {msg:24} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(msg.to_owned());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// A spinner (unknown length) labelled `msg`; hidden unless [`enabled`]`(enabled)`.
pub fn spinner(msg: &str, enabled: bool) -> ProgressBar {
    if !self::enabled(enabled) {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    let style = ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
        .unwrap_or_else(|_| ProgressStyle::default_spinner());
    pb.set_style(style);
    pb.set_message(msg.to_owned());
    pb.enable_steady_tick(Duration::from_millis(120));
    pb
}

/// How often a [`RunProgress`] in log mode prints a line.
pub const LOG_INTERVAL: Duration = Duration::from_secs(5);

/// The simulated-time rate over a recent window of wall-clock time, for an ETA that follows
/// the current time step (a whole-run average would lag when the step shrinks).
#[derive(Clone, Debug)]
pub struct RateWindow {
    /// `(wall seconds, simulated time)` samples, oldest first.
    samples: VecDeque<(f64, f64)>,
    /// Wall seconds of history kept.
    window: f64,
}

impl RateWindow {
    /// A rate over the last `window` wall-clock seconds.
    pub fn new(window: f64) -> Self {
        Self {
            samples: VecDeque::new(),
            window,
        }
    }

    /// Record simulated time `t` at wall time `wall` (seconds, non-decreasing).
    pub fn push(&mut self, wall: f64, t: f64) {
        // One sample per tenth of the window is enough and bounds the memory.
        if self
            .samples
            .back()
            .is_some_and(|&(w, _)| wall - w < 0.1 * self.window)
        {
            return;
        }
        self.samples.push_back((wall, t));
        while self.samples.len() > 2 && wall - self.samples[1].0 >= self.window {
            self.samples.pop_front();
        }
    }

    /// Wall seconds until simulated time `end`, from the rate between the oldest sample kept
    /// and `(wall, t)`; `None` until the rate is known.
    pub fn eta(&self, wall: f64, t: f64, end: f64) -> Option<f64> {
        let &(w0, t0) = self.samples.front()?;
        let rate = (t - t0) / (wall - w0);
        (rate.is_finite() && rate > 0.0).then(|| ((end - t) / rate).max(0.0))
    }
}

/// `12 s`, `3 min 05 s`, `2 h 04 min`.
pub fn fmt_duration(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    }
}

/// The progress text of a scene run: step, simulated time (and its share of `end`), time
/// step, and the ETA if known.
pub fn run_status(step: u64, t: f64, end: f64, dt: f64, eta: Option<f64>) -> String {
    let pct = if end > 0.0 { 100.0 * t / end } else { 100.0 };
    let eta = eta.map_or_else(
        || "eta unknown".to_owned(),
        |e| format!("eta {}", fmt_duration(e)),
    );
    format!("step {step}, t = {t:.4e} s ({pct:.1} %), dt = {dt:.3e} s, {eta}")
}

enum Mode {
    Off,
    Bar(ProgressBar),
    Log { last: f64 },
}

/// Progress of one scene run (see the module documentation). Call [`RunProgress::update`]
/// after every step and [`RunProgress::finish`] at the end.
pub struct RunProgress {
    name: String,
    end: f64,
    start: Instant,
    rate: RateWindow,
    mode: Mode,
}

impl RunProgress {
    /// Progress of the run `name` up to simulated time `end`: off unless `requested`; a bar
    /// if bars are [`enabled`], else log lines every [`LOG_INTERVAL`].
    pub fn new(name: &str, end: f64, requested: bool) -> Self {
        let mode = if !requested {
            Mode::Off
        } else if enabled(true) {
            let pb = ProgressBar::new(1000);
            let style =
                ProgressStyle::with_template("{spinner} {msg:24} [{elapsed_precise}] {bar:30} {prefix}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar());
            pb.set_style(style);
            pb.set_message(name.to_owned());
            pb.enable_steady_tick(Duration::from_millis(120));
            Mode::Bar(pb)
        } else {
            Mode::Log { last: 0.0 }
        };
        Self {
            name: name.to_owned(),
            end,
            start: Instant::now(),
            rate: RateWindow::new(20.0),
            mode,
        }
    }

    /// Report that step `step` reached simulated time `t` with time step `dt`.
    pub fn update(&mut self, step: u64, t: f64, dt: f64) {
        if matches!(self.mode, Mode::Off) {
            return;
        }
        let wall = self.start.elapsed().as_secs_f64();
        self.rate.push(wall, t);
        let eta = self.rate.eta(wall, t, self.end);
        match &mut self.mode {
            Mode::Off => {}
            Mode::Bar(pb) => {
                pb.set_position(((t / self.end) * 1000.0).clamp(0.0, 1000.0) as u64);
                pb.set_prefix(run_status(step, t, self.end, dt, eta));
            }
            Mode::Log { last } => {
                if wall - *last >= LOG_INTERVAL.as_secs_f64() {
                    *last = wall;
                    eprintln!(
                        "{}: {}, {} elapsed",
                        self.name,
                        run_status(step, t, self.end, dt, eta),
                        fmt_duration(wall)
                    );
                }
            }
        }
    }

    /// Clear the bar (log mode prints nothing more).
    pub fn finish(&self) {
        if let Mode::Bar(pb) = &self.mode {
            pb.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disabled_bar_is_hidden_and_usable() {
        let pb = bar(10, "steps", false);
        assert!(pb.is_hidden());
        pb.inc(3);
        assert_eq!(pb.position(), 3);
        pb.finish_and_clear();
        let sp = spinner("x", false);
        assert!(sp.is_hidden());
        sp.finish_and_clear();
    }

    /// The ETA follows the recent rate: after the simulated-time rate drops tenfold (the time
    /// step shrank), the ETA is the remaining time at the new rate once the window has passed,
    /// not the whole-run average.
    #[test]
    fn eta_follows_the_recent_simulated_time_rate() {
        let mut r = RateWindow::new(10.0);
        assert_eq!(r.eta(0.0, 0.0, 1.0), None);
        // 1e-3 simulated seconds per wall second for 100 s.
        for k in 0..=100 {
            r.push(k as f64, 1e-3 * k as f64);
        }
        let eta = r.eta(100.0, 0.1, 1.0).unwrap();
        assert!((eta - 900.0).abs() < 1e-6, "{eta}");
        // Then ten times slower for 30 s (more than the window).
        for k in 1..=30 {
            r.push(100.0 + k as f64, 0.1 + 1e-4 * k as f64);
        }
        let eta = r.eta(130.0, 0.103, 1.0).unwrap();
        assert!((eta - 0.897 / 1e-4).abs() < 1e-3 * 8970.0, "{eta}");
        assert!(r.samples.len() <= 12);
    }

    #[test]
    fn run_status_names_step_time_dt_and_eta() {
        let s = run_status(512, 7.5e-8, 1.5e-7, 1.25e-10, Some(125.0));
        assert_eq!(
            s,
            "step 512, t = 7.5000e-8 s (50.0 %), dt = 1.250e-10 s, eta 2 min 05 s"
        );
        assert!(run_status(0, 0.0, 1.0, 0.0, None).ends_with("eta unknown"));
        assert_eq!(fmt_duration(7384.0), "2 h 03 min");
        assert_eq!(fmt_duration(9.4), "9 s");
    }
}
