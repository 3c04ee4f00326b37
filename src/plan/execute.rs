//! Running one candidate: the move from park, every sample of the timeline through IK and
//! the checks into the sink, the move back to park.
//!
//! Samples are produced, checked and handed to the sink one at a time, with a window of three
//! so velocities are central differences. Memory is bounded by the contour, never by the length
//! of the print.

use nalgebra::{Point2, Point3, Vector3};

use super::park::{BackOff, back_off};
use super::{LayerTiming, PlanError};
use crate::check::collision::CollisionChecker;
use crate::check::{
    Checker, Clearance2d, Dynamics, Limits, SampleContext, Thresholds, joint_velocity,
};
use crate::floor::{Floor, FloorError};
use crate::kinematics::{BasePose, Joints, Stance, base_transform_at};
use crate::pipeline::diff_ik::{DiffIk, IkParams};
use crate::pipeline::hose::{Hose, HoseError, Winding, footprint_distance};
use crate::pipeline::joint_move::JointMove;
use crate::pipeline::timeline::{Setpoint, Timeline, TravelLimits, base_velocity};
use crate::robot::Robot;
use crate::types::{
    Clearances, FirstLayer, Location, Margins, Measured, Sample, SampleSink, Violation,
};

/// What travel moves keep within: the nozzle at the print speed, the base within half of its
/// limits (as the joint moves to and from park).
pub(super) fn travel_limits(robot: &Robot, speed: f64) -> TravelLimits {
    let v = &robot.base.max_velocity;
    let a = &robot.base.max_acceleration;
    TravelLimits {
        speed,
        base_velocity: (v.x.min(v.y), v.z),
        base_acceleration: (a.x.min(a.y), a.z),
    }
}

/// What running a timeline through IK and the checks produced.
pub(super) struct Run {
    pub(super) start_joints: Joints,
    pub(super) extrusion_off_time: f64,
    /// Time with the flow on, s.
    pub(super) flow_time: f64,
    /// From the first extruding sample to the last, s.
    pub(super) print_time: f64,
    /// Nozzle path extruded in each layer, m (index: layer).
    pub(super) extruded: Vec<f64>,
    /// On an uneven floor, where a levelling bead is thicker than the layer height, the same
    /// path's stretches times their beads' heights, m² (index: layer); else empty.
    pub(super) extruded_section: Vec<f64>,
    pub(super) layers: Vec<LayerTiming>,
    pub(super) margins: Margins,
    pub(super) samples: usize,
    pub(super) duration: f64,
    pub(super) clearances: Clearances,
    /// The hose's winding over every sample.
    pub(super) winding: Winding,
    /// The base's steepest tilt on an uneven floor, rad (0 on a flat one).
    pub(super) floor_tilt: f64,
    /// How far the base backed away from the print before the move to park, m.
    pub(super) park_back_off: f64,
}

/// One sample before velocities are known.
#[derive(Clone, Copy, Debug)]
struct Raw {
    t: f64,
    layer: u32,
    contour: u32,
    along: f64,
    extruding: bool,
    base: BasePose,
    nozzle: Point3<f64>,
    q: Joints,
    /// The IK's position and axis errors and its manipulability; joint moves have no
    /// Cartesian target (zero errors, infinite manipulability). Three numbers, not the
    /// whole `IkSample`: three samples are moved along at each step.
    ik: (f64, f64, f64),
}

/// Which candidate a run plans, and how.
#[derive(Clone, Copy, Debug)]
pub(super) struct Attempt {
    /// Only whether the plan passes is asked (see [`execute`]).
    pub(super) dry: bool,
    /// The candidate's strategy and base-path offset, for [`SampleSink::first_layer`].
    pub(super) base_path: &'static str,
    pub(super) base_offset: f64,
}

/// Runs the whole plan: the move from park to the start, every sample of `timeline` through
/// IK, the move back to park; each sample through the checks and into `sink`, which is told
/// the margins of the first layer when it is done ([`SampleSink::first_layer`]).
///
/// A `dry` run only asks whether the plan passes: its collision minima and its smallest base
/// clearance are not kept exact, which spares most exact queries (the violations found are
/// the same). The base's positions
/// wind the `hose`; beyond its limit the plan fails.
///
/// Long because it is the per-sample loop: its state (the three samples in flight, the
/// accelerations, the flow, the layer timing) lives in locals, which a split would pass
/// around on every sample.
pub(super) fn execute(
    timeline: &Timeline,
    clearance: &Clearance2d,
    layer_height: f64,
    hose: &Hose,
    robot: &Robot,
    sink: &mut dyn SampleSink,
    attempt: Attempt,
) -> Result<Run, PlanError> {
    let mut checker = Checker::new(
        &robot.arm,
        &robot.joint_names,
        robot.ik_class,
        Limits {
            base_velocity: robot.base.max_velocity,
            base_acceleration: robot.base.max_acceleration,
            arm_acceleration: robot.motion.max_acceleration,
        },
        Thresholds {
            max_tracking_error: robot.planning.max_tracking_error,
            max_axis_error: robot.planning.max_orientation_error,
            min_base_clearance: robot.planning.base_clearance,
        },
        clearance,
    );
    let mut collisions = CollisionChecker::new(
        &robot.collision,
        &robot.arm,
        robot.base.link_height,
        robot.process.bead_width,
        layer_height,
    );
    if attempt.dry {
        checker = checker.violations_only();
        collisions = collisions.violations_only();
    }
    if let Some(l) = timeline.levelling() {
        collisions = collisions.on_floor(l.clone(), robot.base.length, robot.base.width);
    }
    let mut producer = Producer::new(timeline, robot, clearance)?;
    let (dt, rate) = (timeline.dt(), timeline.rate());
    let mut layers: Vec<LayerTiming> = Vec::new();
    let mut prev = producer.next(0).expect("a plan has a first sample");
    let mut cur = prev;
    let mut next = producer.next(1);
    let mut prev_acc = Joints::zeros();
    let mut i = 0usize;
    // A violation says what the plan was doing then (the collision checker may report one a
    // few samples back).
    let located = |mut v: Box<Violation>, producer: &Producer| {
        v.at.during = producer.describe(v.at.sample, v.at.t);
        PlanError::Violation(v)
    };
    let mut flow = Flow::default();
    let mut winding = hose.winding();
    let mut first_layer_told = false;
    loop {
        let nxt = next.unwrap_or(cur);
        let sample = assemble(&prev, &cur, &nxt);
        if sample.layer > 0 && !first_layer_told {
            first_layer_told = true;
            sink.first_layer(&FirstLayer {
                base_path: attempt.base_path,
                base_offset: attempt.base_offset,
                margins: checker.margins().clone(),
            });
        }
        let dynamics = dynamics(&prev, &cur, &nxt, &mut prev_acc, i == 0, dt);
        let (position_error, axis_error, manipulability) = cur.ik;
        let context = SampleContext {
            index: i,
            along: cur.along,
            position_error,
            axis_error,
            manipulability,
            dynamics,
        };
        checker
            .check(&sample, &context)
            .and_then(|()| collisions.check(&sample, i, cur.along))
            .map_err(|v| located(v, &producer))?;
        if let Some(e) = collisions.take_off_floor() {
            return Err(e.into());
        }
        flow.add(&sample, |x, y| {
            let path = timeline.nozzle_path();
            let (k, h) = (sample.layer, path.layer_height(sample.layer));
            let l = timeline.levelling()?;
            Some(l.bead_height(x, y, path.layer_z(k), h, k == 0))
        });
        let turns = winding.push(Point2::new(sample.base.x, sample.base.y));
        if winding.over() {
            return Err(HoseError::Exceeded {
                turns,
                limit: hose.limit.unwrap_or(f64::INFINITY),
                layer: sample.layer,
                t: sample.t,
            }
            .into());
        }
        if let Some(a) = hose.anchor {
            let (base, clearance) = (&robot.base, robot.planning.base_clearance);
            let distance = footprint_distance(&sample.base, base.length, base.width, a);
            if distance < clearance {
                return Err(HoseError::BaseOverAnchor {
                    x: a.x,
                    y: a.y,
                    distance,
                    clearance,
                    layer: sample.layer,
                    t: sample.t,
                    base_x: sample.base.x,
                    base_y: sample.base.y,
                }
                .into());
            }
        }
        let measured = Measured {
            clearances: collisions.sample_clearances(),
        };
        sink.push_measured(&sample, &measured)?;
        match layers.last_mut() {
            Some(l) if l.layer == sample.layer => l.end = sample.t,
            _ => layers.push(LayerTiming {
                layer: sample.layer,
                start: sample.t,
                end: sample.t,
                z: timeline.nozzle_path().layer_z(sample.layer),
            }),
        }
        if next.is_none() {
            break;
        }
        i += 1;
        prev = cur;
        cur = nxt;
        next = producer.next(i + 1);
        if let Some(e) = producer.ground.as_mut().and_then(|g| g.error.take()) {
            return Err(e.into());
        }
    }
    collisions.finish().map_err(|v| located(v, &producer))?;
    if let Some(e) = collisions.take_off_floor() {
        return Err(e.into());
    }
    Ok(Run {
        start_joints: producer.start_joints,
        extrusion_off_time: flow.off_time(dt),
        flow_time: flow.flowing as f64 * dt,
        print_time: flow.print_time(dt),
        extruded: flow.extruded,
        extruded_section: flow.extruded_section,
        layers,
        margins: checker.into_margins(),
        samples: i + 1,
        duration: i as f64 / rate,
        clearances: collisions.into_clearances(),
        winding,
        park_back_off: producer
            .exit
            .and_then(|e| e.back)
            .map_or(0.0, |b| b.distance()),
        floor_tilt: producer.ground.map_or(0.0, |g| g.max_tilt),
    })
}

/// The accelerations at `cur` by second differences, and the joints' jerk from the previous
/// sample's accelerations (`prev_acc`, updated; zero at the first sample).
#[inline]
fn dynamics(
    prev: &Raw,
    cur: &Raw,
    next: &Raw,
    prev_acc: &mut Joints,
    first: bool,
    dt: f64,
) -> Dynamics {
    let arm_acc = (next.q - 2.0 * cur.q + prev.q) / (dt * dt);
    let base_acc = Vector3::new(
        next.base.x - 2.0 * cur.base.x + prev.base.x,
        next.base.y - 2.0 * cur.base.y + prev.base.y,
        next.base.theta - 2.0 * cur.base.theta + prev.base.theta,
    ) / (dt * dt);
    let arm_jerk = if first {
        Joints::zeros()
    } else {
        (arm_acc - *prev_acc) / dt
    };
    *prev_acc = arm_acc;
    Dynamics {
        arm_acceleration: arm_acc,
        arm_jerk,
        base_acceleration: base_acc,
    }
}

/// When and where material flows: the first and last extruding samples, how many extrude,
/// and the nozzle path between consecutive extruding samples, per layer. The times are
/// counted in samples, so that the time with the flow on is never more than the time from the
/// first bead to the last, even by a rounding.
#[derive(Default)]
struct Flow {
    /// Samples added so far.
    seen: usize,
    /// The first and last extruding samples, by their number among those added.
    first: Option<usize>,
    last: usize,
    flowing: usize,
    /// The previous sample's nozzle, if it extruded.
    from: Option<Point3<f64>>,
    extruded: Vec<f64>,
    extruded_section: Vec<f64>,
}

impl Flow {
    /// `sample`, whose bead is `height(x, y)` tall at a point of the plane where that is not
    /// the layer's height (on an uneven floor).
    fn add(&mut self, sample: &Sample, height: impl Fn(f64, f64) -> Option<f64>) {
        let at = self.seen;
        self.seen += 1;
        if !sample.extruding {
            self.from = None;
            return;
        }
        self.first.get_or_insert(at);
        self.last = at;
        self.flowing += 1;
        let layer = sample.layer as usize;
        if self.extruded.len() <= layer {
            self.extruded.resize(layer + 1, 0.0);
        }
        if let Some(from) = self.from {
            let length = (sample.nozzle - from).norm();
            self.extruded[layer] += length;
            let mid = nalgebra::center(&from, &sample.nozzle);
            if let Some(h) = height(mid.x, mid.y) {
                if self.extruded_section.len() <= layer {
                    self.extruded_section.resize(layer + 1, 0.0);
                }
                self.extruded_section[layer] += length * h;
            }
        }
        self.from = Some(sample.nozzle);
    }

    /// Sample periods from the first extruding sample to the last (each extruding sample counts
    /// one period of flow).
    fn print_periods(&self) -> usize {
        self.first.map_or(0, |first| self.last - first + 1)
    }

    /// From the first extruding sample to the last, s.
    fn print_time(&self, dt: f64) -> f64 {
        self.print_periods() as f64 * dt
    }

    /// Time with the flow off between the first and the last extruding sample, s.
    fn off_time(&self, dt: f64) -> f64 {
        (self.print_periods() - self.flowing) as f64 * dt
    }
}

/// The samples of a plan in order, before velocities: the move from park to the start, the
/// timeline through IK, the move back to park.
struct Producer<'a> {
    timeline: &'a Timeline,
    robot: &'a Robot,
    ik: DiffIk<'a>,
    /// The joints IK starts from.
    start_joints: Joints,
    to_start: JointMove,
    /// Samples of the move from park.
    n_in: usize,
    /// Samples of the timeline.
    n_print: usize,
    first: Setpoint,
    last: Setpoint,
    /// The footprint the way back to park keeps clear of.
    clearance: &'a Clearance2d,
    /// The way back to park starts from wherever IK ends: it is built when the print is done.
    exit: Option<Exit>,
    last_nozzle: Point3<f64>,
    /// The uneven floor the base stands on; none: flat.
    ground: Option<Ground<'a>>,
    /// How the base stands at the first and last setpoints (the joint moves').
    ends: (Option<Stance>, Option<Stance>),
}

/// The way back to park: the base backing off the print (if it must), then the joint move,
/// with their numbers of samples and the setpoint the move holds the base at.
#[derive(Clone, Copy, Debug)]
struct Exit {
    back: Option<BackOff>,
    n_back: usize,
    to_park: JointMove,
    n_park: usize,
    park_at: Setpoint,
    stance: Option<Stance>,
}

/// The floor under the base and the nozzle, sample by sample: the base's stance, the
/// steepest so far, and the first place the floor does not serve.
struct Ground<'a> {
    floor: &'a Floor,
    robot: &'a Robot,
    max_tilt: f64,
    error: Option<FloorError>,
}

impl Ground<'_> {
    /// How the base stands at `sp`, `t` seconds into the plan; a flat stance where the floor
    /// does not serve, the error kept for the loop to return.
    fn stance(&mut self, sp: &Setpoint, t: f64) -> Stance {
        let base = &self.robot.base;
        let when = || format!("at t = {t:.3} s, layer {}", sp.layer);
        let stance = self
            .floor
            .height_for(sp.nozzle.x, sp.nozzle.y, || {
                format!("the nozzle {}", when())
            })
            .and_then(|_| self.floor.stance(&sp.base, base.length, base.width, &when))
            .and_then(|s| match s.tilt() {
                tilt if tilt.to_degrees() > base.max_floor_tilt_deg => Err(FloorError::TooSteep {
                    tilt_deg: tilt.to_degrees(),
                    limit_deg: base.max_floor_tilt_deg,
                    x: sp.base.x,
                    y: sp.base.y,
                    what: when(),
                }),
                _ => Ok(s),
            });
        match stance {
            Ok(s) => {
                self.max_tilt = self.max_tilt.max(s.tilt());
                s
            }
            Err(e) => {
                self.error.get_or_insert(e);
                Stance::default()
            }
        }
    }
}

impl<'a> Producer<'a> {
    fn new(
        timeline: &'a Timeline,
        robot: &'a Robot,
        clearance: &'a Clearance2d,
    ) -> Result<Producer<'a>, PlanError> {
        let params = IkParams {
            damping: robot.planning.ik_damping,
            centring_rate: robot.planning.ik_centring_rate,
            dt: timeline.dt(),
        };
        let first = timeline.setpoint(0);
        let n_print = timeline.len();
        let last = timeline.setpoint(n_print - 1);
        let mut ground = timeline.levelling().map(|l| Ground {
            floor: l.floor(),
            robot,
            max_tilt: 0.0,
            error: None,
        });
        let ends = match &mut ground {
            Some(g) => {
                let t_end = (n_print - 1) as f64 / timeline.rate();
                let ends = (Some(g.stance(&first, 0.0)), Some(g.stance(&last, t_end)));
                if let Some(e) = g.error.take() {
                    return Err(e.into());
                }
                ends
            }
            None => (None, None),
        };
        let target = to_base(robot, &first, ends.0.as_ref());
        let down = down_in_base(robot, &first, ends.0.as_ref());
        let ik = DiffIk::start_along(&robot.arm, robot.ik_class, &target, &down, params).map_err(
            |source| PlanError::Start {
                source,
                at: Box::new(Location {
                    t: 0.0,
                    sample: 0,
                    layer: 0,
                    along: first.s,
                    x: first.nozzle.x,
                    y: first.nozzle.y,
                    joint: None,
                    during: None,
                }),
            },
        )?;
        let start_joints = *ik.joints();
        let to_start = joint_move(robot, robot.motion.park, start_joints);
        Ok(Producer {
            timeline,
            robot,
            ik,
            start_joints,
            n_in: (to_start.duration() * timeline.rate()).ceil() as usize,
            to_start,
            n_print,
            first,
            last,
            clearance,
            exit: None,
            last_nozzle: first.nozzle,
            ground,
            ends,
        })
    }

    /// Sample `i`, or `None` past the end.
    #[inline]
    fn next(&mut self, i: usize) -> Option<Raw> {
        let rate = self.timeline.rate();
        if i < self.n_in {
            let q = self.to_start.at(i as f64 / rate);
            return Some(self.joint_sample(i, q, &self.first, self.ends.0));
        }
        let j = i - self.n_in;
        if j < self.n_print {
            let sp = self.timeline.setpoint(j);
            let stance = self.ground.as_mut().map(|g| g.stance(&sp, i as f64 / rate));
            let target = to_base(self.robot, &sp, stance.as_ref());
            if stance.is_some() {
                self.ik
                    .set_down(down_in_base(self.robot, &sp, stance.as_ref()));
            }
            let step = if j == 0 {
                self.ik.evaluate(&target)
            } else {
                let effort = (sp.nozzle - self.last_nozzle).norm()
                    / (self.timeline.speed() * self.timeline.dt());
                self.ik.step(&target, effort)
            };
            self.last_nozzle = sp.nozzle;
            return Some(Raw {
                t: i as f64 / rate,
                layer: sp.layer,
                contour: sp.contour,
                along: sp.s,
                extruding: sp.extruding,
                base: sp.base,
                nozzle: sp.nozzle,
                q: step.q,
                ik: (step.position_error, step.axis_error, step.manipulability),
            });
        }
        let exit = match self.exit {
            Some(e) => e,
            None => {
                let e = self.exit(i);
                *self.exit.insert(e)
            }
        };
        let q = *self.ik.joints();
        let k = j - self.n_print + 1;
        if let Some(back) = exit.back.filter(|_| k <= exit.n_back) {
            let sp = Setpoint {
                base: back.at(k as f64 / rate),
                ..self.last
            };
            let stance = self.ground.as_mut().map(|g| g.stance(&sp, i as f64 / rate));
            return Some(self.joint_sample(i, q, &sp, stance));
        }
        let k = k - exit.n_back;
        (k <= exit.n_park).then(|| {
            let q = exit.to_park.at(k as f64 / rate);
            self.joint_sample(i, q, &exit.park_at, exit.stance)
        })
    }

    /// The way back to park from the joints IK ends at; its first sample is `i`.
    fn exit(&mut self, i: usize) -> Exit {
        let (robot, rate) = (self.robot, self.timeline.rate());
        let q = *self.ik.joints();
        let path = self.timeline.nozzle_path();
        let (last, nozzle) = (self.last.layer, self.last.nozzle);
        // The print's top, and the layers' below the last (the floor under a first layer).
        let top = |z: f64| (self.timeline.levelling()).map_or(z, |l| l.lift(nozzle.x, nozzle.y, z));
        let below = last.checked_sub(1).map_or(0.0, |k| top(path.layer_z(k)));
        let tops = (top(path.layer_z(last)), below);
        let to_park = joint_move(robot, q, robot.motion.park);
        let back = back_off(
            robot,
            self.clearance,
            &self.last.base,
            (&q, &to_park),
            tops,
            rate,
        );
        let n_back = back.map_or(0, |b| (b.duration() * rate).round() as usize);
        let (park_at, stance) = match back {
            None => (self.last, self.ends.1),
            Some(b) => {
                let sp = Setpoint {
                    base: b.at(b.duration()),
                    ..self.last
                };
                let t = (i + n_back) as f64 / rate;
                (sp, self.ground.as_mut().map(|g| g.stance(&sp, t)))
            }
        };
        Exit {
            back,
            n_back,
            to_park,
            n_park: (to_park.duration() * rate).ceil() as usize,
            park_at,
            stance,
        }
    }

    /// What the plan is doing at sample `i` (`t` s from the first), for a violation's
    /// location: the moves to and from park by name, else as the timeline describes it.
    fn describe(&self, i: usize, t: f64) -> Option<String> {
        let last = self.n_in + self.n_print - 1;
        if i < self.n_in {
            return Some("the move from park".to_owned());
        }
        if i > last {
            let e = self.exit.as_ref();
            return Some(match e.and_then(|e| e.back.map(|b| (b, e.n_back))) {
                Some((b, n)) if i <= last + n => format!(
                    "the base backing {:.3} m off the print before the move back to park",
                    b.distance()
                ),
                Some(_) => "the move back to park (after backing off the print)".to_owned(),
                None => "the move back to park".to_owned(),
            });
        }
        self.timeline
            .describe(t - self.n_in as f64 / self.timeline.rate())
    }

    /// Sample `i` of a joint move at joints `q`, the base held at `sp`'s pose, standing as
    /// `stance` on an uneven floor.
    fn joint_sample(&self, i: usize, q: Joints, sp: &Setpoint, stance: Option<Stance>) -> Raw {
        let tip = base_tf(self.robot, &sp.base, stance.as_ref()) * self.robot.arm.tip_pose(&q);
        Raw {
            t: i as f64 / self.timeline.rate(),
            layer: sp.layer,
            contour: sp.contour,
            along: sp.s,
            extruding: false,
            base: sp.base,
            nozzle: Point3::from(tip.translation.vector),
            q,
            ik: (0.0, 0.0, f64::INFINITY),
        }
    }
}

/// The base link's pose in the world, standing as `stance` on an uneven floor.
#[inline]
fn base_tf(robot: &Robot, b: &BasePose, stance: Option<&Stance>) -> nalgebra::Isometry3<f64> {
    base_transform_at(b, stance, robot.base.link_height)
}

/// A setpoint's nozzle target in the base frame.
#[inline]
fn to_base(robot: &Robot, sp: &Setpoint, stance: Option<&Stance>) -> Point3<f64> {
    base_tf(robot, &sp.base, stance).inverse_transform_point(&sp.nozzle)
}

/// The world's straight down in the base frame: the nozzle stays vertical on a tilted base.
#[inline]
fn down_in_base(robot: &Robot, sp: &Setpoint, stance: Option<&Stance>) -> Vector3<f64> {
    match stance {
        None => -Vector3::z(),
        Some(_) => base_tf(robot, &sp.base, stance).inverse_transform_vector(&-Vector3::z()),
    }
}

/// The rest-to-rest move between two configurations, within the robot's limits.
pub(super) fn joint_move(robot: &Robot, from: Joints, to: Joints) -> JointMove {
    let motion = &robot.motion;
    JointMove::new(
        from,
        to,
        robot.arm.max_velocity(),
        &motion.max_acceleration,
        &motion.max_jerk,
    )
}

/// The sample at the middle of a window, with central-difference velocities.
fn assemble(prev: &Raw, cur: &Raw, next: &Raw) -> Sample {
    let span = next.t - prev.t;
    let (base_vel, arm_vel) = if span > 0.0 {
        (
            base_velocity(&prev.base, &next.base, span),
            joint_velocity(&prev.q, &next.q, span),
        )
    } else {
        (Vector3::zeros(), Joints::zeros())
    };
    Sample {
        t: cur.t,
        layer: cur.layer,
        contour: cur.contour,
        extruding: cur.extruding,
        base: cur.base,
        arm: cur.q,
        base_vel,
        arm_vel,
        nozzle: cur.nozzle,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 5,595 samples flowing at 100 Hz: the time from the first bead to the last is the same
    /// 5,595 periods, not the times' difference, which rounds to 55.949… s against the flow's
    /// 55.95 s (the summary read "flow on 56.0 s of the 55.9 s").
    #[test]
    fn the_flow_is_never_on_longer_than_the_print() {
        let dt = 0.01;
        let mut flow = Flow::default();
        for i in 0..6000 {
            let sample = Sample {
                t: f64::from(i) / 100.0,
                layer: 0,
                extruding: (200..5795).contains(&i),
                contour: 0,
                base: crate::kinematics::BasePose::default(),
                arm: Joints::zeros(),
                base_vel: Vector3::zeros(),
                arm_vel: Joints::zeros(),
                nozzle: Point3::new(f64::from(i) * 1e-3, 0.0, 0.0),
            };
            flow.add(&sample, |_, _| None);
        }
        assert_eq!(flow.flowing, 5595);
        let (on, print) = (flow.flowing as f64 * dt, flow.print_time(dt));
        assert_eq!(on, print);
        assert_eq!(format!("{on:.1} {print:.1}"), "56.0 56.0");
        assert_eq!(flow.off_time(dt), 0.0);
    }
}
