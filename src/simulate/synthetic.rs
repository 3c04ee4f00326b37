//! A paper-like synthetic plan: the fixture that tests, the benchmark and the documentation's
//! numbers share, so that they all talk about the same motion.

use std::f64::consts::{FRAC_PI_2, PI};

use super::PlannedSample;

/// A nozzle running around a rounded rectangle at constant speed, the base abeam of it at a
/// fixed outward offset and heading along the path (camera at the back looking at the ground
/// already driven over).
///
/// Exactly abeam, the base would have to jump from 0.1 to 0.65 m/s and from 0 to 1 rad/s at
/// every corner, far beyond the Ridgeback's 1 m/s² and 1 rad/s². So the base pose is a moving
/// average of the abeam pose over `smoothing` seconds (the arm takes up the difference, a few
/// centimetres at the corners), which makes velocity continuous and the acceleration about
/// Δv / smoothing.
#[derive(Debug, Clone, PartialEq)]
pub struct RectanglePlan {
    /// Outer length along X of the nozzle contour (m).
    pub length: f64,
    /// Outer width along Y (m).
    pub width: f64,
    /// Nozzle corner radius (m), > 0. The base turns on a radius `corner_radius + offset`.
    pub corner_radius: f64,
    /// Distance from the nozzle to the base centre, outward (m).
    pub offset: f64,
    /// Nozzle speed (m/s).
    pub speed: f64,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Number of layers.
    pub layers: u32,
    /// Layer height (m); layer k is printed at z = (k + ½)·h.
    pub layer_height: f64,
    /// Moving-average window of the base pose (s); 0 keeps the base exactly abeam.
    pub smoothing: f64,
}

impl Default for RectanglePlan {
    /// The paper's specimen: 2.10 × 0.45 m, base 0.55 m outside, 10 cm/s, 10 layers of 1 cm.
    fn default() -> Self {
        Self {
            length: 2.10,
            width: 0.45,
            corner_radius: 0.10,
            offset: 0.55,
            speed: 0.10,
            rate_hz: 100.0,
            layers: 10,
            layer_height: 0.01,
            smoothing: 2.0,
        }
    }
}

impl RectanglePlan {
    /// Samples the plan. Counter-clockwise, starting mid-way along the bottom edge; the heading
    /// is continuous (it grows by 2π a layer).
    pub fn samples(&self) -> Vec<PlannedSample> {
        let mut out = self.abeam();
        let n = out.len();
        let h_max = (self.smoothing * self.rate_hz / 2.0).round() as usize;
        if h_max == 0 || n < 3 {
            return out;
        }
        // Centred moving average via prefix sums; the window shrinks near the ends.
        let mut pre = vec![[0.0; 3]; n + 1];
        for (i, s) in out.iter().enumerate() {
            pre[i + 1] = [0, 1, 2].map(|a| pre[i][a] + s.base[a]);
        }
        let smooth: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let h = h_max.min(i).min(n - 1 - i);
                let (lo, hi) = (i - h, i + h + 1);
                let w = (hi - lo) as f64;
                [0, 1, 2].map(|a| (pre[hi][a] - pre[lo][a]) / w)
            })
            .collect();
        let dt = 1.0 / self.rate_hz;
        for i in 0..n {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let span = (b - a) as f64 * dt;
            out[i].base = smooth[i];
            out[i].base_vel = [0, 1, 2].map(|k| (smooth[b][k] - smooth[a][k]) / span);
        }
        out
    }

    /// The plan with the base exactly abeam of the nozzle.
    fn abeam(&self) -> Vec<PlannedSample> {
        let r = self.corner_radius;
        let hx = self.length / 2.0 - r;
        let hy = self.width / 2.0 - r;
        let (ex, ey) = (2.0 * hx, 2.0 * hy);
        let arc = FRAC_PI_2 * r;
        // Pieces in order from the start point (0, −width/2): half bottom, corner, right,
        // corner, top, corner, left, corner, half bottom.
        let perimeter = 2.0 * ex + 2.0 * ey + 4.0 * arc;
        let layer_time = perimeter / self.speed;
        let n_layer = (layer_time * self.rate_hz).round() as usize;
        let dt = 1.0 / self.rate_hz;
        let mut out = Vec::with_capacity(n_layer * self.layers as usize);
        for layer in 0..self.layers {
            let z = (layer as f64 + 0.5) * self.layer_height;
            for i in 0..n_layer {
                let s = i as f64 * self.speed * dt;
                let (p, phi, kappa) = self.point(s, hx, hy, r);
                // Outward normal is the tangent turned clockwise.
                let nrm = [phi.sin(), -phi.cos()];
                let base = [p[0] + self.offset * nrm[0], p[1] + self.offset * nrm[1]];
                let omega = self.speed * kappa;
                // Base speed scales with its radius on the arcs: v (r + offset) / r.
                let vb = self.speed * (1.0 + self.offset * kappa);
                let t = (layer as usize * n_layer + i) as f64 * dt;
                out.push(PlannedSample {
                    t,
                    layer,
                    extruding: true,
                    base: [base[0], base[1], phi + std::f64::consts::TAU * layer as f64],
                    base_vel: [vb * phi.cos(), vb * phi.sin(), omega],
                    nozzle: [p[0], p[1], z],
                    arm: None,
                });
            }
        }
        out
    }

    /// Point, tangent angle and curvature at arc length `s` (wrapping every lap).
    fn point(&self, s: f64, hx: f64, hy: f64, r: f64) -> ([f64; 2], f64, f64) {
        let (ex, ey) = (2.0 * hx, 2.0 * hy);
        let arc = FRAC_PI_2 * r;
        let perimeter = 2.0 * ex + 2.0 * ey + 4.0 * arc;
        let mut s = s.rem_euclid(perimeter);
        let h = self.width / 2.0;
        let l = self.length / 2.0;
        // Straight edges as (start, direction angle, length), each followed by a corner.
        let edges = [
            ([0.0, -h], 0.0, hx),
            ([l, -hy], FRAC_PI_2, ey),
            ([hx, h], PI, ex),
            ([-l, hy], 3.0 * FRAC_PI_2, ey),
            ([-hx, -h], 2.0 * PI, hx),
        ];
        let centres = [[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]];
        for (k, (start, phi, len)) in edges.iter().enumerate() {
            if s <= *len || k == 4 {
                let p = [start[0] + s * phi.cos(), start[1] + s * phi.sin()];
                return (p, *phi, 0.0);
            }
            s -= len;
            if s <= arc {
                let a = phi + s / r;
                let c = centres[k];
                let p = [c[0] + r * a.sin(), c[1] - r * a.cos()];
                return (p, a, 1.0 / r);
            }
            s -= arc;
        }
        unreachable!("the last edge takes every remaining length")
    }
}
