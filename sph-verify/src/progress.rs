//! Progress bars for long checks (indicatif, drawn on stderr).
//!
//! Bars are hidden when not requested, when stderr is not a terminal, or when `CI` is set to
//! something other than `false`/`0`, so logs and test output stay clean. A hidden bar accepts
//! all calls and draws nothing.

use std::io::IsTerminal;
use std::time::Duration;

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
}
