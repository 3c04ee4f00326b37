//! Stage 3: one clock for the nozzle and the base.
//!
//! Sample `i` is at `t = i / rate` exactly. The nozzle's speed is adjusted by at most one
//! sample's worth over the whole print (relative error below `1 / samples`), so the print ends
//! exactly on a sample and every interval is the same: executors can rely on a fixed period.

use nalgebra::{Point3, Vector3};

use crate::base_path::BasePath;
use crate::kinematics::BasePose;
use crate::nozzle_path::NozzlePath;

/// Where the nozzle and the base must be at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Sample index.
    pub index: usize,
    /// Time, s.
    pub t: f64,
    /// Layer being printed.
    pub layer: u32,
    /// Arc length along the contour, m.
    pub s: f64,
    /// Whether material flows.
    pub extruding: bool,
    /// Nozzle tip target in the world.
    pub nozzle: Point3<f64>,
    /// Base pose.
    pub base: BasePose,
}

/// The synchronised nozzle and base motion, evaluated sample by sample.
#[derive(Clone, Debug)]
pub struct Timeline {
    nozzle: NozzlePath,
    base: BasePath,
    rate: f64,
    intervals: usize,
    speed: f64,
}

impl Timeline {
    /// Puts `nozzle` and `base` on one clock at `rate` Hz, the nozzle at about `speed` m/s.
    pub fn new(nozzle: NozzlePath, base: BasePath, speed: f64, rate: f64) -> Timeline {
        let length = nozzle.length();
        let intervals = ((length * rate / speed).ceil() as usize).max(1);
        let speed = length * rate / intervals as f64;
        Timeline {
            nozzle,
            base,
            rate,
            intervals,
            speed,
        }
    }

    /// Number of samples (the first at t = 0, the last at the end of the print).
    pub fn len(&self) -> usize {
        self.intervals + 1
    }

    /// Always false: a timeline has at least two samples.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Sample period, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.rate
    }

    /// Sample rate, Hz.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The nozzle speed actually used (within one sample of the requested one), m/s.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Duration of the print, s.
    pub fn duration(&self) -> f64 {
        self.intervals as f64 / self.rate
    }

    /// The nozzle path.
    pub fn nozzle_path(&self) -> &NozzlePath {
        &self.nozzle
    }

    /// The base path.
    pub fn base_path(&self) -> &BasePath {
        &self.base
    }

    /// The setpoint of sample `i` (clamped to the last sample).
    pub fn setpoint(&self, i: usize) -> Setpoint {
        let i = i.min(self.intervals);
        let t = i as f64 / self.rate;
        let u = if i == self.intervals {
            self.nozzle.length()
        } else {
            self.speed * t
        };
        let state = self.nozzle.at_distance(u);
        Setpoint {
            index: i,
            t,
            layer: state.layer,
            s: state.s,
            extruding: true,
            nozzle: state.point,
            base: self.base.pose_at(state.layer, state.s),
        }
    }
}

/// World-frame base velocity at the middle of three consecutive poses, by central difference
/// (one-sided at the ends, where `prev` or `next` is the middle pose itself).
pub fn base_velocity(prev: &BasePose, next: &BasePose, span: f64) -> Vector3<f64> {
    Vector3::new(
        (next.x - prev.x) / span,
        (next.y - prev.y) / span,
        (next.theta - prev.theta) / span,
    )
}
