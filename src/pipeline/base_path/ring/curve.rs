//! The ring as a curve: uniform resampling, smoothing, its tangent headings, and the
//! Catmull–Rom spline the base follows through its points.

use nalgebra::{Point2, Vector2};

use crate::geometry::angle::wrap_angle;
use crate::geometry::polyline::{Cursor, cumulative};
use crate::geometry::profile::catmull_rom;

/// Segment index and fraction of arc length `x` on a cumulative table (ascending).
#[inline]
pub(super) fn locate(cum: &[f64], x: f64, clamp: bool, cursor: &Cursor) -> (usize, f64) {
    let n = cum.len();
    let i = cursor.upper(cum, x).clamp(1, n - 1) - 1;
    let seg = cum[i + 1] - cum[i];
    let f = if seg > 0.0 { (x - cum[i]) / seg } else { 0.0 };
    (i, if clamp { f.clamp(0.0, 1.0) } else { f })
}

/// Catmull–Rom interpolation through `points` at arc length `x` (closed: the last point
/// repeats the first; open: linear beyond the ends).
pub(super) fn spline(
    points: &[Point2<f64>],
    cum: &[f64],
    x: f64,
    closed: bool,
    cursor: &Cursor,
) -> Point2<f64> {
    let n = points.len();
    let (i, f) = locate(cum, x, closed, cursor);
    if !(0.0..=1.0).contains(&f) {
        return points[i] + (points[i + 1] - points[i]) * f;
    }
    let at = |k: isize| -> Point2<f64> {
        if closed {
            points[k.rem_euclid(n as isize - 1) as usize]
        } else {
            points[k.clamp(0, n as isize - 1) as usize]
        }
    };
    let k = i as isize;
    let (p0, p1, p2, p3) = (at(k - 1), at(k), at(k + 1), at(k + 2));
    let c = |a, b, c, d| catmull_rom(a, b, c, d, f);
    Point2::new(c(p0.x, p1.x, p2.x, p3.x), c(p0.y, p1.y, p2.y, p3.y))
}

/// Resamples a closed ring at a uniform spacing; the result repeats its first point at the end.
pub(super) fn resample(ring: &[Point2<f64>], spacing: f64) -> Vec<Point2<f64>> {
    let mut closed = ring.to_vec();
    closed.push(ring[0]);
    let cum = cumulative(&closed);
    let total = *cum.last().unwrap();
    let n = (total / spacing).ceil().max(3.0) as usize;
    let mut out = Vec::with_capacity(n + 1);
    let mut seg = 0;
    for k in 0..n {
        let sigma = total * k as f64 / n as f64;
        while cum[seg + 1] < sigma {
            seg += 1;
        }
        let len = cum[seg + 1] - cum[seg];
        let f = if len > 0.0 {
            (sigma - cum[seg]) / len
        } else {
            0.0
        };
        out.push(closed[seg] + (closed[seg + 1] - closed[seg]) * f);
    }
    out.push(out[0]);
    out
}

/// Cyclic moving average of a closed resampled ring (first point repeated at the end).
pub(super) fn smooth(ring: &[Point2<f64>], k: usize) -> Vec<Point2<f64>> {
    let n = ring.len() - 1;
    let mut out: Vec<Point2<f64>> = (0..n)
        .map(|i| {
            let sum = (0..=2 * k).fold(Vector2::zeros(), |acc, j| {
                acc + ring[(i + n + j - k) % n].coords
            });
            Point2::from(sum / (2 * k + 1) as f64)
        })
        .collect();
    out.push(out[0]);
    out
}

/// Unwrapped tangent headings, from central differences.
pub(super) fn headings(points: &[Point2<f64>], closed: bool) -> Vec<f64> {
    let n = points.len();
    let dir = |i: usize| -> Vector2<f64> {
        let (prev, next) = if closed {
            // points[n-1] == points[0]
            let prev = if i == 0 { n - 2 } else { i - 1 };
            let next = if i == n - 1 { 1 } else { i + 1 };
            (prev, next)
        } else {
            (i.saturating_sub(1), (i + 1).min(n - 1))
        };
        points[next] - points[prev]
    };
    let mut out = Vec::with_capacity(n);
    let mut last = f64::NAN;
    for i in 0..n {
        let d = dir(i);
        let raw = d.y.atan2(d.x);
        let h = if last.is_nan() {
            raw
        } else {
            last + wrap_angle(raw - last)
        };
        out.push(h);
        last = h;
    }
    out
}
