//! Diagnostics for a failed plan: what the cause is, where, and a hint where one can be
//! computed.
//!
//! The planner stops at the first broken check with a [`PlanError`] that already carries the
//! place (layer, time, distance along the contour, world x/y). This module names the cause in
//! the terms a user acts on ([`Cause`]) and searches for a way out by running the planner
//! again without writing anything:
//!
//! - a speed limit (joint or base) → the highest nozzle speed that plans, by bisection over
//!   dry runs ([`max_feasible_speed`]);
//! - a base that hits the wall or cannot reach, with a given base offset → the offset the
//!   planner would choose itself, if that one plans ([`working_offset`]);
//! - a tracking error at a rate so low that the nozzle moves millimetres between samples →
//!   the rate, doubled until it plans ([`working_rate`]);
//! - a base that cannot follow the contour → the narrowest gap the base would have to drive
//!   through, with its place ([`narrowest_gap`]): a notch narrower than the base.

use std::fmt;

use nalgebra::{Point2, Vector2};
use serde::Serialize;

use crate::kinematics::IkClass;
use crate::pipeline::base_path::BasePathError;
use crate::pipeline::hose::HoseError;
use crate::plan::{PlanError, Refusal, plan};
use crate::robot::Robot;
use crate::types::digits::apart;
use crate::types::{BasePathChoice, PlanOptions};
use crate::types::{Breach, InvalidOption, Location};
use crate::types::{Contour, Specimen};

mod ahead;
mod budget;
mod headroom;

pub use ahead::{SearchAhead, pinned};
pub use budget::{BUDGET_SAMPLES, print_samples};
pub use headroom::{MAX_SPEED, SpeedHeadroom, speed_headroom};

pub use budget::Budget;

/// Rate of the searches' coarse dry runs, Hz: 2 mm of nozzle travel per sample at the
/// default speed, fine enough for the checks, twenty times cheaper than a 1 kHz plan. Their
/// results are confirmed at the plan's own rate.
const SEARCH_RATE: f64 = 50.0;

/// Bisection steps of the speed search: the speed is found to 1/2⁷ of the failing one.
const SPEED_STEPS: usize = 7;

/// Spacing of the points from which [`narrowest_gap`] measures, m (or less for short
/// contours: at most [`GAP_PROBES`] probes).
const GAP_SPACING: f64 = 0.01;

/// Largest number of probe points of [`narrowest_gap`] (its cost is probes × segments).
const GAP_PROBES: usize = 4000;

/// Largest number of samples a plan may have: 10⁹ is 116 days of printing at 100 Hz, so more
/// is a mistake in the options (layers, rate, speed) or the drawing's units, not a print, and
/// refusing it up front beats planning for days.
pub const MAX_SAMPLES: f64 = 1e9;

/// Refuses a job whose plan would have more than [`MAX_SAMPLES`] samples, before planning it.
pub fn check_size(specimen: &Specimen, opts: &PlanOptions) -> Result<(), PlanError> {
    let samples = print_samples(specimen, opts);
    if samples > MAX_SAMPLES {
        return Err(PlanError::from(InvalidOption {
            name: "job size (samples)",
            value: samples.round(),
            reason: "more than 10^9 samples (116 days at 100 Hz) is not a print: check --layers, \
                     --rate, --speed and the drawing's units",
        }));
    }
    Ok(())
}

/// Which singularity an IK class change crossed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Singularity {
    /// q5 through 0: the wrist flipped.
    Wrist,
    /// The elbow stretched out.
    Elbow,
    /// The wrist centre crossed the J1 axis.
    Shoulder,
}

/// Why a plan failed, in the terms a user acts on.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
pub enum Cause {
    /// The nozzle is beyond the arm's reach (tracking error, no IK solution, no offset).
    OutOfReach,
    /// An arm joint reached a position limit.
    JointLimit {
        /// The joint.
        joint: String,
    },
    /// An arm joint exceeded its velocity limit.
    JointSpeedLimit {
        /// The joint.
        joint: String,
    },
    /// Two bodies come closer than their clearance (or touch).
    Collision {
        /// The pair class and the two bodies, as the checker names them.
        bodies: String,
    },
    /// An arm joint exceeded its acceleration limit.
    JointAccelerationLimit {
        /// The joint.
        joint: String,
    },
    /// The base exceeded an acceleration limit.
    BaseAccelerationLimit {
        /// The axis (`base_x`, `base_y` or `base_theta`, base frame).
        axis: String,
    },
    /// The base exceeded a velocity limit.
    BaseSpeedLimit {
        /// The axis (`base_x`, `base_y` or `base_theta`, base frame).
        axis: String,
    },
    /// The arm would cross a singularity and change IK class.
    Singularity {
        /// Which one (none when the class names could not be told apart).
        kind: Option<Singularity>,
    },
    /// The base footprint does not fit beside the wall (clearance, a ring that cannot follow
    /// the contour).
    BaseDoesNotFit,
    /// The hose would wind around the specimen beyond its limit.
    HoseWinding,
    /// The pump (`--hose-anchor`) stands inside or on a wall, or where the base drives.
    PumpPlacement,
    /// The floor tilts too much under the base (`--floor`).
    FloorTilt,
    /// Something other than feasibility (a bad option, the drawing, an output file).
    Input,
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cause::OutOfReach => f.write_str("out of reach"),
            Cause::JointLimit { joint } => write!(f, "joint limit ({joint})"),
            Cause::JointSpeedLimit { joint } => write!(f, "joint speed limit ({joint})"),
            Cause::BaseSpeedLimit { axis } => write!(f, "base speed limit ({axis})"),
            Cause::Collision { bodies } => write!(f, "collision ({bodies})"),
            Cause::JointAccelerationLimit { joint } => {
                write!(f, "joint acceleration limit ({joint})")
            }
            Cause::BaseAccelerationLimit { axis } => write!(f, "base acceleration limit ({axis})"),
            Cause::Singularity { kind: Some(k) } => write!(
                f,
                "{} singularity",
                match k {
                    Singularity::Wrist => "wrist",
                    Singularity::Elbow => "elbow",
                    Singularity::Shoulder => "shoulder",
                }
            ),
            Cause::Singularity { kind: None } => f.write_str("singularity"),
            Cause::BaseDoesNotFit => f.write_str("base does not fit"),
            Cause::HoseWinding => f.write_str("hose winding"),
            Cause::PumpPlacement => f.write_str("pump placement (--hose-anchor)"),
            Cause::FloorTilt => f.write_str("floor too steep"),
            Cause::Input => f.write_str("input"),
        }
    }
}

/// The place where the base would have to pass between two walls closer than it needs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NarrowGap {
    /// Width of the gap between the walls' centrelines, m.
    pub width: f64,
    /// The width the base needs: footprint width, bead width and twice the clearance, m.
    pub needed: f64,
    /// Distance along the contour of the wall point the gap is measured from, m.
    pub along: f64,
    /// That wall point, world x/y, m.
    pub from: [f64; 2],
    /// The facing wall point, world x/y, m.
    pub to: [f64; 2],
}

impl NarrowGap {
    /// Decimals that show the width and the need apart.
    fn digits(&self) -> usize {
        apart(self.width, &[self.needed], 3)
    }
}

impl fmt::Display for NarrowGap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "a gap {:.d$} m wide between ({:.3}, {:.3}) and ({:.3}, {:.3}) m, {:.3} m along the \
             contour, where the base needs {:.d$} m",
            self.width,
            self.from[0],
            self.from[1],
            self.to[0],
            self.to[1],
            self.along,
            self.needed,
            d = self.digits()
        )
    }
}

/// A failed plan, explained.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Diagnosis {
    /// The cause.
    #[serde(flatten)]
    pub cause: Cause,
    /// Where, when the planner got that far.
    pub at: Option<Location>,
    /// The planner's message.
    pub message: String,
    /// The narrowest gap on the base's side, when it is narrower than the base.
    pub narrow: Option<NarrowGap>,
    /// What would work, when a search found it.
    pub hints: Vec<String>,
}

impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}\n  cause: {}", self.message, self.cause)?;
        if let Some(n) = &self.narrow {
            write!(f, "\n  narrow place: {n}")?;
        }
        for h in &self.hints {
            write!(f, "\n  hint: {h}")?;
        }
        Ok(())
    }
}

/// The cause of a plan error, and its place if it has one.
pub fn cause_of(e: &PlanError) -> (Cause, Option<Location>) {
    match e {
        PlanError::Violation(v) => {
            let joint = || v.at.joint.clone().unwrap_or_else(|| "?".into());
            let cause = match &v.breach {
                Breach::JointPosition { .. } => Cause::JointLimit { joint: joint() },
                Breach::JointVelocity { .. } => Cause::JointSpeedLimit { joint: joint() },
                Breach::BaseVelocity { .. } => Cause::BaseSpeedLimit { axis: joint() },
                Breach::JointAcceleration { .. } => {
                    Cause::JointAccelerationLimit { joint: joint() }
                }
                Breach::Collision(c) => Cause::Collision {
                    bodies: format!("{}: {} and {}", c.class, c.bodies[0], c.bodies[1]),
                },
                Breach::BaseAcceleration { .. } => Cause::BaseAccelerationLimit { axis: joint() },
                Breach::IkClass { from, to } => Cause::Singularity {
                    kind: crossed(from, to),
                },
                Breach::Tracking { .. } | Breach::Tilt { .. } => Cause::OutOfReach,
                Breach::BaseClearance { .. } => Cause::BaseDoesNotFit,
            };
            (cause, Some(v.at.clone()))
        }
        PlanError::Start { at, .. } => (Cause::OutOfReach, Some((**at).clone())),
        PlanError::BasePath(BasePathError::NoReach { .. }) => (Cause::OutOfReach, None),
        PlanError::BasePath(_) => (Cause::BaseDoesNotFit, None),
        PlanError::Hose(
            HoseError::AnchorInside { .. }
            | HoseError::AnchorOnWall { .. }
            | HoseError::BaseOverAnchor { .. },
        ) => (Cause::PumpPlacement, None),
        PlanError::Hose(_) => (Cause::HoseWinding, None),
        PlanError::Floor(crate::floor::FloorError::TooSteep { .. }) => (Cause::FloorTilt, None),
        PlanError::Floor(_) => (Cause::Input, None),
        PlanError::InvalidOption(_)
        | PlanError::Empty(_)
        | PlanError::NothingLeft(_)
        | PlanError::ThinLayer { .. }
        | PlanError::Conditioning { .. }
        | PlanError::Output(_) => (Cause::Input, None),
    }
}

/// The singularity between two classes: the first of wrist, elbow and shoulder that differs.
fn crossed(from: &IkClass, to: &IkClass) -> Option<Singularity> {
    if from.wrist != to.wrist {
        Some(Singularity::Wrist)
    } else if from.elbow != to.elbow {
        Some(Singularity::Elbow)
    } else if from.shoulder != to.shoulder {
        Some(Singularity::Shoulder)
    } else {
        None
    }
}

/// The highest nozzle speed below `opts.speed` that plans, to within 1/128 of it, rounded down
/// to 0.1 mm/s and checked at the requested rate; `None` when even the lowest tried fails, or
/// when `budget` ran out before a speed was confirmed at that rate (then `budget.ran_out()`).
/// A budget that runs out during the confirmation leaves the highest speed confirmed so far.
pub fn max_feasible_speed(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    budget: &mut Budget,
) -> Option<f64> {
    let at = |speed: f64, rate: f64| PlanOptions {
        speed,
        rate,
        ..opts.clone()
    };
    let search_rate = opts.rate.min(SEARCH_RATE);
    let lowest = opts.speed / 2f64.powi(SPEED_STEPS as i32);
    let (mut lo, mut hi) = (lowest, opts.speed);
    for _ in 0..SPEED_STEPS {
        let mid = 0.5 * (lo + hi);
        if budget
            .feasible(specimen, robot, &at(mid, search_rate))?
            .is_ok()
        {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // The lowest speed is the dearest plan by far (the print takes longest): tried only if
    // nothing above it planned.
    if lo == lowest
        && budget
            .feasible(specimen, robot, &at(lo, search_rate))?
            .is_err()
    {
        return None;
    }
    // The search ran coarse: confirm at the real rate, below the coarse result, first stepping
    // down by twice as much each time to find a speed that plans.
    let mut top = lo;
    let mut down = lowest;
    let pass = loop {
        let v = on_grid(lo - down);
        if v <= 0.0 {
            break 0.0;
        }
        if budget.feasible(specimen, robot, &at(v, opts.rate))?.is_ok() {
            break v;
        }
        top = v;
        down *= 2.0;
    };
    let (speed, _) = confirm(specimen, robot, opts, pass, (top, top < lo), budget);
    (speed > 0.0).then_some(speed)
}

/// `v` rounded down to 0.1 mm/s: the speeds the searches print are the speeds they checked.
fn on_grid(v: f64) -> f64 {
    (v * 1e4).floor() / 1e4
}

/// The highest speed found that plans at the plan's own rate, by bisection on the
/// [`on_grid`] speeds between `pass`, known to plan at that rate (or 0), and `top.0`, the
/// result of a search at a coarse rate, or a speed known to fail at the plan's rate if
/// `top.1`; and the failure of the lowest speed that failed. The coarse runs can be kind (a
/// peak falls between their samples), hence the check. Where feasibility is not monotone in
/// the speed, this finds a speed that plans with a failing one just above it, not
/// necessarily the highest that plans.
fn confirm(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    pass: f64,
    (top, failed): (f64, bool),
    budget: &mut Budget,
) -> (f64, Option<PlanError>) {
    let at = |speed: f64| PlanOptions {
        speed,
        ..opts.clone()
    };
    let (mut pass, mut top) = (pass, on_grid(top));
    let mut failure = None;
    if top > pass && !failed {
        match budget.feasible(specimen, robot, &at(top)) {
            Some(Ok(_)) => return (top, None),
            Some(Err(e)) => failure = Some(e),
            None => return (pass, failure),
        }
    }
    loop {
        let mid = on_grid(0.5 * (pass + top));
        if mid <= pass || mid >= top {
            return (pass, failure);
        }
        match budget.feasible(specimen, robot, &at(mid)) {
            Some(Ok(_)) => pass = mid,
            Some(Err(e)) => {
                top = mid;
                failure = Some(e);
            }
            None => return (pass, failure),
        }
    }
}

/// A base offset that plans, when the failing plan had one given: the one the planner picks
/// from the arm's reach. `None` if the offset was not given or the planner's own fails too.
pub fn working_offset(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    budget: &mut Budget,
) -> Option<f64> {
    opts.base_offset?;
    let auto = PlanOptions {
        base_offset: None,
        ..opts.clone()
    };
    budget.pay(specimen, &auto).then_some(())?;
    plan(specimen, robot, &auto, &mut ())
        .ok()
        .map(|s| s.base.offset)
}

/// Nozzle travel between samples below which a tracking error is not the rate's, m: the IK
/// takes one step a sample, so its error grows with that step, and at the robot file's rate
/// (100 Hz at 0.1 m/s: 1 mm) it tracks to a fraction of the tolerance.
const TRACKING_STEP: f64 = 2e-3;

/// Most doublings of the rate [`working_rate`] tries.
const RATE_DOUBLINGS: usize = 5;

/// A sample rate that plans, when the plan failed to track its nozzle path at a rate so low
/// that the nozzle moves more than `TRACKING_STEP` (2 mm) between samples: the first of the rate
/// doubled, and doubled again (at most `RATE_DOUBLINGS` (5) times, and no further than that
/// step), that plans. `None` otherwise.
pub fn working_rate(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    budget: &mut Budget,
) -> Option<f64> {
    let mut rate = opts.rate;
    for _ in 0..RATE_DOUBLINGS {
        if opts.speed / rate <= TRACKING_STEP {
            return None;
        }
        rate *= 2.0;
        let faster = PlanOptions {
            rate,
            ..opts.clone()
        };
        budget.pay(specimen, &faster).then_some(())?;
        if plan(specimen, robot, &faster, &mut ()).is_ok() {
            return Some(rate);
        }
    }
    None
}

/// The narrowest gap, on the side the base drives, between two parts of `contour`, when it is
/// narrower than the base needs (footprint width + bead width + twice the clearance).
///
/// From points spaced along the contour, a ray goes out along the normal on the base's side
/// (outside a closed contour; either side of an open one, which may be printed from either
/// end) to the first other wall it meets; the shortest such ray is the gap.
pub fn narrowest_gap(contour: &Contour, robot: &Robot) -> Option<NarrowGap> {
    let needed = robot.base.width + robot.process.bead_width + 2.0 * robot.planning.base_clearance;
    let mut c = contour.clone();
    if c.closed && !c.is_ccw() {
        c.points.reverse();
    }
    let mut pts = c.points.clone();
    if c.closed {
        pts.push(pts[0]);
    }
    let segs: Vec<(Point2<f64>, Point2<f64>)> = pts.windows(2).map(|w| (w[0], w[1])).collect();
    let length: f64 = segs.iter().map(|(a, b)| (b - a).norm()).sum();
    if segs.is_empty() || length <= 0.0 {
        return None;
    }
    let spacing = GAP_SPACING.max(length / GAP_PROBES as f64);
    let sides: &[f64] = if c.closed { &[1.0] } else { &[1.0, -1.0] };
    let mut best: Option<NarrowGap> = None;
    let mut along0 = 0.0;
    for (k, (a, b)) in segs.iter().enumerate() {
        let d = b - a;
        let len = d.norm();
        if len <= 0.0 {
            continue;
        }
        let t = d / len;
        // Right of the direction of travel: outside a counter-clockwise loop.
        let right = Vector2::new(t.y, -t.x);
        let probes = (len / spacing).ceil() as usize;
        for p in 0..probes {
            let f = (p as f64 + 0.5) / probes as f64;
            let origin = a + d * f;
            for &side in sides {
                let dir = right * side;
                let hit = segs
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != k)
                    .filter_map(|(_, (c0, c1))| ray_segment(&origin, &dir, c0, c1))
                    .fold(f64::INFINITY, f64::min);
                if hit < needed && best.as_ref().is_none_or(|g| hit < g.width) {
                    let to = origin + dir * hit;
                    best = Some(NarrowGap {
                        width: hit,
                        needed,
                        along: along0 + f * len,
                        from: [origin.x, origin.y],
                        to: [to.x, to.y],
                    });
                }
            }
        }
        along0 += len;
    }
    best
}

/// Distance along the ray `o + s·dir` (s > 0, `dir` unit) to segment `a–b`, if it meets it.
fn ray_segment(
    o: &Point2<f64>,
    dir: &Vector2<f64>,
    a: &Point2<f64>,
    b: &Point2<f64>,
) -> Option<f64> {
    let e = b - a;
    let denom = dir.x * e.y - dir.y * e.x;
    if denom.abs() < 1e-12 {
        return None;
    }
    let w = a - o;
    let s = (w.x * e.y - w.y * e.x) / denom;
    let u = (w.x * dir.y - w.y * dir.x) / denom;
    (s > 1e-9 && (0.0..=1.0).contains(&u)).then_some(s)
}

/// Explains `refusal`, the failure of planning `specimen` with `opts`, and searches for hints.
///
/// The searches re-plan (dry runs only), so this costs several plans: call it once per
/// failure, not in a loop. Where a last resort's failure is reported, the speed and rate
/// searches re-plan on it alone: the strategies before it did not get into the print, and
/// a plan it passes passes with them tried first.
pub fn diagnose(
    refusal: &Refusal,
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
) -> Diagnosis {
    let error = &refusal.error;
    let (cause, at) = cause_of(error);
    let replan = match refusal.last_resort() {
        Some(name) => PlanOptions {
            base_path: BasePathChoice::only(name),
            ..opts.clone()
        },
        None => opts.clone(),
    };
    let mut hints = Vec::new();
    let footprint = specimen.footprint();
    let contour = match footprint.as_slice() {
        [c] => Some(c),
        _ => None,
    };
    let narrow = match (&cause, contour) {
        (
            Cause::BaseDoesNotFit
            | Cause::OutOfReach
            | Cause::JointLimit { .. }
            | Cause::Collision { .. },
            Some(c),
        ) => narrowest_gap(c, robot),
        _ => None,
    };
    if let Some(n) = &narrow {
        hints.push(format!(
            "widen the gap at ({:.3}, {:.3}) m to at least {:.d$} m, or print that part \
             separately",
            0.5 * (n.from[0] + n.to[0]),
            0.5 * (n.from[1] + n.to[1]),
            n.needed,
            d = n.digits()
        ));
    }
    let mut budget = Budget::new();
    match &cause {
        Cause::JointSpeedLimit { .. }
        | Cause::BaseSpeedLimit { .. }
        | Cause::JointAccelerationLimit { .. }
        | Cause::BaseAccelerationLimit { .. } => {
            match max_feasible_speed(specimen, robot, &replan, &mut budget) {
                Some(v) => hints.push(format!(
                    "the highest nozzle speed that plans is about {v:.4} m/s (--speed {v:.4})"
                )),
                None if budget.ran_out() => {}
                None => hints.push(format!(
                    "no nozzle speed down to {:.4} m/s plans",
                    opts.speed / 2f64.powi(SPEED_STEPS as i32)
                )),
            }
        }
        Cause::BaseDoesNotFit
        | Cause::Collision { .. }
        | Cause::OutOfReach
        | Cause::JointLimit { .. }
        | Cause::Singularity { .. } => {
            let tracking = matches!(error, PlanError::Violation(v)
                if matches!(v.breach, Breach::Tracking { .. } | Breach::Tilt { .. }));
            if tracking && let Some(r) = working_rate(specimen, robot, &replan, &mut budget) {
                hints.push(format!(
                    "at --rate {r} it plans: the IK takes one step a sample, and at {} Hz the \
                     nozzle moves {:.1} mm a step, too far to track within the tolerance",
                    opts.rate,
                    opts.speed / opts.rate * 1e3
                ));
            }
            if let Some(d) = working_offset(specimen, robot, opts, &mut budget) {
                hints.push(format!(
                    "base offset {d:.3} m plans (--base-offset {d:.3}, or leave it out to let \
                     the planner choose)"
                ));
            }
        }
        Cause::HoseWinding | Cause::PumpPlacement | Cause::FloorTilt | Cause::Input => {}
    }
    // A given base offset is the ring's: with one, `auto` tries the ring alone.
    let narrowed = opts.base_path.given_offset(opts.base_offset) != opts.base_path;
    if narrowed && !matches!(cause, Cause::Input) {
        let free = PlanOptions {
            base_offset: None,
            ..opts.clone()
        };
        if let Some(Ok(_)) = budget.feasible(specimen, robot, &free) {
            hints.push(
                "without --base-offset it plans: a given offset is the ring's, and the searched \
                 path and the base standing still are tried only without one"
                    .to_string(),
            );
        }
    }
    if budget.ran_out() {
        hints.push(format!(
            "the hint search ran out of its budget ({:.0e} samples of dry runs, each charged \
             the whole print at its speed and rate) and stopped: a hint may be missing or \
             short of the best",
            BUDGET_SAMPLES
        ));
    }
    Diagnosis {
        cause,
        at,
        message: error.to_string(),
        narrow,
        hints,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_just_narrower_than_the_base_prints_apart_from_its_need() {
        let gap = NarrowGap {
            width: 1.2496,
            needed: 1.25,
            along: 2.0,
            from: [0.0, 0.0],
            to: [1.2496, 0.0],
        };
        assert_eq!(
            gap.to_string(),
            "a gap 1.2496 m wide between (0.000, 0.000) and (1.250, 0.000) m, 2.000 m along \
             the contour, where the base needs 1.2500 m"
        );
    }

    fn violation(breach: Breach, joint: Option<&str>) -> PlanError {
        PlanError::Violation(Box::new(crate::types::Violation {
            breach,
            at: Location {
                t: 1.5,
                sample: 150,
                layer: 2,
                along: 0.7,
                x: 1.0,
                y: -0.5,
                joint: joint.map(String::from),
                during: None,
            },
        }))
    }

    #[test]
    fn every_check_maps_to_a_cause_with_its_place() {
        let (value, limit) = (2.0, 1.0);
        let cases = [
            (
                Breach::JointPosition {
                    value,
                    lower: -limit,
                    upper: limit,
                },
                Some("joint_2"),
                "joint limit (joint_2)",
            ),
            (
                Breach::JointVelocity { value, limit },
                Some("joint_4"),
                "joint speed limit (joint_4)",
            ),
            (
                Breach::BaseVelocity {
                    axis: 2,
                    value,
                    limit,
                },
                Some("base_theta"),
                "base speed limit (base_theta)",
            ),
            (
                Breach::Tracking {
                    error: value,
                    limit,
                },
                None,
                "out of reach",
            ),
            (
                Breach::BaseClearance {
                    gap: 0.0,
                    minimum: 0.03,
                    wall: [0.0; 2],
                    base: [0.0; 2],
                },
                None,
                "base does not fit",
            ),
        ];
        for (breach, joint, text) in cases {
            let (cause, at) = cause_of(&violation(breach, joint));
            assert_eq!(cause.to_string(), text);
            assert_eq!(at.unwrap().layer, 2);
        }
        // A class change names the singularity crossed: the part of the class that changed.
        let class = IkClass::ALL[0];
        for (to, name) in [
            (
                IkClass {
                    wrist: IkClass::ALL[1].wrist,
                    ..class
                },
                "wrist",
            ),
            (
                IkClass {
                    elbow: IkClass::ALL[2].elbow,
                    ..class
                },
                "elbow",
            ),
            (
                IkClass {
                    shoulder: IkClass::ALL[4].shoulder,
                    ..class
                },
                "shoulder",
            ),
        ] {
            assert_ne!(to, class, "{name}");
            let e = violation(Breach::IkClass { from: class, to }, None);
            assert_eq!(cause_of(&e).0.to_string(), format!("{name} singularity"));
        }
        // A collision names its class and both bodies.
        let e = violation(
            Breach::Collision(Box::new(crate::types::CollisionBreach {
                class: crate::robot::ClearanceClass::SelfCollision,
                bodies: ["J4".into(), "nozzle".into()],
                distance: 0.001,
                minimum: 0.002,
                point: [0.0; 3],
                between: None,
                uncertified: false,
            })),
            None,
        );
        assert_eq!(
            cause_of(&e).0.to_string(),
            "collision (self: J4 and nozzle)"
        );
    }

    #[test]
    fn the_narrowest_gap_is_the_notch_and_a_plain_wall_has_none() {
        let robot = Robot::builtin().unwrap();
        let rect = Contour {
            points: [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)]
                .map(|(x, y)| Point2::new(x, y))
                .to_vec(),
            closed: true,
        };
        assert_eq!(narrowest_gap(&rect, &robot), None);
        // A 0.3 m notch, 0.4 m deep, in the top edge (drawn clockwise: the reader's order
        // does not matter).
        let notch = Contour {
            points: [
                (0.0, 0.0),
                (0.0, 1.0),
                (0.85, 1.0),
                (0.85, 0.6),
                (1.15, 0.6),
                (1.15, 1.0),
                (2.0, 1.0),
                (2.0, 0.0),
            ]
            .map(|(x, y)| Point2::new(x, y))
            .to_vec(),
            closed: true,
        };
        let g = narrowest_gap(&notch, &robot).unwrap();
        assert!((g.width - 0.3).abs() < 1e-9, "{g}");
        let mid_x = 0.5 * (g.from[0] + g.to[0]);
        assert!(
            (mid_x - 1.0).abs() < 1e-9 && g.from[1] > 0.6 && g.from[1] < 1.0,
            "{g}"
        );
    }

    #[test]
    fn ray_meets_segment() {
        let o = Point2::new(0.0, 0.0);
        let dir = Vector2::new(1.0, 0.0);
        let hit = ray_segment(&o, &dir, &Point2::new(2.0, -1.0), &Point2::new(2.0, 1.0));
        assert_eq!(hit, Some(2.0));
        assert_eq!(
            ray_segment(&o, &dir, &Point2::new(-2.0, -1.0), &Point2::new(-2.0, 1.0)),
            None
        );
    }
}
