//! The plan as an MCAP file with the `ros2` profile, for ROS 2 tools and executors
//! (`docs/ros.md`): one `moveit_msgs/msg/RobotTrajectory` (the arm, and the base as a planar
//! multi-DOF joint), the nozzle path as a `nav_msgs/msg/Path`, the URDF on
//! `/robot_description`, and a `PrintState` per sample with what the trajectory does not say
//! (layer, contour, extrusion, and the exact time and unwrapped heading).
//!
//! The trajectory and the path are each one message as long as the print. They stream: while
//! planning, their points are encoded at their final positions in the message into spool
//! files, and on [`McapSink::finish`] each message is copied into the file from its spools.
//! Memory stays bounded whatever the print's length; the file is written atomically by the
//! caller's [`crate::io::AtomicFile`].

mod cdr;
mod msgs;
mod read;
mod record;

pub use read::read_mcap;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use self::cdr::CdrWriter;
use self::msgs::{CH_DESCRIPTION, CH_PATH, CH_STATE, CH_TRAJECTORY};
use self::record::{McapWriter, Part};
use crate::io::Rewind;
use crate::types::{MOVING_JOINTS, OutputError, Sample, SampleSink};

/// Whether `path` is a regular file that starts with MCAP's magic bytes (a pipe or device is
/// not read ahead: its first bytes would be gone for the reader).
pub fn starts_as_mcap(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0; record::MAGIC.len()];
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
        && File::open(path).is_ok_and(|mut f| f.read_exact(&mut head).is_ok())
        && head == *record::MAGIC
}

/// A message's points, encoded at their positions in it, on their way to a spool file.
struct Spool {
    file: BufWriter<File>,
    cdr: CdrWriter,
    /// Where in the message the points start.
    start: u64,
}

impl Spool {
    fn new(start: u64) -> std::io::Result<Spool> {
        Ok(Spool {
            file: BufWriter::with_capacity(1 << 16, tempfile::tempfile()?),
            cdr: CdrWriter::at(start),
            start,
        })
    }

    fn push(&mut self, encode: fn(&mut CdrWriter, &Sample), s: &Sample) -> std::io::Result<()> {
        encode(&mut self.cdr, s);
        if self.cdr.buf.len() >= 1 << 15 {
            self.cdr.drain(&mut self.file)?;
        }
        Ok(())
    }

    fn clear(&mut self) -> std::io::Result<()> {
        self.cdr = CdrWriter::at(self.start);
        self.file.flush()?;
        let file = self.file.get_mut();
        file.set_len(0)?;
        std::io::Seek::rewind(file)
    }

    /// The spooled points' file, and the message position after them.
    fn finish(&mut self) -> std::io::Result<(&mut File, u64)> {
        self.cdr.drain(&mut self.file)?;
        self.file.flush()?;
        let end = self.cdr.position();
        Ok((self.file.get_mut(), end))
    }
}

/// The fixed opening of a trajectory (with its joint names) or a path, onto `w`: the header
/// and the point count.
fn opening(mut w: CdrWriter, names: Option<&[&str]>, count: u32) -> CdrWriter {
    msgs::header(&mut w, 0);
    if let Some(names) = names {
        w.strings(names);
    }
    w.u32(count);
    w
}

/// Writes samples as an MCAP file to any writer.
pub struct McapSink<W: Rewind> {
    writer: Option<McapWriter<W>>,
    path: PathBuf,
    arm_names: Vec<String>,
    base_names: Vec<String>,
    urdf: String,
    joints: Spool,
    bases: Spool,
    poses: Spool,
    count: u32,
    state: CdrWriter,
}

impl<W: Rewind> McapSink<W> {
    /// Starts the file: schemas, channels and the robot description. `joints` are the moving
    /// URDF joints in chain order (three planar base joints, six arm joints); `urdf` is the
    /// robot's URDF text; `path` names the file in errors.
    pub fn new(
        inner: W,
        joints: &[String; MOVING_JOINTS],
        urdf: &str,
        path: &Path,
    ) -> Result<Self, OutputError> {
        let io = |source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        };
        let arm_names = joints[3..].to_vec();
        let arm: Vec<&str> = arm_names.iter().map(String::as_str).collect();
        let joint_start = opening(CdrWriter::at(0), Some(&arm), 0).position();
        // The base's points follow the arm's; every arm point ends 8-aligned (checked when
        // the message is closed), so the base's opening is encoded as if it started at 0.
        let base_start = opening(CdrWriter::at(0), Some(&[msgs::BASE_JOINT]), 0).position();
        let mut sink = McapSink {
            writer: None,
            path: path.to_path_buf(),
            arm_names,
            base_names: joints[..3].to_vec(),
            urdf: urdf.to_string(),
            joints: Spool::new(joint_start).map_err(io)?,
            bases: Spool::new(base_start).map_err(io)?,
            poses: Spool::new(opening(CdrWriter::at(0), None, 0).position()).map_err(io)?,
            count: 0,
            state: CdrWriter::message(),
        };
        sink.start(inner).map_err(io)?;
        Ok(sink)
    }

    fn io(&self, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn start(&mut self, inner: W) -> std::io::Result<()> {
        let library = concat!("pwm-plan ", env!("CARGO_PKG_VERSION"));
        let mut writer = McapWriter::new(
            inner,
            "ros2",
            library,
            &msgs::schemas(),
            &msgs::channels(&self.base_names),
        )?;
        let mut w = CdrWriter::message();
        w.string(&self.urdf);
        writer.message(CH_DESCRIPTION, 0, 0, &w.buf)?;
        self.writer = Some(writer);
        Ok(())
    }

    /// Closes the file: the trajectory and path messages from their spools, then the summary.
    pub fn finish(mut self) -> Result<W, OutputError> {
        self.close().map_err(|e| self.io(e))
    }

    /// Closes the file and makes it durable ([`Rewind::settle`]).
    pub fn finish_settled(mut self) -> Result<W, OutputError> {
        self.close()
            .and_then(|mut inner| inner.settle().map(|()| inner))
            .map_err(|e| self.io(e))
    }

    /// The file's path, for messages.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn close(&mut self) -> std::io::Result<W> {
        let mut writer = self.writer.take().expect("a sink always holds its writer");
        let n = self.count;
        let arm: Vec<&str> = self.arm_names.iter().map(String::as_str).collect();
        let (joints, joints_end) = self.joints.finish()?;
        let head = opening(CdrWriter::message(), Some(&arm), n).buf;
        let middle = opening(CdrWriter::at(joints_end), Some(&[msgs::BASE_JOINT]), n);
        if middle.position() % 8 != self.bases.start % 8 {
            return Err(std::io::Error::other(
                "the base points were encoded at a misaligned position (a bug)",
            ));
        }
        let (bases, _) = self.bases.finish()?;
        writer.streamed_message(
            CH_TRAJECTORY,
            0,
            0,
            &mut [
                Part::Bytes(&head),
                Part::File(joints),
                Part::Bytes(&middle.buf),
                Part::File(bases),
            ],
        )?;
        let path_head = opening(CdrWriter::message(), None, n).buf;
        let (poses, _) = self.poses.finish()?;
        writer.streamed_message(
            CH_PATH,
            0,
            0,
            &mut [Part::Bytes(&path_head), Part::File(poses)],
        )?;
        writer.finish()
    }
}

impl<W: Rewind> SampleSink for McapSink<W> {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        let spooled = self
            .joints
            .push(msgs::joint_point, s)
            .and_then(|()| self.bases.push(msgs::base_point, s))
            .and_then(|()| self.poses.push(msgs::nozzle_pose, s));
        self.state.restart_message();
        msgs::print_state(&mut self.state, s);
        let writer = self
            .writer
            .as_mut()
            .expect("a sink always holds its writer");
        let sequence = self.count;
        let written = spooled
            .and_then(|()| writer.message(CH_STATE, sequence, msgs::nanos(s.t), &self.state.buf));
        self.count += 1;
        written.map_err(|e| self.io(e))
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        let mut inner = self
            .writer
            .take()
            .expect("a sink always holds its writer")
            .into_inner();
        let cleared = inner
            .rewind()
            .and_then(|()| self.joints.clear())
            .and_then(|()| self.bases.clear())
            .and_then(|()| self.poses.clear());
        self.count = 0;
        cleared
            .and_then(|()| self.start(inner))
            .map_err(|e| self.io(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{BasePose, Joints};
    use nalgebra::{Point3, Vector3};

    fn sample(k: u32) -> Sample {
        let t = f64::from(k) * 0.01;
        Sample {
            t,
            layer: k / 3,
            extruding: k % 2 == 0,
            contour: k % 3,
            base: BasePose {
                x: t.sin(),
                y: -t,
                // Unwrapped past a turn: the quaternion alone could not say so.
                theta: 7.0 + t,
            },
            arm: Joints::from_fn(|i, _| t * i as f64 - 0.3),
            base_vel: Vector3::new(0.1, -0.2, 0.3 + t),
            arm_vel: Joints::from_fn(|i, _| 1.0 / (1.0 + i as f64 + t)),
            nozzle: Point3::new(t, 1.0 / 3.0, 0.05),
        }
    }

    fn joints() -> [String; MOVING_JOINTS] {
        std::array::from_fn(|i| format!("j{i}"))
    }

    fn write(runs: &[Vec<u32>]) -> Vec<u8> {
        let mut sink = McapSink::new(Vec::new(), &joints(), "<robot/>", Path::new("m")).unwrap();
        for (i, run) in runs.iter().enumerate() {
            if i > 0 {
                sink.restart().unwrap();
            }
            for &k in run {
                sink.push(&sample(k)).unwrap();
            }
        }
        sink.finish().unwrap()
    }

    #[test]
    fn every_sample_reads_back_exactly_and_a_restart_leaves_only_the_last_run() {
        let all: Vec<u32> = (0..40).collect();
        let once = write(std::slice::from_ref(&all));
        assert_eq!(write(&[(0..7).collect(), all.clone()]), once);
        assert_eq!(write(&[Vec::new(), all]), once);
        let back = read::decode(&once).unwrap();
        assert_eq!(back.joint_names, joints());
        let expected: Vec<Sample> = (0..40).map(sample).collect();
        assert_eq!(back.samples, expected);
    }

    #[test]
    fn a_file_cut_short_or_with_a_byte_changed_is_refused() {
        let file = write(&[(0..40).collect()]);
        assert!(read::decode(&file[..file.len() / 2]).is_err());
        let mut changed = file.clone();
        let at = changed.len() / 2;
        changed[at] ^= 0x10;
        let e = read::decode(&changed).unwrap_err();
        assert!(e.contains("MCAP") || e.contains("CRC"), "{e}");
    }
}
