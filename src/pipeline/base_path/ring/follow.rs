//! One contour's base path on the ring: where the base is, and how it is turned, while the
//! nozzle prints each point of the contour (the synchronisation map of the module doc).

use nalgebra::{Point2, Vector2};

use super::curve::{headings, locate, spline};
use super::staircase::{Averaged, Staircase};
use super::{BasePathParams, RING_SPACING, Ring};
use crate::geometry::polyline::{Cursor, Polyline, cumulative, wrap_length};
use crate::kinematics::BasePose;
use crate::pipeline::base_path::BasePathError;
use crate::types::Contour;

/// How much of the contour the ring's projection may miss (its last step), m.
const COVERAGE_SLACK: f64 = 0.02;

/// The base centre path and its synchronisation with the nozzle.
#[derive(Clone, Debug)]
pub struct BasePath {
    /// Resampled ring (closed: first point repeated at the end) or side path (open, with
    /// straight extensions at both ends).
    points: Vec<Point2<f64>>,
    /// Cumulative arc length at each point (open: zero at the start of the side path).
    cum: Vec<f64>,
    /// For the spline's search of `cum`.
    cursor: Cursor,
    closed: bool,
    /// Ring position abeam of each nozzle position, F(s).
    sigma: Staircase,
    /// Base heading abeam of each nozzle position, Θ(s).
    heading: Staircase,
    /// What the base follows: F and Θ averaged over `params.window` and
    /// `params.heading_window`.
    smooth_sigma: Averaged,
    smooth_heading: Averaged,
    /// Ring (or side path) length.
    length: f64,
    contour_length: f64,
    /// Contour length as the caller measures it (exact arcs, where this path was built from
    /// their chords): `s` is rescaled so a lap of the caller's is exactly a lap of the ring.
    caller_length: f64,
    params: BasePathParams,
}

/// How far an open side path is continued beyond its ends, m: more than any lead or kernel.
pub(super) const EXTENSION: f64 = 2.0;

impl BasePath {
    /// Builds the ring around `contour` alone and its synchronisation map.
    ///
    /// A closed contour must be counter-clockwise (the base then runs outside it).
    pub fn new(contour: &Contour, params: BasePathParams) -> Result<BasePath, BasePathError> {
        Ring::around(std::slice::from_ref(contour), params)?.follow(contour, params)
    }

    /// The synchronisation map of `contour` on `ring`, which runs around it (and maybe around
    /// other contours too).
    pub(super) fn on_ring(
        contour: &Contour,
        ring: &Ring,
        params: BasePathParams,
    ) -> Result<BasePath, BasePathError> {
        let poly = Polyline::new(contour);
        let ring = ring.points.clone();
        let (mut points, s_of_point) = if contour.closed {
            closed_projection(&poly, ring, params.offset)?
        } else {
            open_projection(&poly, ring, params.offset)?
        };
        let raw_cum = cumulative(&points);
        let raw_heading = headings(&points, contour.closed);
        let length = *raw_cum.last().unwrap();
        let p = poly.length();
        // Where the base centre is, and how it is turned, when the nozzle is at each knot:
        // `lead` behind the abeam ring point, with that point's heading.
        let cursor = Cursor::default();
        let heading_at = |sigma: f64| -> f64 {
            let (i, f) = locate(&raw_cum, sigma, contour.closed, &cursor);
            raw_heading[i] + (raw_heading[i + 1] - raw_heading[i]) * f
        };
        let m = points.len();
        let mut sk: Vec<(f64, f64)> = Vec::with_capacity(3 * m);
        let mut hk: Vec<(f64, f64)> = Vec::with_capacity(3 * m);
        if contour.closed {
            for shift in [-1.0, 0.0, 1.0] {
                for (s, sigma) in s_of_point.iter().zip(&raw_cum).take(m - 1) {
                    let back = sigma - params.lead;
                    let turns = (back / length).floor();
                    let h = heading_at(back - turns * length) + turns * std::f64::consts::TAU;
                    sk.push((s + shift * p, back + shift * length));
                    hk.push((s + shift * p, h + shift * std::f64::consts::TAU));
                }
            }
        } else {
            for (s, sigma) in s_of_point.iter().zip(&raw_cum) {
                let back = (sigma - params.lead).max(0.0);
                sk.push((*s, sigma - params.lead));
                hk.push((*s, heading_at(back)));
            }
        }
        let (cum, closed) = if contour.closed {
            (raw_cum, true)
        } else {
            // Straight extensions, so the base can follow the nozzle's leads past the ends.
            let t0 = (points[1] - points[0]).normalize();
            let n = points.len();
            let t1 = (points[n - 1] - points[n - 2]).normalize();
            // Sampled like the ring, so the spline's spacing stays even.
            let k = (EXTENSION / RING_SPACING).round() as usize;
            let step = EXTENSION / k as f64;
            let (p0, p1) = (points[0], points[n - 1]);
            let before = (1..=k).rev().map(|j| p0 - t0 * (step * j as f64));
            let after = (1..=k).map(|j| p1 + t1 * (step * j as f64));
            points = before.chain(points.iter().copied()).chain(after).collect();
            let cum: Vec<f64> = cumulative(&points).iter().map(|c| c - EXTENSION).collect();
            (cum, false)
        };
        let sigma = Staircase::new(&sk, if contour.closed { 0.0 } else { 1.0 });
        let heading = Staircase::new(&hk, 0.0);
        Ok(BasePath {
            points,
            cursor: Cursor::default(),
            cum,
            closed,
            smooth_sigma: sigma.averaged(params.window),
            smooth_heading: heading.averaged(params.heading_window),
            sigma,
            heading,
            length,
            contour_length: p,
            caller_length: p,
            params,
        })
    }

    /// The parameters the path was built with.
    pub fn params(&self) -> &BasePathParams {
        &self.params
    }

    /// The same path, for a caller whose contour measures `length` (the flattened contour
    /// this path was built from is a few micrometres shorter than its exact arcs).
    pub fn with_contour_length(mut self, length: f64) -> BasePath {
        self.caller_length = length;
        self
    }

    /// The same path with other kernel half-widths.
    pub fn with_windows(mut self, window: f64, heading_window: f64) -> BasePath {
        if window != self.params.window {
            self.params.window = window;
            self.smooth_sigma = self.sigma.averaged(window);
        }
        if heading_window != self.params.heading_window {
            self.params.heading_window = heading_window;
            self.smooth_heading = self.heading.averaged(heading_window);
        }
        self
    }

    /// The largest jumps of the abeam position (m) and heading (rad): what the kernels must
    /// spread, at convex corners.
    pub fn corner_jumps(&self) -> (f64, f64) {
        let span = 0.01;
        (
            self.sigma.largest_jump(span),
            self.heading.largest_jump(span),
        )
    }

    /// Length of the ring (or side path), m.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The ring's points, for reports and plots.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Ring arc length of the base while the nozzle is at contour position `s`.
    pub fn sigma_at(&self, s: f64) -> f64 {
        self.smooth_sigma.at(s)
    }

    /// The base pose while the nozzle prints contour position `s` on lap `lap`.
    ///
    /// On a closed contour each lap is one more turn of the ring, and the heading keeps
    /// turning (it is not wrapped), so the base never spins back. The position is a
    /// Catmull–Rom spline through the ring's points, so the base's velocity is continuous.
    pub fn pose_at(&self, lap: i64, s: f64) -> BasePose {
        let s = s * (self.contour_length / self.caller_length);
        let (s, sigma, turns) = if self.closed {
            let s = s.clamp(0.0, self.contour_length);
            // A lap is one more turn of the ring: the same place, the heading a turn on.
            (s, wrap_length(self.sigma_at(s), self.length), lap as f64)
        } else {
            (s, self.sigma_at(s), 0.0)
        };
        let p = spline(&self.points, &self.cum, sigma, self.closed, &self.cursor);
        let theta = self.smooth_heading.at(s) + turns * std::f64::consts::TAU;
        BasePose {
            x: p.x,
            y: p.y,
            theta,
        }
    }
}

/// The contour arc length abeam of ring point `i`: where the ring's inward normal (to its
/// left, the ring being counter-clockwise) first meets the contour, or the closest point if the
/// normal misses it.
///
/// The normal, unlike the closest point, spreads a concave corner's fillet continuously over
/// the contour on both sides of the corner: the base keeps moving while the nozzle turns the
/// corner, instead of waiting at the fillet while the arm sweeps the whole corner.
fn abeam(poly: &Polyline, ring: &[Point2<f64>], i: usize, closed_ring: bool) -> f64 {
    let n = ring.len() - 1;
    let (prev, next) = if closed_ring {
        (ring[(i + n - 1) % n], ring[(i + 1) % n])
    } else {
        (ring[i.saturating_sub(1)], ring[(i + 1).min(n)])
    };
    let t = next - prev;
    let normal = Vector2::new(-t.y, t.x);
    let p = ring[i];
    let (s_near, d_near) = poly.project(&p);
    if normal.norm() == 0.0 {
        return s_near;
    }
    let normal = normal.normalize();
    // Rays longer than twice the nearest distance are not "abeam".
    let mut best = (2.0 * d_near + 1e-9, s_near);
    let cum = poly.cumulative();
    for (k, w) in poly.points().windows(2).enumerate() {
        let e = w[1] - w[0];
        let denom = normal.perp(&e);
        if denom.abs() < 1e-15 {
            continue;
        }
        let ap = w[0] - p;
        let t_ray = ap.perp(&e) / denom;
        let f = ap.perp(&normal) / denom;
        if t_ray >= 0.0 && (0.0..=1.0).contains(&f) && t_ray < best.0 {
            best = (t_ray, cum[k] + f * (cum[k + 1] - cum[k]));
        }
    }
    best.1
}

/// Projects a closed ring onto a closed contour: rotates the ring so that the projections run
/// from about 0 to about the contour length, monotone.
fn closed_projection(
    poly: &Polyline,
    ring: Vec<Point2<f64>>,
    offset: f64,
) -> Result<(Vec<Point2<f64>>, Vec<f64>), BasePathError> {
    let p = poly.length();
    let n = ring.len() - 1; // last repeats first
    let raw: Vec<f64> = (0..n).map(|i| abeam(poly, &ring, i, true)).collect();
    // Start just after the largest backward jump (the wrap from ~P to ~0).
    let start = (0..n)
        .min_by(|&a, &b| {
            let da = raw[a] - raw[(a + n - 1) % n];
            let db = raw[b] - raw[(b + n - 1) % n];
            da.total_cmp(&db)
        })
        .unwrap_or(0);
    let mut points = Vec::with_capacity(n + 1);
    let mut s = Vec::with_capacity(n + 1);
    let mut unwrap = 0.0;
    let mut last = f64::NEG_INFINITY;
    for k in 0..n {
        let i = (start + k) % n;
        let mut v = raw[i] + unwrap;
        if k > 0 && v < last - 0.5 * p {
            unwrap += p;
        } else if k > 0 && v > last + 0.5 * p {
            unwrap -= p;
        }
        v = (raw[i] + unwrap).max(last);
        if k > 0 {
            // Noise at the closing corner must not count a second lap.
            v = v.min(s.first().copied().unwrap_or(v) + p);
        }
        last = v;
        points.push(ring[i]);
        s.push(v);
    }
    points.push(points[0]);
    s.push(s[0] + p);
    let covered = s[n - 1] - s[0];
    // The projection must sweep the whole contour once, with no backward run.
    if covered < p - COVERAGE_SLACK {
        return Err(BasePathError::DoesNotFollow {
            offset,
            covered,
            length: p,
        });
    }
    Ok((points, s))
}

/// Keeps the part of the ring on the right-hand side of an open contour, from abeam its start
/// to abeam its end.
fn open_projection(
    poly: &Polyline,
    ring: Vec<Point2<f64>>,
    offset: f64,
) -> Result<(Vec<Point2<f64>>, Vec<f64>), BasePathError> {
    let len = poly.length();
    let n = ring.len() - 1;
    let first = poly.points()[0];
    let last = *poly.points().last().unwrap();
    let t0 = poly.tangent_at(0.0);
    let t1 = poly.tangent_at(len);
    let keep: Vec<Option<f64>> = (0..n)
        .map(|i| {
            let q = &ring[i];
            // Which side, and whether abeam, by the closest point; the arc length by the normal.
            let (near, _) = poly.project(q);
            let foot = poly.point_at(near);
            let t = poly.tangent_at(near);
            let right = t.perp(&(q - foot)) < 0.0;
            let within = (q - first).dot(&t0) >= 0.0 && (q - last).dot(&t1) <= 0.0;
            (right && within).then(|| abeam(poly, &ring, i, true).clamp(0.0, len))
        })
        .collect();
    // The kept run is contiguous on the ring: start after the first dropped point.
    let Some(gap) = keep.iter().position(|k| k.is_none()) else {
        return Err(BasePathError::DoesNotFollow {
            offset,
            covered: 0.0,
            length: len,
        });
    };
    let mut points = Vec::new();
    let mut s: Vec<f64> = Vec::new();
    for k in 1..=n {
        let i = (gap + k) % n;
        if let Some(v) = keep[i] {
            points.push(ring[i]);
            s.push(v.max(s.last().copied().unwrap_or(f64::NEG_INFINITY)));
        } else if !points.is_empty() {
            break;
        }
    }
    let covered = match (s.first(), s.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    if points.len() < 2 || covered < len - COVERAGE_SLACK {
        return Err(BasePathError::DoesNotFollow {
            offset,
            covered,
            length: len,
        });
    }
    Ok((points, s))
}
