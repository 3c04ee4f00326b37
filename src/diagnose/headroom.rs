//! The highest feasible nozzle speed above a plan's: predicted from the plan's margins,
//! confirmed by full plans at the plan's own rate.
//!
//! Along a fixed path retimed faster, velocities scale with the nozzle speed and
//! accelerations with its square, so the worst margins of a plan say roughly where its first
//! velocity or acceleration limit would be reached. Roughly: the leads grow with the speed,
//! the joint moves from and to park and the travel moves are timed by their own limits, and
//! the other checks (reach, collisions, IK class) do not scale at all. So the prediction only
//! says where to plan next; the answer is always a speed that planned, with one that failed
//! just above it.

use serde::Serialize;

use super::{Budget, cause_of, on_grid};
use crate::plan::PlanError;
use crate::robot::Robot;
use crate::types::{Breach, Extreme, Location, Margins, PlanOptions, Specimen};

/// How much faster a feasible plan could print.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpeedHeadroom {
    /// The highest nozzle speed found that meets every limit, m/s (checked at the plan's rate).
    pub speed: f64,
    /// The limit that binds just above it, if the search found one below [`MAX_SPEED`].
    pub binding: Option<String>,
    /// Where that limit binds.
    pub at: Option<Location>,
    /// The search stopped at its budget ([`Budget`]) before it reached its resolution: the
    /// speed is one that planned, the highest may be above it. Left out of the report when
    /// false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub budget_ran_out: bool,
}

/// The fastest nozzle speed the speed search tries, m/s.
pub const MAX_SPEED: f64 = 2.0;

/// The search's resolution: it stops when a failing speed lies within this fraction of the
/// passing one above it (or 0.1 mm/s, the grid of the speeds it tries, if that is more).
const RESOLUTION: f64 = 1.0 / 128.0;

/// The grid of the speeds tried, m/s (see [`on_grid`]).
const GRID: f64 = 1e-4;

/// The highest nozzle speed above the feasible `opts.speed` at which the plan still meets
/// every limit, and which limit binds above it; `margins` are those of the plan at
/// `opts.speed`.
///
/// Every speed tried is a full dry run at `opts.rate`, within the searches' [`Budget`]: when
/// that runs out, the search stops at the highest speed that planned and says so. Each is aimed at the speed predicted
/// from the last result: from a pass, where its margins would reach a limit (a lower
/// estimate, since some of what they measure does not speed up); from a failure, where its
/// violation would just meet the limit (an upper estimate: the first violation need not be
/// the worst). A prediction within the resolution of a passing speed tries one step above it,
/// and of a failing speed one step below, so a good prediction costs two plans. Passes without
/// a failure above them step up at least twice as far each time; once a failure brackets the
/// answer, a bracket that did not halve over two plans is bisected. The search ends with a
/// failing speed within the resolution above a passing one: the passing one is reported, with
/// the failure's cause and place. Where feasibility is not monotone in the speed, this finds a
/// speed that plans with a failing one just above it, not necessarily the highest that plans.
pub fn speed_headroom(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    margins: &Margins,
) -> SpeedHeadroom {
    let mut budget = Budget::new();
    let target = predicted_from_margins(opts.speed, margins);
    let (pass, fail) = search(opts, target, &mut |o| budget.feasible(specimen, robot, o));
    headroom(pass, fail, &budget)
}

/// What the search takes from the margins of the plan at `speed`, when it starts towards
/// `target`: the first speed it tries and whether that is a rise. Two searches from the same
/// options with the same opening try the same speeds and find the same answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Opening(f64, bool);

impl Opening {
    pub(super) fn new(speed: f64, margins: &Margins) -> Opening {
        let (v, rising) = rise_to(speed, step(speed), predicted_from_margins(speed, margins));
        Opening(v, rising)
    }
}

/// The speed search of [`speed_headroom`] from `opts.speed` (feasible) towards `target`,
/// planning through `try_plan` (`None`: no more plans, the search stops where it is): the
/// highest speed that passed and the failure just above it, if any.
pub(super) fn search(
    opts: &PlanOptions,
    target: f64,
    try_plan: &mut dyn FnMut(&PlanOptions) -> Option<Result<Margins, PlanError>>,
) -> (f64, Option<(f64, PlanError)>) {
    let at = |speed: f64| PlanOptions {
        speed,
        ..opts.clone()
    };
    let mut pass = opts.speed;
    let mut target = target;
    let mut fail: Option<(f64, PlanError)> = None;
    // The least step up from a pass while nothing above it has failed.
    let mut rise = step(pass);
    // The bracket's width after each plan since a failure bracketed the answer.
    let mut widths: Vec<f64> = Vec::new();
    loop {
        let step = step(pass);
        let mut rising = false;
        let v = match &fail {
            None if pass >= MAX_SPEED => break,
            None => {
                let (v, r) = rise_to(pass, rise, target);
                rising = r;
                v
            }
            Some((top, _)) if top - pass <= step => break,
            Some((top, _)) => {
                let stalled = matches!(widths.as_slice(), [.., before, now] if *now > 0.5 * before);
                let v = if stalled || top - pass < 2.0 * step {
                    0.5 * (pass + top)
                } else {
                    target.clamp(pass + step, top - step)
                };
                on_grid(v)
            }
        };
        let top = fail.as_ref().map_or(f64::INFINITY, |(t, _)| *t);
        if v <= pass || v >= top {
            break;
        }
        let Some(result) = try_plan(&at(v)) else {
            break;
        };
        match result {
            Ok(m) => {
                target = predicted_from_margins(v, &m);
                if rising {
                    rise *= 2.0;
                }
                pass = v;
            }
            Err(e) => {
                target = predicted_from_failure(v, &e).unwrap_or(0.5 * (pass + v));
                fail = Some((v, e));
            }
        }
        if let Some((top, _)) = &fail {
            widths.push(top - pass);
        }
    }
    (pass, fail)
}

/// The next speed to try above `pass` with nothing failed yet: towards `target`, at least
/// `rise` up; and whether it is that least rise.
fn rise_to(pass: f64, rise: f64, target: f64) -> (f64, bool) {
    let v = on_grid(target.max(pass + rise).min(MAX_SPEED));
    (v, target < pass + rise)
}

/// The report of a search that ended at `pass`, with `fail` above it, within `budget`.
pub(super) fn headroom(
    pass: f64,
    fail: Option<(f64, PlanError)>,
    budget: &Budget,
) -> SpeedHeadroom {
    let (binding, at) = match &fail {
        Some((_, e)) => {
            let (cause, place) = cause_of(e);
            (Some(cause.to_string()), place)
        }
        None => (None, None),
    };
    SpeedHeadroom {
        speed: pass,
        binding,
        at,
        budget_ran_out: budget.ran_out(),
    }
}

/// The search's resolution at a passing `speed`, m/s.
fn step(speed: f64) -> f64 {
    (speed * RESOLUTION).max(GRID)
}

/// The speed at which a plan at `speed` with worst `margins` would reach its first velocity
/// or acceleration limit if velocities scaled with the speed and accelerations with its
/// square; [`MAX_SPEED`] if no such margin was measured. (Fitting the growth of each margin
/// between two plans instead overshoots where the first plan's peak does not scale.)
pub(super) fn predicted_from_margins(speed: f64, margins: &Margins) -> f64 {
    let scaled = |e: &Option<Extreme>, power: f64| match e {
        Some(e) if e.value > 0.0 => speed / e.value.powf(1.0 / power),
        _ => f64::INFINITY,
    };
    [
        scaled(&margins.joint_velocity_fraction, 1.0),
        scaled(&margins.base_velocity_fraction, 1.0),
        scaled(&margins.joint_acceleration_fraction, 2.0),
        scaled(&margins.base_acceleration_fraction, 2.0),
    ]
    .into_iter()
    .fold(MAX_SPEED, f64::min)
}

/// The speed at which the violation that failed a plan at `speed` would just meet its limit,
/// under the same scaling; `None` for a check that does not scale with the speed.
fn predicted_from_failure(speed: f64, e: &PlanError) -> Option<f64> {
    let PlanError::Violation(v) = e else {
        return None;
    };
    let (value, limit, power) = match v.breach {
        Breach::JointVelocity { value, limit } | Breach::BaseVelocity { value, limit, .. } => {
            (value, limit, 1.0)
        }
        Breach::JointAcceleration { value, limit }
        | Breach::BaseAcceleration { value, limit, .. } => (value, limit, 2.0),
        _ => return None,
    };
    let ratio = limit.abs() / value.abs();
    (ratio.is_finite() && ratio > 0.0).then(|| speed * ratio.powf(1.0 / power))
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::plan::feasible;
    use crate::types::Violation;

    fn place() -> Location {
        Location {
            t: 1.0,
            sample: 100,
            layer: 0,
            along: 0.1,
            x: 0.0,
            y: 0.0,
            joint: None,
            during: None,
        }
    }

    /// The two-wall example of `layers` on the built-in robot, planned at 50 Hz.
    pub(in crate::diagnose) fn two_wall(layers: u32) -> (Specimen, Robot, PlanOptions) {
        let robot = Robot::builtin().unwrap();
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/two-wall.svg");
        let specimen =
            Specimen::from(crate::io::specimen::read_svg_file(std::path::Path::new(path)).unwrap());
        let opts = PlanOptions {
            rate: 50.0,
            ..PlanOptions::defaults(&robot, layers)
        };
        (specimen, robot, opts)
    }

    fn extreme(value: f64) -> Option<Extreme> {
        Some(Extreme { value, at: place() })
    }

    #[test]
    fn margins_predict_by_the_scaling_of_a_retimed_path() {
        // At 0.1 m/s: a quarter of an acceleration limit (twice as fast reaches it) and 0.8 of
        // a velocity limit (1.25 times as fast reaches it).
        let mut m = Margins {
            joint_acceleration_fraction: extreme(0.25),
            base_velocity_fraction: extreme(0.8),
            ..Margins::default()
        };
        assert!((predicted_from_margins(0.1, &m) - 0.125).abs() < 1e-12);
        m.base_velocity_fraction = extreme(0.1);
        assert!((predicted_from_margins(0.1, &m) - 0.2).abs() < 1e-12);
        // Nothing measured, nothing that scales: as far as the search goes.
        assert_eq!(predicted_from_margins(0.1, &Margins::default()), MAX_SPEED);
    }

    #[test]
    fn a_violation_predicts_where_it_would_just_meet_its_limit() {
        let failed = |breach| {
            PlanError::Violation(Box::new(Violation {
                breach,
                at: place(),
            }))
        };
        let acc = failed(Breach::JointAcceleration {
            value: -4.0,
            limit: 1.0,
        });
        assert!((predicted_from_failure(0.2, &acc).unwrap() - 0.1).abs() < 1e-12);
        let vel = failed(Breach::BaseVelocity {
            axis: 0,
            value: 0.5,
            limit: 0.4,
        });
        assert!((predicted_from_failure(0.2, &vel).unwrap() - 0.16).abs() < 1e-12);
        let reach = failed(Breach::Tracking {
            error: 0.01,
            limit: 0.001,
        });
        assert_eq!(predicted_from_failure(0.2, &reach), None);
    }

    /// The answer is honest: a full plan at the reported speed passes at the requested rate,
    /// and one a step (the resolution) faster fails on the limit named.
    #[test]
    fn the_speed_found_plans_and_a_step_faster_fails_on_what_binds() {
        let (specimen, robot, opts) = two_wall(1);
        let margins = feasible(&specimen, &robot, &opts).unwrap();
        let h = speed_headroom(&specimen, &robot, &opts, &margins);
        assert!(h.speed > opts.speed && h.speed < MAX_SPEED, "{h:?}");
        let at = |speed| PlanOptions {
            speed,
            ..opts.clone()
        };
        assert!(feasible(&specimen, &robot, &at(h.speed)).is_ok(), "{h:?}");
        let faster = on_grid(h.speed + step(h.speed));
        let e = feasible(&specimen, &robot, &at(faster)).unwrap_err();
        assert_eq!(Some(cause_of(&e).0.to_string()), h.binding, "{e}");
    }
}
