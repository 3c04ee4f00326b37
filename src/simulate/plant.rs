//! The simulated robot: a base that follows body-frame velocity commands through a first-order
//! lag with wheel slip and noise, its drifting odometry, and the shake of camera and nozzle.

use nalgebra::{Vector2, Vector3};

use crate::kinematics::BasePose;

/// The true base and its odometry.
#[derive(Debug, Clone)]
pub(crate) struct Base {
    /// True pose in the world.
    pub pose: BasePose,
    /// True body-frame velocity (vx, vy, omega).
    pub vel_body: Vector3<f64>,
    /// Pose integrated from the wheel encoders.
    pub odom: BasePose,
}

/// Moves `pose` by the body velocity `v` over `dt`, at the mid-step heading.
#[inline]
fn integrate(pose: &mut BasePose, v: &Vector3<f64>, dt: f64) {
    let mid = BasePose {
        theta: pose.theta + 0.5 * dt * v.z,
        ..*pose
    };
    let d = mid.rotate(&v.xy()) * dt;
    pose.x += d.x;
    pose.y += d.y;
    pose.theta += v.z * dt;
}

impl Base {
    /// World-frame velocity of the true base.
    #[inline]
    pub(crate) fn vel_world(&self) -> Vector3<f64> {
        let v = self.pose.rotate(&self.vel_body.xy());
        Vector3::new(v.x, v.y, self.vel_body.z)
    }

    /// One step: the velocity relaxes towards `target` (body frame) with time constant `tau`,
    /// then pose and odometry are integrated at the mid-step heading.
    #[inline]
    pub(crate) fn step(
        &mut self,
        target: &Vector3<f64>,
        tau: f64,
        dt: f64,
        odom_scale: f64,
        odom_drift: f64,
    ) {
        let alpha = if tau > 0.0 {
            1.0 - (-dt / tau).exp()
        } else {
            1.0
        };
        self.vel_body += (target - self.vel_body) * alpha;
        let v = self.vel_body;
        integrate(&mut self.pose, &v, dt);
        let measured = Vector3::new(
            v.x * (1.0 + odom_scale),
            v.y * (1.0 + odom_scale),
            v.z + odom_drift,
        );
        integrate(&mut self.odom, &measured, dt);
    }
}

/// A damped 2-D oscillator driven by acceleration beyond a threshold: the shake of a point
/// (camera or nozzle) on its mount. Its static deflection is `gain` metres per m/s².
#[derive(Debug, Clone, Default)]
pub(crate) struct Shake {
    pub d: Vector2<f64>,
    v: Vector2<f64>,
}

impl Shake {
    /// Semi-implicit Euler, stable while ω·dt < 2 (the config keeps it below π/2).
    #[inline]
    pub(crate) fn step(
        &mut self,
        acc: &Vector2<f64>,
        gain: f64,
        omega: f64,
        zeta: f64,
        thr: f64,
        dt: f64,
    ) {
        let n = acc.norm();
        let drive = if n > thr && gain > 0.0 {
            acc * ((n - thr) / n)
        } else {
            Vector2::zeros()
        };
        let a = -2.0 * zeta * omega * self.v - omega * omega * (self.d + gain * drive);
        self.v += a * dt;
        self.d += self.v * dt;
    }
}
