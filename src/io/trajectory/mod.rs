//! The trajectory file, streamed while planning: one CSV row per sample ([`CsvSink`]), or an
//! MCAP file of ROS 2 messages ([`McapSink`]), the format following the extension; in the
//! command, on a thread of its own ([`BackgroundWriter`]).
//!
//! The format is documented for executor writers in `docs/trajectory-format.md`. Floats are
//! written in their shortest round-trip form (zmij), so a reader gets back the exact values the
//! planner computed and a rerun gives identical bytes.

mod background;
mod mcap;
mod read;
mod write;

pub use background::{BackgroundWriter, Closing};
pub use mcap::McapSink;
pub use read::{Trajectory, read_trajectory_from};
pub use write::CsvSink;

use std::path::Path;
use std::sync::Arc;

use crate::floor::Floor;
use crate::io::Rewind;
use crate::robot::Robot;
use crate::types::{MOVING_JOINTS, OutputError, Sample, SampleSink};

/// A trajectory file's format.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// One row per sample (`docs/trajectory-format.md`).
    #[default]
    Csv,
    /// ROS 2 messages in an MCAP file (`docs/ros.md`).
    Mcap,
}

impl Format {
    /// The format a file's extension names: `.mcap` is MCAP, anything else CSV.
    pub fn of(path: &Path) -> Format {
        match path.extension() {
            Some(e) if e.eq_ignore_ascii_case("mcap") => Format::Mcap,
            _ => Format::Csv,
        }
    }
}

/// A trajectory file being written, in either format.
pub enum TrajectoryWriter<W: Rewind> {
    /// CSV rows.
    Csv(CsvSink<W>),
    /// ROS 2 messages in MCAP (boxed: its spools make it several times a CSV sink's size).
    Mcap(Box<McapSink<W>>),
}

impl<W: Rewind> TrajectoryWriter<W> {
    /// Starts a trajectory of `robot` in `format` into `inner`; `path` names it in errors.
    pub fn new(format: Format, inner: W, robot: &Robot, path: &Path) -> Result<Self, OutputError> {
        Ok(match format {
            Format::Csv => TrajectoryWriter::Csv(CsvSink::new(inner, &robot.joint_names, path)?),
            Format::Mcap => TrajectoryWriter::Mcap(Box::new(McapSink::new(
                inner,
                &robot.joint_names,
                &robot.urdf_text,
                path,
            )?)),
        })
    }

    /// On an uneven floor (`floor`), the base's stance as the CSV's last three columns
    /// ([`CsvSink::on_floor`]); the MCAP export has no place for it yet and refuses one.
    pub fn on_floor(self, floor: Option<&Arc<Floor>>, robot: &Robot) -> Result<Self, OutputError> {
        let Some(floor) = floor else {
            return Ok(self);
        };
        match self {
            TrajectoryWriter::Csv(s) => Ok(TrajectoryWriter::Csv(s.on_floor(
                floor.clone(),
                robot.base.length,
                robot.base.width,
            )?)),
            TrajectoryWriter::Mcap(s) => Err(OutputError::Unsupported {
                path: s.path().to_path_buf(),
                message: "an MCAP trajectory cannot carry the base's stance on an uneven floor \
                          (--floor): write a .csv trajectory"
                    .into(),
            }),
        }
    }

    /// Completes the file and makes it durable ([`Rewind::settle`]).
    pub fn finish_settled(self) -> Result<W, OutputError> {
        match self {
            TrajectoryWriter::Csv(s) => s.finish_settled(),
            TrajectoryWriter::Mcap(s) => s.finish_settled(),
        }
    }

    /// The file's path, for messages.
    pub fn path(&self) -> &Path {
        match self {
            TrajectoryWriter::Csv(s) => s.path(),
            TrajectoryWriter::Mcap(s) => s.path(),
        }
    }

    fn sink(&mut self) -> &mut dyn SampleSink {
        match self {
            TrajectoryWriter::Csv(s) => s,
            TrajectoryWriter::Mcap(s) => s.as_mut(),
        }
    }
}

impl<W: Rewind> SampleSink for TrajectoryWriter<W> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        self.sink().push(sample)
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.sink().restart()
    }
}

/// Reads a trajectory file in the format its extension names, or MCAP under any name when a
/// regular file starts with MCAP's magic bytes (`plan --format mcap -o x.csv` writes one).
pub fn read_trajectory(path: &Path) -> Result<Trajectory, OutputError> {
    if Format::of(path) == Format::Mcap || mcap::starts_as_mcap(path) {
        mcap::read_mcap(path)
    } else {
        read::read_trajectory(path)
    }
}

/// The columns a trajectory planned on an uneven floor (`--floor`) adds after the nozzle's:
/// the floor plane's height under the base centre (m) and the base's roll and pitch (rad),
/// `base_link` at `T(x, y, base_z)·Rz(θ)·Ry(pitch)·Rx(roll)·T(0, 0, link height)`.
pub const FLOOR_COLUMNS: [&str; 3] = ["base_z", "base_roll", "base_pitch"];

/// The CSV header for a robot whose moving joints are `joints` (URDF names, chain order).
pub fn header(joints: &[String; MOVING_JOINTS]) -> Vec<String> {
    let mut h = vec![
        "t".to_string(),
        "layer".into(),
        "extruding".into(),
        "contour".into(),
    ];
    h.extend(joints.iter().cloned());
    h.extend(joints.iter().map(|j| format!("{j}_vel")));
    h.extend(["nozzle_x", "nozzle_y", "nozzle_z"].map(String::from));
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An MCAP trajectory on a floor is refused as a format that cannot hold the stance, not
    /// as a file that does not decode.
    #[test]
    fn mcap_on_a_floor_is_refused_as_unsupported() {
        let robot = Robot::builtin().unwrap();
        let floor = crate::floor::parse_floor("x,y,z\n0,0,0\n1,0,0\n0,1,0\n1,1,0\n", "f.csv")
            .map(Arc::new)
            .unwrap();
        let path = Path::new("t.mcap");
        let w = TrajectoryWriter::new(Format::Mcap, Vec::new(), &robot, path).unwrap();
        let e = w.on_floor(Some(&floor), &robot).err().unwrap();
        assert!(
            matches!(&e, OutputError::Unsupported { path: p, .. } if p == path),
            "{e:?}"
        );
        assert!(e.to_string().contains("write a .csv trajectory"), "{e}");
    }
}
