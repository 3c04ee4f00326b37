//! The walls the base keeps clear of, bucketed for exact footprint distances.

use nalgebra::{Point2, Vector2};

use crate::geometry::simplify::{segment_distance, simplify_closed, simplify_open};
use crate::kinematics::BasePose;
use crate::types::Contour;

/// Side of a bucket, m.
const BUCKET: f64 = 0.25;

/// Tolerance the walls are simplified within, m: the distances are then lowered by the
/// simplification's deviation (at most this), so they never exceed the true ones, and a
/// 1 m arc drawn every 16 mm becomes a chord every 9 cm: a few times fewer segments to
/// measure against the hundreds of thousands of footprints of a lattice.
const SIMPLIFY: f64 = 0.001;

/// Every wall segment (the blended contours' polylines), in buckets of a grid.
#[derive(Clone, Debug)]
pub(in crate::pipeline::base_path) struct Walls {
    segments: Vec<(Point2<f64>, Point2<f64>)>,
    origin: Point2<f64>,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
    /// Half length and half width of the base footprint, m.
    half: Vector2<f64>,
    /// How far the simplified walls are from the drawn ones, m (subtracted from distances).
    slack: f64,
}

impl Walls {
    /// The walls of `contours`, for a footprint of `length` × `width`.
    pub(in crate::pipeline::base_path) fn new(
        contours: &[Contour],
        length: f64,
        width: f64,
    ) -> Walls {
        let mut segments = Vec::new();
        let mut slack = 0.0f64;
        for c in contours {
            let simple = if c.closed {
                simplify_closed(&c.points, SIMPLIFY)
            } else {
                simplify_open(&c.points, SIMPLIFY)
            };
            slack = slack.max(simple.deviation);
            let points = simple.points;
            let n = points.len();
            let m = if c.closed { n } else { n.saturating_sub(1) };
            for i in 0..m {
                segments.push((points[i], points[(i + 1) % n]));
            }
        }
        let (mut lo, mut hi) = (
            Point2::new(f64::INFINITY, f64::INFINITY),
            Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for (a, b) in &segments {
            for p in [a, b] {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
        }
        let origin = lo - Vector2::new(BUCKET, BUCKET);
        let nx = ((hi.x - origin.x) / BUCKET).ceil() as usize + 2;
        let ny = ((hi.y - origin.y) / BUCKET).ceil() as usize + 2;
        let mut buckets = vec![Vec::new(); nx * ny];
        for (k, (a, b)) in segments.iter().enumerate() {
            let (x0, y0) = cell(origin, &a.inf(b));
            let (x1, y1) = cell(origin, &a.sup(b));
            for y in y0..=y1.min(ny - 1) {
                for x in x0..=x1.min(nx - 1) {
                    buckets[y * nx + x].push(k as u32);
                }
            }
        }
        Walls {
            segments,
            origin,
            nx,
            ny,
            buckets,
            half: Vector2::new(0.5 * length, 0.5 * width),
            slack,
        }
    }

    /// Half the footprint's diagonal, m: the radius it sweeps turning on the spot.
    pub(super) fn half_diagonal(&self) -> f64 {
        self.half.norm()
    }

    /// Distance from the footprint at `pose` to the nearest wall, capped at `cap` (0 if one
    /// crosses it). Once it is known to be under `floor` it may return any value under it:
    /// callers that only ask whether `floor` is kept stop looking there.
    pub(in crate::pipeline::base_path) fn footprint_distance(
        &self,
        pose: &BasePose,
        floor: f64,
        cap: f64,
    ) -> f64 {
        self.footprint_distance_turned(pose, pose.theta.sin_cos(), floor, cap)
    }

    /// [`Walls::footprint_distance`], given `pose.theta.sin_cos()` (a lattice shares each
    /// heading among many poses).
    pub(super) fn footprint_distance_turned(
        &self,
        pose: &BasePose,
        (s, c): (f64, f64),
        floor: f64,
        cap: f64,
    ) -> f64 {
        let centre = Point2::new(pose.x, pose.y);
        let to_local = |p: &Point2<f64>| {
            let d = p - centre;
            Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
        };
        let radius = self.half.norm();
        let h = self.half;
        let (floor, cap) = (floor + self.slack, cap + self.slack);
        let mut best = cap;
        self.nearest_first(&centre, radius, &mut best, |a, b, best| {
            let (a, b) = (to_local(a), to_local(b));
            // The gap between the box and the segment's bounding box, along either axis, is
            // a lower bound of their distance: a segment no nearer than the best so far is
            // passed over.
            let gap = |lo: f64, hi: f64, half: f64| (lo - half).max(-half - hi);
            let bound =
                gap(a.x.min(b.x), a.x.max(b.x), h.x).max(gap(a.y.min(b.y), a.y.max(b.y), h.y));
            if bound < *best {
                *best = best.min(box_segment(h, a, b));
            }
            *best >= floor
        });
        best - self.slack
    }

    /// Distance from `p` to the nearest wall, capped at `cap`.
    pub(super) fn point_distance(&self, p: &Point2<f64>, cap: f64) -> f64 {
        let mut best = cap + self.slack;
        self.nearest_first(p, 0.0, &mut best, |a, b, best| {
            *best = best.min(segment_distance(p, a, b));
            true
        });
        best - self.slack
    }

    /// Calls `f` on the segments of the buckets that may hold one nearer than `*best` to a
    /// shape within `pad` of `p` (`f` lowers `*best`), the buckets in square rings of growing
    /// size around `p`'s, until `f` answers false or every bucket left is too far.
    ///
    /// A segment's nearest point to the shape lies in a bucket that lists it, no nearer to
    /// `p` than that bucket; so passing over a bucket farther than `*best + pad` (and every
    /// ring beyond) passes over no segment that would lower `*best`, and the least distance
    /// found is the one a scan of every segment finds. (A margin of 1 nm keeps exact ties.)
    fn nearest_first(
        &self,
        p: &Point2<f64>,
        pad: f64,
        best: &mut f64,
        mut f: impl FnMut(&Point2<f64>, &Point2<f64>, &mut f64) -> bool,
    ) {
        const TIE: f64 = 1e-9;
        let (fx, fy) = (
            (p.x - self.origin.x) / BUCKET,
            (p.y - self.origin.y) / BUCKET,
        );
        let (cx, cy) = (fx.floor() as i64, fy.floor() as i64);
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let last = cx.max(nx - 1 - cx).max(cy).max(ny - 1 - cy);
        let mut bucket = |x: i64, y: i64, best: &mut f64| -> bool {
            if x < 0 || y < 0 || x >= nx || y >= ny {
                return true;
            }
            let gap = |f: f64, k: i64| (k as f64 - f).max(f - (k + 1) as f64).max(0.0);
            let (gx, gy) = (gap(fx, x), gap(fy, y));
            // Not `hypot`, a slow library call here; the margin covers the rounding.
            let near = BUCKET * (gx * gx + gy * gy).sqrt();
            if near - pad > *best + TIE {
                return true;
            }
            for &k in &self.buckets[(y * nx + x) as usize] {
                let (a, b) = &self.segments[k as usize];
                if !f(a, b, best) {
                    return false;
                }
            }
            true
        };
        for ring in 0..=last.max(0) {
            if (ring - 1) as f64 * BUCKET - pad > *best + TIE {
                return;
            }
            for y in cy - ring..=cy + ring {
                let edge = y == cy - ring || y == cy + ring;
                let step = if edge || ring == 0 { 1 } else { 2 * ring };
                let mut x = cx - ring;
                while x <= cx + ring {
                    if !bucket(x, y, best) {
                        return;
                    }
                    x += step;
                }
            }
        }
    }
}

/// The bucket of `p` (clamped at the low edges).
fn cell(origin: Point2<f64>, p: &Point2<f64>) -> (usize, usize) {
    let x = ((p.x - origin.x) / BUCKET).floor().max(0.0) as usize;
    let y = ((p.y - origin.y) / BUCKET).floor().max(0.0) as usize;
    (x, y)
}

/// Distance from the box `[-h.x, h.x] × [-h.y, h.y]` to segment `ab`: 0 if they meet, else
/// the least of the ends' distances to the box and the corners' to the segment (two convex
/// sets apart are nearest at a vertex of one of them).
fn box_segment(h: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    if clips(h, a, b) {
        return 0.0;
    }
    let to_box = |p: Vector2<f64>| {
        let d = Vector2::new((p.x.abs() - h.x).max(0.0), (p.y.abs() - h.y).max(0.0));
        d.norm()
    };
    let (pa, pb) = (Point2::from(a), Point2::from(b));
    let corners = [(h.x, h.y), (-h.x, h.y), (-h.x, -h.y), (h.x, -h.y)];
    corners
        .iter()
        .map(|&(x, y)| segment_distance(&Point2::new(x, y), &pa, &pb))
        .fold(to_box(a).min(to_box(b)), f64::min)
}

/// Whether segment `ab` meets the box (Liang–Barsky clipping).
fn clips(h: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x + h.x),
        (d.x, h.x - a.x),
        (-d.y, a.y + h.y),
        (d.y, h.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distances found nearest first are those of a scan of every segment, to the bit.
    #[test]
    fn the_nearest_first_search_finds_what_a_scan_of_every_segment_finds() {
        // A dense S of two half circles, a long diagonal (in many buckets) and a short wall.
        let s = crate::s_wall(200);
        let contours = [
            Contour {
                points: s,
                closed: false,
            },
            Contour {
                points: vec![Point2::new(-1.0, -1.5), Point2::new(2.7, 2.1)],
                closed: false,
            },
            Contour {
                points: vec![Point2::new(2.0, -0.4), Point2::new(2.1, -0.35)],
                closed: false,
            },
        ];
        let walls = Walls::new(&contours, 0.96, 0.793);
        let mut u = crate::sweep(11);
        for _ in 0..3000 {
            let pose = BasePose {
                x: -2.0 + 6.0 * u(),
                y: -2.0 + 5.0 * u(),
                theta: 7.0 * u(),
            };
            let cap = 1.5 * u();
            let (s, c) = pose.theta.sin_cos();
            let local = |p: &Point2<f64>| {
                let d = p - Point2::new(pose.x, pose.y);
                Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
            };
            let scan = walls
                .segments
                .iter()
                .map(|(a, b)| box_segment(walls.half, local(a), local(b)))
                .fold(cap + walls.slack, f64::min)
                - walls.slack;
            assert_eq!(walls.footprint_distance(&pose, 0.0, cap), scan, "{pose:?}");
            let p = Point2::new(pose.x, pose.y);
            let scan = walls
                .segments
                .iter()
                .map(|(a, b)| segment_distance(&p, a, b))
                .fold(cap + walls.slack, f64::min)
                - walls.slack;
            assert_eq!(walls.point_distance(&p, cap), scan, "{p}");
        }
    }
}
