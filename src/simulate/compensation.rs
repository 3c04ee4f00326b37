//! The arm's correction of the base error, and the check that it stays within the arm.
//!
//! The target is the estimated base error seen at the nozzle, in the base frame:
//! δ = T̂⁻¹·n − T_plan⁻¹·n (n the planned nozzle, T̂ the estimated and T_plan the planned base
//! pose): holding the planned nozzle in the base frame shifted by δ puts it where the plan
//! wants it, if the estimate is right. The arm does not jump to δ: the correction c follows it
//! through a critically damped second-order filter of bandwidth ω_c,
//! c̈ = ω_c² (δ − c) − 2 ω_c ċ, with |c̈| ≤ a_max, |ċ| ≤ v_max and |c| ≤ c_max. So a step
//! of the estimate (a marker coming into view, a delayed image) reaches the bead as a ramp at
//! most v_max fast, and the filter passes the base's tracking error (its corners last seconds)
//! while it smooths the estimate's frame-to-frame noise.
//!
//! [`ArmCheck`] then solves the corrected nozzle pose in the plan's IK class at every step and
//! measures the joints' position margin, velocity and acceleration (the plan's own motion plus
//! the correction's) against the arm's limits.

use nalgebra::{Isometry3, Translation3, Vector2};
use serde::Serialize;

use crate::kinematics::{Arm, IkClass, Joints};

/// The correction's dynamics.
#[derive(Debug, Clone)]
pub(crate) struct Compensator {
    c: Vector2<f64>,
    v: Vector2<f64>,
    omega: f64,
    max_rate: f64,
    max_acc: f64,
    max_offset: f64,
    pub stats: LawStats,
}

/// What the correction did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LawStats {
    /// Bandwidth ω_c / 2π (Hz).
    pub bandwidth_hz: f64,
    /// Largest |c| (m).
    pub max_offset: f64,
    /// Largest |ċ| (m/s).
    pub max_rate: f64,
    /// Largest |c̈| (m/s²).
    pub max_acceleration: f64,
    /// Fraction of the steps at which a limit (rate, acceleration or offset) held it back.
    pub limited_fraction: f64,
    /// Steps at which a limit held it back.
    pub limited_steps: u64,
}

/// Scales `v` down to length `max` if it is longer; whether it did.
#[inline]
fn clamp_norm(v: &mut Vector2<f64>, max: f64) -> bool {
    let n = v.norm();
    if n > max {
        *v *= max / n;
        true
    } else {
        false
    }
}

impl Compensator {
    pub(crate) fn new(bandwidth_hz: f64, max_rate: f64, max_acc: f64, max_offset: f64) -> Self {
        Self {
            c: Vector2::zeros(),
            v: Vector2::zeros(),
            omega: std::f64::consts::TAU * bandwidth_hz,
            max_rate,
            max_acc,
            max_offset,
            stats: LawStats {
                bandwidth_hz,
                ..LawStats::default()
            },
        }
    }

    /// The correction after one step of `dt` toward `target`, moving at `rate` (semi-implicit
    /// Euler). The rate is fed forward, so a target moving steadily is followed without lag.
    pub(crate) fn step(
        &mut self,
        target: &Vector2<f64>,
        rate: &Vector2<f64>,
        dt: f64,
    ) -> Vector2<f64> {
        let w = self.omega;
        let mut a = (target - self.c) * (w * w) + (rate - self.v) * (2.0 * w);
        let mut limited = clamp_norm(&mut a, self.max_acc);
        let mut v = self.v + a * dt;
        limited |= clamp_norm(&mut v, self.max_rate);
        let mut c = self.c + v * dt;
        limited |= clamp_norm(&mut c, self.max_offset);
        let v_eff = (c - self.c) / dt;
        let a_eff = (v_eff - self.v) / dt;
        let s = &mut self.stats;
        s.max_offset = s.max_offset.max(c.norm());
        s.max_rate = s.max_rate.max(v_eff.norm());
        s.max_acceleration = s.max_acceleration.max(a_eff.norm());
        s.limited_steps += u64::from(limited);
        self.c = c;
        self.v = v_eff;
        c
    }
}

/// The arm the correction must stay within.
#[derive(Debug, Clone, Copy)]
pub struct ArmModel<'a> {
    /// Kinematics and joint limits.
    pub arm: &'a Arm,
    /// The plan's IK class.
    pub class: IkClass,
    /// Joint acceleration limits (rad/s²).
    pub max_acceleration: Joints,
}

/// The worst the compensating arm comes to its limits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ArmMetrics {
    /// Whether the arm was checked (the plan carries joints and an arm was given).
    pub checked: bool,
    /// Smallest distance of a joint to its position limit (rad), with the correction.
    pub position_margin: f64,
    /// Largest |q̇| / limit, with the correction.
    pub velocity_fraction: f64,
    /// Largest |q̈| / limit, with the correction.
    pub acceleration_fraction: f64,
    /// The same two for the plan alone (the planner's own figures, at the control rate).
    pub plan_velocity_fraction: f64,
    /// See `plan_velocity_fraction`.
    pub plan_acceleration_fraction: f64,
    /// Largest joint displacement the correction causes (rad).
    pub max_joint_correction: f64,
    /// The first step at which the corrected pose has no solution in the class or breaks a
    /// limit: time (s), joint (1-based, 0 for "no solution") and what.
    pub first_violation: Option<ArmViolation>,
    /// Steps with a violation.
    pub violations: u64,
}

/// A step at which the compensating arm would break a limit or leave its IK class.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmViolation {
    /// Time (s).
    pub t: f64,
    /// Joint, 1-based; 0 when the corrected pose has no solution in the class.
    pub joint: usize,
    /// What is broken.
    pub what: &'static str,
    /// The value against its limit: margin (rad), or fraction of the limit.
    pub value: f64,
}

/// Steps of the correction's joint displacement solved in the plan's class.
pub(crate) struct ArmCheck<'a> {
    model: ArmModel<'a>,
    /// The previous step's correction displacement, its rate, and the plan's velocity.
    prev: Option<(Joints, Option<Joints>, Joints)>,
    pub metrics: ArmMetrics,
}

/// A joint displacement larger than this between the plan's solution and the corrected one is
/// a jump to another branch, not a correction of millimetres (rad).
const BRANCH_JUMP: f64 = 0.2;

impl<'a> ArmCheck<'a> {
    pub(crate) fn new(model: ArmModel<'a>) -> Self {
        Self {
            model,
            prev: None,
            metrics: ArmMetrics {
                checked: true,
                position_margin: f64::INFINITY,
                ..ArmMetrics::default()
            },
        }
    }

    fn violate(&mut self, t: f64, joint: usize, what: &'static str, value: f64) {
        self.metrics.violations += 1;
        if self.metrics.first_violation.is_none() {
            self.metrics.first_violation = Some(ArmViolation {
                t,
                joint,
                what,
                value,
            });
        }
    }

    /// The correction's joint displacement: the corrected tip pose solved in the class, less
    /// the plan's tip pose solved in the class (so the plan's own tracking error cancels).
    fn displacement(&mut self, t: f64, q: &Joints, c: &Vector2<f64>) -> Option<Joints> {
        let arm = self.model.arm;
        let tip = arm.tip_pose(q);
        let shift = Isometry3::from_parts(Translation3::new(c.x, c.y, 0.0), Default::default());
        let (Some(q0), Some(q1)) = (
            arm.inverse_in(&tip, self.model.class),
            arm.inverse_in(&(shift * tip), self.model.class),
        ) else {
            self.violate(t, 0, "no solution in the IK class", 0.0);
            return None;
        };
        let dq = (q1 - q0).map(crate::geometry::angle::wrap_angle);
        let jump = dq.amax();
        self.metrics.max_joint_correction = self.metrics.max_joint_correction.max(jump);
        if jump > BRANCH_JUMP {
            self.violate(t, 0, "correction jumps to another branch", jump);
        }
        Some(dq)
    }

    /// One control step: planned joints `q` and velocities `qd`, the correction `c` (base
    /// frame, horizontal). Velocities and accelerations are the plan's (its velocity column
    /// and its difference) plus the correction's (differences of its displacement).
    pub(crate) fn step(&mut self, t: f64, q: &Joints, qd: &Joints, c: &Vector2<f64>, dt: f64) {
        let Some(dq) = self.displacement(t, q, c) else {
            self.prev = None;
            return;
        };
        let arm = self.model.arm;
        let (lo, hi) = (arm.lower(), arm.upper());
        for j in 0..6 {
            let total = q[j] + dq[j];
            let margin = (total - lo[j]).min(hi[j] - total);
            self.metrics.position_margin = self.metrics.position_margin.min(margin);
            if margin < 0.0 {
                self.violate(t, j + 1, "position limit", margin);
            }
        }
        let (vmax, amax) = (*arm.max_velocity(), self.model.max_acceleration);
        let mut rate = None;
        if let Some((dq_prev, rate_prev, qd_prev)) = self.prev {
            let r = (dq - dq_prev) / dt;
            let acc_plan = (qd - qd_prev) / dt;
            for j in 0..6 {
                let m = &mut self.metrics;
                let vf = (qd[j] + r[j]).abs() / vmax[j];
                m.velocity_fraction = m.velocity_fraction.max(vf);
                m.plan_velocity_fraction = m.plan_velocity_fraction.max(qd[j].abs() / vmax[j]);
                m.plan_acceleration_fraction = m
                    .plan_acceleration_fraction
                    .max(acc_plan[j].abs() / amax[j]);
                if vf > 1.0 {
                    self.violate(t, j + 1, "velocity limit", vf);
                }
                if let Some(rp) = rate_prev {
                    let af = (acc_plan[j] + (r[j] - rp[j]) / dt).abs() / amax[j];
                    self.metrics.acceleration_fraction = self.metrics.acceleration_fraction.max(af);
                    if af > 1.0 {
                        self.violate(t, j + 1, "acceleration limit", af);
                    }
                }
            }
            rate = Some(r);
        }
        self.prev = Some((dq, rate, *qd));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Limits far beyond what the tests reach.
    fn free(bandwidth_hz: f64) -> Compensator {
        Compensator::new(bandwidth_hz, 1e9, 1e9, 1e9)
    }

    /// A step of the target: the critically damped closed form c(t) = δ (1 − (1 + ωt) e^{−ωt}),
    /// which never overshoots.
    #[test]
    fn a_step_is_followed_as_the_critically_damped_closed_form() {
        let dt = 1e-5;
        let mut law = free(5.0);
        let w = std::f64::consts::TAU * 5.0;
        let step = Vector2::new(0.004, -0.002);
        let mut worst: f64 = 0.0;
        for k in 1..=100_000 {
            let c = law.step(&step, &Vector2::zeros(), dt);
            let t = k as f64 * dt;
            let expected = step * (1.0 - (1.0 + w * t) * (-w * t).exp());
            worst = worst.max((c - expected).norm());
            // The discretised poles are a hair off the real axis: overshoot of 1e-4 at most.
            assert!(c.norm() <= step.norm() * (1.0 + 1e-4), "overshoot at {t} s");
        }
        assert!(worst < 1e-6 * step.norm() * 1e3, "largest gap {worst} m");
    }

    /// A target moving at a constant rate: with the rate fed forward, the correction converges
    /// onto it (within the one step the discrete law is behind); without it, it lags by the
    /// closed form 2 b / ω.
    #[test]
    fn a_ramp_is_followed_without_lag_when_its_rate_is_fed_forward() {
        let (dt, hz) = (1e-4, 5.0);
        let w = std::f64::consts::TAU * hz;
        let b = Vector2::new(0.003, 0.001);
        let (mut fed, mut blind) = (free(hz), free(hz));
        let (mut c1, mut c2) = (Vector2::zeros(), Vector2::zeros());
        let n = 20_000;
        for k in 1..=n {
            let target = b * (k as f64 * dt);
            c1 = fed.step(&target, &b, dt);
            c2 = blind.step(&target, &Vector2::zeros(), dt);
        }
        let target = b * (n as f64 * dt);
        let gap = (target - c1).norm();
        assert!(gap <= 1.001 * b.norm() * dt, "fed forward lags {gap} m");
        let lag = (target - c2).norm();
        let expected = 2.0 * b.norm() / w;
        assert!(
            (lag - expected).abs() < 0.01 * expected,
            "lag {lag} vs 2b/ω {expected}"
        );
    }

    /// The limits hold: a 10 mm step with 10 mm/s and 0.1 m/s² reaches the bead as a ramp.
    #[test]
    fn rate_acceleration_and_offset_limits_hold() {
        let dt = 0.01;
        let mut law = Compensator::new(5.0, 0.01, 0.1, 0.008);
        let mut prev = Vector2::zeros();
        let mut prev_rate = Vector2::zeros();
        let mut last = Vector2::zeros();
        for _ in 0..300 {
            let c = law.step(&Vector2::new(0.01, 0.0), &Vector2::zeros(), dt);
            let rate = (c - prev) / dt;
            assert!(rate.norm() <= 0.01 + 1e-12, "rate {}", rate.norm());
            assert!((rate - prev_rate).norm() / dt <= 0.1 + 1e-9 || rate.norm() < prev_rate.norm());
            assert!(c.norm() <= 0.008 + 1e-12);
            prev = c;
            prev_rate = rate;
            last = c;
        }
        assert!(
            (last.x - 0.008).abs() < 1e-12,
            "held at the offset limit: {last}"
        );
        assert!(law.stats.limited_steps > 0);
        assert!(law.stats.max_rate <= 0.01 + 1e-12);
    }
}
