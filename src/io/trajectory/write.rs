//! Streaming CSV writer.
//!
//! The header goes through the `csv` crate, which quotes any joint name that needs it. Rows hold
//! only numbers, which never need quoting, so they are formatted straight into a block of
//! rows (zmij for floats, itoa for integers) that goes to the writer whole. Formatting is most
//! of the cost of writing a plan, so nothing is copied twice: [`Block::put`] copies a number
//! in fixed-size moves (no call for its varying length), and a block as large as the file's
//! buffer goes past it.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use super::{FLOOR_COLUMNS, header};
use crate::floor::Floor;
use crate::io::Rewind;
use crate::types::{MOVING_JOINTS, OutputError, Sample, SampleSink};

/// Bytes of rows gathered before they are written: the capacity of [`crate::io::AtomicFile`]'s
/// buffer, which a write that large bypasses.
const BLOCK: usize = crate::io::BUFFER;

/// The longest row: 25 floats (24 characters at most each, with the floor's columns) with
/// their commas, two integers (twenty digits at most), the extruding flag's `,1,` and the
/// newline.
const ROW_LONGEST: usize = 25 * (24 + 1) + 2 * 20 + 3 + 1;

/// Room kept past [`BLOCK`] for one row and the 32 bytes [`Block::put`] may touch past its end.
const ROW_MAX: usize = 1024;
const _: () = assert!(ROW_LONGEST + 32 <= ROW_MAX);

/// Rows being gathered, with room for one more row past [`BLOCK`].
struct Block {
    bytes: Box<[u8]>,
    len: usize,
}

impl Block {
    fn new() -> Block {
        Block {
            bytes: vec![0; BLOCK + ROW_MAX].into_boxed_slice(),
            len: 0,
        }
    }

    /// Appends `s`, at most 32 bytes (a number): moves of 16, 8 or 4 bytes from each end
    /// cover it, overlapping in the middle, so no call is made for its varying length.
    #[inline(always)]
    fn put(&mut self, s: &[u8]) {
        let n = s.len();
        let at = self.len;
        let dst = &mut self.bytes[at..at + 32];
        if n >= 16 {
            dst[..16].copy_from_slice(&s[..16]);
            dst[n - 16..n].copy_from_slice(&s[n - 16..]);
        } else if n >= 8 {
            dst[..8].copy_from_slice(&s[..8]);
            dst[n - 8..n].copy_from_slice(&s[n - 8..]);
        } else if n >= 4 {
            dst[..4].copy_from_slice(&s[..4]);
            dst[n - 4..n].copy_from_slice(&s[n - 4..]);
        } else {
            for (d, b) in dst.iter_mut().zip(s) {
                *d = *b;
            }
        }
        self.len += n;
    }

    #[inline(always)]
    fn byte(&mut self, b: u8) {
        self.bytes[self.len] = b;
        self.len += 1;
    }

    /// Whether a row may not fit any more: the block is to be written.
    fn full(&self) -> bool {
        self.len >= BLOCK
    }

    fn filled(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// Writes samples as CSV rows to any writer, one row per [`SampleSink::push`].
pub struct CsvSink<W: Rewind> {
    inner: W,
    path: PathBuf,
    /// The header line, written again on a restart.
    header: Vec<u8>,
    /// Rows not yet written to `inner`.
    rows: Block,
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
            rows: Block::new(),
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

    /// Writes the rows gathered so far to the inner writer.
    fn write_rows(&mut self) -> Result<(), OutputError> {
        let written = self.inner.write_all(self.rows.filled());
        self.rows.len = 0;
        written.map_err(|source| self.io(source))
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> Result<W, OutputError> {
        self.write_rows()?;
        self.inner.flush().map_err(|source| self.io(source))?;
        Ok(self.inner)
    }

    /// Flushes, settles ([`Rewind::settle`]) and returns the inner writer.
    pub fn finish_settled(mut self) -> Result<W, OutputError> {
        self.write_rows()?;
        self.inner.settle().map_err(|source| self.io(source))?;
        Ok(self.inner)
    }

    /// The file's path, for messages.
    pub fn path(&self) -> &Path {
        &self.path
    }

    #[inline(always)]
    fn float(&mut self, x: f64) {
        self.rows.byte(b',');
        self.rows.put(self.floats.format(x).as_bytes());
    }
}

impl<W: Rewind> SampleSink for CsvSink<W> {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        self.rows.put(self.floats.format(s.t).as_bytes());
        self.rows.byte(b',');
        self.rows
            .put(itoa::Buffer::new().format(s.layer).as_bytes());
        self.rows.put(if s.extruding { b",1," } else { b",0," });
        self.rows
            .put(itoa::Buffer::new().format(s.contour).as_bytes());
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
        self.rows.byte(b'\n');
        if self.rows.full() {
            self.write_rows()?;
        }
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.rows.len = 0;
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

    /// Every length a number can have, at every offset modulo 16, after bytes of its own:
    /// the bytes appended are the number's, and nothing before them changes.
    #[test]
    fn a_block_appends_each_length_exactly() {
        let src: Vec<u8> = (0..32u8).map(|b| b'a' + b % 26).collect();
        let mut block = Block::new();
        let mut expected = Vec::new();
        for offset in 0..16 {
            for n in 0..=32 {
                for k in 0..offset {
                    block.byte(b'0' + k as u8);
                    expected.push(b'0' + k as u8);
                }
                block.put(&src[..n]);
                expected.extend_from_slice(&src[..n]);
            }
        }
        assert_eq!(block.filled(), expected.as_slice());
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
