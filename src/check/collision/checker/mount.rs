//! Where the robot stands: `base_link`'s height above the floor and, on an uneven floor
//! (`--floor`), the floor under the footprint that sets the base's height and tilt.

use std::sync::Arc;

use nalgebra::{Isometry3, Vector2, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};

use super::motion::Steps;
use crate::floor::{Floor, FloorError};
use crate::kinematics::{BasePose, base_transform, base_transform_on};

/// How far beside a body's box the floor is looked at, m, and so the most an uneven floor's
/// clearance reads: above the floor threshold and the bodies' motion between samples, so that
/// a clear sample certifies.
pub(super) const SIDE: f64 = 0.05;

/// The base's mount on the floor.
#[derive(Clone, Debug)]
pub(super) struct Mount {
    /// Height of `base_link` above the floor, m.
    pub(super) link_height: f64,
    /// The uneven floor and the footprint's length and width, m; none: flat at z = 0.
    pub(super) floor: Option<(Arc<Floor>, f64, f64)>,
    /// The floor's steepest slope ([`Floor::max_slope`]); 0 on a flat floor.
    pub(super) slope: f64,
}

impl Mount {
    /// A base on a flat floor.
    pub(super) fn flat(link_height: f64) -> Mount {
        Mount {
            link_height,
            floor: None,
            slope: 0.0,
        }
    }

    /// A base of footprint `length` × `width` on `floor`.
    pub(super) fn on(&mut self, floor: Arc<Floor>, length: f64, width: f64) {
        self.slope = floor.max_slope();
        self.floor = Some((floor, length, width));
    }

    /// How far a point of a body can move along `step` beyond what the base's planar motion
    /// and the joints account for: the base's height and tilt follow the floor under the
    /// footprint's corners, which changes between samples. Each corner travels at most
    /// `c = step.planar_path(corner radius)`, so its height changes by at most `slope·c`; the
    /// stance's height is the corners' mean (at most `slope·c`), its slopes along base x and
    /// y their differences over `2·length` and `2·width` (at most `2·slope·c/length` and
    /// `2·slope·c/width`); pitch `−atan(s_x)` changes by at most the change of `s_x`, roll
    /// `asin(s_y/√(1 + s_x² + s_y²))` by at most that of `s_y` plus half that of `s_x`; and a
    /// tilt changing by an angle `δ` moves a point `r` from the stance's origin by at most
    /// `δ·r`, with `r` at most `base_link`'s height plus `reach`, the body's farthest from
    /// `base_link` (`Body::reach[0]`). Zero on a flat floor.
    #[inline]
    pub(super) fn drift(&self, reach: f64, step: &Steps) -> f64 {
        let Some((_, length, width)) = &self.floor else {
            return 0.0;
        };
        let c = self.slope * step.planar_path(0.5 * length.hypot(*width));
        let tilt = c * (3.0 / length + 2.0 / width);
        c + tilt * (self.link_height + reach)
    }

    /// The offset that lets the base's yaw and J1 be bounded as one rotation, on a flat floor
    /// only: on a tilted base J1's axis is no longer parallel to the yaw's, and the two
    /// rotations leave a residue the combined bound does not count.
    #[inline]
    pub(super) fn yaw_j1(&self, offset: Option<f64>) -> Option<f64> {
        offset.filter(|_| self.floor.is_none())
    }

    /// What the floor query's motion bound is multiplied by: a body that moves `m` can come
    /// `m` nearer the floor's height under it, and the floor under it can rise by `slope·m`.
    #[inline]
    pub(super) fn floor_factor(&self) -> f64 {
        1.0 + self.slope
    }

    /// `base_link` in the world at `pose`, and the plane the base stands on as
    /// `z = p[0] + p[1]·x + p[2]·y` (z = 0 on a flat floor). Off the grid (only between
    /// samples at its edge: the plan refuses every sample there), the floor's nearest points.
    #[inline]
    pub(super) fn base(&self, pose: &BasePose) -> (Isometry3<f64>, [f64; 3]) {
        match &self.floor {
            None => (base_transform(pose, self.link_height), [0.0; 3]),
            Some((f, l, w)) => {
                let stance = f.stance_clamped(pose, *l, *w);
                let base = base_transform_on(pose, &stance, self.link_height);
                let n = base.rotation * Vector3::z();
                let (gx, gy) = (-n.x / n.z, -n.y / n.z);
                (base, [stance.z - gx * pose.x - gy * pose.y, gx, gy])
            }
        }
    }

    /// A corner of the outline of `aabb`, a body's box in the world, off the floor's grid,
    /// where nothing says how high the floor under the body is; none on a flat floor.
    pub(super) fn off_grid(&self, aabb: &Aabb) -> Option<(f64, f64)> {
        let (f, ..) = self.floor.as_ref()?;
        let (lo, hi) = (aabb.mins, aabb.maxs);
        [(lo.x, lo.y), (hi.x, lo.y), (lo.x, hi.y), (hi.x, hi.y)]
            .into_iter()
            .find(|&(x, y)| f.height(x, y).is_none())
    }

    /// The error for `what` needing the floor at `(x, y)` off the grid.
    pub(super) fn outside(&self, x: f64, y: f64, what: String) -> Option<FloorError> {
        let (f, ..) = self.floor.as_ref()?;
        f.height_for(x, y, || what).err()
    }

    /// How far the box `half` (half extents) at `pose`, inside `aabb`, is above the floor, the
    /// base standing on `plane`: on a flat floor the box's bottom; on an uneven one its lowest
    /// corner above the plane less the most the floor rises above the plane under it and up to
    /// [`SIDE`] beside it (where the grid has it: the box itself must be on the grid,
    /// [`Mount::off_grid`]), and never more than [`SIDE`]: floor farther beside the box than
    /// that is farther than that from it, whatever its height.
    #[inline]
    pub(super) fn floor_gap(&self, aabb: &Aabb, pose: &Pose, half: Vector, plane: [f64; 3]) -> f64 {
        let Some((f, ..)) = &self.floor else {
            return aabb.mins.z;
        };
        // Height above the plane is linear, `g · p − plane[0]`: least at the corner where each
        // axis runs against `g`.
        let g = Vector::new(-plane[1], -plane[2], 1.0);
        let c = pose.translation;
        let mut low = g.dot(c) - plane[0];
        for (e, h) in [
            (Vector::X, half.x),
            (Vector::Y, half.y),
            (Vector::Z, half.z),
        ] {
            low -= h * g.dot(pose.rotation * e).abs();
        }
        let (lo, hi) = (aabb.mins, aabb.maxs);
        let lo = Vector2::new(lo.x - SIDE, lo.y - SIDE);
        let hi = Vector2::new(hi.x + SIDE, hi.y + SIDE);
        (low - f.highest_above(lo, hi, plane)).min(SIDE)
    }
}

#[cfg(test)]
mod tests {
    use super::super::Config;
    use super::*;
    use crate::floor::parse_floor;
    use crate::kinematics::Joints;

    /// A box 10 mm above a flat floor, a 30 mm spike 20 mm beside it: the clearance is never
    /// more than the box's distance to a point of the floor's slope up to the spike.
    #[test]
    fn floor_beside_a_box_counts() {
        let mut text = String::from("x,y,z\n");
        for j in -10..=10 {
            for i in -10..=10 {
                let z = if (i, j) == (2, 0) { 0.03 } else { 0.0 };
                text += &format!("{},{},{z}\n", 0.01 * i as f64, 0.01 * j as f64);
            }
        }
        let mut mount = Mount::flat(0.2);
        mount.on(
            Arc::new(parse_floor(&text, "spike.csv").unwrap()),
            0.96,
            0.79,
        );
        let half = Vector::new(0.01, 0.01, 0.01);
        let pose = Pose::from_translation(Vector::new(0.0, 0.0, 0.02));
        let aabb = Aabb::new(pose.translation - half, pose.translation + half);
        let gap = mount.floor_gap(&aabb, &pose, half, [0.0; 3]);
        // (0.015, 0, 0.015) is on the floor (halfway up the spike's slope); the box's nearest
        // point to it is (0.01, 0, 0.015).
        assert!(gap <= 0.005, "{gap}");
        // Farther from the spike than `SIDE`, the box's height.
        let away = Pose::from_translation(Vector::new(-0.08, 0.0, 0.02));
        let aabb = Aabb::new(away.translation - half, away.translation + half);
        assert!((mount.floor_gap(&aabb, &away, half, [0.0; 3]) - 0.01).abs() < 1e-12);
    }

    /// Points fixed to the base, up to `reach` from `base_link`, moved along steps on a bumpy
    /// floor: they never move farther than the planar part of the bound (translation, and the
    /// yaw about the vertical through the base centre, which carries them at most
    /// `base_link`'s height plus `reach` from it) plus [`Mount::drift`]; without the drift,
    /// the tilt's change alone exceeds it (the test checks that it matters).
    #[test]
    fn the_drift_bounds_what_the_floor_adds_between_samples() {
        let mut text = String::from("x,y,z\n");
        for j in 0..=20 {
            for i in 0..=20 {
                let (x, y) = (-1.0 + 0.1 * i as f64, -1.0 + 0.1 * j as f64);
                let z = 0.004 * ((7.0 * x).sin() + (5.0 * y).cos()) + 0.01 * x;
                text += &format!("{x},{y},{z}\n");
            }
        }
        let floor = Arc::new(parse_floor(&text, "bumps.csv").unwrap());
        let mut mount = Mount::flat(0.2);
        mount.on(floor, 0.96, 0.79);
        let reach = 1.2;
        let local = [
            Vector3::new(reach, 0.0, 0.0),
            Vector3::new(0.0, -reach, 0.0),
            Vector3::new(0.0, 0.0, reach),
            Vector3::new(-0.6, 0.6, 0.848),
        ];
        let (mut worst, mut worst_planar) = (0.0f64, 0.0f64);
        let cfg = |x: f64, y: f64, theta: f64| Config {
            base: BasePose { x, y, theta },
            arm: Joints::zeros(),
        };
        for k in 0..200 {
            let t = k as f64;
            let a = cfg(
                0.1 * (0.7 * t).sin(),
                0.1 * (1.3 * t).cos(),
                0.5 * (0.3 * t).sin(),
            );
            let d = 0.02 * (1.0 + (0.9 * t).sin());
            // Every other step turns the base as it goes, the others only drive it (where
            // the tilt's change is not hidden by the yaw's allowance).
            let turn = if k % 2 == 0 {
                0.04 * (2.1 * t).cos()
            } else {
                0.0
            };
            let b = cfg(a.base.x + d, a.base.y - 0.5 * d, a.base.theta + turn);
            let step = Steps::between(&a, &b);
            let planar = step.planar_path(mount.link_height + reach);
            let bound = planar + mount.drift(reach, &step);
            let (ta, _) = mount.base(&a.base);
            for f in [0.25, 0.5, 0.75, 1.0] {
                let (tc, _) = mount.base(&a.lerp(&b, f).base);
                for p in &local {
                    let moved =
                        (tc * nalgebra::Point3::from(*p) - ta * nalgebra::Point3::from(*p)).norm();
                    assert!(moved <= bound, "step {k}, f {f}: {moved} > {bound}");
                    worst = worst.max(moved / bound);
                    worst_planar = worst_planar.max(moved / planar);
                }
            }
        }
        assert!(
            worst > 0.5,
            "the bound is not loose by more than twice: {worst}"
        );
        assert!(
            worst_planar > 1.0,
            "the tilt's change matters: {worst_planar}"
        );
    }
}
