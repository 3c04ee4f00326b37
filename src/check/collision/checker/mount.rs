//! Where the robot stands: `base_link`'s height above the floor and, on an uneven floor
//! (`--floor`), the floor under the footprint that sets the base's height and tilt.

use std::sync::Arc;

use nalgebra::{Isometry3, Vector2, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};

use crate::floor::Floor;
use crate::kinematics::{BasePose, base_transform, base_transform_on};

/// The base's mount on the floor.
#[derive(Clone, Debug)]
pub(super) struct Mount {
    /// Height of `base_link` above the floor, m.
    pub(super) link_height: f64,
    /// The uneven floor and the footprint's length and width, m; none: flat at z = 0.
    pub(super) floor: Option<(Arc<Floor>, f64, f64)>,
}

impl Mount {
    /// A base on a flat floor.
    pub(super) fn flat(link_height: f64) -> Mount {
        Mount {
            link_height,
            floor: None,
        }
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

    /// How far the box `half` (half extents) at `pose`, inside `aabb`, is above the floor, the
    /// base standing on `plane`: on a flat floor the box's bottom; on an uneven one its lowest
    /// corner above the plane less the most the floor rises above the plane under it.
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
        low - f.highest_above(Vector2::new(lo.x, lo.y), Vector2::new(hi.x, hi.y), plane)
    }
}
