//! The trajectory written on a thread of its own, so that formatting and writing the CSV (a
//! quarter of a plan's work at 1 kHz) run on the second core while the planner plans.
//!
//! The planner hands samples over in batches through a bounded channel: memory stays a few
//! batches whatever the print's length, and the planner waits only if the writer falls that
//! far behind. One thread writes in the order the samples came, so the bytes are those of
//! the same writer on the planner's thread. When the planner is done, [`BackgroundWriter::close`] lets
//! the writer flush and make the file durable ([`Rewind::settle`]) while the planner goes on
//! (the speed search); [`Closing::join`] waits for it before the commit.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, channel, sync_channel};
use std::thread::JoinHandle;

use super::TrajectoryWriter;
use crate::io::Rewind;
use crate::types::{OutputError, Sample, SampleSink};

/// Samples handed over at once.
const BATCH: usize = 1024;

/// Batches in flight: the planner may run this far ahead of the writer.
const DEPTH: usize = 4;

enum Message {
    Samples(Vec<Sample>),
    Restart,
    /// The last batch went before: flush and settle the file. A channel closed without it
    /// means the plan failed and the file is dropped as it is.
    Finish,
}

/// What the writer thread gives back: the settled writer, or the first error.
type Written<W> = Result<W, OutputError>;

/// A [`SampleSink`] that writes through a [`TrajectoryWriter`] on a thread of its own.
pub struct BackgroundWriter<W: Rewind + Send + 'static> {
    /// Until the writer stopped, or the sink was closed.
    writer: Option<Writer<W>>,
    /// The batch being filled.
    batch: Vec<Sample>,
    path: PathBuf,
}

struct Writer<W> {
    send: SyncSender<Message>,
    /// Batches the writer is done with, to fill again.
    spent: Receiver<Vec<Sample>>,
    thread: JoinHandle<Written<W>>,
}

impl<W: Rewind + Send + 'static> BackgroundWriter<W> {
    /// Moves `sink` (its header written) onto a writer thread. `path` is only used in error
    /// messages.
    pub fn spawn(sink: TrajectoryWriter<W>, path: &Path) -> Result<Self, OutputError> {
        let (send, receive) = sync_channel(DEPTH);
        let (give_back, spent) = channel();
        let thread = std::thread::Builder::new()
            .name("trajectory writer".into())
            .spawn(move || write(sink, &receive, &give_back))
            .map_err(|source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(BackgroundWriter {
            writer: Some(Writer {
                send,
                spent,
                thread,
            }),
            batch: Vec::with_capacity(BATCH),
            path: path.to_path_buf(),
        })
    }

    /// Hands the last samples over and lets the writer flush and settle the file while the
    /// caller goes on.
    pub fn close(mut self) -> Closing<W> {
        let sent = self.send_batch().and_then(|()| self.send(Message::Finish));
        Closing {
            outcome: match sent {
                Ok(()) => Ok(self.writer.take()),
                Err(e) => Err(e),
            },
        }
    }

    fn send_batch(&mut self) -> Result<(), OutputError> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let next = self
            .writer
            .as_ref()
            .and_then(|w| w.spent.try_recv().ok())
            .unwrap_or_else(|| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, next);
        self.send(Message::Samples(full))
    }

    /// Sends `message`; if the writer has stopped, its error.
    fn send(&mut self, message: Message) -> Result<(), OutputError> {
        let Some(writer) = &self.writer else {
            return Err(self.stopped());
        };
        if writer.send.send(message).is_ok() {
            return Ok(());
        }
        // The writer only stops early on an error: return it.
        let writer = self.writer.take().expect("checked above");
        drop(writer.send);
        match joined(writer.thread) {
            Err(e) => Err(e),
            Ok(_) => Err(self.stopped()),
        }
    }

    fn stopped(&self) -> OutputError {
        OutputError::Io {
            path: self.path.clone(),
            source: std::io::Error::other("the trajectory writer stopped after an earlier error"),
        }
    }
}

impl<W: Rewind + Send + 'static> SampleSink for BackgroundWriter<W> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        self.batch.push(*sample);
        if self.batch.len() == BATCH {
            self.send_batch()?;
        }
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.batch.clear();
        self.send(Message::Restart)
    }
}

/// A failed plan: the writer stops without flushing and drops the file (an
/// [`crate::io::AtomicFile`] deletes its temporary) before the caller goes on.
impl<W: Rewind + Send + 'static> Drop for BackgroundWriter<W> {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            drop(writer.send);
            let _ = joined(writer.thread);
        }
    }
}

/// A closed [`BackgroundWriter`]: the writer finishing the file.
pub struct Closing<W> {
    outcome: Result<Option<Writer<W>>, OutputError>,
}

impl<W> Closing<W> {
    /// Waits for the writer: the flushed and settled writer, or the first error.
    pub fn join(mut self) -> Result<W, OutputError> {
        match std::mem::replace(&mut self.outcome, Ok(None)) {
            Ok(Some(writer)) => joined(writer.thread),
            Ok(None) => unreachable!("a Closing is joined once"),
            Err(e) => Err(e),
        }
    }
}

/// Dropped without [`Closing::join`] (an error elsewhere): the writer is waited for, so that
/// the file it drops is gone before the caller goes on.
impl<W> Drop for Closing<W> {
    fn drop(&mut self) {
        if let Ok(Some(writer)) = std::mem::replace(&mut self.outcome, Ok(None)) {
            let _ = joined(writer.thread);
        }
    }
}

/// The writer thread's result; its panic, a bug, goes on in the caller.
fn joined<W>(thread: JoinHandle<Written<W>>) -> Written<W> {
    thread
        .join()
        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// The writer thread: every message in order until [`Message::Finish`].
fn write<W: Rewind>(
    mut sink: TrajectoryWriter<W>,
    receive: &Receiver<Message>,
    give_back: &std::sync::mpsc::Sender<Vec<Sample>>,
) -> Written<W> {
    while let Ok(message) = receive.recv() {
        match message {
            Message::Samples(mut batch) => {
                batch.iter().try_for_each(|s| sink.push(s))?;
                batch.clear();
                // The planner may be gone already (a failed plan): nothing to give back to.
                let _ = give_back.send(batch);
            }
            Message::Restart => sink.restart()?,
            Message::Finish => return sink.finish_settled(),
        }
    }
    // The planner dropped the sink without closing it: the plan failed.
    Err(OutputError::Io {
        path: sink.path().to_path_buf(),
        source: std::io::Error::other("the plan ended without its last samples"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::trajectory::CsvSink;
    use crate::kinematics::{BasePose, Joints};
    use crate::types::MOVING_JOINTS;
    use nalgebra::{Point3, Vector3};
    use std::io::Write;
    use std::sync::{Arc, Mutex};

    fn sample(i: usize) -> Sample {
        let t = i as f64 / 1000.0;
        Sample {
            t,
            layer: (i / 700) as u32,
            extruding: i % 3 != 0,
            contour: (i % 5) as u32,
            base: BasePose {
                x: t.sin(),
                y: 0.1 * t,
                theta: -t,
            },
            arm: Joints::from_fn(|k, _| (t * (k + 1) as f64).cos()),
            base_vel: Vector3::new(1.0 / 3.0, t, -2.5),
            arm_vel: Joints::from_fn(|k, _| t.powi(k as i32)),
            nozzle: Point3::new(t, 1e-9 * t, 12345.678),
        }
    }

    fn joints() -> [String; MOVING_JOINTS] {
        std::array::from_fn(|i| format!("j{i}"))
    }

    /// What the writer thread was asked to do, seen from outside.
    #[derive(Default)]
    struct Log {
        bytes: Vec<u8>,
        settled: bool,
        dropped: bool,
    }

    /// A writer that records into a shared [`Log`] and fails once it holds `fail_after` bytes.
    struct Shared {
        log: Arc<Mutex<Log>>,
        fail_after: usize,
    }

    impl Write for Shared {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let mut log = self.log.lock().unwrap();
            if log.bytes.len() + buf.len() > self.fail_after {
                return Err(std::io::Error::other("disk full"));
            }
            log.bytes.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Rewind for Shared {
        fn rewind(&mut self) -> std::io::Result<()> {
            self.log.lock().unwrap().bytes.clear();
            Ok(())
        }
        fn settle(&mut self) -> std::io::Result<()> {
            self.log.lock().unwrap().settled = true;
            Ok(())
        }
    }

    impl Drop for Shared {
        fn drop(&mut self) {
            self.log.lock().unwrap().dropped = true;
        }
    }

    fn shared(fail_after: usize) -> (Arc<Mutex<Log>>, BackgroundWriter<Shared>) {
        let log = Arc::new(Mutex::new(Log::default()));
        let writer = Shared {
            log: log.clone(),
            fail_after,
        };
        let path = Path::new("memory");
        let sink = TrajectoryWriter::Csv(CsvSink::new(writer, &joints(), path).unwrap());
        (log, BackgroundWriter::spawn(sink, path).unwrap())
    }

    #[test]
    fn the_bytes_are_those_written_on_the_planners_thread_restarts_included() {
        // Runs longer than a batch, a restart mid-batch and one on a batch's edge.
        let runs: [&[usize]; 3] = [&[1500, 0], &[BATCH, 0], &[3 * BATCH + 17]];
        for run in runs {
            let mut direct = CsvSink::new(Vec::new(), &joints(), Path::new("memory")).unwrap();
            let (log, mut background) = shared(usize::MAX);
            for (k, &n) in run.iter().enumerate() {
                if k > 0 {
                    direct.restart().unwrap();
                    background.restart().unwrap();
                }
                for i in 0..n {
                    direct.push(&sample(i)).unwrap();
                    background.push(&sample(i)).unwrap();
                }
            }
            let direct = direct.finish().unwrap();
            let written = background.close().join().unwrap();
            drop(written);
            let log = log.lock().unwrap();
            assert!(log.settled && log.dropped);
            assert_eq!(log.bytes, direct, "runs {run:?}");
        }
    }

    #[test]
    fn a_write_error_reaches_the_planner_with_the_file() {
        let (log, mut sink) = shared(10_000);
        let error = (0..100 * BATCH)
            .find_map(|i| sink.push(&sample(i)).err())
            .expect("a push fails once the writer has failed");
        assert!(error.to_string().contains("memory: disk full"), "{error}");
        // Every later call says why, and the file was dropped unsettled.
        assert!(sink.restart().is_err());
        assert!(sink.close().join().is_err());
        let log = log.lock().unwrap();
        assert!(log.dropped && !log.settled);
    }

    #[test]
    fn a_failed_plan_drops_the_file_unsettled_before_the_planner_goes_on() {
        let (log, mut sink) = shared(usize::MAX);
        for i in 0..2 * BATCH + 5 {
            sink.push(&sample(i)).unwrap();
        }
        drop(sink);
        let log = log.lock().unwrap();
        assert!(log.dropped && !log.settled);
    }

    #[test]
    fn a_closing_dropped_unjoined_still_waits_for_the_writer() {
        let (log, mut sink) = shared(usize::MAX);
        sink.push(&sample(0)).unwrap();
        drop(sink.close());
        assert!(log.lock().unwrap().dropped);
    }
}
