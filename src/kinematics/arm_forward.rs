//! Forward kinematics of the URDF chain: tip pose, link frames, wrist centre, Jacobian.

use super::Joints;
use super::arm::Arm;
use nalgebra::{Isometry3, Matrix6, Point3};

impl Arm {
    /// Frames of J1 … J6 (each joint's child link) in the `base_link` frame.
    #[inline]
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
    /// rotation's zero translation left out, the same numbers with one quaternion-vector
    /// product fewer (a tenth of a plan at 1 kHz).
    #[inline]
    fn joint_step(&self, t: &Isometry3<f64>, i: usize, a: f64) -> Isometry3<f64> {
        let o = &self.origins[i];
        Isometry3::from_parts(
            (t.translation.vector + t.rotation * o.translation.vector).into(),
            t.rotation * o.rotation * self.joint_quaternion(i, a),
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
        let frames = self.joint_frames(q);
        let tip = frames[5] * self.tool;
        let p = tip.translation.vector;
        let mut j = Matrix6::zeros();
        for (i, f) in frames.iter().enumerate() {
            let z = f.rotation * self.axes[i].into_inner();
            let v = z.cross(&(p - f.translation.vector));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (tip, j)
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
        let z = flange.rotation * nalgebra::Vector3::z();
        Point3::from(flange.translation.vector - z * self.opw.c4)
    }
}
