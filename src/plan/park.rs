//! The way back to park after the print: where the joint move into the park configuration
//! would come down on the finished print, the base first backs straight away from it.
//!
//! The park configuration tucks the nozzle low beside the base (the built-in robot's: 0.28 m
//! up, just past the base's left side, 0.52 m from its centre). Beside a print taller than
//! that, served from closer than that, the move sweeps the nozzle down through the wall. Once
//! the print's last joints are known the move is fixed relative to the base, so it is probed
//! before it is made: every arm body's bounding capsule, at [`PROBES`] configurations along
//! it, is held against the walls in the plane where it reaches down to the print as the checks
//! see it (the nozzle, the layers below the last; the other bodies, every layer), and the base
//! backs away from the nozzle by as much as the closest comes short. This only chooses the
//! distance: every sample of the back-off and of the move is checked like any other, so a
//! probe that misses something is caught there.

use nalgebra::{Isometry3, Point3, Vector2};

use crate::check::Clearance2d;
use crate::geometry::convert::iso_to_pose;
use crate::geometry::profile::{QUINTIC_PEAK_CURVATURE, QUINTIC_PEAK_SLOPE, quintic};
use crate::kinematics::{BasePose, Joints, base_transform_at};
use crate::pipeline::joint_move::JointMove;
use crate::robot::{Robot, Side};

/// Configurations of the move to park held against the walls, both ends included.
const PROBES: usize = 128;

/// Added to each step of the back-off, m, so that it settles in one or two.
const SLACK: f64 = 0.005;

/// Steps of the back-off before it is taken as it stands (the checks then say what is near).
const STEPS: usize = 8;

/// The farthest the base backs off, m.
const MAX_BACK_OFF: f64 = 1.0;

/// Steps at which the back-off's path is held against the walls behind the base, m.
const PATH_STEP: f64 = 0.005;

/// The base's straight move away from the print, with the arm held, before the move to park.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct BackOff {
    from: BasePose,
    by: Vector2<f64>,
    duration: f64,
}

impl BackOff {
    /// How far the base backs off, m.
    pub(super) fn distance(&self) -> f64 {
        self.by.norm()
    }

    /// Duration, s: whole samples at the plan's rate.
    pub(super) fn duration(&self) -> f64 {
        self.duration
    }

    /// The base `t` s into the move (clamped to it): a quintic, from rest to rest.
    pub(super) fn at(&self, t: f64) -> BasePose {
        let f = quintic(t / self.duration);
        BasePose {
            x: self.from.x + f * self.by.x,
            y: self.from.y + f * self.by.y,
            theta: self.from.theta,
        }
    }
}

/// The back-off that keeps `move_to_park`, from the print's last joints `q`, clear of the walls
/// of `clearance` (the print's footprint, whose top is `tops.0` m high, the layers below the
/// last `tops.1`), from the base's last pose `base`, as far as the footprint keeps its own
/// clearance; none when the move is clear from where the base stands (or the base cannot back
/// off at all). The base moves within half its limits, as the timeline's travel moves do, on
/// whole samples of `rate`.
pub(super) fn back_off(
    robot: &Robot,
    clearance: &Clearance2d,
    base: &BasePose,
    (q, move_to_park): (&Joints, &JointMove),
    tops: (f64, f64),
    rate: f64,
) -> Option<BackOff> {
    let probes: Vec<[Isometry3<f64>; 8]> = (0..PROBES)
        .map(|k| {
            let t = move_to_park.duration() * k as f64 / (PROBES - 1) as f64;
            robot.arm.link_frames(&move_to_park.at(t))
        })
        .collect();
    let away = away_from_nozzle(robot, base, q);
    let at = |distance: f64| BasePose {
        x: base.x + distance * away.x,
        y: base.y + distance * away.y,
        theta: base.theta,
    };
    let mut distance = 0.0;
    for _ in 0..STEPS {
        let short = shortfall(robot, clearance, &probes, &at(distance), tops);
        // Not short, or NaN: nothing to back off from.
        if short.is_nan() || short <= 0.0 {
            break;
        }
        distance = (distance + short + SLACK).min(MAX_BACK_OFF);
        if distance == MAX_BACK_OFF {
            break;
        }
    }
    // No farther than the footprint keeps its clearance from a wall behind it: where it
    // cannot back off all the way, part of the way may still do.
    let mut clear = 0.0;
    while clear < distance {
        let next = (clear + PATH_STEP).min(distance);
        if clearance.clearance(&at(next)).0 < robot.planning.base_clearance {
            break;
        }
        clear = next;
    }
    let distance = clear;
    (distance > 0.0).then(|| {
        let v = &robot.base.max_velocity;
        let a = &robot.base.max_acceleration;
        let (v, a) = (0.5 * v.x.min(v.y), 0.5 * a.x.min(a.y));
        let duration =
            (QUINTIC_PEAK_SLOPE * distance / v).max((QUINTIC_PEAK_CURVATURE * distance / a).sqrt());
        BackOff {
            from: *base,
            by: away * distance,
            duration: (duration * rate).ceil() / rate,
        }
    })
}

/// The unit vector in the plane from the nozzle at `q` towards the base centre: backing that
/// way takes the arm straight off the wall it printed. The base's own rearward axis for a
/// nozzle over the base centre.
fn away_from_nozzle(robot: &Robot, base: &BasePose, q: &Joints) -> Vector2<f64> {
    let tip = robot.arm.tip_pose(q).translation.vector;
    let (s, c) = base.theta.sin_cos();
    let ahead = Vector2::new(c * tip.x - s * tip.y, s * tip.x + c * tip.y);
    match ahead.try_normalize(1e-6) {
        Some(u) => -u,
        None => Vector2::new(-c, -s),
    }
}

/// By how much the arm, at the `probes`' link frames with the base at `base`, comes short of
/// its clearance from the walls in the plane (negative: clear): each arm body whose box
/// reaches below the top it is held to (`tops`, see [`back_off`]) plus its threshold, by its
/// bounding capsule, against the bead's edge. As the checker does, the nozzle is held to the
/// layers below the last only: a nozzle that leaves the last bead without a hop is not short.
fn shortfall(
    robot: &Robot,
    clearance: &Clearance2d,
    probes: &[[Isometry3<f64>; 8]],
    base: &BasePose,
    tops: (f64, f64),
) -> f64 {
    let to_world = base_transform_at(base, None, robot.base.link_height);
    let params = &robot.collision.params;
    let mut worst = f64::NEG_INFINITY;
    for body in &robot.collision.bodies {
        let (threshold, top) = match body.side {
            Side::Base => continue,
            Side::Arm => (params.arm_specimen_clearance, tops.0),
            Side::Nozzle => (params.nozzle_layer_clearance, tops.1),
        };
        let mut before: Option<(Point3<f64>, Point3<f64>)> = None;
        for frames in probes {
            // Frame 0 is the base link; `link_frames` starts at frame 1.
            let frame = to_world * frames[body.frame - 1];
            let (a, b, radius) = body.core;
            let (a, b) = (frame * Point3::from(a), frame * Point3::from(b));
            // Between two probes the capsule comes no nearer than about half the way its ends
            // moved from the one before.
            let flat = |v: nalgebra::Vector3<f64>| v.xy().norm();
            let between = before.map_or(0.0, |(pa, pb)| 0.5 * flat(a - pa).max(flat(b - pb)));
            before = Some((a, b));
            let lowest = body
                .shape
                .compute_aabb(&(iso_to_pose(&frame) * body.local))
                .mins
                .z;
            if lowest > top + threshold {
                continue;
            }
            // Every point of the segment is within a quarter of its length (in the plane) of
            // its ends or its middle.
            let span = Vector2::new(b.x - a.x, b.y - a.y).norm();
            let needs = radius + 0.25 * span + threshold + between;
            let mid = nalgebra::center(&a, &b);
            for p in [a, mid, b] {
                worst = worst.max(needs - clearance.point_gap([p.x, p.y]));
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Contour;
    use nalgebra::Point2;

    /// Straight walls, each through a point along a direction, as the clearance sees them
    /// (the built-in bead and footprint).
    fn walls(robot: &Robot, walls: &[(Vector2<f64>, Vector2<f64>)]) -> Clearance2d {
        let walls: Vec<Contour> = walls
            .iter()
            .map(|&(at, along)| Contour {
                points: vec![
                    Point2::from(at - along * 3.0),
                    Point2::from(at + along * 3.0),
                ],
                closed: false,
            })
            .collect();
        let b = &robot.base;
        Clearance2d::new(&walls, robot.process.bead_width, b.length, b.width)
    }

    /// The nozzle tip in the plane at `q` with the base at `base`.
    fn tip(robot: &Robot, base: &BasePose, q: &Joints) -> Vector2<f64> {
        let tf = base_transform_at(base, None, robot.base.link_height);
        (tf * robot.arm.tip_pose(q)).translation.vector.xy()
    }

    #[test]
    fn the_base_backs_straight_off_a_tall_wall_in_the_way_of_park_and_only_then() {
        let robot = Robot::builtin().unwrap();
        let (park, bead) = (robot.motion.park, robot.process.bead_width);
        // Parked already: the move to park stands still there.
        let still = super::super::execute::joint_move(&robot, park, park);
        let base = BasePose {
            x: 0.0,
            y: 0.0,
            theta: 0.3,
        };
        let (s, c) = base.theta.sin_cos();
        let (ahead, left) = (Vector2::new(c, s), Vector2::new(-s, c));
        // The built-in robot parks the nozzle just past the base's left side.
        let parked = tip(&robot, &base, &park);
        let side = 0.5 * robot.base.width;
        assert!(parked.dot(&left) > side, "parked at {parked}");
        // A wall along the left side, as near as the footprint may come (2 mm to spare), and
        // taller than the arm: the parked nozzle would be in it.
        let wall_at = side + 0.5 * bead + robot.planning.base_clearance + 0.002;
        let wall = (left * wall_at, ahead);
        let one = walls(&robot, &[wall]);
        let b =
            back_off(&robot, &one, &base, (&park, &still), (1.0, 1.0), 100.0).expect("backs off");
        assert_eq!(b.at(0.0), base);
        let end = b.at(b.duration());
        let moved = Vector2::new(end.x - base.x, end.y - base.y);
        assert_eq!(end.theta, base.theta);
        let u = parked.normalize();
        assert!(
            (moved + u * b.distance()).norm() < 1e-12,
            "straight back: {moved}"
        );
        // Clear of the bead's face by the nozzle's radius (the URDF's 20 mm cylinder) and the
        // layer threshold.
        let face = wall_at - 0.5 * bead;
        let off = face - tip(&robot, &end, &park).dot(&left);
        let needs = 0.020 + robot.collision.params.nozzle_layer_clearance;
        assert!(off >= needs, "{off} m off the face");
        // Within the base's half limits, on whole samples.
        let v = QUINTIC_PEAK_SLOPE * b.distance() / b.duration();
        assert!(v <= 0.5 * robot.base.max_velocity.x.min(robot.base.max_velocity.y));
        assert!((b.duration() * 100.0 - (b.duration() * 100.0).round()).abs() < 1e-9);
        // The same wall lower than the parked arm, or farther off: no back-off.
        assert_eq!(
            back_off(&robot, &one, &base, (&park, &still), (0.1, 0.1), 100.0),
            None
        );
        let far = walls(&robot, &[(left * (wall_at + 0.5), ahead)]);
        assert_eq!(
            back_off(&robot, &far, &base, (&park, &still), (1.0, 1.0), 100.0),
            None
        );
        // A wall along the right side 10 mm farther than the footprint may come: backing off
        // nears it at u's share, so the base backs off no farther than that leaves it; at its
        // clearance, not at all.
        let rate = u.dot(&left);
        assert!(rate > 0.5, "backing off nears the right side: {rate}");
        for (room, most) in [(0.01, 0.01 / rate), (0.0, 0.0)] {
            let right = (-left * (wall_at - 0.002 + room), ahead);
            let two = walls(&robot, &[wall, right]);
            let d = back_off(&robot, &two, &base, (&park, &still), (1.0, 1.0), 100.0)
                .map_or(0.0, |b| b.distance());
            assert!(
                d <= most + 1e-9 && d > most - PATH_STEP,
                "{d} m with {room} m to spare"
            );
        }
    }
}
