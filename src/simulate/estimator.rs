//! The localisation filter: an extended Kalman filter on the base pose that knows how the
//! base answers its commands, estimates each marker's survey error as a bias, and fuses a
//! delayed image against the pose at the instant it was taken.
//!
//! State (n = 9 + 3·markers + 3·pending images):
//!
//! | slice | what | model |
//! |---|---|---|
//! | 0..3 | pose p = (x, y, θ), world | p ← p + Δ·R(θ_mid)·v |
//! | 3..6 | body velocity v (vx, vy, ω) the base actually has | v ← v + α (k ∘ u_b − v), α = 1 − e^{−Δ/τ} |
//! | 6..9 | delivered fraction k of each commanded body velocity | constant, slow random walk |
//! | 9 + 3i | survey error b_i of marker i (x, y, θ) | constant |
//! | clones | a copy of p taken when an image is taken | constant |
//!
//! u_b is the command the base controller receives (the planned base motion plus the MPC's
//! correction, turned into the body frame), so the prediction follows the plan through the
//! base's lag without waiting for a marker. A marker measurement is its pose in the base
//! frame, z = p⁻¹ ∘ (M_i + b_i), with the covariance the camera's geometry gives; it is fused
//! against the clone of the pose taken with the image, so a 50 ms delay costs nothing but the
//! correction's age. Markers seen together tie their biases to each other, and every pass
//! over a marker refines its bias, so the survey error stops being noise that follows the
//! base around.
//!
//! With τ = 0, the fraction fixed (prior 0), no bias states and `Propagate`, this is the
//! paper's filter: x ← x + Δu, measurements moved on by Δ Σ u.
//!
//! The covariance is a dense row-major n × n matrix allocated once; prediction touches only
//! the 9 moving rows and columns, and each measurement is one rank-3 update. Nothing
//! allocates per step.

use nalgebra::{Matrix3, Vector3};

use crate::geometry::angle::wrap_angle;

/// Index of the pose, velocity and delivered-fraction slices.
const POSE: usize = 0;
const VEL: usize = 3;
const SCALE: usize = 6;
/// The moving part of the state.
const DYN: usize = 9;

/// The filter's settings, resolved from the simulation settings.
#[derive(Debug, Clone)]
pub(crate) struct FilterParams {
    /// Lag factor α per control step (1: the base follows the command at once).
    pub alpha: f64,
    /// Pose random walk per step (m, m, rad).
    pub q_pose: [f64; 3],
    /// Velocity random walk per step.
    pub q_vel: [f64; 3],
    /// Delivered-fraction random walk per step.
    pub q_scale: f64,
    /// Prior sigma of the delivered fraction (0: held at 1).
    pub scale_sigma: f64,
    /// Prior sigma of each marker's survey error; `None`: surveyed poses are exact.
    pub marker_sigma: Option<[f64; 3]>,
    /// Initial pose sigma.
    pub initial_sigma: [f64; 3],
    /// Pending images the filter can hold at once.
    pub slots: usize,
}

/// Where a measurement's pose comes from.
#[derive(Debug, Clone, Copy)]
pub(crate) enum PoseAt {
    /// The present pose moved back by a world-frame displacement (the paper's propagation;
    /// zero without delay compensation).
    Shifted(Vector3<f64>),
    /// The clone in this slot.
    Clone(usize),
}

/// The filter.
#[derive(Debug, Clone)]
pub(crate) struct Filter {
    n: usize,
    markers: usize,
    x: Vec<f64>,
    p: Vec<f64>,
    params: FilterParams,
    used: Vec<bool>,
    /// Scratch: P Hᵀ (n × 3) and the gain (n × 3).
    ph: Vec<[f64; 3]>,
    gain: Vec<[f64; 3]>,
}

impl Filter {
    /// A filter at `pose`, at rest, with `markers` bias states (if the params estimate them).
    pub(crate) fn new(pose: Vector3<f64>, markers: usize, params: FilterParams) -> Self {
        let markers = if params.marker_sigma.is_some() {
            markers
        } else {
            0
        };
        let n = DYN + 3 * markers + 3 * params.slots;
        let mut f = Self {
            n,
            markers,
            x: vec![0.0; n],
            p: vec![0.0; n * n],
            used: vec![false; params.slots],
            ph: vec![[0.0; 3]; n],
            gain: vec![[0.0; 3]; n],
            params,
        };
        for a in 0..3 {
            f.x[POSE + a] = pose[a];
            f.x[SCALE + a] = 1.0;
            f.set(POSE + a, POSE + a, f.params.initial_sigma[a].powi(2));
            // The plan starts at rest, and the base with it.
            f.set(VEL + a, VEL + a, 1e-6);
            f.set(SCALE + a, SCALE + a, f.params.scale_sigma.powi(2));
        }
        if let Some(s) = f.params.marker_sigma {
            for i in 0..markers {
                for (a, sa) in s.iter().enumerate() {
                    let k = f.bias(i) + a;
                    f.set(k, k, sa * sa);
                }
            }
        }
        f
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> f64 {
        self.p[i * self.n + j]
    }

    #[inline]
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.p[i * self.n + j] = v;
    }

    #[inline]
    fn bias(&self, marker: usize) -> usize {
        DYN + 3 * marker
    }

    #[inline]
    fn clone_index(&self, slot: usize) -> usize {
        DYN + 3 * self.markers + 3 * slot
    }

    /// The estimated pose.
    #[inline]
    pub(crate) fn pose(&self) -> Vector3<f64> {
        Vector3::new(self.x[0], self.x[1], self.x[2])
    }

    /// The estimated body velocity (vx, vy, ω).
    #[inline]
    pub(crate) fn velocity(&self) -> Vector3<f64> {
        Vector3::new(self.x[VEL], self.x[VEL + 1], self.x[VEL + 2])
    }

    /// The estimated survey error of a marker (zero if not estimated).
    pub(crate) fn marker_bias(&self, marker: usize) -> Vector3<f64> {
        if marker < self.markers {
            let b = self.bias(marker);
            Vector3::new(self.x[b], self.x[b + 1], self.x[b + 2])
        } else {
            Vector3::zeros()
        }
    }

    /// One control step with the body-frame command `u_b` the base received.
    pub(crate) fn predict(&mut self, u_b: &Vector3<f64>, dt: f64) {
        let alpha = self.params.alpha;
        let mut v1 = [0.0; 3];
        for (a, v) in v1.iter_mut().enumerate() {
            let v0 = self.x[VEL + a];
            *v = v0 + alpha * (self.x[SCALE + a] * u_b[a] - v0);
        }
        let th = self.x[2] + 0.5 * dt * v1[2];
        let (s, c) = th.sin_cos();
        // F = ∂(p', v', k')/∂(p, v, k) for the moving block; identity elsewhere.
        let mut f = [[0.0; DYN]; DYN];
        for (a, row) in f.iter_mut().enumerate() {
            row[a] = 1.0;
        }
        // ∂p'/∂v' (through v' and the mid-step heading).
        let dpx = [dt * c, -dt * s, 0.5 * dt * dt * (-s * v1[0] - c * v1[1])];
        let dpy = [dt * s, dt * c, 0.5 * dt * dt * (c * v1[0] - s * v1[1])];
        let dpt = [0.0, 0.0, dt];
        f[0][2] = dt * (-s * v1[0] - c * v1[1]);
        f[1][2] = dt * (c * v1[0] - s * v1[1]);
        for a in 0..3 {
            // ∂v'_a/∂v_a = 1 − α, ∂v'_a/∂k_a = α u_a.
            let (dv, dk) = (1.0 - alpha, alpha * u_b[a]);
            f[VEL + a][VEL + a] = dv;
            f[VEL + a][SCALE + a] = dk;
            for (r, d) in [(0, dpx[a]), (1, dpy[a]), (2, dpt[a])] {
                f[r][VEL + a] = d * dv;
                f[r][SCALE + a] = d * dk;
            }
        }
        self.x[0] += dt * (c * v1[0] - s * v1[1]);
        self.x[1] += dt * (s * v1[0] + c * v1[1]);
        self.x[2] += dt * v1[2];
        self.x[VEL..VEL + 3].copy_from_slice(&v1);
        self.propagate_covariance(&f);
    }

    /// P ← F P Fᵀ + Q with F the identity outside the moving block.
    // The indices address P's rows and columns and F's entries together: ranges read best.
    #[allow(clippy::needless_range_loop)]
    fn propagate_covariance(&mut self, f: &[[f64; DYN]; DYN]) {
        let n = self.n;
        // Rows of the moving block: P[d, :] ← F P[d', :] (every column).
        let mut rows = [[0.0; DYN]; DYN];
        for j in 0..n {
            let mut col = [0.0; DYN];
            for (b, cb) in col.iter_mut().enumerate() {
                *cb = self.at(b, j);
            }
            for a in 0..DYN {
                let v: f64 = (0..DYN).map(|b| f[a][b] * col[b]).sum();
                if j < DYN {
                    rows[a][j] = v;
                } else {
                    self.set(a, j, v);
                    self.set(j, a, v);
                }
            }
        }
        // The moving block itself: (F P) Fᵀ.
        for a in 0..DYN {
            for b in 0..DYN {
                let v: f64 = (0..DYN).map(|c| rows[a][c] * f[b][c]).sum();
                self.set(a, b, v);
            }
        }
        let q = &self.params;
        let qd = [
            q.q_pose[0],
            q.q_pose[1],
            q.q_pose[2],
            q.q_vel[0],
            q.q_vel[1],
            q.q_vel[2],
            q.q_scale,
            q.q_scale,
            q.q_scale,
        ];
        let scale_free = q.scale_sigma > 0.0;
        for (a, s) in qd.iter().enumerate() {
            if a >= SCALE && !scale_free {
                continue;
            }
            let k = a * n + a;
            self.p[k] += s * s;
        }
    }

    /// Keeps a copy of the present pose for an image taken now; `None` if every slot is busy
    /// (the image is then fused against the present pose).
    pub(crate) fn clone_pose(&mut self) -> Option<usize> {
        let slot = self.used.iter().position(|u| !u)?;
        self.used[slot] = true;
        let c = self.clone_index(slot);
        let n = self.n;
        for a in 0..3 {
            self.x[c + a] = self.x[POSE + a];
            for j in 0..n {
                let v = self.at(POSE + a, j);
                self.set(c + a, j, v);
                self.set(j, c + a, v);
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                let v = self.at(POSE + a, POSE + b);
                self.set(c + a, c + b, v);
            }
        }
        Some(slot)
    }

    /// Frees a clone once its image has been fused.
    pub(crate) fn release(&mut self, slot: usize) {
        let c = self.clone_index(slot);
        let n = self.n;
        for a in 0..3 {
            self.x[c + a] = 0.0;
            for j in 0..n {
                self.set(c + a, j, 0.0);
                self.set(j, c + a, 0.0);
            }
        }
        self.used[slot] = false;
    }

    /// Fuses one marker's measurement `z` (its pose in the base frame) with covariance `r`:
    /// `marker` is its index and `m` its surveyed pose.
    pub(crate) fn update(
        &mut self,
        z: &Vector3<f64>,
        r: &Matrix3<f64>,
        marker: usize,
        m: &Vector3<f64>,
        at: PoseAt,
    ) {
        let (pi, shift) = match at {
            PoseAt::Shifted(d) => (POSE, d),
            PoseAt::Clone(slot) => (self.clone_index(slot), Vector3::zeros()),
        };
        let bi = (marker < self.markers).then(|| self.bias(marker));
        let b = bi.map_or(Vector3::zeros(), |k| {
            Vector3::new(self.x[k], self.x[k + 1], self.x[k + 2])
        });
        let (px, py, th) = (
            self.x[pi] - shift.x,
            self.x[pi + 1] - shift.y,
            self.x[pi + 2] - shift.z,
        );
        let (s, c) = th.sin_cos();
        let (dx, dy) = (m.x + b.x - px, m.y + b.y - py);
        let h = Vector3::new(c * dx + s * dy, -s * dx + c * dy, m.z + b.z - th);
        let mut y = z - h;
        y.z = wrap_angle(y.z);
        // H's non-zero columns: (state index, 3 rows).
        let mut cols: [(usize, [f64; 3]); 6] = [
            (pi, [-c, s, 0.0]),
            (pi + 1, [-s, -c, 0.0]),
            (pi + 2, [-s * dx + c * dy, -c * dx - s * dy, -1.0]),
            (0, [0.0; 3]),
            (0, [0.0; 3]),
            (0, [0.0; 3]),
        ];
        let mut ncols = 3;
        if let Some(k) = bi {
            cols[3] = (k, [c, -s, 0.0]);
            cols[4] = (k + 1, [s, c, 0.0]);
            cols[5] = (k + 2, [0.0, 0.0, 1.0]);
            ncols = 6;
        }
        self.rank3_update(&cols[..ncols], &y, r);
    }

    /// x ← x + K y, P ← P − K S Kᵀ for a 3-row measurement whose Jacobian has the given
    /// non-zero columns.
    fn rank3_update(&mut self, cols: &[(usize, [f64; 3])], y: &Vector3<f64>, r: &Matrix3<f64>) {
        let n = self.n;
        for i in 0..n {
            let mut acc = [0.0; 3];
            for (j, hj) in cols {
                let pij = self.p[i * n + j];
                for a in 0..3 {
                    acc[a] += pij * hj[a];
                }
            }
            self.ph[i] = acc;
        }
        let mut s = *r;
        for (j, hj) in cols {
            let phj = self.ph[*j];
            for a in 0..3 {
                for b in 0..3 {
                    s[(a, b)] += hj[a] * phj[b];
                }
            }
        }
        let s = (s + s.transpose()) * 0.5;
        let Some(s_inv) = s.try_inverse() else { return };
        for i in 0..n {
            let ph = Vector3::from(self.ph[i]);
            let g = s_inv * ph;
            self.gain[i] = [g.x, g.y, g.z];
            self.x[i] += g.dot(y);
        }
        for i in 0..n {
            let g = self.gain[i];
            for j in i..n {
                let ph = self.ph[j];
                let d = g[0] * ph[0] + g[1] * ph[1] + g[2] * ph[2];
                let v = self.p[i * n + j] - d;
                self.p[i * n + j] = v;
                self.p[j * n + i] = v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;

    fn params(slots: usize) -> FilterParams {
        FilterParams {
            alpha: 0.2,
            q_pose: [1e-4; 3],
            q_vel: [1e-3; 3],
            q_scale: 1e-4,
            scale_sigma: 0.05,
            marker_sigma: Some([0.01, 0.01, 0.01]),
            initial_sigma: [0.02, 0.03, 0.01],
            slots,
        }
    }

    /// The sparse rank-3 update equals the textbook dense one, K = P Hᵀ (H P Hᵀ + R)⁻¹.
    #[test]
    fn measurement_update_equals_the_dense_kalman_update() {
        let mut f = Filter::new(Vector3::new(1.0, 2.0, 0.3), 2, params(1));
        f.predict(&Vector3::new(0.2, 0.01, 0.3), 0.01);
        let slot = f.clone_pose().unwrap();
        f.predict(&Vector3::new(0.2, 0.01, 0.3), 0.01);
        let n = f.n;
        let p0 = DMatrix::from_row_slice(n, n, &f.p);
        let x0 = DVector::from_vec(f.x.clone());
        let m = Vector3::new(0.2, 1.5, 0.1);
        let z = Vector3::new(-1.0, -0.3, -0.2);
        let r = Matrix3::new(4e-6, 1e-6, 0.0, 1e-6, 3e-6, 0.0, 0.0, 0.0, 2e-5);
        // The dense Jacobian by central differences of h.
        let c = f.clone_index(slot);
        let b = f.bias(1);
        let h = |x: &DVector<f64>| {
            let (s, co) = x[c + 2].sin_cos();
            let (dx, dy) = (m.x + x[b] - x[c], m.y + x[b + 1] - x[c + 1]);
            Vector3::new(
                co * dx + s * dy,
                -s * dx + co * dy,
                m.z + x[b + 2] - x[c + 2],
            )
        };
        let mut hm = DMatrix::zeros(3, n);
        for j in 0..n {
            let mut xp = x0.clone();
            let mut xm = x0.clone();
            xp[j] += 1e-7;
            xm[j] -= 1e-7;
            let d = (h(&xp) - h(&xm)) / 2e-7;
            for a in 0..3 {
                hm[(a, j)] = d[a];
            }
        }
        let rr = DMatrix::from_iterator(3, 3, r.iter().copied());
        let s = &hm * &p0 * hm.transpose() + rr;
        let k = &p0 * hm.transpose() * s.try_inverse().unwrap();
        let y = DVector::from_iterator(3, (z - h(&x0)).iter().copied());
        let x1 = &x0 + &k * y;
        let p1 = &p0 - &k * &hm * &p0;
        f.update(&z, &r, 1, &m, PoseAt::Clone(slot));
        for i in 0..n {
            assert!(
                (f.x[i] - x1[i]).abs() < 1e-9,
                "x[{i}] {} vs {}",
                f.x[i],
                x1[i]
            );
            for j in 0..n {
                assert!((f.at(i, j) - p1[(i, j)]).abs() < 1e-12, "P[{i},{j}]");
            }
        }
    }

    /// The sparse prediction equals F P Fᵀ + Q with F by central differences of the motion.
    #[test]
    fn prediction_equals_the_dense_propagation() {
        let mut f = Filter::new(Vector3::new(1.0, 2.0, 0.3), 1, params(1));
        let u = Vector3::new(0.3, -0.05, 0.4);
        for _ in 0..20 {
            f.predict(&u, 0.01);
        }
        f.clone_pose();
        let n = f.n;
        let x0 = f.x.clone();
        let p0 = DMatrix::from_row_slice(n, n, &f.p);
        let step = |x: &[f64]| {
            let mut g = f.clone();
            g.x = x.to_vec();
            g.predict(&u, 0.01);
            g.x
        };
        let mut fm = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut xp = x0.clone();
            let mut xm = x0.clone();
            xp[j] += 1e-7;
            xm[j] -= 1e-7;
            let (a, b) = (step(&xp), step(&xm));
            for i in 0..n {
                fm[(i, j)] = (a[i] - b[i]) / 2e-7;
            }
        }
        f.predict(&u, 0.01);
        let mut expected = &fm * &p0 * fm.transpose();
        let q = &f.params;
        for (a, s) in [q.q_pose, q.q_vel].concat().iter().enumerate() {
            expected[(a, a)] += s * s;
        }
        for a in SCALE..DYN {
            expected[(a, a)] += q.q_scale * q.q_scale;
        }
        for i in 0..n {
            for j in 0..n {
                let d = (f.at(i, j) - expected[(i, j)]).abs();
                assert!(d < 1e-10 * (1.0 + expected[(i, j)].abs()), "P[{i},{j}]");
            }
        }
    }

    /// Standing still with one marker under the base every step, each axis is a scalar random
    /// walk measured directly: the covariance settles at the discrete Riccati equation's closed
    /// form, P⁻ = (q + √(q² + 4 q r)) / 2 before the update and P = P⁻ r / (P⁻ + r) after, and
    /// the gain at P⁻ / (P⁻ + r).
    #[test]
    fn standing_still_the_covariance_settles_at_the_riccati_closed_form() {
        let q_pose = [2e-4, 1e-4, 3e-4];
        let r_diag = [4e-6, 9e-6, 1e-6];
        let p = FilterParams {
            alpha: 1.0,
            q_pose,
            q_vel: [1e-3; 3],
            q_scale: 0.0,
            scale_sigma: 0.0,
            marker_sigma: None,
            initial_sigma: [0.05, 0.05, 0.05],
            slots: 0,
        };
        let mut f = Filter::new(Vector3::zeros(), 1, p);
        let r = Matrix3::from_diagonal(&Vector3::from(r_diag));
        let (m, z) = (Vector3::zeros(), Vector3::zeros());
        for _ in 0..2000 {
            f.predict(&Vector3::zeros(), 0.01);
            f.update(&z, &r, 0, &m, PoseAt::Shifted(Vector3::zeros()));
        }
        for a in 0..3 {
            let (q, r) = (q_pose[a] * q_pose[a], r_diag[a]);
            let prior = 0.5 * (q + (q * q + 4.0 * q * r).sqrt());
            let post = prior * r / (prior + r);
            let got = f.at(a, a);
            assert!(
                (got - post).abs() < 1e-9 * post.max(1e-12) * 1e3,
                "axis {a}: {got} vs {post}"
            );
        }
        // One more cycle with the base measured 1 mm off in x: the estimate moves by the gain.
        f.predict(&Vector3::zeros(), 0.01);
        let prior = f.at(0, 0);
        f.update(
            &Vector3::new(-0.001, 0.0, 0.0),
            &r,
            0,
            &m,
            PoseAt::Shifted(Vector3::zeros()),
        );
        let gain = prior / (prior + r_diag[0]);
        assert!(
            (f.pose().x - 0.001 * gain).abs() < 1e-12,
            "{} vs {}",
            f.pose().x,
            0.001 * gain
        );
    }
}
