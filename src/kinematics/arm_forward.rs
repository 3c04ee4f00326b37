//! Forward kinematics of the URDF chain: tip pose, link frames, wrist centre, Jacobian.

use super::Joints;
use super::arm::Arm;
use nalgebra::{Isometry3, Matrix6, Point3, Vector3};

impl Arm {
    /// Frames of J1 … J6 (each joint's child link) in the `base_link` frame.
    #[inline(always)]
    fn joint_frames(&self, q: &Joints) -> [Isometry3<f64>; 6] {
        let mut frames = [Isometry3::identity(); 6];
        let mut t = self.mount;
        for (i, frame) in frames.iter_mut().enumerate() {
            t = self.joint_step(&t, i, q[i]);
            *frame = t;
        }
        frames
    }

    /// `t` times joint `i`'s origin and its rotation by `a`: `t * origin * rotation` with the
    /// rotation's zero translation left out, and the origin's rotation and the joint's turn
    /// in one ([`Arm::turned`]): the same numbers but for rounding, with a quaternion-vector
    /// and a quaternion product fewer.
    #[inline(always)]
    fn joint_step(&self, t: &Isometry3<f64>, i: usize, a: f64) -> Isometry3<f64> {
        let o = &self.origins[i];
        Isometry3::from_parts(
            (t.translation.vector + t.rotation * o.translation.vector).into(),
            self.turned(&t.rotation, i, a),
        )
    }

    /// The flange (J6 frame) in the `arm_base_link` frame, from the chain.
    pub(super) fn flange_in_arm_base(&self, q: &Joints) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for i in 0..6 {
            t = self.joint_step(&t, i, q[i]);
        }
        t
    }

    /// `nozzle_tip` in the `base_link` frame.
    pub fn tip_pose(&self, q: &Joints) -> Isometry3<f64> {
        self.joint_frames(q)[5] * self.tool
    }

    /// `nozzle_tip` in the `base_link` frame and the geometric Jacobian at the tip: column i
    /// is the tip twist per unit `q̇_i`, rows `[linear velocity; angular velocity]`, both
    /// expressed in the `base_link` frame.
    pub fn tip_pose_and_jacobian(&self, q: &Joints) -> (Isometry3<f64>, Matrix6<f64>) {
        let mut j = Matrix6::zeros();
        let tip = self.tip_pose_and_columns(q, |i, v, z| {
            j.fixed_view_mut::<3, 1>(0, i).copy_from(v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(z);
        });
        (tip, j)
    }

    /// [`Arm::tip_pose_and_jacobian`], the columns handed to `column(i, linear, angular)` as
    /// they are made: the IK keeps only five rows, and a 6×6 matrix on the way was a copy per
    /// sample.
    #[inline(always)]
    pub(crate) fn tip_pose_and_columns(
        &self,
        q: &Joints,
        mut column: impl FnMut(usize, &Vector3<f64>, &Vector3<f64>),
    ) -> Isometry3<f64> {
        let frames = self.joint_frames(q);
        let tip = frames[5] * self.tool;
        let p = tip.translation.vector;
        for (i, f) in frames.iter().enumerate() {
            let z = f.rotation * self.axes[i].into_inner();
            column(i, &z.cross(&(p - f.translation.vector)), &z);
        }
        tip
    }

    /// Frames in the `base_link` frame, for collision shapes: `arm_base_link`, J1 … J6 (J6 is
    /// the flange), `nozzle_tip`.
    pub fn link_frames(&self, q: &Joints) -> [Isometry3<f64>; 8] {
        let f = self.joint_frames(q);
        [
            self.mount,
            f[0],
            f[1],
            f[2],
            f[3],
            f[4],
            f[5],
            f[5] * self.tool,
        ]
    }

    /// The wrist centre (where the J4, J5 and J6 axes meet), in the `base_link` frame:
    /// `c4` behind the flange along its z axis.
    pub fn wrist_centre(&self, q: &Joints) -> Point3<f64> {
        let flange = self.joint_frames(q)[5];
        let z = flange.rotation * Vector3::z();
        Point3::from(flange.translation.vector - z * self.opw.c4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{ArmSpec, OpwParams};
    use nalgebra::{Quaternion, Translation3, Unit, UnitQuaternion, Vector3};

    #[test]
    fn a_plain_joints_turn_is_the_full_products_bits() {
        // The built-in arm's joints are all plain (no origin rotation, axis y or z); each
        // written-out product must give the generic one's bits, x axis included.
        let mut arm = crate::robot::Robot::builtin().unwrap().arm;
        assert_eq!(
            arm.plain,
            [Some(2), Some(1), Some(1), Some(2), Some(1), Some(2)]
        );
        arm.plain[0] = Some(0);
        arm.turns[0].1 = Quaternion::from_imag(Vector3::x());
        let mut uniform = crate::sweep(0x1f83_d9ab_fb41_bd6b);
        for _ in 0..1000 {
            let r =
                UnitQuaternion::from_scaled_axis(Vector3::from_fn(|_, _| 4.0 * uniform() - 2.0));
            let a = 8.0 * uniform() - 4.0;
            for i in 0..6 {
                let full = r * arm.origin_and_turn(i, a);
                assert_eq!(arm.turned(&r, i, a).coords, full.coords, "joint {i}");
            }
        }
    }

    #[test]
    fn rotated_origins_compose_as_the_urdf_says() {
        // The project's URDF has no rotated origins; a chain of random ones checks the
        // folded step against `frame · origin · rotation about the axis`, composed plainly.
        let mut uniform = crate::sweep(0x2f6b_1a3c_9d4e_8075);
        let mut unit = || Unit::new_normalize(Vector3::from_fn(|_, _| uniform() - 0.5));
        let mut pose = || {
            let (offset, axis) = (unit(), unit());
            Isometry3::from_parts(
                Translation3::from(offset.into_inner() * 0.3),
                UnitQuaternion::from_axis_angle(&axis, 2.0),
            )
        };
        let (mount, origins, tool) = (pose(), std::array::from_fn(|_| pose()), pose());
        // The axes: each origin's rotated x axis, as random as the origins.
        let axes = origins.map(|o: Isometry3<f64>| Unit::new_normalize(o.rotation * Vector3::x()));
        let spec = ArmSpec {
            mount,
            origins,
            axes,
            tool,
            lower: [-3.0; 6].into(),
            upper: [3.0; 6].into(),
            max_velocity: [1.0; 6].into(),
            opw: OpwParams {
                a1: 0.0,
                a2: 0.0,
                b: 0.0,
                c1: 0.0,
                c2: 0.0,
                c3: 0.0,
                c4: 0.0,
            },
        };
        let arm = Arm::new(spec.clone());
        let mut uniform = crate::sweep(7);
        for _ in 0..100 {
            let q: Joints = Joints::from_fn(|_, _| 6.0 * uniform() - 3.0);
            let mut t = spec.mount;
            let frames = arm.link_frames(&q);
            for i in 0..6 {
                t = t * spec.origins[i] * UnitQuaternion::from_axis_angle(&spec.axes[i], q[i]);
                let d = frames[1 + i].translation.vector - t.translation.vector;
                let r = frames[1 + i].rotation.angle_to(&t.rotation);
                assert!(d.norm() < 1e-14 && r < 1e-14, "joint {i}: {d} {r}");
            }
            let tip = t * spec.tool;
            assert!((frames[7].translation.vector - tip.translation.vector).norm() < 1e-14);
        }
    }
}
