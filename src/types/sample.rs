//! One timed sample of the plan, where samples go, and why a sink can fail.

use std::path::PathBuf;

use nalgebra::{Point3, Vector3};
use thiserror::Error;

use super::Margins;
use crate::kinematics::{BasePose, Joints};

/// Number of moving joints in a trajectory row: three planar base joints and six arm joints.
pub const MOVING_JOINTS: usize = 9;

/// One timed sample of the plan, as written to the file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time since the start of the plan, s.
    pub t: f64,
    /// Layer, 0-based.
    pub layer: u32,
    /// Whether material flows.
    pub extruding: bool,
    /// The contour printed (or travelled to): its index within the layer in the input.
    pub contour: u32,
    /// Base pose in the world.
    pub base: BasePose,
    /// Arm joint positions, rad.
    pub arm: Joints,
    /// World-frame base velocity: vx, vy (m/s), omega (rad/s).
    pub base_vel: Vector3<f64>,
    /// Arm joint velocities, rad/s.
    pub arm_vel: Joints,
    /// Planned nozzle tip position in the world, m.
    pub nozzle: Point3<f64>,
}

/// What the planner's checks measured at a sample, handed to sinks beside it, so that a
/// sink that plots it need not measure it again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Smallest collision clearance of each pair class at the sample, m, in
    /// [`crate::robot::ClearanceClass::ALL`] order: exact where the checker measured it,
    /// elsewhere its lower bound; not finite where the class has no pair or nothing was
    /// measured.
    pub clearances: [f64; 6],
}

/// A base-path candidate's plan past its first layer: what the speed search ahead of the plan
/// opens from (`diagnose::SearchAhead`).
#[derive(Clone, Debug, PartialEq)]
pub struct FirstLayer {
    /// The candidate's strategy, as [`crate::plan::PlanSummary::base_path`] names it.
    pub base_path: &'static str,
    /// Its base path's offset, as [`crate::plan::PlanSummary::base`]'s.
    pub base_offset: f64,
    /// The worst margins of the move from park and the first layer.
    pub margins: Margins,
}

/// Where samples go: a file while planning, nowhere for `check`, memory in tests.
pub trait SampleSink {
    /// Takes the next sample, in time order.
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError>;

    /// Takes the next sample with what the checks measured at it. Most sinks only need the
    /// sample.
    fn push_measured(&mut self, sample: &Sample, measured: &Measured) -> Result<(), OutputError> {
        let _ = measured;
        self.push(sample)
    }

    /// Drops every sample taken: the planner tried a base path that failed a check, and the
    /// next one starts from the first sample again. Required, so that no sink keeps a failed
    /// attempt by default.
    fn restart(&mut self) -> Result<(), OutputError>;

    /// Asked before each base-path candidate is planned: an error stops the planner there
    /// with it, as a failed `push` would, so a plan no longer wanted stops between candidates
    /// too (building one takes no samples). Most sinks never stop.
    fn proceed(&mut self) -> Result<(), OutputError> {
        Ok(())
    }

    /// Told once per candidate, when its first sample past the first layer comes (before it
    /// is checked); a plan of one layer never tells. Most sinks do not need it.
    fn first_layer(&mut self, first: &FirstLayer) {
        let _ = first;
    }
}

/// Samples are discarded (planning only to check).
impl SampleSink for () {
    fn push(&mut self, _: &Sample) -> Result<(), OutputError> {
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
}

/// Samples are kept in memory.
impl SampleSink for Vec<Sample> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        Vec::push(self, *sample);
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.clear();
        Ok(())
    }
}

/// Writing or reading a trajectory or report file failed.
#[derive(Debug, Error)]
pub enum OutputError {
    /// The operating system refused.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A trajectory file does not follow the format.
    #[error("{path}: line {line}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line number (1 is the header).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// An MCAP trajectory does not hold what the export writes.
    #[error("{path}: {message}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// What is wrong, and in which message.
        message: String,
    },
    /// The output's format has no place for what the plan holds (an MCAP trajectory of a
    /// plan on an uneven floor: the base's stance).
    #[error("{path}: {message}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What the format cannot hold, and what to write instead.
        message: String,
    },
    /// An output would overwrite an input.
    #[error("{path}: the output path is the same file as an input")]
    SameAsInput {
        /// The path.
        path: PathBuf,
    },
    /// A dry run was stopped because its answer was no longer needed (never reported: the
    /// caller that stopped it drops its result).
    #[error("the dry run was stopped: its answer was no longer needed")]
    Stopped,
}

/// Every sample goes to each of several sinks in turn: a trajectory file, a recording for the
/// plots, a check.
pub struct Fanout<'a>(pub Vec<&'a mut dyn SampleSink>);

impl SampleSink for Fanout<'_> {
    fn push(&mut self, sample: &Sample) -> Result<(), OutputError> {
        self.0.iter_mut().try_for_each(|s| s.push(sample))
    }

    fn push_measured(&mut self, sample: &Sample, measured: &Measured) -> Result<(), OutputError> {
        (self.0)
            .iter_mut()
            .try_for_each(|s| s.push_measured(sample, measured))
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        self.0.iter_mut().try_for_each(|s| s.restart())
    }

    fn proceed(&mut self) -> Result<(), OutputError> {
        self.0.iter_mut().try_for_each(|s| s.proceed())
    }

    fn first_layer(&mut self, first: &FirstLayer) {
        for s in &mut self.0 {
            s.first_layer(first);
        }
    }
}
