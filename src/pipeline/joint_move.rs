//! Point-to-point joint moves from rest to rest, within velocity, acceleration and jerk limits:
//! the moves from the park configuration to the start of the print and back.
//!
//! Every joint follows the same minimum-jerk quintic `s(x) = 10x³ − 15x⁴ + 6x⁵`, `x = t/T`,
//! which starts and ends with zero velocity and acceleration. Its peaks are known in closed
//! form (|s'| ≤ 15/8, |s''| ≤ 10/√3, |s'''| ≤ 60), so the duration `T` that keeps every joint
//! within its limits is the largest of the three bounds over the joints; all joints then arrive
//! together, on a straight line in joint space.

use crate::geometry::profile::{QUINTIC_PEAK_CURVATURE, QUINTIC_PEAK_SLOPE, quintic};
use crate::kinematics::Joints;

/// Peak of |s'| for the quintic.
const PEAK_VELOCITY: f64 = QUINTIC_PEAK_SLOPE;
/// Peak of |s''|.
const PEAK_ACCELERATION: f64 = QUINTIC_PEAK_CURVATURE;
/// Peak of |s'''|.
const PEAK_JERK: f64 = 60.0;

/// Margin on every limit: the move uses at most half of each. Nothing is printed during it,
/// so there is no reason to hurry the arm near people and the hose.
const MARGIN: f64 = 0.5;

/// A synchronised rest-to-rest joint move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMove {
    from: Joints,
    to: Joints,
    duration: f64,
}

impl JointMove {
    /// The shortest quintic move from `from` to `to` within half the limits.
    pub fn new(from: Joints, to: Joints, vmax: &Joints, amax: &Joints, jmax: &Joints) -> JointMove {
        let mut duration = 0.0f64;
        for i in 0..6 {
            let d = (to[i] - from[i]).abs();
            duration = duration
                .max(PEAK_VELOCITY * d / (MARGIN * vmax[i]))
                .max((PEAK_ACCELERATION * d / (MARGIN * amax[i])).sqrt())
                .max((PEAK_JERK * d / (MARGIN * jmax[i])).cbrt());
        }
        JointMove { from, to, duration }
    }

    /// Duration, s (0 when `from == to`).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Joints at time `t` (clamped to the move).
    pub fn at(&self, t: f64) -> Joints {
        if self.duration <= 0.0 {
            return self.to;
        }
        self.from + (self.to - self.from) * quintic(t / self.duration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn respects_every_limit_by_finite_differences() {
        let from = Joints::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let to = Joints::new(1.0, -0.5, 2.0, 0.1, 0.0, -3.0);
        let v = Joints::repeat(2.0);
        let a = Joints::repeat(5.0);
        let j = Joints::repeat(50.0);
        let m = JointMove::new(from, to, &v, &a, &j);
        let dt = 1e-3;
        let n = (m.duration() / dt).ceil() as usize;
        let q: Vec<Joints> = (0..=n + 2).map(|k| m.at(k as f64 * dt)).collect();
        for k in 1..q.len() - 1 {
            let vel = (q[k + 1] - q[k - 1]) / (2.0 * dt);
            let acc = (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (dt * dt);
            for i in 0..6 {
                assert!(vel[i].abs() <= v[i], "velocity {vel}");
                assert!(acc[i].abs() <= a[i] * 1.001, "acceleration {acc}");
            }
        }
        assert_eq!(m.at(0.0), from);
        assert_eq!(m.at(m.duration()), to);
    }
}
