//! The simulated robot: a base that follows body-frame velocity commands through a first-order
//! lag with wheel slip and noise, its drifting odometry, and the shake of camera and nozzle.

use nalgebra::{Vector2, Vector3};

/// The true base and its odometry.
#[derive(Debug, Clone)]
pub(crate) struct Base {
    /// True pose in the world.
    pub pose: Vector3<f64>,
    /// True body-frame velocity (vx, vy, omega).
    pub vel_body: Vector3<f64>,
    /// Pose integrated from the wheel encoders.
    pub odom: Vector3<f64>,
}

impl Base {
    /// World-frame velocity of the true base.
    #[inline]
    pub(crate) fn vel_world(&self) -> Vector3<f64> {
        let (s, c) = self.pose.z.sin_cos();
        let v = &self.vel_body;
        Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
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
        let th = self.pose.z + 0.5 * dt * v.z;
        let (s, c) = th.sin_cos();
        self.pose += Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z) * dt;
        let (vx, vy) = (v.x * (1.0 + odom_scale), v.y * (1.0 + odom_scale));
        let w = v.z + odom_drift;
        let th = self.odom.z + 0.5 * dt * w;
        let (s, c) = th.sin_cos();
        self.odom += Vector3::new(c * vx - s * vy, s * vx + c * vy, w) * dt;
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
