//! The planar pose of the mobile base and its transform into the world.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::geometry::trig::sin_cos;

/// Pose of `base_link` on the floor: the values of the URDF joints `base_x`, `base_y`
/// (m, world frame) and `base_theta` (rad, about world Z).
///
/// `theta` is not wrapped: it accumulates over closed-contour laps, so that the base heading
/// stays continuous along a print.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BasePose {
    /// World x of the base centre (m).
    pub x: f64,
    /// World y of the base centre (m).
    pub y: f64,
    /// Heading about world Z (rad), accumulated.
    pub theta: f64,
}

impl BasePose {
    /// Distance between the base centres, m. A plain square root: `hypot`'s guard against
    /// overflow costs several times more, and every sample takes a few of these.
    #[inline]
    pub fn distance_to(&self, other: &BasePose) -> f64 {
        let (dx, dy) = (other.x - self.x, other.y - self.y);
        (dx * dx + dy * dy).sqrt()
    }
}

/// Planar rigid-body operations, for the execution simulator's poses (true, planned,
/// estimated, a marker's). `theta` is used as it is: compositions add headings without
/// wrapping, so an accumulated heading stays continuous.
impl BasePose {
    /// The pose from `[x, y, theta]`.
    #[inline]
    pub fn from_array(v: [f64; 3]) -> BasePose {
        BasePose {
            x: v[0],
            y: v[1],
            theta: v[2],
        }
    }

    /// `[x, y, theta]`.
    #[inline]
    pub fn to_array(&self) -> [f64; 3] {
        [self.x, self.y, self.theta]
    }

    /// The pose as a vector `(x, y, theta)`, for the filters and the controller, which treat
    /// poses as points of R³.
    #[inline]
    pub fn vector(&self) -> Vector3<f64> {
        Vector3::new(self.x, self.y, self.theta)
    }

    /// The pose of a vector `(x, y, theta)`.
    #[inline]
    pub fn from_vector(v: &Vector3<f64>) -> BasePose {
        BasePose {
            x: v.x,
            y: v.y,
            theta: v.z,
        }
    }

    /// `self ∘ other`: `other`, given in this pose's frame, in this pose's parent frame.
    #[inline]
    pub fn compose(&self, other: &BasePose) -> BasePose {
        let (s, c) = sin_cos(self.theta);
        BasePose {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            theta: self.theta + other.theta,
        }
    }

    /// `self⁻¹`.
    #[inline]
    pub fn inverse(&self) -> BasePose {
        let (s, c) = sin_cos(self.theta);
        BasePose {
            x: -(c * self.x + s * self.y),
            y: s * self.x - c * self.y,
            theta: -self.theta,
        }
    }

    /// A point given in this pose's frame, in the parent frame.
    #[inline]
    pub fn transform_point(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = sin_cos(self.theta);
        Vector2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// A point given in the parent frame, in this pose's frame.
    #[inline]
    pub fn inverse_transform_point(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = sin_cos(self.theta);
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        Vector2::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// A vector (a velocity, a displacement) given in this pose's frame, in the parent frame.
    #[inline]
    pub fn rotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = sin_cos(self.theta);
        Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
    }

    /// A vector given in the parent frame, in this pose's frame.
    #[inline]
    pub fn unrotate(&self, v: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = sin_cos(self.theta);
        Vector2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
    }
}

/// The transform world → `base_link` for a base pose; `link_height` is the height of
/// `base_link` above the floor (from the URDF, `Robot::base.link_height`).
#[inline]
pub fn base_transform(pose: &BasePose, link_height: f64) -> Isometry3<f64> {
    // The yaw's quaternion `(cos θ/2, 0, 0, sin θ/2)`, as `UnitQuaternion::from_axis_angle`
    // about Z, with the crate's own sine.
    let (s, c) = sin_cos(0.5 * pose.theta);
    Isometry3::from_parts(
        Translation3::new(pose.x, pose.y, link_height),
        UnitQuaternion::new_unchecked(Quaternion::new(c, 0.0, 0.0, s)),
    )
}

/// How the base stands on an uneven floor (`--floor`): the height of the floor plane under
/// its centre and the plane's tilt as roll and pitch about base x and y. On a flat floor all
/// are zero and [`base_transform`] is the transform.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stance {
    /// World z of the floor plane under the base centre, m.
    pub z: f64,
    /// Rotation about base x, rad (`Rz(θ)·Ry(pitch)·Rx(roll)`).
    pub roll: f64,
    /// Rotation about base y, rad.
    pub pitch: f64,
}

impl Stance {
    /// The stance on a plane through height `z` at the base centre rising `slope_x` along
    /// base x and `slope_y` along base y: the rotation that turns base z onto the plane's
    /// normal `(−slope_x, −slope_y, 1)` (in the heading's frame) with no turn about it.
    pub fn from_slopes(z: f64, slope_x: f64, slope_y: f64) -> Stance {
        let n = (1.0 + slope_x * slope_x + slope_y * slope_y).sqrt();
        Stance {
            z,
            roll: (slope_y / n).asin(),
            pitch: -slope_x.atan(),
        }
    }

    /// The angle between base z and world Z, rad.
    pub fn tilt(&self) -> f64 {
        // cos(tilt) = cos(roll)·cos(pitch), taken through the half-angle for small tilts.
        let c = self.roll.cos() * self.pitch.cos();
        2.0 * ((0.5 * (1.0 - c)).max(0.0).sqrt()).asin()
    }
}

/// The transform world → `base_link` of a base at `pose` standing as `stance`:
/// `T(x, y, z)·Rz(θ)·Ry(pitch)·Rx(roll)·T(0, 0, link_height)`, `base_link` `link_height` above
/// the floor plane along its normal.
pub fn base_transform_on(pose: &BasePose, stance: &Stance, link_height: f64) -> Isometry3<f64> {
    let rotation = UnitQuaternion::from_euler_angles(stance.roll, stance.pitch, pose.theta);
    let up = rotation * Vector3::new(0.0, 0.0, link_height);
    Isometry3::from_parts(
        Translation3::new(pose.x + up.x, pose.y + up.y, stance.z + up.z),
        rotation,
    )
}

/// [`base_transform`] on a flat floor (no stance), [`base_transform_on`] on an uneven one.
#[inline]
pub fn base_transform_at(
    pose: &BasePose,
    stance: Option<&Stance>,
    link_height: f64,
) -> Isometry3<f64> {
    match stance {
        None => base_transform(pose, link_height),
        Some(s) => base_transform_on(pose, s, link_height),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composition, inverse and the point maps against the homogeneous 3×3 matrices.
    #[test]
    fn planar_operations_agree_with_homogeneous_matrices() {
        let m = |p: &BasePose| {
            let (s, c) = p.theta.sin_cos();
            nalgebra::Matrix3::new(c, -s, p.x, s, c, p.y, 0.0, 0.0, 1.0)
        };
        let a = BasePose {
            x: 1.0,
            y: -2.0,
            theta: 0.7,
        };
        let b = BasePose {
            x: 0.3,
            y: 0.4,
            theta: -1.1,
        };
        let ab = a.compose(&b);
        assert!((m(&ab) - m(&a) * m(&b)).norm() < 1e-12);
        assert!((ab.theta - (-0.4)).abs() < 1e-15, "headings add unwrapped");
        assert!((m(&a.inverse()) - m(&a).try_inverse().unwrap()).norm() < 1e-12);
        let p = Vector2::new(0.25, -0.5);
        let q = m(&a) * Vector3::new(p.x, p.y, 1.0);
        assert!((a.transform_point(&p) - q.xy()).norm() < 1e-12);
        assert!((a.inverse_transform_point(&a.transform_point(&p)) - p).norm() < 1e-12);
        assert!((a.rotate(&p) - (a.transform_point(&p) - Vector2::new(a.x, a.y))).norm() < 1e-12);
        assert!((a.unrotate(&a.rotate(&p)) - p).norm() < 1e-12);
        assert_eq!(BasePose::from_vector(&a.vector()), a);
        assert_eq!(BasePose::from_array(a.to_array()), a);
    }
}
