//! Kinematics of the arm on its planar base: forward kinematics, the geometric Jacobian,
//! closed-form OPW inverse kinematics and the eight IK classes.
//!
//! Everything here works on fixed-size `nalgebra` types and never allocates, because the
//! differential-IK loop calls it once per sample (hundreds of thousands of times per plan).
//!
//! # Files
//!
//! One concern per file, named after the concept it holds (the parry/nalgebra rule):
//! - `arm.rs`: the [`Arm`] type and its construction from an [`ArmSpec`];
//! - `arm_forward.rs`: forward kinematics, link frames and the Jacobian of the URDF chain;
//! - `arm_inverse.rs`: inverse kinematics, wrapping into limits, classes and singularity margins;
//! - `opw.rs`: the closed-form ortho-parallel spherical-wrist (OPW) model, both directions;
//! - `ik_class.rs`: [`IkClass`] and its three parts;
//! - `base.rs`: the planar base pose and its transform.
//!
//! # Frames
//!
//! [`Arm`] methods take and return poses in the `base_link` frame (the child of `base_theta`);
//! the OPW model works in the `arm_base_link` frame (the parent of `joint_1`), and [`Arm`]
//! converts with its [`Arm::mount`]. The tip is `nozzle_tip`, whose z axis points out of the
//! nozzle.

mod arm;
mod arm_forward;
mod arm_inverse;
mod base;
mod ik_class;
mod opw;

pub use arm::{Arm, ArmSpec, OpwCheck};
pub use arm_inverse::SingularityMargins;
pub use base::{BasePose, Stance, base_transform, base_transform_at, base_transform_on};
pub use ik_class::{Elbow, IkClass, Shoulder, Wrist};
pub use opw::{Forearm, OpwParams};

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3};

/// Arm joint positions (rad), `joint_1` … `joint_6`. Base joints are kept apart in [`BasePose`].
pub type Joints = nalgebra::Vector6<f64>;

/// Yoshikawa manipulability of the tip *position*: `sqrt(det(Jv Jv^T))`, with `Jv` the three
/// linear-velocity rows of the geometric Jacobian `j` (as returned by
/// [`Arm::tip_pose_and_jacobian`]), in m³/rad³.
///
/// The position rows are used, rather than the 5-DoF printing task, because the 5-DoF task
/// depends on the tool axis, which a bare Jacobian does not carry; position manipulability
/// still drops to zero at the elbow and shoulder singularities and is frame-invariant under
/// rotations of the base. The wrist singularity is tracked separately by
/// [`Arm::singularity_margins`].
pub fn manipulability(j: &Matrix6<f64>) -> f64 {
    let jv = j.fixed_rows::<3>(0);
    let m = jv * jv.transpose();
    m.determinant().max(0.0).sqrt()
}

/// The nozzle pose in the base frame at `p` with spin `psi`: tip z axis along −Z.
pub fn nozzle_down(p: &Point3<f64>, psi: f64) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Isometry3::from_parts(Translation3::from(p.coords), rot)
}
