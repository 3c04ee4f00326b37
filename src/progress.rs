//! Progress of long work on stderr: a bar when stderr is a terminal, nothing otherwise (CI,
//! pipes, files) and nothing under `--quiet`.
//!
//! The planner streams samples into a [`SampleSink`]; [`Counted`] wraps any sink and ticks
//! the bar per sample, so the pipeline itself knows nothing of progress.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::trajectory::{OutputError, Sample, SampleSink};

/// A progress bar that may be hidden.
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// A bar of `len` steps named `what`, shown only when stderr is a terminal and `quiet` is
    /// off.
    pub fn new(len: u64, what: &str, quiet: bool) -> Progress {
        if quiet || !std::io::stderr().is_terminal() {
            return Progress::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{msg:>10} [{elapsed_precise}] {wide_bar} {human_pos}/{human_len} samples, eta {eta}",
            )
            .expect("the template is valid"),
        );
        bar.set_message(what.to_string());
        // Redraw on a timer, so the bar moves while the planner picks a base path.
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress { bar: Some(bar) }
    }

    /// A spinner with the elapsed time, for work whose length is not known in advance (a
    /// simulation); shown under the same conditions as a bar.
    pub fn spinner(what: &str, quiet: bool) -> Progress {
        if quiet || !std::io::stderr().is_terminal() {
            return Progress::hidden();
        }
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
                .expect("the template is valid"),
        );
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(100));
        Progress { bar: Some(bar) }
    }

    /// A bar that never shows.
    pub fn hidden() -> Progress {
        Progress { bar: None }
    }

    /// Whether the bar is shown.
    pub fn is_visible(&self) -> bool {
        self.bar.is_some()
    }

    /// Changes the bar's label.
    pub fn set_message(&self, what: &str) {
        if let Some(b) = &self.bar {
            b.set_message(what.to_string());
        }
    }

    /// Advances by `n` steps.
    pub fn inc(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }

    /// Sets the length, when it becomes known better than the estimate.
    pub fn set_length(&self, len: u64) {
        if let Some(b) = &self.bar {
            b.set_length(len);
        }
    }

    /// Removes the bar from the terminal (the summary printed next replaces it).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // On an error path, clear the bar so the error message is not drawn over.
        self.finish();
    }
}

/// A sink that counts samples on a [`Progress`] bar and passes them on.
pub struct Counted<'a> {
    inner: &'a mut dyn SampleSink,
    progress: &'a Progress,
    pending: u64,
}

/// Samples counted between two updates of the bar: cheap enough at any rate.
const TICK: u64 = 1024;

impl<'a> Counted<'a> {
    /// Counts the samples going into `inner` on `progress`.
    pub fn new(inner: &'a mut dyn SampleSink, progress: &'a Progress) -> Counted<'a> {
        Counted {
            inner,
            progress,
            pending: 0,
        }
    }
}

impl SampleSink for Counted<'_> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        self.inner.push(sample)?;
        self.pending += 1;
        if self.pending == TICK {
            self.progress.inc(TICK);
            self.pending = 0;
        }
        Ok(())
    }
}

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.progress.inc(self.pending);
    }
}
