//! Recording a trajectory for plotting, in bounded memory.
//!
//! A print at 1 kHz has half a million samples, far more than a chart has pixels. The
//! [`Recorder`] keeps, for every quantity plotted over time, the minimum and the maximum in
//! each of at most [`BUCKETS`] time buckets (doubling the bucket width whenever they fill), so
//! a peak that lasts one sample still shows; and it keeps every k-th pose for the top view.
//! It is a [`SampleSink`], so it can record while the planner streams, or from a file.

use nalgebra::Point2;

use crate::check::Clearance2d;
use crate::check::collision::CollisionChecker;
use crate::kinematics::{Arm, BasePose};
use crate::robot::ClearanceClass;
use crate::types::Clearances;
use crate::types::Violation;
use crate::types::{Measured, OutputError, Sample, SampleSink};

/// Most time buckets kept per quantity: a little more than a wide chart's pixels.
pub const BUCKETS: usize = 2048;

/// Most poses kept for the top view.
const PATH_POINTS: usize = 16384;

/// A quantity recorded over time, by its index in a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Arm joint position `i` (0-based), rad.
    Joint(usize),
    /// Arm joint velocity `i`, rad/s.
    JointVelocity(usize),
    /// Base velocity in the base frame: 0 = x, 1 = y (m/s), 2 = yaw rate (rad/s).
    BaseVelocity(usize),
    /// Base acceleration in the base frame: 0 = x, 1 = y (m/s²), 2 = yaw (rad/s²).
    BaseAcceleration(usize),
    /// Arm joint acceleration `i`, rad/s².
    JointAcceleration(usize),
    /// Manipulability of the 5-DoF printing task (as the planner's check measures it).
    Manipulability,
    /// Distance of q5 from the wrist singularity, rad.
    Wrist,
    /// Distance of q3 from the stretched elbow, rad.
    Elbow,
    /// Horizontal distance of the wrist centre from the J1 axis, m.
    Shoulder,
    /// Gap between the base footprint and the bead's edge, m (only with a specimen).
    BaseClearance,
    /// Smallest collision clearance of a pair class, m (only with collisions replayed; see
    /// [`Recorder::with_collisions`]). Exact where the checker measured it, elsewhere the
    /// checker's lower bound: conservative, never above the true clearance.
    Clearance(ClearanceClass),
}

/// Number of channels.
pub const CHANNELS: usize = 35;

impl Channel {
    /// Index into a bucket's arrays.
    pub fn index(self) -> usize {
        match self {
            Channel::Joint(i) => i,
            Channel::JointVelocity(i) => 6 + i,
            Channel::BaseVelocity(i) => 12 + i,
            Channel::BaseAcceleration(i) => 15 + i,
            Channel::Manipulability => 18,
            Channel::Wrist => 19,
            Channel::Elbow => 20,
            Channel::Shoulder => 21,
            Channel::BaseClearance => 22,
            Channel::JointAcceleration(i) => 23 + i,
            Channel::Clearance(c) => 29 + c.index(),
        }
    }
}

/// Minimum and maximum of every channel over a span of time, with when they occurred.
#[derive(Clone, Copy, Debug)]
struct Bucket {
    min: [f64; CHANNELS],
    min_t: [f64; CHANNELS],
    max: [f64; CHANNELS],
    max_t: [f64; CHANNELS],
}

impl Bucket {
    fn new(t: f64, v: &[f64; CHANNELS]) -> Bucket {
        Bucket {
            min: *v,
            min_t: [t; CHANNELS],
            max: *v,
            max_t: [t; CHANNELS],
        }
    }

    fn absorb(&mut self, other: &Bucket) {
        for c in 0..CHANNELS {
            // A channel missing (NaN) where the bucket starts takes the other's values.
            if other.min[c] < self.min[c] || self.min[c].is_nan() {
                self.min[c] = other.min[c];
                self.min_t[c] = other.min_t[c];
            }
            if other.max[c] > self.max[c] || self.max[c].is_nan() {
                self.max[c] = other.max[c];
                self.max_t[c] = other.max_t[c];
            }
        }
    }
}

/// One pose of the top view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// Time, s.
    pub t: f64,
    /// Layer, 0-based.
    pub layer: u32,
    /// Nozzle position in the world plane, m.
    pub nozzle: Point2<f64>,
    /// Whether material flows.
    pub extruding: bool,
    /// Base pose.
    pub base: BasePose,
}

/// What a recording holds once finished.
#[derive(Clone, Debug)]
pub struct Recording {
    buckets: Vec<Bucket>,
    /// Poses for the top view, every k-th sample, first and last included.
    pub path: Vec<PathPoint>,
    /// Base poses at regular distances along the first layer, where footprints are drawn.
    pub footprints: Vec<BasePose>,
    /// The first extruding sample (the first sample if none extrudes): where the nozzle and
    /// base paths are synchronised at the start of the print.
    pub first: PathPoint,
    /// Time of the last sample, s.
    pub duration: f64,
    /// Number of samples recorded.
    pub samples: usize,
    /// Whether [`Channel::BaseClearance`] was measured (a specimen was given).
    pub has_clearance: bool,
    /// The collision replay's class minima (exact, as the planner reports them), when
    /// collisions were replayed: the [`Channel::Clearance`] channels were measured.
    pub clearances: Option<Clearances>,
    /// The first collision the replay found, when it found one: the clearances are not
    /// recorded after it (the checker's bounds are not defined past a collision).
    pub collision: Option<CollisionNote>,
}

/// A collision found while recording.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionNote {
    /// When, s.
    pub t: f64,
    /// The checker's message.
    pub detail: String,
}

impl Recording {
    /// The channel as a polyline of (t, value): per bucket its minimum and maximum, in the
    /// order they occurred. Drawn at chart resolution it looks like every sample drawn.
    pub fn series(&self, channel: Channel) -> Vec<(f64, f64)> {
        let c = channel.index();
        let mut out = Vec::with_capacity(2 * self.buckets.len());
        for b in &self.buckets {
            let (lo, hi) = ((b.min_t[c], b.min[c]), (b.max_t[c], b.max[c]));
            match lo.0.total_cmp(&hi.0) {
                std::cmp::Ordering::Less => out.extend([lo, hi]),
                std::cmp::Ordering::Greater => out.extend([hi, lo]),
                std::cmp::Ordering::Equal => out.push(lo),
            }
        }
        out
    }

    /// Smallest and largest value of a channel over the whole recording.
    pub fn range(&self, channel: Channel) -> (f64, f64) {
        let c = channel.index();
        self.buckets
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), b| {
                (lo.min(b.min[c]), hi.max(b.max[c]))
            })
    }

    /// The largest magnitude of a channel, and when it occurred.
    pub fn peak(&self, channel: Channel) -> (f64, f64) {
        let c = channel.index();
        let mut best = (0.0, 0.0);
        for b in &self.buckets {
            for (v, t) in [(b.min[c], b.min_t[c]), (b.max[c], b.max_t[c])] {
                if v.abs() > best.0 {
                    best = (v.abs(), t);
                }
            }
        }
        best
    }
}

/// A [`SampleSink`] that records what the plots need. Memory is bounded whatever the length
/// of the print.
pub struct Recorder<'a> {
    arm: &'a Arm,
    clearance: Option<Clearance2d>,
    collisions: Option<CollisionChecker<'a>>,
    /// The checker as given, before any sample: a restart replays from it.
    fresh_collisions: Option<CollisionChecker<'a>>,
    /// The collision clearances of `current` (NaN where not measured).
    current_clear: [f64; 6],
    collision: Option<CollisionNote>,
    footprint_spacing: f64,
    buckets: Vec<Bucket>,
    /// Samples per bucket (a power of two).
    width: usize,
    open: Option<Bucket>,
    in_open: usize,
    path: Vec<PathPoint>,
    stride: usize,
    footprints: Vec<BasePose>,
    travelled: f64,
    first: Option<PathPoint>,
    /// The sample before `current`, and the current one: a sample's accelerations are
    /// central differences, so it is recorded once the next one arrives.
    before: Option<Sample>,
    current: Option<Sample>,
    last: Option<PathPoint>,
    samples: usize,
}

impl<'a> Recorder<'a> {
    /// A recorder for a plan of `arm`. With `clearance` (the specimen's wall), the base
    /// footprint's clearance is measured too. Footprints are kept every `footprint_spacing`
    /// metres of base travel in the first layer.
    pub fn new(arm: &'a Arm, clearance: Option<Clearance2d>, footprint_spacing: f64) -> Self {
        Recorder {
            arm,
            clearance,
            collisions: None,
            fresh_collisions: None,
            current_clear: [f64::NAN; 6],
            collision: None,
            footprint_spacing,
            buckets: Vec::with_capacity(BUCKETS),
            width: 1,
            open: None,
            in_open: 0,
            path: Vec::new(),
            stride: 1,
            footprints: Vec::new(),
            travelled: 0.0,
            first: None,
            before: None,
            current: None,
            last: None,
            samples: 0,
        }
    }

    /// Also records the minimum clearance of each collision pair class over time, by running
    /// `checker` (a fresh one, for the plan's robot, bead and layer height) on every sample, as
    /// `verify` replays collisions. A skipped exact query counts with the checker's lower
    /// bound (see [`CollisionChecker::sample_clearances`]), so the series is conservative.
    pub fn with_collisions(mut self, checker: CollisionChecker<'a>) -> Self {
        self.fresh_collisions = Some(checker.clone());
        self.collisions = Some(checker);
        self
    }

    /// The recording. `None` if no sample was recorded.
    pub fn finish(mut self) -> Option<Recording> {
        let cur = self.current.take()?;
        // The path always keeps the very first sample.
        let first = self.first.or(self.path.first().copied())?;
        // The checker may hold the last sample back (it measures every 10 ms or so).
        self.replay(CollisionChecker::finish);
        // The last sample has no next one: it stands in for it, as in the planner's checks.
        self.record(&cur, &cur);
        if let Some(b) = self.open.take() {
            self.buckets.push(b);
        }
        let last_point = self.last.expect("a first sample implies a last");
        if self.path.last().is_none_or(|p| p.t < last_point.t) {
            self.path.push(last_point);
        }
        Some(Recording {
            buckets: self.buckets,
            path: self.path,
            footprints: self.footprints,
            first,
            duration: cur.t,
            samples: self.samples,
            has_clearance: self.clearance.is_some(),
            clearances: self.collisions.as_ref().map(CollisionChecker::clearances),
            collision: self.collision,
        })
    }

    /// Runs `step` on the collision checker, unless there is none or it found a collision
    /// already, and keeps the clearances it knows at the current sample.
    fn replay(
        &mut self,
        step: impl FnOnce(&mut CollisionChecker<'a>) -> Result<(), Box<Violation>>,
    ) {
        if self.collision.is_none()
            && let Some(checker) = &mut self.collisions
        {
            let result = step(checker);
            // A class with no query (infinite) has no series; nor has a sample the checker
            // did not measure.
            self.current_clear = checker
                .sample_clearances()
                .map(|d| if d.is_finite() { d } else { f64::NAN });
            if let Err(v) = result {
                self.collision = Some(CollisionNote {
                    t: v.at.t,
                    detail: v.breach.to_string(),
                });
            }
        }
    }

    /// The channels of `s`, with `prev` and `next` its neighbours (or itself at either end).
    fn values(&self, prev: &Sample, s: &Sample, next: &Sample) -> [f64; CHANNELS] {
        let mut v = [0.0; CHANNELS];
        // Accelerations are central second differences of the positions, as the planner
        // checks them, at the file's sample period.
        // At either end a neighbour is the sample itself, and the other's gap is the period.
        let span = next.t - prev.t;
        let dt = if prev.t < s.t && s.t < next.t {
            0.5 * span
        } else {
            span
        };
        let second = |a: f64, b: f64, c: f64| {
            if dt > 0.0 {
                (a - 2.0 * b + c) / (dt * dt)
            } else {
                0.0
            }
        };
        for i in 0..6 {
            v[Channel::Joint(i).index()] = s.arm[i];
            v[Channel::JointVelocity(i).index()] = s.arm_vel[i];
            v[Channel::JointAcceleration(i).index()] = second(prev.arm[i], s.arm[i], next.arm[i]);
        }
        // Rotated into the base frame, where the Ridgeback's limits are given.
        let (sn, cs) = s.base.theta.sin_cos();
        let local = |w: [f64; 3]| [cs * w[0] + sn * w[1], -sn * w[0] + cs * w[1], w[2]];
        let vel = local([s.base_vel.x, s.base_vel.y, s.base_vel.z]);
        let acc = local([
            second(prev.base.x, s.base.x, next.base.x),
            second(prev.base.y, s.base.y, next.base.y),
            second(prev.base.theta, s.base.theta, next.base.theta),
        ]);
        for k in 0..3 {
            v[Channel::BaseVelocity(k).index()] = vel[k];
            v[Channel::BaseAcceleration(k).index()] = acc[k];
        }
        // The same 5-DoF task manipulability the planner checks: position rows and the two
        // tilt rows of the tip Jacobian (the spin about the nozzle axis is free).
        let (_, j) = self.arm.tip_pose_and_jacobian(&s.arm);
        let jt = j.fixed_rows::<5>(0);
        v[Channel::Manipulability.index()] = (jt * jt.transpose()).determinant().max(0.0).sqrt();
        let sing = self.arm.singularity_margins(&s.arm);
        v[Channel::Wrist.index()] = sing.wrist;
        v[Channel::Elbow.index()] = sing.elbow;
        v[Channel::Shoulder.index()] = sing.shoulder;
        v[Channel::BaseClearance.index()] = match &self.clearance {
            Some(c) => c.clearance(&s.base).0,
            None => f64::NAN,
        };
        for class in ClearanceClass::ALL {
            v[Channel::Clearance(class).index()] = self.current_clear[class.index()];
        }
        v
    }

    fn push_bucket(&mut self, b: Bucket) {
        self.buckets.push(b);
        if self.buckets.len() == BUCKETS {
            // Full: merge neighbours, so each bucket spans twice the samples.
            let merged = self
                .buckets
                .chunks(2)
                .map(|pair| {
                    let mut m = pair[0];
                    if let Some(b) = pair.get(1) {
                        m.absorb(b);
                    }
                    m
                })
                .collect();
            self.buckets = merged;
            self.width *= 2;
        }
    }

    /// Records the channels of the current sample, now that its successor `next` is known.
    fn record(&mut self, cur: &Sample, next: &Sample) {
        let prev = self.before.unwrap_or(*cur);
        let v = self.values(&prev, cur, next);
        let bucket = Bucket::new(cur.t, &v);
        match &mut self.open {
            Some(b) => b.absorb(&bucket),
            None => self.open = Some(bucket),
        }
        self.in_open += 1;
        if self.in_open >= self.width {
            let b = self.open.take().expect("just filled");
            self.in_open = 0;
            self.push_bucket(b);
        }
    }
}

impl SampleSink for Recorder<'_> {
    fn push(&mut self, s: &Sample) -> Result<(), OutputError> {
        if let Some(cur) = self.current {
            self.record(&cur, s);
            self.before = Some(cur);
        }
        self.current = Some(*s);
        self.current_clear = [f64::NAN; 6];
        let index = self.samples;
        self.replay(|c| c.check(s, index, 0.0));
        let prev = self.last;
        let point = PathPoint {
            t: s.t,
            layer: s.layer,
            nozzle: Point2::new(s.nozzle.x, s.nozzle.y),
            extruding: s.extruding,
            base: s.base,
        };
        if self.samples % self.stride == 0 {
            self.path.push(point);
            if self.path.len() == PATH_POINTS {
                let kept = self.path.iter().step_by(2).copied().collect();
                self.path = kept;
                self.stride *= 2;
            }
        }
        if s.layer == 0 {
            if let Some(p) = &prev {
                self.travelled += (s.base.x - p.base.x).hypot(s.base.y - p.base.y);
            }
            if self.footprints.is_empty() || self.travelled >= self.footprint_spacing {
                self.footprints.push(s.base);
                self.travelled = 0.0;
            }
        }
        if s.extruding {
            self.first.get_or_insert(point);
        }
        self.last = Some(point);
        self.samples += 1;
        Ok(())
    }

    /// A live plan hands over the clearances its checker measured: the recorder keeps them
    /// rather than replay the checks.
    fn push_measured(&mut self, s: &Sample, measured: &Measured) -> Result<(), OutputError> {
        self.push(s)?;
        if self.collisions.is_none() {
            self.current_clear = measured
                .clearances
                .map(|d| if d.is_finite() { d } else { f64::NAN });
        }
        Ok(())
    }

    fn restart(&mut self) -> Result<(), OutputError> {
        let fresh = self.fresh_collisions.take();
        *self = Recorder {
            collisions: fresh.clone(),
            fresh_collisions: fresh,
            ..Recorder::new(self.arm, self.clearance.take(), self.footprint_spacing)
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::io::specimen::read_svg;
    use crate::plan::plan;
    use crate::robot::Robot;
    use crate::types::PlanOptions;
    use crate::types::Specimen;
    use crate::types::{Sample, SampleSink};

    #[test]
    fn a_restarted_recorder_records_as_a_fresh_one() {
        let robot = Robot::builtin().unwrap();
        let svg = br#"<svg xmlns="http://www.w3.org/2000/svg" width="60cm" height="60cm"
            viewBox="0 0 60 60"><circle cx="30" cy="30" r="20" fill="none" stroke="black"/></svg>"#;
        let drawing = Specimen::from(read_svg(svg, "circle.svg").unwrap());
        let opts = PlanOptions::defaults(&robot, 1);
        let mut samples: Vec<Sample> = Vec::new();
        plan(&drawing, &robot, &opts, &mut samples).unwrap();
        let footprint = drawing.footprint();
        let record = |restart_after: Option<usize>| {
            let mut rec = super::super::recorder(&robot, Some(&footprint), Some(0.01));
            if let Some(n) = restart_after {
                // A failed attempt: other samples (here the plan's, shifted), then a restart.
                for s in &samples[..n] {
                    let mut s = *s;
                    s.base.x += 0.3;
                    rec.push(&s).unwrap();
                }
                rec.restart().unwrap();
            }
            for s in &samples {
                rec.push(s).unwrap();
            }
            format!("{:?}", rec.finish())
        };
        let fresh = record(None);
        assert!(fresh.len() > 1000);
        assert_eq!(record(Some(samples.len() / 3)), fresh);
    }
}
