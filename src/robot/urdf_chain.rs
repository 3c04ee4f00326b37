//! Reading the kinematic chain `world` → `nozzle_tip` out of a URDF.

use super::error::RobotError;
use crate::kinematics::{ArmSpec, Joints, OpwParams};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use urdf_rs::JointType;

/// Root link the chain must start from.
pub const ROOT_LINK: &str = "world";
/// Link the chain must end in.
pub const TIP_LINK: &str = "nozzle_tip";
/// Required base joints: name, axis.
const BASE_JOINTS: [(&str, [f64; 3]); 3] = [
    ("base_x", [1.0, 0.0, 0.0]),
    ("base_y", [0.0, 1.0, 0.0]),
    ("base_theta", [0.0, 0.0, 1.0]),
];

/// What the chain gives: the joint names, the base_link height, and the arm spec.
pub(super) struct Chain {
    pub joint_names: [String; 9],
    pub link_height: f64,
    pub arm: ArmSpec,
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn type_name(t: &JointType) -> String {
    format!("{t:?}").to_lowercase()
}

/// Walks the URDF from `nozzle_tip` up to `world` and checks the structure the planner needs.
pub(super) fn extract(
    urdf: &urdf_rs::Robot,
    file: &str,
    opw: OpwParams,
) -> Result<Chain, RobotError> {
    let chain = chain_to_root(urdf, file)?;
    let mut names: Vec<String> = Vec::with_capacity(9);
    let mut link_height = 0.0;
    let mut fixed = Isometry3::identity(); // accumulated fixed joints since the last moving one
    let mut mount = Isometry3::identity();
    let mut origins = [Isometry3::identity(); 6];
    let mut axes = [Vector3::z_axis(); 6];
    let (mut lower, mut upper, mut vel) = (Joints::zeros(), Joints::zeros(), Joints::zeros());
    let mut arm_count = 0usize;
    for j in &chain {
        let moving = j.joint_type != JointType::Fixed;
        if names.len() < 3 {
            link_height += base_offset(j, file)?;
            if moving {
                check_base_joint(j, names.len(), file)?;
                names.push(j.name.clone());
            }
            continue;
        }
        if !moving {
            fixed *= pose(&j.origin);
            continue;
        }
        if arm_count >= 6 {
            arm_count += 1;
            continue; // counted, reported below
        }
        let (axis, l) = check_arm_joint(j, file)?;
        if arm_count == 0 {
            mount = fixed;
            origins[0] = pose(&j.origin);
        } else {
            origins[arm_count] = fixed * pose(&j.origin);
        }
        fixed = Isometry3::identity();
        axes[arm_count] = axis;
        lower[arm_count] = l.lower;
        upper[arm_count] = l.upper;
        vel[arm_count] = l.velocity;
        names.push(j.name.clone());
        arm_count += 1;
    }
    if names.len() < 3 {
        return Err(RobotError::Chain {
            file: file.to_owned(),
            reason: format!(
                "missing base joint `{}` (expected base_x, base_y, base_theta)",
                BASE_JOINTS[names.len()].0
            ),
        });
    }
    if arm_count != 6 {
        return Err(RobotError::ArmJointCount {
            file: file.to_owned(),
            found: arm_count,
        });
    }
    let joint_names: [String; 9] = names
        .try_into()
        .expect("3 base joints + 6 arm joints were pushed");
    Ok(Chain {
        joint_names,
        link_height,
        arm: ArmSpec {
            mount,
            origins,
            axes,
            tool: fixed,
            lower,
            upper,
            max_velocity: vel,
            opw,
        },
    })
}

/// The joints from `world` down to `nozzle_tip`, in order.
fn chain_to_root<'u>(
    urdf: &'u urdf_rs::Robot,
    file: &str,
) -> Result<Vec<&'u urdf_rs::Joint>, RobotError> {
    for link in [ROOT_LINK, TIP_LINK] {
        if !urdf.links.iter().any(|l| l.name == link) {
            return Err(RobotError::MissingLink {
                file: file.to_owned(),
                link: link.to_owned(),
            });
        }
    }
    let by_child: HashMap<&str, &urdf_rs::Joint> = urdf
        .joints
        .iter()
        .map(|j| (j.child.link.as_str(), j))
        .collect();
    let mut chain = Vec::new();
    let mut link = TIP_LINK;
    while let Some(j) = by_child.get(link) {
        if chain.len() > urdf.joints.len() {
            return Err(RobotError::Chain {
                file: file.to_owned(),
                reason: "the joints form a cycle".into(),
            });
        }
        chain.push(*j);
        link = j.parent.link.as_str();
    }
    if link != ROOT_LINK {
        return Err(RobotError::Chain {
            file: file.to_owned(),
            reason: format!("the chain's root is `{link}`, expected `{ROOT_LINK}`"),
        });
    }
    chain.reverse();
    Ok(chain)
}

/// The height a joint between `world` and `base_link` adds: it may not rotate, nor offset
/// other than along z.
fn base_offset(j: &urdf_rs::Joint, file: &str) -> Result<f64, RobotError> {
    let o = &j.origin;
    let reason = if o.rpy.iter().any(|a| *a != 0.0) {
        "joints between world and base_link must not rotate (rpy = 0 0 0)"
    } else if o.xyz[0] != 0.0 || o.xyz[1] != 0.0 {
        "joints between world and base_link may only offset along z"
    } else {
        return Ok(o.xyz[2]);
    };
    Err(RobotError::BaseFrame {
        file: file.to_owned(),
        joint: j.name.clone(),
        reason,
    })
}

/// Checks base joint `k` (0 `base_x`, 1 `base_y`, 2 `base_theta`): name, type and axis.
fn check_base_joint(j: &urdf_rs::Joint, k: usize, file: &str) -> Result<(), RobotError> {
    let (expected, axis) = BASE_JOINTS[k];
    if j.name != expected {
        return Err(RobotError::JointName {
            file: file.to_owned(),
            position: k,
            expected,
            found: j.name.clone(),
        });
    }
    let (ok_type, type_expected) = if k < 2 {
        (j.joint_type == JointType::Prismatic, "prismatic")
    } else {
        (
            matches!(j.joint_type, JointType::Revolute | JointType::Continuous),
            "revolute or continuous",
        )
    };
    if !ok_type {
        return Err(joint_type_error(j, file, type_expected));
    }
    let a = Vector3::from(j.axis.xyz.0);
    let n = a.norm();
    if n.is_nan() || n <= 0.0 || (a / n - Vector3::from(axis)).norm() > 1e-9 {
        return Err(RobotError::JointAxis {
            file: file.to_owned(),
            joint: j.name.clone(),
            found: j.axis.xyz.0,
            reason: match k {
                0 => "base_x must move along world X (1 0 0)",
                1 => "base_y must move along world Y (0 1 0)",
                _ => "base_theta must turn about world Z (0 0 1)",
            },
        });
    }
    Ok(())
}

/// Checks an arm joint: revolute, a non-zero axis, finite ordered limits and a positive
/// velocity limit. Its unit axis and limits.
fn check_arm_joint<'j>(
    j: &'j urdf_rs::Joint,
    file: &str,
) -> Result<(Unit<Vector3<f64>>, &'j urdf_rs::JointLimit), RobotError> {
    if j.joint_type != JointType::Revolute {
        return Err(joint_type_error(j, file, "revolute"));
    }
    let Some(axis) = Unit::try_new(Vector3::from(j.axis.xyz.0), 1e-12) else {
        return Err(RobotError::JointAxis {
            file: file.to_owned(),
            joint: j.name.clone(),
            found: j.axis.xyz.0,
            reason: "axis must not be zero",
        });
    };
    let l = &j.limit;
    let limit_err = |reason| RobotError::Limit {
        file: file.to_owned(),
        joint: j.name.clone(),
        reason,
        lower: l.lower,
        upper: l.upper,
        velocity: l.velocity,
    };
    if !l.lower.is_finite() || !l.upper.is_finite() {
        return Err(limit_err("position limits must be finite"));
    }
    if l.lower >= l.upper {
        return Err(limit_err("lower must be below upper"));
    }
    if !(l.velocity.is_finite() && l.velocity > 0.0) {
        return Err(limit_err("velocity limit must be finite and positive"));
    }
    Ok((axis, l))
}

fn joint_type_error(j: &urdf_rs::Joint, file: &str, expected: &'static str) -> RobotError {
    RobotError::JointType {
        file: file.to_owned(),
        joint: j.name.clone(),
        expected,
        found: type_name(&j.joint_type),
    }
}
