//! The camera: which markers it sees, and what it measures of them.
//!
//! A pinhole camera fixed to the base, its intrinsics from the field of view and the image
//! size. A marker counts as seen only when all four of its corners are inside the image and
//! within the detection range. A seen marker is measured as the software would: each corner's
//! pixel (projected through the true, shaken camera) gets Gaussian noise, is cast back onto the
//! floor through the nominal camera the software knows, and the marker's pose in the base frame
//! is fitted to the four floor points, weighted by how each pixel's noise spreads on the floor.
//! The measurement's covariance comes out of the same geometry: far corners and the view's
//! depth direction are noisier, and a single small marker gives a poor heading.

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::{Marker, SimConfig};
use crate::kinematics::BasePose;

/// A marker's pose in the base frame as the camera measured it, with its covariance for a
/// corner noise of one pixel (scale by σ² for the filter's assumed σ).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Detection {
    /// (x, y, heading) of the marker in the base frame.
    pub z: Vector3<f64>,
    /// Covariance of `z` per px² of corner noise.
    pub unit_cov: Matrix3<f64>,
}

/// A pinhole view fixed to the base. Optical frame: z forward, x right, y down.
#[derive(Debug, Clone)]
pub(crate) struct Camera {
    /// Optical centre in the base frame (z = height above the floor).
    pos: Vector3<f64>,
    /// Columns: optical x, y, z axes expressed in the base frame.
    rot: Matrix3<f64>,
    tan_h: f64,
    tan_v: f64,
    /// Focal lengths (px).
    fx: f64,
    fy: f64,
    rmin2: f64,
    rmax2: f64,
    rmax: f64,
}

/// Corner offsets of a unit marker in its own frame, counter-clockwise.
const CORNERS: [(f64, f64); 4] = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)];

impl Camera {
    pub(crate) fn new(cfg: &SimConfig) -> Self {
        let (sy, cy) = cfg.camera_yaw.sin_cos();
        let (sp, cp) = cfg.camera_pitch.sin_cos();
        let fwd = Vector3::new(cy * cp, sy * cp, -sp);
        let right = Vector3::new(sy, -cy, 0.0);
        let down = fwd.cross(&right);
        let tan_h = (cfg.camera_fov[0] / 2.0).tan();
        let tan_v = (cfg.camera_fov[1] / 2.0).tan();
        Self {
            pos: Vector3::from(cfg.camera_position),
            rot: Matrix3::from_columns(&[right, down, fwd]),
            tan_h,
            tan_v,
            fx: cfg.camera_resolution[0] / 2.0 / tan_h,
            fy: cfg.camera_resolution[1] / 2.0 / tan_v,
            rmin2: cfg.camera_range[0].powi(2),
            rmax2: cfg.camera_range[1].powi(2),
            rmax: cfg.camera_range[1],
        }
    }

    /// Camera optical centre in the world (xy), for a base pose and an extra xy shake.
    #[inline]
    pub(crate) fn world_xy(&self, base: &BasePose, shake: &Vector2<f64>) -> Vector2<f64> {
        base.transform_point(&self.pos.xy()) + shake
    }

    /// The ray from the optical centre to a floor point (world xy), in the base frame's axes.
    #[inline]
    fn ray_to(&self, base: &BasePose, cam_xy: &Vector2<f64>, p: &Vector2<f64>) -> Vector3<f64> {
        let d = base.unrotate(&(p - cam_xy));
        Vector3::new(d.x, d.y, -self.pos.z)
    }

    /// Whether a ground point (world xy, z = 0) is inside the view.
    #[inline]
    fn sees_point(&self, base: &BasePose, cam_xy: &Vector2<f64>, p: &Vector2<f64>) -> bool {
        let d = self.ray_to(base, cam_xy, p);
        let r2 = d.norm_squared();
        if r2 < self.rmin2 || r2 > self.rmax2 {
            return false;
        }
        let o = self.rot.tr_mul(&d);
        o.z > 0.0 && o.x.abs() <= self.tan_h * o.z && o.y.abs() <= self.tan_v * o.z
    }

    /// The world positions of a marker's four corners.
    #[inline]
    fn corners(m: &Marker, size: f64) -> [Vector2<f64>; 4] {
        let pose = BasePose {
            x: m.x,
            y: m.y,
            theta: m.theta,
        };
        let half = size / 2.0;
        CORNERS.map(|(a, b)| pose.transform_point(&Vector2::new(a * half, b * half)))
    }

    /// Whether a square of side `size` centred on the marker lies wholly inside the view.
    #[inline]
    pub(crate) fn sees(
        &self,
        base: &BasePose,
        cam_xy: &Vector2<f64>,
        m: &Marker,
        size: f64,
    ) -> bool {
        // Cheap reject: the centre must be within range plus the half diagonal.
        let reach = self.rmax + size / 2.0 * std::f64::consts::SQRT_2;
        if (m.x - cam_xy.x).powi(2) + (m.y - cam_xy.y).powi(2) > reach * reach {
            return false;
        }
        Self::corners(m, size)
            .iter()
            .all(|p| self.sees_point(base, cam_xy, p))
    }

    /// The measurement of a marker in view: the true camera (base pose and shake) images its
    /// true corners with `sigma` px of noise; the nominal camera casts them back to the floor.
    pub(crate) fn detect(
        &self,
        base: &BasePose,
        cam_xy: &Vector2<f64>,
        m: &Marker,
        size: f64,
        sigma: f64,
        rng: &mut ChaCha8Rng,
    ) -> Detection {
        let world = Self::corners(m, size);
        let mut floor = [Vector2::zeros(); 4];
        let mut spread = [Matrix2::zeros(); 4];
        for (j, p) in world.iter().enumerate() {
            let o = self.rot.tr_mul(&self.ray_to(base, cam_xy, p));
            let nu: f64 = rng.sample(StandardNormal);
            let nv: f64 = rng.sample(StandardNormal);
            let u = self.fx * o.x / o.z + sigma * nu;
            let v = self.fy * o.y / o.z + sigma * nv;
            let (q, jac) = self.back_project(u, v);
            floor[j] = q;
            spread[j] = jac * jac.transpose();
        }
        let half = size / 2.0;
        let template = CORNERS.map(|(a, b)| Vector2::new(a * half, b * half));
        fit_square(&floor, &spread, &template)
    }

    /// The floor point (base frame) seen at pixel (u, v) from the principal point, through the
    /// nominal camera, and its derivative with respect to (u, v).
    fn back_project(&self, u: f64, v: f64) -> (Vector2<f64>, Matrix2<f64>) {
        let ru = self.rot.column(0) / self.fx;
        let rv = self.rot.column(1) / self.fy;
        let ray = ru * u + rv * v + self.rot.column(2);
        // A corner imaged in view lies below the horizon, so the ray points down.
        let s = -self.pos.z / ray.z.min(-1e-9);
        let q = Vector2::new(self.pos.x + s * ray.x, self.pos.y + s * ray.y);
        let ds_du = self.pos.z * ru.z / (ray.z * ray.z);
        let ds_dv = self.pos.z * rv.z / (ray.z * ray.z);
        let jac = Matrix2::new(
            ds_du * ray.x + s * ru.x,
            ds_dv * ray.x + s * rv.x,
            ds_du * ray.y + s * ru.y,
            ds_dv * ray.y + s * rv.y,
        );
        (q, jac)
    }

    /// Where the ray through normalised image coordinates (tan x, tan y) meets the floor, in
    /// the base frame, if it points down.
    pub(crate) fn ground_point(&self, u: f64, v: f64) -> Option<Vector2<f64>> {
        let dir = self.rot * Vector3::new(u * self.tan_h, v * self.tan_v, 1.0);
        if dir.z >= -1e-9 {
            return None;
        }
        let s = -self.pos.z / dir.z;
        Some(Vector2::new(self.pos.x + s * dir.x, self.pos.y + s * dir.y))
    }
}

/// The pose (x, y, heading) of a square whose corners `template` (its own frame) best match
/// the floor points `q`, each with covariance `spread` (per px²): weighted least squares by
/// Gauss–Newton from the unweighted (Procrustes) fit, and the fit's covariance.
fn fit_square(
    q: &[Vector2<f64>; 4],
    spread: &[Matrix2<f64>; 4],
    template: &[Vector2<f64>; 4],
) -> Detection {
    let centre = q.iter().sum::<Vector2<f64>>() / 4.0;
    let (mut dot, mut cross) = (0.0, 0.0);
    for (p, c) in q.iter().zip(template) {
        let r = p - centre;
        dot += c.dot(&r);
        cross += c.x * r.y - c.y * r.x;
    }
    let mut z = Vector3::new(centre.x, centre.y, cross.atan2(dot));
    let weights = spread.map(|s| s.try_inverse().unwrap_or_else(Matrix2::identity));
    let mut normal = Matrix3::identity();
    for _ in 0..3 {
        let (s, c) = z.z.sin_cos();
        let mut a = Matrix3::zeros();
        let mut g = Vector3::zeros();
        for j in 0..4 {
            let t = template[j];
            let model = Vector2::new(z.x + c * t.x - s * t.y, z.y + s * t.x + c * t.y);
            let r = q[j] - model;
            let jac = Matrix2x3::new(1.0, 0.0, -s * t.x - c * t.y, 0.0, 1.0, c * t.x - s * t.y);
            let jw = jac.transpose() * weights[j];
            a += jw * jac;
            g += jw * r;
        }
        normal = a;
        let Some(step) = a.try_inverse().map(|inv| inv * g) else {
            break;
        };
        z += step;
        if step.norm() < 1e-12 {
            break;
        }
    }
    Detection {
        z,
        unit_cov: normal.try_inverse().unwrap_or_else(Matrix3::identity),
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    /// Without noise the fit returns the marker's exact pose in the base frame; with noise the
    /// spread of many fits matches the covariance the fit reports (an independent estimate of
    /// the same quantity), within sampling error.
    #[test]
    fn fitted_pose_is_exact_without_noise_and_its_covariance_matches_the_scatter() {
        let cfg = SimConfig::default();
        let cam = Camera::new(&cfg);
        let base = BasePose {
            x: 1.0,
            y: 2.0,
            theta: 0.3,
        };
        let cam_xy = cam.world_xy(&base, &Vector2::zeros());
        let rel = BasePose {
            x: -1.1,
            y: 0.2,
            theta: 0.4,
        };
        let w = base.compose(&rel);
        let m = Marker {
            id: 0,
            x: w.x,
            y: w.y,
            theta: w.theta,
        };
        assert!(cam.sees(&base, &cam_xy, &m, cfg.marker_size));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let d = cam.detect(&base, &cam_xy, &m, cfg.marker_size, 0.0, &mut rng);
        assert!((d.z - rel.vector()).norm() < 1e-9, "{} vs {:?}", d.z, rel);
        let n = 20_000;
        let sigma = 0.5;
        let mut mean = Vector3::zeros();
        let mut zs = Vec::with_capacity(n);
        for _ in 0..n {
            let z = cam
                .detect(&base, &cam_xy, &m, cfg.marker_size, sigma, &mut rng)
                .z;
            mean += z;
            zs.push(z);
        }
        mean /= n as f64;
        let mut cov = Matrix3::zeros();
        for z in &zs {
            cov += (z - mean) * (z - mean).transpose();
        }
        cov /= (n - 1) as f64;
        let expected = d.unit_cov * sigma * sigma;
        for a in 0..3 {
            let rel_err = (cov[(a, a)] - expected[(a, a)]).abs() / expected[(a, a)];
            assert!(rel_err < 0.05, "axis {a}: {cov} vs {expected}");
        }
        // The heading of one 12 cm marker is its weak part: several mrad for half a pixel.
        assert!(expected[(2, 2)].sqrt() > 2e-3, "{expected}");
    }
}
