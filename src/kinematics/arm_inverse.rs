//! Inverse kinematics of the arm: closed-form OPW solutions wrapped into the joint limits,
//! the IK class of a joint vector, and its distances to the three singularities.

use super::Joints;
use super::arm::Arm;
use super::ik_class::{Elbow, IkClass, Shoulder, Wrist};
use super::opw::wrap_pi;
use nalgebra::Isometry3;
use std::f64::consts::PI;

/// Distances of a joint vector to the three singularities that separate IK classes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularityMargins {
    /// Distance of `q5` (rad) from the nearest wrist singularity (`q5 = 0` or `±π`).
    pub wrist: f64,
    /// Distance (rad) of `q3` from the stretched-elbow angle `−psi3` (or the folded one,
    /// `π − psi3`, which the VS-087 limits never reach).
    pub elbow: f64,
    /// Horizontal distance (m) of the wrist centre from the J1 axis (its distance from the
    /// shoulder singularity, for b = 0).
    pub shoulder: f64,
}

impl SingularityMargins {
    /// True if any margin is below its threshold (`rad`, `rad`, `m`).
    pub fn any_below(&self, wrist: f64, elbow: f64, shoulder: f64) -> bool {
        self.wrist < wrist || self.elbow < elbow || self.shoulder < shoulder
    }
}

impl Arm {
    /// All closed-form solutions for a `nozzle_tip` pose in the `base_link` frame, indexed by
    /// [`IkClass::index`].
    ///
    /// Each angle is first wrapped into (−π, π]; if that is outside the joint's limits, the
    /// value ±2π is tried (this matters for J4 and J6, whose ranges exceed ±π). `None` if the
    /// pose is out of reach or the solution is outside the limits.
    pub fn inverse(&self, tip: &Isometry3<f64>) -> [Option<Joints>; 8] {
        let flange = self.mount_inv * tip * self.tool_inv;
        let mut sols = self.opw.inverse(&flange);
        for s in sols.iter_mut() {
            *s = s.and_then(|q| self.wrap_into_limits(&q));
        }
        sols
    }

    /// [`Arm::inverse`] of one class alone (the same joints, a third of the work).
    pub fn inverse_in(&self, tip: &Isometry3<f64>, class: IkClass) -> Option<Joints> {
        let flange = self.mount_inv * tip * self.tool_inv;
        let q = self.opw.inverse_in(&flange, class)?;
        self.wrap_into_limits(&q)
    }

    /// The representative of `q` (each joint modulo 2π) inside the limits: wrapped into
    /// (−π, π], then ±2π if needed. `None` if no representative fits.
    pub fn wrap_into_limits(&self, q: &Joints) -> Option<Joints> {
        let mut out = Joints::zeros();
        for i in 0..6 {
            let a = wrap_pi(q[i]);
            let (lo, hi) = (self.lower[i], self.upper[i]);
            out[i] = [a, a + 2.0 * PI, a - 2.0 * PI]
                .into_iter()
                .find(|v| *v >= lo && *v <= hi)?;
        }
        Some(out)
    }

    /// True if every joint is within its position limits.
    pub fn within_limits(&self, q: &Joints) -> bool {
        self.outside_limits(q).is_none()
    }

    /// The first joint of `q` outside its position limits, if any.
    pub fn outside_limits(&self, q: &Joints) -> Option<usize> {
        (0..6).find(|&i| !(q[i] >= self.lower[i] && q[i] <= self.upper[i]))
    }

    /// The IK class of a joint vector, consistent with [`Arm::inverse`]:
    /// `class_of(inverse(p)[c.index()]) == c`. On a singularity the tie goes to front, up
    /// and no-flip.
    pub fn class_of(&self, q: &Joints) -> IkClass {
        self.posture(q).class()
    }

    /// Distances to the wrist, elbow and shoulder singularities (see [`SingularityMargins`]).
    pub fn singularity_margins(&self, q: &Joints) -> SingularityMargins {
        self.posture(q).margins(self.opw.b)
    }

    /// [`Arm::class_of`] and [`Arm::singularity_margins`] at once, for the per-sample checks:
    /// they share their trigonometry.
    pub fn class_and_margins(&self, q: &Joints) -> (IkClass, SingularityMargins) {
        let p = self.posture(q);
        (p.class(), p.margins(self.opw.b))
    }

    fn posture(&self, q: &Joints) -> Posture {
        Posture {
            reach: self.opw.shoulder_reach(q[1], q[2], &self.forearm),
            bend: wrap_pi(q[2] + self.forearm.psi3),
            q5: wrap_pi(q[4]),
        }
    }
}

/// What decides the IK class: the wrist centre's signed reach from the J1 axis, the elbow's
/// bend from stretched and the wrist angle, the last two wrapped into (−π, π].
struct Posture {
    reach: f64,
    bend: f64,
    q5: f64,
}

impl Posture {
    fn class(&self) -> IkClass {
        let shoulder = if self.reach >= 0.0 {
            Shoulder::Front
        } else {
            Shoulder::Back
        };
        let up = if shoulder == Shoulder::Front {
            self.bend >= 0.0
        } else {
            self.bend <= 0.0
        };
        IkClass {
            shoulder,
            elbow: if up { Elbow::Up } else { Elbow::Down },
            wrist: if self.q5 >= 0.0 {
                Wrist::NoFlip
            } else {
                Wrist::Flip
            },
        }
    }

    fn margins(&self, b: f64) -> SingularityMargins {
        let (q5, bend) = (self.q5.abs(), self.bend.abs());
        SingularityMargins {
            wrist: q5.min(PI - q5),
            elbow: bend.min(PI - bend),
            // Lengths of a metre: `hypot`'s guard against overflow is not needed.
            shoulder: (self.reach * self.reach + b * b).sqrt(),
        }
    }
}
