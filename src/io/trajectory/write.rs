//! Streaming CSV writer.
//!
//! The header goes through the `csv` crate, which quotes any joint name that needs it. Rows hold
//! only numbers, which never need quoting, so they are formatted straight into a line buffer
//! (zmij for floats, itoa for integers): formatting is most of the cost of writing a plan.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use super::{FLOOR_COLUMNS, header};
use crate::floor::Floor;
use crate::io::Rewind;
use crate::types::{MOVING_JOINTS, OutputError, Sample, SampleSink};

/// Writes samples as CSV rows to any writer, one row per [`SampleSink::push`].
pub struct CsvSink<W: Rewind> {
    inner: W,
    path: PathBuf,
    /// The header line, written again on a restart.
    header: Vec<u8>,
    line: Vec<u8>,
    floats: zmij::Buffer,
    /// On an uneven floor: the floor and the footprint's length and width, for the base's
    /// `base_z`, `base_roll`, `base_pitch` columns.
    floor: Option<(Arc<Floor>, f64, f64)>,
}

impl<W: Rewind> CsvSink<W> {
    /// Starts the file with its header. `path` is only used in error messages.
    pub fn new(
        inner: W,
        joints: &[String; MOVING_JOINTS],
        path: &Path,
    ) -> Result<Self, OutputError> {
        let mut csv = csv::Writer::from_writer(Vec::new());
        let header = csv
            .write_record(header(joints))
            .map_err(csv_io)
            .and_then(|()| csv.into_inner().map_err(|e| e.into_error()));
        let mut sink = CsvSink {
            inner,
            path: path.to_path_buf(),
            header: header.map_err(|source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            })?,
            line: Vec::with_capacity(512),
            floats: zmij::Buffer::new(),
            floor: None,
        };
        sink.write_header()?;
        Ok(sink)
    }

    /// Adds the base's stance on `floor` (footprint `length` × `width`, m) as the last three
    /// columns, `base_z`, `base_roll`, `base_pitch`: the file starts again with their header.
    pub fn on_floor(
        mut self,
        floor: Arc<Floor>,
        length: f64,
        width: f64,
    ) -> Result<Self, OutputError> {
        // The joint names may be quoted; the new names never need it.
        let end = self.header.len()
            - self
                .header
                .iter()
                .rev()
                .take_while(|b| b"\r\n".contains(b))
                .count();
        let columns = format!(",{}", FLOOR_COLUMNS.join(","));
        self.header.splice(end..end, columns.bytes());
        self.floor = Some((floor, length, width));
        self.restart()?;
        Ok(self)
    }

    fn write_header(&mut self) -> Result<(), OutputError> {
        self.inner
            .write_all(&self.header)
            .map_err(|source| self.io(source))
    }

    fn io(&self, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> Result<W, OutputError> {
        self.inner.flush().map_err(|source| self.io(source))?;
        Ok(self.inner)
    }

    /// Flushes, settles ([`Rewind::settle`]) and returns the inner writer.
    pub fn finish_settled(mut self) -> Result<W, OutputError> {
        self.inner.settle().map_err(|source| self.io(source))?;
        Ok(self.inner)
    }

    /// The file's path, for messages.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn float(&mut self, x: f64) {
        self.line.push(b',');
        self.line
            .extend_from_slice(self.floats.format(x).as_bytes());
    }
}

impl<W: Rewind> SampleSink for CsvSink<W> {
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
        if let Some((f, l, w)) = &self.floor {
            // The plan refused every sample where the floor does not cover the footprint.
            let st = f.stance_clamped(&s.base, *l, *w);
            for x in [st.z, st.roll, st.pitch] {
                self.float(x);
            }
        }
        self.line.push(b'\n');
        self.inner
            .write_all(&self.line)
            .map_err(|source| self.io(source))
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.inner.rewind().map_err(|source| self.io(source))?;
        self.write_header()
    }
}

fn csv_io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(io) => io,
        other => std::io::Error::other(format!("{other:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{BasePose, Joints};
    use nalgebra::{Point3, Vector3};

    fn sample(t: f64) -> Sample {
        Sample {
            t,
            layer: 0,
            extruding: true,
            contour: 0,
            base: BasePose {
                x: t,
                y: 0.0,
                theta: 0.0,
            },
            arm: Joints::zeros(),
            base_vel: Vector3::zeros(),
            arm_vel: Joints::zeros(),
            nozzle: Point3::origin(),
        }
    }

    #[test]
    fn a_restart_leaves_the_header_and_only_the_rows_after_it() {
        let joints: [String; MOVING_JOINTS] = std::array::from_fn(|i| format!("j{i}"));
        let write = |times: &[&[f64]]| {
            let mut sink = CsvSink::new(Vec::new(), &joints, Path::new("memory")).unwrap();
            for (k, run) in times.iter().enumerate() {
                if k > 0 {
                    sink.restart().unwrap();
                }
                for &t in *run {
                    sink.push(&sample(t)).unwrap();
                }
            }
            String::from_utf8(sink.finish().unwrap()).unwrap()
        };
        let once = write(&[&[0.0, 0.5]]);
        assert_eq!(write(&[&[0.0, 0.1, 0.2, 0.3], &[0.0, 0.5]]), once);
        assert_eq!(write(&[&[], &[0.0, 0.5]]), once);
        let lines: Vec<&str> = once.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("t,layer,extruding,"), "{}", lines[0]);
        assert!(lines[2].starts_with("0.5,0,1,0,0.5,"), "{}", lines[2]);
    }
}
