//! Streaming CSV writer.

use std::io::Write;

use super::{MOVING_JOINTS, OutputError, Sample, SampleSink, header};

/// Writes samples as CSV rows to any writer, one row per [`SampleSink::push`].
pub struct CsvSink<W: Write> {
    csv: csv::Writer<W>,
    path: std::path::PathBuf,
    floats: ryu::Buffer,
}

impl<W: Write> CsvSink<W> {
    /// Starts the file with its header. `path` is only used in error messages.
    pub fn new(
        inner: W,
        joints: &[String; MOVING_JOINTS],
        path: &std::path::Path,
    ) -> Result<Self, OutputError> {
        let mut csv = csv::WriterBuilder::new().from_writer(inner);
        let path = path.to_path_buf();
        csv.write_record(header(joints))
            .map_err(|e| csv_error(&path, e))?;
        Ok(CsvSink {
            csv,
            path,
            floats: ryu::Buffer::new(),
        })
    }

    /// Flushes and returns the inner writer.
    pub fn finish(self) -> Result<W, OutputError> {
        let path = self.path;
        self.csv.into_inner().map_err(|e| OutputError::Io {
            path,
            source: e.into_error(),
        })
    }

    fn float(&mut self, x: f64) -> Result<(), OutputError> {
        let text = self.floats.format(x);
        self.csv
            .write_field(text)
            .map_err(|e| csv_error(&self.path, e))
    }
}

impl<W: Write> SampleSink for CsvSink<W> {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        self.float(s.t)?;
        let mut int = itoa::Buffer::new();
        let layer = int.format(s.layer);
        self.csv
            .write_field(layer)
            .map_err(|e| csv_error(&self.path, e))?;
        self.csv
            .write_field(if s.extruding { "1" } else { "0" })
            .map_err(|e| csv_error(&self.path, e))?;
        for x in [s.base.x, s.base.y, s.base.theta] {
            self.float(x)?;
        }
        for &q in s.arm.iter() {
            self.float(q)?;
        }
        for &v in s.base_vel.iter() {
            self.float(v)?;
        }
        for &v in s.arm_vel.iter() {
            self.float(v)?;
        }
        for &x in s.nozzle.coords.iter() {
            self.float(x)?;
        }
        self.csv
            .write_record(None::<&[u8]>)
            .map_err(|e| csv_error(&self.path, e))
    }
}

fn csv_error(path: &std::path::Path, e: csv::Error) -> OutputError {
    let source = match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        other => std::io::Error::other(format!("{other:?}")),
    };
    OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}
