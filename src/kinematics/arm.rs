//! The [`Arm`] type: the six-joint chain from `base_link` to `nozzle_tip`, and its construction.

use super::Joints;
use super::opw::{Forearm, OpwParams};
use nalgebra::{Isometry3, Quaternion, Unit, UnitQuaternion, Vector3};

/// Everything needed to build an [`Arm`], as read from a URDF (fixed joints already folded).
#[derive(Clone, Debug)]
pub struct ArmSpec {
    /// `base_link` → `arm_base_link` (the parent link of `joint_1`).
    pub mount: Isometry3<f64>,
    /// For joint i: the parent joint's frame (or `arm_base_link`) → joint i's frame at q = 0,
    /// i.e. the URDF origin with any fixed joints in between folded in.
    pub origins: [Isometry3<f64>; 6],
    /// Joint axes in their own joint frame (unit).
    pub axes: [Unit<Vector3<f64>>; 6],
    /// Flange (`joint_6`'s child) → `nozzle_tip`.
    pub tool: Isometry3<f64>,
    /// Lower position limits (rad).
    pub lower: Joints,
    /// Upper position limits (rad).
    pub upper: Joints,
    /// Velocity limits (rad/s).
    pub max_velocity: Joints,
    /// The closed-form model used for [`Arm::inverse`].
    pub opw: OpwParams,
}

/// The arm: a six-revolute chain mounted on `base_link`, ending in the nozzle tip, with an
/// OPW closed-form model for its inverse kinematics.
///
/// Forward kinematics and the Jacobian use the URDF chain itself (origins and axes), so they
/// are exact for whatever the URDF says; the inverse uses the OPW model, which
/// [`Arm::check_opw`] compares with the chain.
#[derive(Clone, Debug)]
pub struct Arm {
    pub(super) mount: Isometry3<f64>,
    pub(super) mount_inv: Isometry3<f64>,
    pub(super) origins: [Isometry3<f64>; 6],
    pub(super) axes: [Unit<Vector3<f64>>; 6],
    pub(super) tool: Isometry3<f64>,
    pub(super) tool_inv: Isometry3<f64>,
    pub(super) lower: Joints,
    pub(super) upper: Joints,
    pub(super) max_velocity: Joints,
    pub(super) opw: OpwParams,
    pub(super) forearm: Forearm,
    /// Each joint's origin rotation `O` and `O·(0, axis)`, for [`Arm::origin_and_turn`].
    pub(super) turns: [(Quaternion<f64>, Quaternion<f64>); 6],
    /// For a joint whose origin has no rotation and whose axis is the frame's x, y or z axis
    /// (every joint of the VS-087 and of most URDFs), that axis: its turn's quaternion then
    /// has two non-zero parts, for [`Arm::turned`].
    pub(super) plain: [Option<usize>; 6],
}

/// The worst disagreement found by [`Arm::check_opw`] between the OPW model and the chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OpwCheck {
    /// Largest flange position difference (m).
    pub position_error: f64,
    /// Largest flange rotation difference (rad).
    pub rotation_error: f64,
    /// The joint vector where the worst difference occurred.
    pub at: Joints,
}

impl Arm {
    /// Builds the arm. Validation of the numbers (limits, OPW consistency) is the caller's
    /// job: see `crate::robot`, which reports errors with file and field.
    pub fn new(spec: ArmSpec) -> Arm {
        Arm {
            mount_inv: spec.mount.inverse(),
            mount: spec.mount,
            origins: spec.origins,
            axes: spec.axes,
            tool_inv: spec.tool.inverse(),
            tool: spec.tool,
            lower: spec.lower,
            upper: spec.upper,
            max_velocity: spec.max_velocity,
            opw: spec.opw,
            forearm: spec.opw.forearm(),
            turns: std::array::from_fn(|i| {
                let o = *spec.origins[i].rotation.quaternion();
                (o, o * Quaternion::from_imag(spec.axes[i].into_inner()))
            }),
            plain: std::array::from_fn(|i| {
                let unturned = spec.origins[i].rotation == UnitQuaternion::identity();
                let axis = spec.axes[i].into_inner();
                (0..3).find(|&k| unturned && axis == Vector3::ith(k, 1.0))
            }),
        }
    }

    /// Compares the closed-form OPW flange pose with the chain's on a fixed set of joint
    /// vectors (zero, each joint alone, and a few mixed ones) and returns the worst case.
    pub fn check_opw(&self) -> OpwCheck {
        let mut configs: Vec<Joints> = vec![Joints::zeros()];
        for i in 0..6 {
            let mut q = Joints::zeros();
            q[i] = 0.7;
            configs.push(q);
            q[i] = -1.1;
            configs.push(q);
        }
        configs.push(Joints::new(0.3, 0.5, 0.9, -1.2, 0.8, 2.0));
        configs.push(Joints::new(-2.0, -0.9, 1.7, 2.5, -1.5, -0.4));
        configs.push(Joints::new(1.4, 1.9, -1.3, 0.2, 1.9, 3.0));
        let mut worst = OpwCheck {
            position_error: 0.0,
            rotation_error: 0.0,
            at: Joints::zeros(),
        };
        let mut worst_score = -1.0;
        for q in &configs {
            let chain = self.flange_in_arm_base(q);
            let opw = self.opw.forward(q);
            let dp = (chain.translation.vector - opw.translation.vector).norm();
            let dr = chain.rotation.angle_to(&opw.rotation);
            // One metre of position error weighs like one radian.
            if dp + dr > worst_score {
                worst_score = dp + dr;
                worst = OpwCheck {
                    position_error: dp,
                    rotation_error: dr,
                    at: *q,
                };
            }
        }
        worst
    }

    /// Each joint's distance from its nearer position limit, as a fraction of its half range:
    /// 1 at mid-range, 0 at a limit, negative past it.
    pub fn limit_margins(&self, q: &Joints) -> impl Iterator<Item = f64> + '_ {
        let q = *q;
        (0..6).map(move |i| {
            let half = (self.upper[i] - self.lower[i]) * 0.5;
            (self.upper[i] - q[i]).min(q[i] - self.lower[i]) / half
        })
    }

    /// The smallest of [`Arm::limit_margins`]: how close the nearest joint is to a limit.
    pub fn least_limit_margin(&self, q: &Joints) -> f64 {
        self.limit_margins(q).fold(f64::INFINITY, f64::min)
    }

    /// Lower position limits (rad).
    pub fn lower(&self) -> &Joints {
        &self.lower
    }

    /// Upper position limits (rad).
    pub fn upper(&self) -> &Joints {
        &self.upper
    }

    /// Velocity limits (rad/s).
    pub fn max_velocity(&self) -> &Joints {
        &self.max_velocity
    }

    /// `base_link` → `arm_base_link`.
    pub fn mount(&self) -> &Isometry3<f64> {
        &self.mount
    }

    /// Flange → `nozzle_tip`.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// The OPW parameters used by [`Arm::inverse`].
    pub fn opw(&self) -> &OpwParams {
        &self.opw
    }

    /// Joint `i`'s origin rotation followed by its turn by `a` about its axis:
    /// `O·(cos(a/2) + sin(a/2)·axis) = cos(a/2)·O + sin(a/2)·(O·axis)`, with `O·axis` kept
    /// from the start, so a joint's step takes one quaternion product, not two.
    #[inline]
    pub(super) fn origin_and_turn(&self, i: usize, a: f64) -> UnitQuaternion<f64> {
        let (s, c) = crate::geometry::trig::sin_cos(0.5 * a);
        let (o, o_axis) = &self.turns[i];
        UnitQuaternion::new_unchecked(o * c + o_axis * s)
    }

    /// `r · origin_and_turn(i, a)`. For a plain joint the product is written out over the
    /// turn's two non-zero parts: the terms left out are exact zeros, so the bits are the
    /// full product's, at half its multiplications.
    #[inline(always)]
    pub(super) fn turned(&self, r: &UnitQuaternion<f64>, i: usize, a: f64) -> UnitQuaternion<f64> {
        let Some(k) = self.plain[i] else {
            return r * self.origin_and_turn(i, a);
        };
        let (s, c) = crate::geometry::trig::sin_cos(0.5 * a);
        let (w, x, y, z) = (r.w, r.i, r.j, r.k);
        // The Hamilton product `(w, x, y, z) · (c, s·e_k)`.
        let (w, x, y, z) = match k {
            0 => (w * c - x * s, x * c + w * s, y * c + z * s, z * c - y * s),
            1 => (w * c - y * s, x * c - z * s, y * c + w * s, z * c + x * s),
            _ => (w * c - z * s, x * c + y * s, y * c - x * s, z * c + w * s),
        };
        UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z))
    }
}
