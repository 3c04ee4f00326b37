//! The paper's localisation filter (§III-C): a Kalman filter on the planar pose, predicted
//! with the commands (x_{k+1} = x_k + Δu_k + w¹) and corrected by marker measurements.
//!
//! All markers seen in one frame form the stacked measurement z = [x^p_1 … x^p_M] with
//! H = [I … I]ᵀ and block-diagonal noise diag(R, …, R). Because the blocks are independent,
//! the stacked update equals M sequential 3×3 updates exactly, which is how it is computed:
//! fixed-size matrices, no allocation.

use nalgebra::{Matrix3, Vector3};

use super::se2::wrap;

/// Filter state: the estimated pose and its covariance.
#[derive(Debug, Clone)]
pub(crate) struct Ekf {
    pub x: Vector3<f64>,
    pub p: Matrix3<f64>,
    q: Matrix3<f64>,
    r: Matrix3<f64>,
}

fn diag_sq(s: [f64; 3]) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(s[0] * s[0], s[1] * s[1], s[2] * s[2]))
}

impl Ekf {
    pub(crate) fn new(x0: Vector3<f64>, p0: [f64; 3], q: [f64; 3], r: [f64; 3]) -> Self {
        Self {
            x: x0,
            p: diag_sq(p0),
            q: diag_sq(q),
            r: diag_sq(r),
        }
    }

    /// x ← x + Δu, P ← P + Q (A = I).
    #[inline]
    pub(crate) fn predict(&mut self, u: &Vector3<f64>, dt: f64) {
        self.x += u * dt;
        self.p += self.q;
    }

    /// One 3×3 block of the stacked update (H = I), Joseph form for a symmetric P.
    #[inline]
    pub(crate) fn update(&mut self, z: &Vector3<f64>) {
        let mut y = z - self.x;
        y.z = wrap(y.z);
        let s = self.p + self.r;
        let Some(s_inv) = s.try_inverse() else { return };
        let k = self.p * s_inv;
        self.x += k * y;
        let ik = Matrix3::identity() - k;
        self.p = ik * self.p * ik.transpose() + k * self.r * k.transpose();
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;

    /// The sequential 3×3 updates equal the paper's stacked update with diag(R, …, R).
    #[test]
    fn sequential_updates_equal_the_stacked_update() {
        let x0 = Vector3::new(1.0, 2.0, 0.3);
        let mut ekf = Ekf::new(x0, [0.02, 0.03, 0.01], [0.0; 3], [0.004, 0.005, 0.006]);
        ekf.p[(0, 1)] = 1e-4;
        ekf.p[(1, 0)] = 1e-4;
        let (p0, r) = (ekf.p, ekf.r);
        let zs = [
            Vector3::new(1.01, 1.98, 0.31),
            Vector3::new(0.995, 2.01, 0.295),
            Vector3::new(1.003, 2.004, 0.302),
        ];
        for z in &zs {
            ekf.update(z);
        }
        let m = zs.len();
        let mut h = DMatrix::zeros(3 * m, 3);
        let mut rr = DMatrix::zeros(3 * m, 3 * m);
        let mut y = DVector::zeros(3 * m);
        for (i, z) in zs.iter().enumerate() {
            for a in 0..3 {
                h[(3 * i + a, a)] = 1.0;
                y[3 * i + a] = z[a] - x0[a];
                for b in 0..3 {
                    rr[(3 * i + a, 3 * i + b)] = r[(a, b)];
                }
            }
        }
        let p = DMatrix::from_iterator(3, 3, p0.iter().copied());
        let s = &h * &p * h.transpose() + rr;
        let k = &p * h.transpose() * s.try_inverse().unwrap();
        let x = DVector::from_iterator(3, x0.iter().copied()) + &k * y;
        let p1 = (DMatrix::identity(3, 3) - &k * &h) * &p;
        for a in 0..3 {
            assert!((ekf.x[a] - x[a]).abs() < 1e-12, "{} vs {}", ekf.x, x);
            for b in 0..3 {
                assert!((ekf.p[(a, b)] - p1[(a, b)]).abs() < 1e-12);
            }
        }
    }
}
