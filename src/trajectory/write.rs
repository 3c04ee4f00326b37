//! Streaming CSV writer.
//!
//! The header goes through the `csv` crate, which quotes any joint name that needs it. Rows hold
//! only numbers, which never need quoting, so they are formatted straight into a line buffer
//! (zmij for floats, itoa for integers): formatting is most of the cost of writing a plan.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{MOVING_JOINTS, OutputError, Sample, SampleSink, header};

/// Writes samples as CSV rows to any writer, one row per [`SampleSink::push`].
pub struct CsvSink<W: Write> {
    inner: W,
    path: PathBuf,
    line: Vec<u8>,
    floats: zmij::Buffer,
}

impl<W: Write> CsvSink<W> {
    /// Starts the file with its header. `path` is only used in error messages.
    pub fn new(
        inner: W,
        joints: &[String; MOVING_JOINTS],
        path: &Path,
    ) -> Result<Self, OutputError> {
        let io = |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut csv = csv::Writer::from_writer(inner);
        csv.write_record(header(joints))
            .map_err(|e| io(csv_io(e)))?;
        let inner = csv.into_inner().map_err(|e| io(e.into_error()))?;
        Ok(CsvSink {
            inner,
            path: path.to_path_buf(),
            line: Vec::with_capacity(512),
            floats: zmij::Buffer::new(),
        })
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> Result<W, OutputError> {
        self.inner.flush().map_err(|source| OutputError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(self.inner)
    }

    fn float(&mut self, x: f64) {
        self.line.push(b',');
        self.line
            .extend_from_slice(self.floats.format(x).as_bytes());
    }
}

impl<W: Write> SampleSink for CsvSink<W> {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        self.line.clear();
        self.line
            .extend_from_slice(self.floats.format(s.t).as_bytes());
        self.line.push(b',');
        self.line
            .extend_from_slice(itoa::Buffer::new().format(s.layer).as_bytes());
        self.line
            .extend_from_slice(if s.extruding { b",1," } else { b",0," });
        self.line
            .extend_from_slice(itoa::Buffer::new().format(s.contour).as_bytes());
        for x in [s.base.x, s.base.y, s.base.theta] {
            self.float(x);
        }
        for i in 0..6 {
            self.float(s.arm[i]);
        }
        for i in 0..3 {
            self.float(s.base_vel[i]);
        }
        for i in 0..6 {
            self.float(s.arm_vel[i]);
        }
        for i in 0..3 {
            self.float(s.nozzle[i]);
        }
        self.line.push(b'\n');
        self.inner
            .write_all(&self.line)
            .map_err(|source| OutputError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

fn csv_io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        other => std::io::Error::other(format!("{other:?}")),
    }
}
