//! Polylines measured by arc length, and the cursor that makes their lookups cheap when
//! queries come in order.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{Point2, Vector2};
use rstar::RTree;
use rstar::primitives::{GeomWithData, Rectangle};

use crate::types::Contour;

/// Segments past which a polyline's nearest-segment queries go through an R-tree of the
/// segments' boxes (built at the first query) instead of a scan of every segment: a ring
/// projected onto a contour asks once per ring vertex, which a scan makes quadratic.
const INDEXED: usize = 64;

/// How much farther than the nearest so far a segment's lower bound may be and the segment
/// still be measured, m: ties of distances computed two ways are kept.
const TIE: f64 = 1e-9;

/// A segment's bounding box, with its index.
type SegmentBox = GeomWithData<Rectangle<[f64; 2]>, usize>;

/// A contour as a polyline with cumulative arc length, for O(log n) lookup by distance.
#[derive(Clone, Debug)]
pub struct Polyline {
    points: Vec<Point2<f64>>,
    /// `cum[i]` is the arc length from the first point to `points[i]`.
    cum: Vec<f64>,
    closed: bool,
    /// The segments' boxes, past [`INDEXED`] segments.
    index: SegmentIndex,
}

/// The R-tree of a polyline's segments' boxes, built at the first query that needs it; none
/// where a vertex is not finite (the tree orders by comparisons a NaN would break).
#[derive(Clone, Default)]
struct SegmentIndex(OnceLock<Option<RTree<SegmentBox>>>);

impl std::fmt::Debug for SegmentIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SegmentIndex")
    }
}

impl Polyline {
    /// Builds the polyline of a contour; a closed contour gets its closing segment.
    pub fn new(contour: &Contour) -> Self {
        let mut points = contour.points.clone();
        if contour.closed {
            points.push(contour.points[0]);
        }
        let cum = cumulative(&points);
        Polyline {
            points,
            cum,
            closed: contour.closed,
            index: SegmentIndex::default(),
        }
    }

    /// The R-tree of the segments' boxes (none if a vertex is not finite).
    fn index(&self) -> Option<&RTree<SegmentBox>> {
        let tree = self.index.0.get_or_init(|| {
            if !self
                .points
                .iter()
                .all(|p| p.x.is_finite() && p.y.is_finite())
            {
                return None;
            }
            let boxes = self
                .points
                .windows(2)
                .enumerate()
                .map(|(i, w)| {
                    let (lo, hi) = (w[0].inf(&w[1]), w[0].sup(&w[1]));
                    GeomWithData::new(Rectangle::from_corners([lo.x, lo.y], [hi.x, hi.y]), i)
                })
                .collect();
            Some(RTree::bulk_load(boxes))
        });
        tree.as_ref()
    }

    /// Total length, closing segment included.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap_or(&0.0)
    }

    /// Whether the contour is a loop.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The vertices; a closed polyline repeats its first point at the end.
    pub fn points(&self) -> &[Point2<f64>] {
        &self.points
    }

    /// Cumulative arc length at each vertex.
    pub fn cumulative(&self) -> &[f64] {
        &self.cum
    }

    /// The segment index holding arc length `s` (clamped to the polyline).
    fn segment_at(&self, s: f64) -> usize {
        let n = self.points.len() - 1;
        self.cum.partition_point(|&c| c <= s).clamp(1, n) - 1
    }

    /// The point at arc length `s`; beyond the ends of an open polyline, the end segments
    /// are continued in a straight line.
    pub fn point_at(&self, s: f64) -> Point2<f64> {
        let i = self.segment_at(s);
        let (a, b) = (self.points[i], self.points[i + 1]);
        let len = self.cum[i + 1] - self.cum[i];
        let f = if len > 0.0 {
            (s - self.cum[i]) / len
        } else {
            0.0
        };
        let f = if self.closed { f.clamp(0.0, 1.0) } else { f };
        a + (b - a) * f
    }

    /// Unit tangent of the segment holding arc length `s`.
    pub fn tangent_at(&self, s: f64) -> Vector2<f64> {
        let i = self.segment_at(s);
        (self.points[i + 1] - self.points[i]).normalize()
    }

    /// The closest point of the polyline to `p`: its arc length and distance (of the first
    /// segment at the least distance).
    ///
    /// Past `INDEXED` segments (and where `p` and every vertex are finite) the R-tree yields
    /// the segments in order of their boxes' distances, each no more than the segment's own:
    /// every segment at the least distance comes before the first box farther than it (a
    /// nanometre spares the roundings), and the least (distance, index) among those seen is
    /// the scan's first minimum, to the bit.
    pub fn project(&self, p: &Point2<f64>) -> (f64, f64) {
        let n = self.points.len().saturating_sub(1);
        let mut best = (0.0, f64::INFINITY);
        let finite = p.x.is_finite() && p.y.is_finite();
        let Some(tree) = (n > INDEXED && finite).then(|| self.index()).flatten() else {
            return self.scan(p);
        };
        let mut first = usize::MAX;
        for (b, d2) in tree.nearest_neighbor_iter_with_distance_2(&[p.x, p.y]) {
            if d2.sqrt() > best.1 + TIE {
                break;
            }
            let i = b.data;
            let (along, d) = self.project_on(i, p);
            if d < best.1 || (d == best.1 && i < first) {
                best = (along, d);
                first = i;
            }
        }
        best
    }

    /// [`Polyline::project`] by a scan of every segment, in order.
    fn scan(&self, p: &Point2<f64>) -> (f64, f64) {
        let mut best = (0.0, f64::INFINITY);
        for i in 0..self.points.len().saturating_sub(1) {
            let (along, d) = self.project_on(i, p);
            if d < best.1 {
                best = (along, d);
            }
        }
        best
    }

    /// [`Polyline::project`] on segment `i` alone (from `points[i]` to `points[i + 1]`).
    #[inline]
    pub fn project_on(&self, i: usize, p: &Point2<f64>) -> (f64, f64) {
        let (a, b) = (&self.points[i], &self.points[i + 1]);
        let (f, d) = segment_projection(p, a, b);
        (self.cum[i] + f * (b - a).norm(), d)
    }
}

/// The nearest point to `p` on segment `a–b`, as the fraction of the way from `a`, and its
/// distance (a zero-length segment: `a`).
#[inline]
pub fn segment_projection(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> (f64, f64) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let f = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (f, (a + ab * f - p).norm())
}

/// `x.rem_euclid(len)`, `len > 0`, without the library's `fmod` (a loop in software) where
/// `x` is already in `[0, len)`: there the remainder is `x` itself, so the bits are the
/// same. Each sample wraps two arc lengths.
#[inline]
pub(crate) fn wrap_length(x: f64, len: f64) -> f64 {
    if (0.0..len).contains(&x) {
        x
    } else {
        x.rem_euclid(len)
    }
}

/// Cumulative arc length at each point of a polyline.
pub(crate) fn cumulative(points: &[Point2<f64>]) -> Vec<f64> {
    let mut cum = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    cum.push(0.0);
    for w in points.windows(2) {
        acc += (w[1] - w[0]).norm();
        cum.push(acc);
    }
    cum
}

/// Where the last search of a sorted table ended. Samples come in time order, so the next
/// search nearly always ends at the same entry or the next one: it looks there first. It is
/// only a hint: [`Cursor::upper`] returns what `partition_point` does, whatever the hint (an
/// atomic, so a shared path stays `Sync`; relaxed, since any value is a valid hint).
#[derive(Debug, Default)]
pub(crate) struct Cursor(AtomicUsize);

impl Clone for Cursor {
    fn clone(&self) -> Cursor {
        Cursor(AtomicUsize::new(self.0.load(Ordering::Relaxed)))
    }
}

impl Cursor {
    /// `table.partition_point(|&c| c <= x)`, for a `table` in ascending order.
    pub(crate) fn upper(&self, table: &[f64], x: f64) -> usize {
        let n = table.len();
        // The partition point of a sorted table is the one `p` with every entry before it
        // `<= x` and none from it on.
        let fits = |p: usize| (p == 0 || table[p - 1] <= x) && (p == n || table[p] > x);
        let h = self.0.load(Ordering::Relaxed).min(n);
        let p = if fits(h) {
            h
        } else if h < n && fits(h + 1) {
            h + 1
        } else {
            table.partition_point(|&c| c <= x)
        };
        self.0.store(p, Ordering::Relaxed);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_a_length_gives_the_remainders_bits() {
        let len = 5.1;
        let mut uniform = crate::sweep(0x94d0_49bb_1331_11eb);
        let edges = [
            0.0,
            -0.0,
            len,
            -len,
            len * (1.0 - f64::EPSILON),
            1e-300,
            -1e-300,
        ];
        let random = (0..10_000).map(|_| 40.0 * uniform() - 20.0);
        for x in edges.into_iter().chain(random) {
            let (ours, theirs) = (wrap_length(x, len), x.rem_euclid(len));
            assert_eq!(ours.to_bits(), theirs.to_bits(), "{x}");
        }
    }

    /// Past the indexed size the R-tree's answer is a scan's, to the bit: the first segment
    /// at the least distance, ties included (a square drawn twice over, whose copies tie
    /// exactly, and query points on its axes, where neighbouring sides tie).
    #[test]
    fn the_indexed_projection_is_the_scan_of_every_segment() {
        let mut points = Vec::new();
        for _ in 0..2 {
            for k in 0..100 {
                let t = k as f64 / 25.0;
                let (x, y) = match k / 25 {
                    0 => (t, 0.0),
                    1 => (1.0, t - 1.0),
                    2 => (3.0 - t, 1.0),
                    _ => (0.0, 4.0 - t),
                };
                points.push(Point2::new(x, y));
            }
        }
        let poly = Polyline::new(&Contour {
            points,
            closed: true,
        });
        assert!(poly.points().len() - 1 > INDEXED);
        let mut u = crate::sweep(5);
        let axes = (0..=40).map(|k| Point2::new(0.5, -1.0 + 0.075 * k as f64));
        let random = (0..3000).map(|_| Point2::new(-1.0 + 3.0 * u(), -1.0 + 3.0 * u()));
        for p in axes.chain(random) {
            let (a, b) = (poly.project(&p), poly.scan(&p));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{p}"
            );
        }
        // A point that is not one, and a polyline with one such vertex: the scan's answers.
        let nan = Point2::new(f64::NAN, 0.5);
        assert_eq!(poly.project(&nan), (0.0, f64::INFINITY));
        let mut points = poly.points().to_vec();
        points[7].y = f64::NAN;
        let broken = Polyline::new(&Contour {
            points,
            closed: false,
        });
        let p = Point2::new(0.5, -0.2);
        assert_eq!(broken.project(&p).0.to_bits(), broken.scan(&p).0.to_bits());
    }

    #[test]
    fn projection_finds_the_nearest_segment() {
        let square = Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(1.0, 0.0),
                Point2::new(1.0, 1.0),
                Point2::new(0.0, 1.0),
            ],
            closed: true,
        };
        let poly = Polyline::new(&square);
        let (s, d) = poly.project(&Point2::new(1.5, 0.5));
        assert!((s - 1.5).abs() < 1e-12);
        assert!((d - 0.5).abs() < 1e-12);
    }
}
