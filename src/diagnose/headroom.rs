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
/// every limit, and which limit binds above it; `margins` are those of a plan at
/// `opts.speed` (`SearchAhead` gives its first layer's).
///
/// Every speed tried is a full dry run at `opts.rate`, within the searches' [`Budget`]: when
/// that runs out, the search stops at the highest speed that planned and says so. Each is
/// aimed from the last result: from a pass, at where its margins would reach a limit (a lower
/// estimate, since some of what they measure does not speed up); from a failure, at where its
/// violation would just meet the limit (an upper estimate: the first violation need not be
/// the worst). A passing plan runs to the end of the print, a failing one only to its
/// violation, so the search spends failures rather than passes: with nothing failed yet it
/// tries one step (the resolution) above the predicted limit, or a single step above the pass
/// when the prediction is within two steps of it; once a failure brackets the answer and its
/// prediction says the lowest speed within a step below it plans, it tries that speed, whose
/// pass ends the search. A prediction within a step of the limit thus costs one pass and one
/// or two failures, whichever side it errs on. Passes without a failure above them step up at
/// least twice as far each time; a bracket that did not halve over two plans is bisected. The
/// search ends with a failing speed within the resolution above a passing one: the passing
/// one is reported, with the failure's cause and place. Where feasibility is not monotone in
/// the speed, this finds a speed that plans with a failing one just above it, not necessarily
/// the highest that plans.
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
                // On the grid already: not rounded again. A target within half a grid step
                // of it reaches it: the grid is all the search resolves.
                let last = finishing(*top);
                if last > pass && target >= last - 0.5 * GRID {
                    last
                } else if stalled || top - pass < 2.0 * step {
                    on_grid(0.5 * (pass + top))
                } else {
                    on_grid(target.clamp(pass + step, top - step))
                }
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

/// The next speed to try above `pass` with nothing failed yet, towards the limit predicted
/// at `target`: one step above it (a failure there is cheap, and the pass below it that
/// follows ends the search), at least `rise` up; a single step up, at least `rise`, when the
/// prediction is within two steps of `pass` (a failure there ends the search). And whether
/// that is the least rise, which doubles after a pass.
fn rise_to(pass: f64, rise: f64, target: f64) -> (f64, bool) {
    let aim = target + step(target);
    let near = aim <= pass + 2.0 * step(pass);
    let v = if near {
        pass + step(pass).max(rise)
    } else {
        aim.max(pass + rise)
    };
    (on_grid(v.min(MAX_SPEED)), near || aim < pass + rise)
}

/// The lowest speed on the grid whose pass ends a search with a failure at `top`: within a
/// step of it.
fn finishing(top: f64) -> f64 {
    // Counted in grid steps and divided as `on_grid` divides, so that the speed is one of the
    // grid's, not a rounding off it.
    let at = |k: f64| k / 1e4;
    let mut k = (top / (1.0 + RESOLUTION) * 1e4)
        .ceil()
        .min((top * 1e4).round() - 1.0);
    // A gap of one grid step is within a step, whatever the rounding of the difference.
    while top - at(k) > step(at(k)) * (1.0 + 1e-9) {
        k += 1.0;
    }
    at(k)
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

    /// The search against a model of a plan that meets its acceleration limit at `limit`
    /// m/s, its margins predicting `bias · limit`: the speeds it ends at, and how many passes
    /// and failures that took.
    fn modelled(limit: f64, bias: f64) -> ((f64, f64), usize, usize) {
        let robot = Robot::builtin().unwrap();
        let opts = PlanOptions::defaults(&robot, 1);
        let predicted = bias * limit;
        let margins = |v: f64| Margins {
            joint_acceleration_fraction: extreme((v / predicted).powi(2)),
            ..Margins::default()
        };
        let (mut passes, mut failures) = (0, 0);
        let (pass, fail) = search(
            &opts,
            predicted_from_margins(opts.speed, &margins(opts.speed)),
            &mut |o| {
                Some(if o.speed <= limit {
                    passes += 1;
                    Ok(margins(o.speed))
                } else {
                    failures += 1;
                    Err(PlanError::Violation(Box::new(Violation {
                        breach: Breach::JointAcceleration {
                            value: 20.0 * (o.speed / limit).powi(2),
                            limit: 20.0,
                        },
                        at: place(),
                    })))
                })
            },
        );
        let top = fail.map(|(v, _)| v).unwrap_or(f64::NAN);
        ((pass, top), passes, failures)
    }

    /// A passing plan runs the whole print and a failing one stops at its violation: a
    /// prediction within a step of the limit, on either side, costs one pass; and the answer
    /// plans, with a failure within a step above it.
    #[test]
    fn a_good_prediction_costs_one_pass() {
        for (limit, bias) in [
            (0.1215, 1.0),
            (0.12405, 0.993),
            (0.12405, 1.004),
            (0.2, 1.0),
        ] {
            let ((pass, top), passes, failures) = modelled(limit, bias);
            let case = format!("limit {limit}, bias {bias}: {pass} .. {top}, {passes} passes");
            assert!(
                pass <= limit && top > limit && top - pass <= step(pass),
                "{case}"
            );
            assert_eq!(passes, 1, "{case}");
            assert!((1..=2).contains(&failures), "{case}");
        }
        // A poor prediction costs more plans, for an answer as good.
        for bias in [0.8, 1.3] {
            let ((pass, top), _, _) = modelled(0.1523, bias);
            assert!(
                pass <= 0.1523 && top > 0.1523 && top - pass <= step(pass),
                "{bias}"
            );
        }
    }

    #[test]
    fn the_finishing_speed_is_the_lowest_on_the_grid_within_a_step() {
        for top in [0.1224, 0.1246, 0.0051, 1.9999, 0.0129] {
            let v = finishing(top);
            assert!(top - v <= step(v) * (1.0 + 1e-9) && v < top, "{top}: {v}");
            let below = v - GRID;
            assert!(top - below > step(below), "{top}: {v}");
            assert_eq!(v, on_grid(v + 0.5 * GRID), "{top}: {v} is on the grid");
        }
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

    /// The memo of the dry runs changes their cost, not their answers: over a searched base
    /// path (an S wall too tight for the ring) the search tries the same speeds and finds the
    /// same as with every dry run planned afresh.
    #[test]
    fn the_speed_search_finds_the_same_with_the_memo_as_without() {
        let robot = Robot::builtin().unwrap();
        let drawing = crate::types::Drawing {
            contours: vec![crate::types::Contour {
                points: crate::s_wall(100),
                closed: false,
            }],
            warnings: Vec::new(),
        };
        let specimen = Specimen::from(drawing);
        let opts = PlanOptions {
            rate: 20.0,
            base_path: crate::types::BasePathChoice::Search,
            ..PlanOptions::defaults(&robot, 1)
        };
        let margins = feasible(&specimen, &robot, &opts).unwrap();
        let target = predicted_from_margins(opts.speed, &margins);
        let mut tried = (Vec::new(), Vec::new());
        let fresh = search(&opts, target, &mut |o| {
            tried.0.push(o.speed);
            Some(feasible(&specimen, &robot, o))
        });
        let memo = crate::pipeline::base_path::BaseMemo::default();
        let kept = search(&opts, target, &mut |o| {
            tried.1.push(o.speed);
            Some(crate::plan::feasible_in(&specimen, &robot, o, &memo))
        });
        assert_eq!(tried.0, tried.1);
        assert!(tried.0.len() >= 2, "{tried:?}");
        assert_eq!(fresh.0, kept.0);
        let failure = |f: &Option<(f64, PlanError)>| f.as_ref().map(|(v, e)| (*v, e.to_string()));
        assert_eq!(failure(&fresh.1), failure(&kept.1));
        assert!(format!("{memo:?}").contains("kept: true"));
    }
}
