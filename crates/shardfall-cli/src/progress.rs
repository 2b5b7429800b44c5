//! Step-by-step progress on stderr, drawn only when stderr is a terminal.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// A spinner that shows `[k/n] message` for the current step.
pub struct Steps {
    bar: ProgressBar,
    total: usize,
    done: usize,
}

impl Steps {
    /// A spinner for `total` steps; hidden when stderr is not a terminal.
    pub fn new(total: usize) -> Steps {
        let bar = if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new_spinner();
            if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
                bar.set_style(style);
            }
            bar.enable_steady_tick(Duration::from_millis(100));
            bar
        } else {
            ProgressBar::hidden()
        };
        Steps {
            bar,
            total,
            done: 0,
        }
    }

    /// Starts the next step.
    pub fn step(&mut self, message: impl Into<String>) {
        self.done += 1;
        // One update, so the step number and its message never show half-changed.
        let text = format!("[{}/{}] {}", self.done, self.total, message.into());
        self.bar.set_message(text);
    }

    /// Runs `f` (which prints) with the spinner hidden, so lines do not mix with it.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Clears the spinner.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for Steps {
    fn drop(&mut self) {
        // Also on early return by `?`, so no stale spinner is left above the error.
        self.bar.finish_and_clear();
    }
}
