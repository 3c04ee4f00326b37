//! The base standing still: a specimen the arm reaches whole from one place is printed with
//! the base parked beside it, the arm alone moving, as on a fixed printer; contours no one
//! place serves, each from a place of its own, the base driving between them with the flow
//! off.
//!
//! It is the last strategy: the driver turns to it only when neither the ring nor the searched
//! path planned. That is a column too small to drive around: the ring turns the base a whole
//! turn a lap, and around a 12 cm column the base's yaw acceleration passes its limit at
//! 0.1 m/s. Its failure replaces another strategy's only where it got into the print and
//! the other's did not start it (see [`crate::plan`]): a cluster of small columns the ring
//! cannot start is refused on the limit the standing base met, and its hints re-plan on it.
//!
//! The stances tried stand as the ring would at the print's first point: the nozzle path on
//! the base's left, its nearest point at one of the ring's comfortable offsets, centred
//! abeam of J1 (the move from park, which tucks the nozzle beside the base's left side,
//! then swings out as it does for the ring), at the ring's heading there and turned from it
//! in steps. A stance is proposed only if the searched path's reach map (each node solved
//! when first asked for: a small specimen touches a few) reaches every point of the nozzle
//! path (every wall and its leads, at the lowest and the highest layer) and the footprint
//! keeps its clearance from every wall. A stance per contour stands so beside its contour's
//! first point; the base travels between stances as the searched path does, over the free
//! floor (`corridor::Floor`).

use std::sync::Arc;

use nalgebra::{Point2, Vector2};

use super::corridor::{FLOOR_SPAN, Floor, LazyReach, ReachMap, Walls, need};
use super::ring::offsets;
use super::{
    BaseMotion, BasePathError, BaseStrategy, BaseSummary, BaseTravel, Candidate, Setup, Trial,
};
use crate::kinematics::BasePose;
use crate::pipeline::job::Job;
use crate::pipeline::nozzle_path::footprint;
use crate::types::{Contour, points_box};

/// The headings tried are a whole turn over this apart.
const HEADINGS: usize = 16;

/// The headings tried at each offset, in steps of [`HEADINGS`] from the ring's at the print's
/// first point, in order.
const TURNS: [i32; 5] = [0, 2, -2, 4, -4];

/// Most stances for the whole print planned: each that fails costs a plan.
const MAX_STANCES: usize = 8;

/// Stances kept for each contour when each has its own; as many plans are tried, the k-th
/// of every contour's (or its last) in the k-th.
const PER_CONTOUR: usize = 3;

/// Spacing of the points the reach is measured at along the walls, m: half the reach map's
/// step, so no stretch of wall between two points is further than a step from both.
const SPACING: f64 = 0.02;

/// The base standing still beside the specimen (see the module doc).
#[derive(Clone, Copy, Debug)]
pub struct Stand;

impl BaseStrategy for Stand {
    fn name(&self) -> &'static str {
        "stand"
    }

    fn last_resort(&self) -> bool {
        true
    }

    fn search(&self, job: &Job, setup: &Setup, trial: &mut dyn Trial) -> Result<(), BasePathError> {
        let (robot, opts) = (setup.robot, setup.options);
        let walls = footprint(&job.contours, opts.corner_radius);
        let (z_low, z_high) = job.z_range();
        let (offsets, source) = offsets(job, setup)?;
        let clear = Arc::new(Walls::new(&walls, robot.base.length, robot.base.width));
        let place = Place {
            reach: LazyReach::new(robot, z_low, z_high),
            walls: Arc::clone(&clear),
            need: need(robot),
            lead: robot.arm.mount().translation.x,
            offsets,
        };
        let lead = setup.layers.lead;
        let summary = |offset: f64| BaseSummary {
            offset,
            offset_source: source,
            path_length: 0.0,
            cuts: Vec::new(),
        };
        let mut number = 0;
        // One stance for the whole print, from its first point.
        let first = job
            .layers
            .first()
            .and_then(|l| l.contours.first())
            .map_or(0, |c| c.path);
        let whole = nozzle_points(&walls, lead);
        for (d, pose) in place.stances(&whole, walls.get(first)).take(MAX_STANCES) {
            number += 1;
            let candidate = Candidate {
                number,
                job: job.clone(),
                motion: Arc::new(Still(pose)),
                summary: summary(d),
            };
            if trial.attempt(candidate).is_break() {
                return Ok(());
            }
        }
        // Else a stance per contour, the base driving between them over the free floor.
        if walls.len() > 1 {
            let each: Vec<Vec<(f64, BasePose)>> = walls
                .iter()
                .map(|w| {
                    let points = nozzle_points(std::slice::from_ref(w), lead);
                    place.stances(&points, Some(w)).take(PER_CONTOUR).collect()
                })
                .collect();
            if each.iter().all(|s| !s.is_empty()) {
                let around: Vec<Point2<f64>> =
                    walls.iter().flat_map(|w| w.points.clone()).collect();
                let floor = Arc::new(Floor::new(clear, place.need, &around, FLOOR_SPAN));
                for k in 0..PER_CONTOUR {
                    let chosen: Vec<(f64, BasePose)> =
                        each.iter().map(|s| s[k.min(s.len() - 1)]).collect();
                    number += 1;
                    let candidate = Candidate {
                        number,
                        job: job.clone(),
                        motion: Arc::new(Stances {
                            poses: chosen.iter().map(|c| c.1).collect(),
                            floor: Arc::clone(&floor),
                        }),
                        summary: summary(
                            chosen.iter().map(|c| c.0).sum::<f64>() / chosen.len() as f64,
                        ),
                    };
                    if trial.attempt(candidate).is_break() {
                        return Ok(());
                    }
                }
            }
        }
        if number == 0 {
            return Err(BasePathError::NoStance {
                why: "no place beside it (nor beside each of its contours) puts the nozzle path \
                      within the arm's reach with the base clear of the walls",
            });
        }
        Ok(())
    }
}

/// Where the nozzle prints, world m: every wall at most [`SPACING`] apart, and an open wall's
/// leads (`lead` m past each end, along its end segments).
fn nozzle_points(walls: &[Contour], lead: f64) -> Vec<Point2<f64>> {
    let mut points = Vec::new();
    for c in walls {
        let p = &c.points;
        let n = p.len();
        let segments = if c.closed { n } else { n.saturating_sub(1) };
        for i in 0..segments {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let pieces = ((b - a).norm() / SPACING).ceil().max(1.0) as usize;
            points.extend((0..pieces).map(|k| a + (b - a) * (k as f64 / pieces as f64)));
        }
        if c.closed || n == 0 {
            continue;
        }
        points.push(p[n - 1]);
        if n >= 2 {
            for (end, towards) in [(p[0], p[1]), (p[n - 1], p[n - 2])] {
                if let Some(out) = (end - towards).try_normalize(0.0) {
                    points.push(end + out * lead);
                }
            }
        }
    }
    points
}

/// The centre of the points' bounding box, if the box is no wider nor longer than `side`
/// (the reach map's).
fn centre_within(points: &[Point2<f64>], side: f64) -> Option<Point2<f64>> {
    let (lo, hi) = points_box(points)?;
    let size = hi - lo;
    (size.x <= side && size.y <= side).then(|| nalgebra::center(&lo, &hi))
}

/// What a stance is measured against.
struct Place<'a> {
    reach: LazyReach<'a>,
    walls: Arc<Walls>,
    /// The footprint's clearance from a wall's centreline, m.
    need: f64,
    /// How far J1 is ahead of the base centre, m.
    lead: f64,
    /// The lateral offsets tried, in order.
    offsets: Vec<f64>,
}

impl Place<'_> {
    /// The stances that serve `points` ([`nozzle_points`]), in the order tried: at each
    /// offset, the headings of [`TURNS`] from the ring's at the first point of `first` (the
    /// base abeam of it, the points on its left), with their offsets.
    fn stances<'p>(
        &'p self,
        points: &'p [Point2<f64>],
        first: Option<&Contour>,
    ) -> impl Iterator<Item = (f64, BasePose)> + 'p {
        let centre = centre_within(points, 2.0 * ReachMap::HALF);
        let abeam = centre.map_or(0.0, |centre| {
            let start = first.and_then(|c| c.points.first()).unwrap_or(&centre);
            let out = (start - centre)
                .try_normalize(1e-9)
                .unwrap_or(-Vector2::y());
            out.x.atan2(-out.y)
        });
        let step = std::f64::consts::TAU / HEADINGS as f64;
        // Nothing when the points are wider than the map: no stance reaches them all.
        let offsets = if centre.is_some() {
            &self.offsets[..]
        } else {
            &[]
        };
        offsets
            .iter()
            .flat_map(move |&d| TURNS.iter().map(move |&k| (d, abeam + f64::from(k) * step)))
            .filter_map(move |(d, theta)| self.at(points, d, theta))
    }

    /// The stance at heading `theta` as the ring would stand at the print's side: `points` on
    /// the base's left, the nearest `offset` from the base centre, centred abeam of J1; none
    /// if a point is out of the arm's reach or the footprint comes within its clearance of a
    /// wall.
    fn at(&self, points: &[Point2<f64>], offset: f64, theta: f64) -> Option<(f64, BasePose)> {
        let (s, c) = theta.sin_cos();
        // In the base's axes, about the world origin.
        let local = |p: &Point2<f64>| Vector2::new(c * p.x + s * p.y, -s * p.x + c * p.y);
        let (lo, hi) = points.iter().map(local).fold(
            (
                Vector2::repeat(f64::INFINITY),
                Vector2::repeat(f64::NEG_INFINITY),
            ),
            |(lo, hi), l| (lo.inf(&l), hi.sup(&l)),
        );
        // The base centre, in the same axes.
        let b = Vector2::new(0.5 * (lo.x + hi.x) - self.lead, lo.y - offset);
        let reaches = |p: &Point2<f64>| {
            let l = local(p) - b;
            self.reach.at(l.x, l.y) > 0.0
        };
        // The farthest point first: out of reach, it is the one that says so, at the cost of
        // the few nodes around it.
        let farthest = points
            .iter()
            .map(|p| (p, (local(p) - b).norm_squared()))
            .max_by(|x, y| x.1.total_cmp(&y.1));
        let reached = farthest.is_none_or(|(p, _)| reaches(p)) && points.iter().all(reaches);
        let pose = BasePose {
            x: c * b.x - s * b.y,
            y: s * b.x + c * b.y,
            theta,
        };
        let clear = self.walls.footprint_distance(&pose, self.need, self.need) >= self.need;
        (reached && clear).then_some((offset, pose))
    }
}

/// The base standing at one pose for the whole print.
#[derive(Clone, Copy, Debug)]
struct Still(BasePose);

impl BaseMotion for Still {
    fn pose(&self, _path: usize, _lap: i64, _s: f64) -> BasePose {
        self.0
    }

    fn travel(&self, _from: &BasePose, _to: &BasePose) -> Arc<dyn BaseTravel> {
        Arc::new(*self)
    }
}

/// A stance per contour (`poses[path]`), the base driving between them over the free floor.
#[derive(Debug)]
struct Stances {
    poses: Vec<BasePose>,
    floor: Arc<Floor>,
}

impl BaseMotion for Stances {
    fn pose(&self, path: usize, _lap: i64, _s: f64) -> BasePose {
        self.poses[path]
    }

    fn travel(&self, from: &BasePose, to: &BasePose) -> Arc<dyn BaseTravel> {
        if from == to {
            Arc::new(Still(*from))
        } else {
            Arc::new(self.floor.travel(from, to))
        }
    }
}

/// The base's part of a travel move: it stays; the nozzle alone moves.
impl BaseTravel for Still {
    fn pose(&self, _f: f64) -> BasePose {
        self.0
    }

    fn turns(&self) -> i64 {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use nalgebra::{Isometry2, Vector2};

    fn circle(centre: Point2<f64>, r: f64) -> Contour {
        Contour {
            points: (0..90)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 90.0;
                    centre + Vector2::new(a.cos(), a.sin()) * r
                })
                .collect(),
            closed: true,
        }
    }

    /// What stances of `walls` are measured against, and the nozzle path along them.
    fn place<'a>(robot: &'a Robot, walls: &[Contour]) -> (Place<'a>, Vec<Point2<f64>>) {
        let place = Place {
            reach: LazyReach::new(robot, 0.01, 0.1),
            walls: Arc::new(Walls::new(walls, robot.base.length, robot.base.width)),
            need: need(robot),
            lead: robot.arm.mount().translation.x,
            offsets: vec![0.5],
        };
        (place, nozzle_points(walls, 0.05))
    }

    #[test]
    fn a_stance_stands_as_the_ring_would_beside_a_small_column() {
        let robot = Robot::builtin().unwrap();
        let walls = [circle(Point2::new(0.3, 0.3), 0.06)];
        let (place, points) = place(&robot, &walls);
        let lead = robot.arm.mount().translation.x;
        for k in 0..HEADINGS {
            let theta = 0.3 + k as f64 * std::f64::consts::TAU / HEADINGS as f64;
            let (d, pose) = place
                .at(&points, 0.5, theta)
                .expect("a 12 cm column is within reach");
            assert_eq!((d, pose.theta), (0.5, theta));
            // The column in the base frame, by nalgebra's isometry: on the base's left, its
            // nearest point 0.5 m out, centred on J1.
            let base = Isometry2::new(Vector2::new(pose.x, pose.y), pose.theta);
            let local: Vec<Point2<f64>> = walls[0]
                .points
                .iter()
                .map(|p| base.inverse_transform_point(p))
                .collect();
            let low = local.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
            let (x0, x1) = local
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.x), b.max(p.x))
                });
            assert!((low - 0.5).abs() < 1e-9, "heading {k}: nearest {low} m");
            assert!((0.5 * (x0 + x1) - lead).abs() < 1e-9, "heading {k}");
        }
    }

    #[test]
    fn no_stance_reaches_a_wall_longer_than_the_arm_or_crosses_a_wall() {
        let robot = Robot::builtin().unwrap();
        // The paper specimen's 2.1 m × 0.45 m wall: out of reach from any one place.
        let rect = Contour {
            points: vec![
                Point2::new(0.1, -0.55),
                Point2::new(2.2, -0.55),
                Point2::new(2.2, -0.1),
                Point2::new(0.1, -0.1),
            ],
            closed: true,
        };
        let (long, points) = place(&robot, std::slice::from_ref(&rect));
        for k in 0..HEADINGS {
            let theta = k as f64 * std::f64::consts::TAU / HEADINGS as f64;
            assert!(long.at(&points, 0.5, theta).is_none(), "heading {k}");
        }
        // A small column inside a ring wall 0.3 m out: wherever the base would stand to
        // print the column, the ring wall runs under its footprint.
        let column = circle(Point2::new(0.0, 0.0), 0.06);
        let (walled, _) = place(
            &robot,
            &[column.clone(), circle(Point2::new(0.0, 0.0), 0.36)],
        );
        let (alone, points) = place(&robot, &[column]);
        assert!(alone.at(&points, 0.5, 0.0).is_some());
        assert!(walled.at(&points, 0.5, 0.0).is_none());
    }

    #[test]
    fn an_open_wall_s_leads_are_reached_too() {
        let wall = Contour {
            points: vec![Point2::new(0.0, 0.0), Point2::new(0.2, 0.0)],
            closed: false,
        };
        let points = nozzle_points(&[wall], 0.05);
        for end in [
            Point2::new(-0.05, 0.0),
            Point2::new(0.25, 0.0),
            Point2::new(0.2, 0.0),
        ] {
            assert!(points.iter().any(|p| (p - end).norm() < 1e-12), "{end}");
        }
        assert!(
            points
                .windows(2)
                .take(10)
                .all(|w| (w[1] - w[0]).norm() <= SPACING + 1e-12)
        );
    }
}
