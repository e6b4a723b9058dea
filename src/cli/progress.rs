//! Progress on stderr for long commands: a spinner naming the current phase
//! and the time spent, drawn only when stderr is a terminal (indicatif
//! hides itself otherwise), so pipes and `--json` output stay clean.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// A phase display; dropped (or [`Progress::finish`]ed) it clears its line.
pub struct Progress(ProgressBar);

impl Progress {
    pub fn start(first_phase: impl Into<String>) -> Self {
        let bar = ProgressBar::new_spinner();
        bar.set_style(ProgressStyle::with_template("{spinner} {msg} ({elapsed})").unwrap_or_else(|_| ProgressStyle::default_spinner()));
        bar.set_message(first_phase.into());
        bar.enable_steady_tick(Duration::from_millis(120));
        Progress(bar)
    }

    pub fn phase(&self, name: impl Into<String>) {
        self.0.set_message(name.into());
    }

    pub fn finish(self) {
        self.0.finish_and_clear();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}
