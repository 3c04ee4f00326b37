//! Progress of long work on stderr: a bar when stderr is a terminal, nothing otherwise (CI,
//! pipes, files) and nothing under `--quiet`.
//!
//! The planner streams samples into a [`SampleSink`]; [`Counted`] wraps any sink and ticks
//! the bar per sample, so the pipeline itself knows nothing of progress. A batch ticks one
//! step per specimen from its worker threads; a simulation one step per simulator step, shown
//! as simulated time.
//!
//! The count is kept whether or not the bar is shown, so it can be tested without a terminal.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::types::{FirstLayer, Measured, OutputError, Sample, SampleSink};

/// A progress bar that may be hidden. It is `Sync`: worker threads may tick it.
pub struct Progress {
    bar: Option<ProgressBar>,
    /// Steps done and the length, counted whether or not the bar is shown.
    pos: AtomicU64,
    len: AtomicU64,
}

/// Whether a bar would be drawn: stderr is a terminal and `quiet` is off.
fn shown(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

impl Progress {
    /// A bar of `len` samples named `what`, shown only when stderr is a terminal and `quiet`
    /// is off.
    pub fn new(len: u64, what: &str, quiet: bool) -> Progress {
        Progress::counting(len, what, "samples", quiet)
    }

    /// A bar of `len` steps counted in `unit` (`done/total unit`), named `what`; shown under
    /// the same conditions as [`Progress::new`].
    pub fn counting(len: u64, what: &str, unit: &str, quiet: bool) -> Progress {
        let template = format!(
            "{{msg:>10}} [{{elapsed_precise}}] {{wide_bar}} {{human_pos}}/{{human_len}} {unit}, eta {{eta}}"
        );
        Progress::styled(len, what, quiet, || {
            ProgressStyle::with_template(&template).expect("the template is valid")
        })
    }

    /// A bar of `len` steps of `step` seconds each, shown as simulated time (`12.3/60.0 s
    /// simulated`), named `what`; shown under the same conditions as [`Progress::new`].
    pub fn simulated_time(len: u64, step: f64, what: &str, quiet: bool) -> Progress {
        Progress::styled(len, what, quiet, || {
            ProgressStyle::with_template(
                "{msg:>10} [{elapsed_precise}] {wide_bar} {simulated} simulated, eta {eta}",
            )
            .expect("the template is valid")
            .with_key(
                "simulated",
                move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let total = s.len().unwrap_or(0) as f64 * step;
                    let _ = write!(w, "{:.1}/{total:.1} s", s.pos() as f64 * step);
                },
            )
        })
    }

    fn styled(len: u64, what: &str, quiet: bool, style: impl FnOnce() -> ProgressStyle) -> Self {
        let bar = shown(quiet).then(|| {
            let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
            bar.set_style(style());
            bar.set_message(what.to_string());
            // Redraw on a timer, so the bar moves while the planner picks a base path.
            bar.enable_steady_tick(Duration::from_millis(200));
            bar
        });
        Progress {
            bar,
            pos: AtomicU64::new(0),
            len: AtomicU64::new(len),
        }
    }

    /// A bar that never shows (it still counts).
    pub fn hidden() -> Progress {
        Progress {
            bar: None,
            pos: AtomicU64::new(0),
            len: AtomicU64::new(0),
        }
    }

    /// Steps done so far.
    pub fn position(&self) -> u64 {
        self.pos.load(Ordering::Relaxed)
    }

    /// The length (0 for a spinner or a bare hidden bar).
    pub fn length(&self) -> u64 {
        self.len.load(Ordering::Relaxed)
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
        self.pos.fetch_add(n, Ordering::Relaxed);
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }

    /// Goes back to the start, as a plan does when it tries its next base path.
    pub fn rewind(&self) {
        self.pos.store(0, Ordering::Relaxed);
        if let Some(b) = &self.bar {
            b.set_position(0);
        }
    }

    /// Sets the length, when it becomes known better than the estimate.
    pub fn set_length(&self, len: u64) {
        self.len.store(len, Ordering::Relaxed);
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

impl Counted<'_> {
    fn tick(&mut self) {
        self.pending += 1;
        if self.pending == TICK {
            self.progress.inc(TICK);
            self.pending = 0;
        }
    }
}

impl SampleSink for Counted<'_> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        self.inner.push(sample)?;
        self.tick();
        Ok(())
    }

    fn push_measured(&mut self, sample: &Sample, measured: &Measured) -> Result<(), OutputError> {
        self.inner.push_measured(sample, measured)?;
        self.tick();
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.pending = 0;
        self.progress.rewind();
        self.inner.restart()
    }

    fn proceed(&mut self) -> Result<(), OutputError> {
        self.inner.proceed()
    }

    fn first_layer(&mut self, first: &FirstLayer) {
        self.inner.first_layer(first);
    }
}

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.progress.inc(self.pending);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quiet_bar_is_hidden_and_counts_ticks_from_many_threads() {
        let p = Progress::counting(40, "planning", "specimens", true);
        assert!(!p.is_visible());
        assert_eq!((p.position(), p.length()), (0, 40));
        // As rayon workers tick a batch's bar: one step per specimen.
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| (0..10).for_each(|_| p.inc(1)));
            }
        });
        assert_eq!(p.position(), 40);
        p.set_message("done");
        p.finish();
        assert_eq!(p.position(), 40);
    }

    #[test]
    fn simulated_time_bar_takes_its_length_when_known() {
        let p = Progress::simulated_time(100, 0.01, "simulating", true);
        assert!(!p.is_visible());
        p.set_length(2500);
        p.inc(2500);
        assert_eq!((p.position(), p.length()), (2500, 2500));
    }

    #[test]
    fn counted_sink_counts_every_sample_batched_or_not() {
        let p = Progress::new(0, "recording", true);
        let mut samples: Vec<Sample> = Vec::new();
        let s = Sample {
            t: 0.0,
            layer: 0,
            extruding: false,
            contour: 0,
            base: crate::kinematics::BasePose {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            arm: crate::kinematics::Joints::zeros(),
            base_vel: nalgebra::Vector3::zeros(),
            arm_vel: crate::kinematics::Joints::zeros(),
            nozzle: nalgebra::Point3::origin(),
        };
        let n = 3 * TICK + 5;
        {
            let mut c = Counted::new(&mut samples, &p);
            for _ in 0..n {
                c.push(&s).unwrap();
            }
            // Batched: the last partial batch is counted when the sink is dropped.
            assert_eq!(p.position(), 3 * TICK);
        }
        assert_eq!(p.position(), n);
        assert_eq!(samples.len() as u64, n);
        // A restart empties the inner sink and takes the bar back to the start.
        {
            let mut c = Counted::new(&mut samples, &p);
            c.push(&s).unwrap();
            c.restart().unwrap();
            c.push(&s).unwrap();
        }
        assert_eq!((p.position(), samples.len()), (1, 1));
    }
}
