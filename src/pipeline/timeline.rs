//! Stage 3: one clock for the nozzle and the base.
//!
//! The print is a sequence of passes (see [`crate::pipeline::nozzle_path`]), each from rest to rest. Each
//! pass is time-scaled: over `lead_time` the nozzle's speed rises from 0 to the print speed
//! along a smoothstep (so acceleration is continuous and jerk bounded), stays constant while
//! the material flows, and falls back to 0 the same way. The base follows the nozzle's
//! progress through its contour's synchronisation map, so it starts and stops with it.
//!
//! **Travel moves.** Between passes that do not join (a change of contour), the nozzle and the
//! base travel together from rest to rest along a quintic (zero velocity and acceleration at
//! both ends, like the passes' ends). The base follows the base path's travel move
//! ([`BaseMotion::travel`]), which keeps it clear of the specimen; the nozzle moves on a straight line *in the base's frame*
//! between its two end positions, which keeps it where the arm can reach, while it stays
//! `lift` above the layer it leaves (the passes end and start that high). The duration is the
//! shortest that keeps the nozzle within the print speed relative to the base, and the base
//! within half its limits.
//!
//! Samples are at `t = i / rate` exactly; a print's last sample holds the final rest state.

use nalgebra::{Point3, Vector2, Vector3};
use serde::Serialize;

use crate::floor::Levelling;
use crate::geometry::profile::{QUINTIC_PEAK_SLOPE, quintic};
use crate::kinematics::BasePose;
use std::sync::Arc;

use crate::pipeline::base_path::{BaseMotion, BaseTravel};
use crate::pipeline::nozzle_path::{NozzlePath, Pass};

/// Where the nozzle and the base must be at one instant of the print.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Time since the start of the print (after the move from park), s.
    pub t: f64,
    /// Layer being printed (the layer travelled to, during a travel move).
    pub layer: u32,
    /// The contour's label (its index within the layer in the input).
    pub contour: u32,
    /// Arc length along the contour, m.
    pub s: f64,
    /// Whether material flows.
    pub extruding: bool,
    /// Whether this is a travel move between contours.
    pub travel: bool,
    /// Nozzle tip target in the world.
    pub nozzle: Point3<f64>,
    /// Base pose.
    pub base: BasePose,
}

/// The base's limits a travel move keeps within half of, and the nozzle's travel speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelLimits {
    /// Nozzle speed, m/s (relative to the base and in the world).
    pub speed: f64,
    /// Base speed (m/s) and yaw rate (rad/s).
    pub base_velocity: (f64, f64),
    /// Base acceleration (m/s²) and yaw acceleration (rad/s²).
    pub base_acceleration: (f64, f64),
}

/// Totals of the travel moves of a print.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct TravelSummary {
    /// Number of travel moves.
    pub moves: usize,
    /// Nozzle travel, m (straight-line distance between the ends of each move).
    pub distance: f64,
    /// Time spent travelling, s.
    pub time: f64,
}

/// A travel move between two passes.
#[derive(Clone, Debug)]
struct Travel {
    /// The pass it leads to.
    to: usize,
    base: Arc<dyn BaseTravel>,
    /// Nozzle at both ends, in the base frame (horizontal) and its heights.
    rel: (Vector2<f64>, Vector2<f64>),
    z: (f64, f64),
    /// Nozzle at both ends in the world, for the summary.
    distance: f64,
    duration: f64,
}

/// One piece of the timeline.
#[derive(Clone, Copy, Debug)]
enum Piece {
    Pass(usize),
    Travel(usize),
}

/// The synchronised nozzle and base motion, evaluated sample by sample.
#[derive(Clone, Debug)]
pub struct Timeline {
    nozzle: NozzlePath,
    base: Arc<dyn BaseMotion>,
    passes: Vec<Pass>,
    /// Whole turns added to the base heading in each pass (after travel moves).
    turns: Vec<i64>,
    travels: Vec<Travel>,
    pieces: Vec<Piece>,
    /// Start time of each piece, and the end of the last one.
    starts: Vec<f64>,
    rate: f64,
    speed: f64,
    lead_time: f64,
    /// How the layers follow an uneven floor; none: flat.
    levelling: Option<Levelling>,
}

/// Steps over which a travel move's peaks are measured.
const TRAVEL_PROBES: usize = 400;

/// Peak rates of a travel move's base (world frame; yaw about z).
#[derive(Clone, Copy, Debug, Default)]
struct Peaks {
    base_velocity: f64,
    base_acceleration: f64,
    yaw_rate: f64,
    yaw_acceleration: f64,
}

impl Timeline {
    /// Puts `nozzle` and `base` on one clock at `rate` Hz, the nozzle at `speed` m/s while
    /// extruding, accelerating over `lead_time` s; travel moves within `limits`. The nozzle
    /// path's lead must be `speed · lead_time / 2`, the distance that acceleration covers, or
    /// shorter: a shorter lead is crossed in proportionally less time.
    /// On an uneven floor, the nozzle's heights follow `levelling`.
    pub fn new(
        nozzle: NozzlePath,
        base: Arc<dyn BaseMotion>,
        speed: f64,
        rate: f64,
        lead_time: f64,
        limits: &TravelLimits,
        levelling: Option<Levelling>,
    ) -> Timeline {
        let passes = nozzle.passes();
        let mut timeline = Timeline {
            nozzle,
            base,
            turns: vec![0; passes.len()],
            passes,
            travels: Vec::new(),
            pieces: Vec::new(),
            starts: Vec::new(),
            rate,
            speed,
            lead_time,
            levelling,
        };
        let mut t = 0.0;
        for i in 0..timeline.passes.len() {
            if i > 0 && !timeline.nozzle.joined_to_next(i - 1) {
                let travel = timeline.travel(i - 1, i, limits);
                // The move's end heading already counts the turns before it.
                timeline.turns[i] = travel.base.turns();
                timeline.pieces.push(Piece::Travel(timeline.travels.len()));
                timeline.starts.push(t);
                t += travel.duration;
                timeline.travels.push(travel);
            } else if i > 0 {
                timeline.turns[i] = timeline.turns[i - 1];
            }
            timeline.pieces.push(Piece::Pass(i));
            timeline.starts.push(t);
            t += 2.0 * timeline.lead_time_of(i) + timeline.passes[i].length / speed;
        }
        timeline.starts.push(t);
        timeline
    }

    /// The travel move from the end of pass `a` to the start of pass `b`.
    fn travel(&self, a: usize, b: usize, limits: &TravelLimits) -> Travel {
        let (pa, pb) = (&self.passes[a], &self.passes[b]);
        let end = self.pass_setpoint(a, pa.length + pa.lead);
        let start = self.pass_setpoint(b, -pb.lead);
        let base = self.base.travel(&end.base, &start.base);
        let rel = |sp: &Setpoint| -> Vector2<f64> {
            let (s, c) = sp.base.theta.sin_cos();
            let d = Vector2::new(sp.nozzle.x - sp.base.x, sp.nozzle.y - sp.base.y);
            Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
        };
        let rel = (rel(&end), rel(&start));
        let z = (end.nozzle.z, start.nozzle.z);
        let distance = (start.nozzle - end.nozzle).norm();
        // The path is fixed and the clock scales it: over a duration T every velocity goes as
        // 1/T and every acceleration as 1/T². So the peaks are measured once, over T = 1 s,
        // and T is the smallest that brings each within its limit.
        let mut travel = Travel {
            to: b,
            base,
            rel,
            z,
            distance,
            duration: 1.0,
        };
        let (v, w) = limits.base_velocity;
        let (acc, alpha) = limits.base_acceleration;
        let peaks = self.travel_peaks(&travel);
        // The arm moves the nozzle relative to the base on a straight line: a quintic's peak
        // speed is 1.875·D/T and its peak acceleration 5.77·D/T².
        let arm = (rel.1 - rel.0).norm().hypot(z.1 - z.0);
        let duration = [
            QUINTIC_PEAK_SLOPE * arm / limits.speed,
            (5.774 * arm / (limits.speed / self.lead_time)).sqrt(),
            peaks.base_velocity / (0.5 * v),
            peaks.yaw_rate / (0.5 * w),
            (peaks.base_acceleration / (0.5 * acc)).sqrt(),
            (peaks.yaw_acceleration / (0.5 * alpha)).sqrt(),
            self.lead_time,
        ]
        .into_iter()
        .fold(0.0, f64::max);
        // Whole samples, so the next pass starts on the same grid as a print without travel.
        travel.duration = (duration * self.rate).ceil() / self.rate;
        travel
    }

    /// Peak speeds and accelerations of a travel move over its duration, by finite
    /// differences over [`TRAVEL_PROBES`] steps, with a 5 % allowance for their error.
    fn travel_peaks(&self, m: &Travel) -> Peaks {
        let n = TRAVEL_PROBES;
        let h = m.duration / n as f64;
        let at = |k: usize| self.travel_setpoint(m, h * k as f64);
        let (mut prev, mut cur) = (at(0), at(1));
        let mut p = Peaks::default();
        for k in 1..n {
            let next = at(k + 1);
            let (b0, b1, b2) = (prev.base, cur.base, next.base);
            let bv = Vector2::new(b2.x - b0.x, b2.y - b0.y) / (2.0 * h);
            let ba = Vector2::new(b2.x - 2.0 * b1.x + b0.x, b2.y - 2.0 * b1.y + b0.y) / (h * h);
            p.base_velocity = p.base_velocity.max(bv.norm());
            p.base_acceleration = p.base_acceleration.max(ba.norm());
            p.yaw_rate = p.yaw_rate.max(((b2.theta - b0.theta) / (2.0 * h)).abs());
            p.yaw_acceleration = p
                .yaw_acceleration
                .max(((b2.theta - 2.0 * b1.theta + b0.theta) / (h * h)).abs());
            (prev, cur) = (cur, next);
        }
        let scale = 1.05;
        Peaks {
            base_velocity: p.base_velocity * scale,
            base_acceleration: p.base_acceleration * scale,
            yaw_rate: p.yaw_rate * scale,
            yaw_acceleration: p.yaw_acceleration * scale,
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

    /// Duration of the print, leads and travel moves included, s.
    pub fn duration(&self) -> f64 {
        *self.starts.last().unwrap()
    }

    /// The nozzle path.
    pub fn nozzle_path(&self) -> &NozzlePath {
        &self.nozzle
    }

    /// How the layers follow an uneven floor, if one is given.
    pub fn levelling(&self) -> Option<&Levelling> {
        self.levelling.as_ref()
    }

    /// The base's motion.
    pub fn base_motion(&self) -> &Arc<dyn BaseMotion> {
        &self.base
    }

    /// The travel moves' totals.
    pub fn travel_summary(&self) -> TravelSummary {
        TravelSummary {
            moves: self.travels.len(),
            distance: self.travels.iter().map(|t| t.distance).sum(),
            time: self.travels.iter().map(|t| t.duration).sum(),
        }
    }

    /// What the print is doing at time `t`, in words, when it has several contours: which
    /// contour of which layer, or which travel move. `None` for a print of one contour.
    pub fn describe(&self, t: f64) -> Option<String> {
        let several = self
            .passes
            .iter()
            .any(|p| p.path != self.passes[0].path || p.label != self.passes[0].label);
        if !several {
            return None;
        }
        let name = |p: &Pass| match p.line {
            0 => format!("contour {} of layer {}", p.label, p.layer),
            line => format!("contour {} of layer {} (line {line})", p.label, p.layer),
        };
        Some(match self.pieces[self.piece_at(t)] {
            Piece::Pass(i) => name(&self.passes[i]),
            Piece::Travel(j) => {
                let to = self.travels[j].to;
                format!(
                    "travel from {} to {}",
                    name(&self.passes[to - 1]),
                    name(&self.passes[to])
                )
            }
        })
    }

    fn piece_at(&self, t: f64) -> usize {
        (self.starts.partition_point(|&s| s <= t).max(1) - 1).min(self.pieces.len() - 1)
    }

    /// The setpoint at time `t` of the print (clamped to the print).
    pub fn at(&self, t: f64) -> Setpoint {
        let t = t.clamp(0.0, self.duration());
        let k = self.piece_at(t);
        let tau = t - self.starts[k];
        let mut sp = match self.pieces[k] {
            Piece::Pass(i) => {
                let a = progress(tau, &self.passes[i], self.speed, self.lead_time_of(i));
                self.pass_setpoint(i, a)
            }
            Piece::Travel(j) => self.travel_setpoint(&self.travels[j], tau),
        };
        sp.t = t;
        sp
    }

    /// How long pass `i`'s leads take, s: `lead_time`, or, where the nozzle path shortened
    /// the lead (to half its contour, so a closed contour's lead-in stays within one lap),
    /// the time its acceleration covers that lead in: with `lead_time` the speed would
    /// reach the print speed past the end of the lead, and the nozzle jump back to it.
    fn lead_time_of(&self, i: usize) -> f64 {
        let lead = self.passes[i].lead;
        if lead < 0.5 * self.speed * self.lead_time {
            2.0 * lead / self.speed
        } else {
            self.lead_time
        }
    }

    /// The setpoint at distance `a` along pass `i`.
    fn pass_setpoint(&self, i: usize, a: f64) -> Setpoint {
        let pass = &self.passes[i];
        let mut state = self.nozzle.at(pass, a);
        if let Some(l) = &self.levelling {
            let p = &mut state.point;
            p.z = l.lift(p.x, p.y, p.z);
        }
        let mut base = self.base.pose(state.path, state.lap, state.s);
        base.theta += self.turns[i] as f64 * std::f64::consts::TAU;
        Setpoint {
            t: 0.0,
            layer: state.layer,
            contour: pass.label,
            s: state.s,
            extruding: state.extruding,
            travel: false,
            nozzle: state.point,
            base,
        }
    }

    /// The setpoint `tau` seconds into travel move `m`.
    fn travel_setpoint(&self, m: &Travel, tau: f64) -> Setpoint {
        let f = quintic(tau / m.duration);
        let base = m.base.pose(f);
        let r = m.rel.0 + (m.rel.1 - m.rel.0) * f;
        let (s, c) = base.theta.sin_cos();
        let to = &self.passes[m.to];
        Setpoint {
            t: 0.0,
            layer: to.layer,
            contour: to.label,
            s: self.nozzle.at(to, -to.lead).s,
            extruding: false,
            travel: true,
            nozzle: Point3::new(
                base.x + c * r.x - s * r.y,
                base.y + s * r.x + c * r.y,
                m.z.0 + (m.z.1 - m.z.0) * f,
            ),
            base,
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
