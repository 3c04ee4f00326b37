//! Stage 3: one clock for the nozzle and the base.
//!
//! The print is a sequence of passes (see [`crate::nozzle_path`]), each from rest to rest. Each
//! pass is time-scaled: over `lead_time` the nozzle's speed rises from 0 to the print speed
//! along a smoothstep (so acceleration is continuous and jerk bounded), stays constant while
//! the material flows, and falls back to 0 the same way. The base follows the nozzle's
//! progress through the synchronisation map, so it starts and stops with it.
//!
//! Samples are at `t = i / rate` exactly; a print's last sample holds the final rest state.

use nalgebra::{Point3, Vector3};

use crate::base_path::BasePath;
use crate::kinematics::BasePose;
use crate::nozzle_path::{NozzlePath, Pass};

/// Where the nozzle and the base must be at one instant of the print.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Time since the start of the print (after the move from park), s.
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
    passes: Vec<Pass>,
    /// Start time of each pass, and the end of the last one.
    starts: Vec<f64>,
    rate: f64,
    speed: f64,
    lead_time: f64,
}

impl Timeline {
    /// Puts `nozzle` and `base` on one clock at `rate` Hz, the nozzle at `speed` m/s while
    /// extruding, accelerating over `lead_time` s. The nozzle path's lead must be
    /// `speed · lead_time / 2`, the distance that acceleration covers.
    pub fn new(
        nozzle: NozzlePath,
        base: BasePath,
        speed: f64,
        rate: f64,
        lead_time: f64,
    ) -> Timeline {
        let passes = nozzle.passes();
        let mut starts = Vec::with_capacity(passes.len() + 1);
        let mut t = 0.0;
        for p in &passes {
            starts.push(t);
            t += 2.0 * lead_time + p.length / speed;
        }
        starts.push(t);
        Timeline {
            nozzle,
            base,
            passes,
            starts,
            rate,
            speed,
            lead_time,
        }
    }

    /// Number of samples, the first at rest at the start, the last at rest at the end.
    pub fn len(&self) -> usize {
        (self.duration() * self.rate).ceil() as usize + 1
    }

    /// Always false: a timeline has at least one sample.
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

    /// The nozzle speed while extruding, m/s.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Duration of the print, leads included, s.
    pub fn duration(&self) -> f64 {
        *self.starts.last().unwrap()
    }

    /// The nozzle path.
    pub fn nozzle_path(&self) -> &NozzlePath {
        &self.nozzle
    }

    /// The base path.
    pub fn base_path(&self) -> &BasePath {
        &self.base
    }

    /// The setpoint at time `t` of the print (clamped to the print).
    pub fn at(&self, t: f64) -> Setpoint {
        let t = t.clamp(0.0, self.duration());
        let k = (self.starts.partition_point(|&s| s <= t).max(1) - 1).min(self.passes.len() - 1);
        let pass = &self.passes[k];
        let a = progress(t - self.starts[k], pass, self.speed, self.lead_time);
        let state = self.nozzle.at(pass, a);
        Setpoint {
            t,
            layer: state.layer,
            s: state.s,
            extruding: state.extruding,
            nozzle: state.point,
            base: self.base.pose_at(state.lap, state.s),
        }
    }

    /// The setpoint of sample `i`.
    pub fn setpoint(&self, i: usize) -> Setpoint {
        self.at(i as f64 / self.rate)
    }
}

/// Distance along a pass after `tau` seconds: smoothstep speed up over `lead_time`, constant
/// `speed` over the pass, smoothstep down.
fn progress(tau: f64, pass: &Pass, speed: f64, lead_time: f64) -> f64 {
    let cruise = pass.length / speed;
    let run = speed * lead_time;
    if tau < lead_time {
        let x = (tau / lead_time).max(0.0);
        -pass.lead + run * (x * x * x - 0.5 * x * x * x * x)
    } else if tau < lead_time + cruise {
        speed * (tau - lead_time)
    } else {
        let x = ((tau - lead_time - cruise) / lead_time).min(1.0);
        pass.length + run * (x - x * x * x + 0.5 * x * x * x * x)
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
