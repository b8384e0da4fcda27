//! Progress on the terminal: one bar over the stages of a command, drawn on stderr only when
//! stderr is a terminal and `--quiet` was not given.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar over a known number of stages.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar of `stages` steps; hidden when `quiet` or when stderr is not a terminal.
    pub fn new(stages: u64, quiet: bool) -> Self {
        let target = if quiet || !std::io::stderr().is_terminal() {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(stages), target);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
            )
            .expect("the template is valid")
            .progress_chars("=> "),
        );
        bar.enable_steady_tick(Duration::from_millis(120));
        Progress { bar }
    }

    /// Starts the next stage, described by `what`.
    pub fn stage(&self, what: impl Into<String>) {
        self.bar.set_message(what.into());
    }

    /// Marks the current stage done.
    pub fn done(&self) {
        self.bar.inc(1);
    }

    /// Removes the bar (before the summary is printed).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // An error path must not leave a half-drawn bar above the error message.
        self.bar.finish_and_clear();
    }
}
