//! The camera's view: a marker counts as seen only when all four of its corners are inside the
//! frustum (both half-angles) and within the detection range.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::{Marker, SimConfig};

/// A pinhole view cone fixed to the base. Optical frame: z forward, x right, y down.
#[derive(Debug, Clone)]
pub(crate) struct Camera {
    /// Optical centre in the base frame (z = height above the floor).
    pos: Vector3<f64>,
    /// Columns: optical x, y, z axes expressed in the base frame.
    rot: Matrix3<f64>,
    tan_h: f64,
    tan_v: f64,
    rmin2: f64,
    rmax2: f64,
    rmax: f64,
}

impl Camera {
    pub(crate) fn new(cfg: &SimConfig) -> Self {
        let (sy, cy) = cfg.camera_yaw.sin_cos();
        let (sp, cp) = cfg.camera_pitch.sin_cos();
        let fwd = Vector3::new(cy * cp, sy * cp, -sp);
        let right = Vector3::new(sy, -cy, 0.0);
        let down = fwd.cross(&right);
        Self {
            pos: Vector3::from(cfg.camera_position),
            rot: Matrix3::from_columns(&[right, down, fwd]),
            tan_h: (cfg.camera_fov[0] / 2.0).tan(),
            tan_v: (cfg.camera_fov[1] / 2.0).tan(),
            rmin2: cfg.camera_range[0].powi(2),
            rmax2: cfg.camera_range[1].powi(2),
            rmax: cfg.camera_range[1],
        }
    }

    /// Camera optical centre in the world (xy), for a base pose and an extra xy shake.
    #[inline]
    pub(crate) fn world_xy(&self, base: &Vector3<f64>, shake: &Vector2<f64>) -> Vector2<f64> {
        super::se2::apply(base, &Vector2::new(self.pos.x, self.pos.y)) + shake
    }

    /// Whether a ground point (world xy, z = 0) is inside the view.
    #[inline]
    fn sees_point(&self, base: &Vector3<f64>, cam_xy: &Vector2<f64>, p: &Vector2<f64>) -> bool {
        let (s, c) = base.z.sin_cos();
        let (dx, dy) = (p.x - cam_xy.x, p.y - cam_xy.y);
        let d = Vector3::new(c * dx + s * dy, -s * dx + c * dy, -self.pos.z);
        let r2 = d.norm_squared();
        if r2 < self.rmin2 || r2 > self.rmax2 {
            return false;
        }
        let o = self.rot.tr_mul(&d);
        o.z > 0.0 && o.x.abs() <= self.tan_h * o.z && o.y.abs() <= self.tan_v * o.z
    }

    /// Whether a square of side `size` centred on the marker lies wholly inside the view.
    #[inline]
    pub(crate) fn sees(
        &self,
        base: &Vector3<f64>,
        cam_xy: &Vector2<f64>,
        m: &Marker,
        size: f64,
    ) -> bool {
        let half = size / 2.0;
        // Cheap reject: the centre must be within range plus the half diagonal.
        let reach = self.rmax + half * std::f64::consts::SQRT_2;
        if (m.x - cam_xy.x).powi(2) + (m.y - cam_xy.y).powi(2) > reach * reach {
            return false;
        }
        let (s, c) = m.theta.sin_cos();
        [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .iter()
            .all(|(a, b)| {
                let (lx, ly) = (a * half, b * half);
                let p = Vector2::new(m.x + c * lx - s * ly, m.y + s * lx + c * ly);
                self.sees_point(base, cam_xy, &p)
            })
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
