//! Verify's geometry in the plane: the drawing's wall segments in an R-tree of their boxes, and
//! the two questions the checks ask of them at every row: which contour point is nearest the
//! nozzle (where the row is along its contour), and how near the base's footprint comes to a
//! wall (the base clearance).
//!
//! Both answers are exact: the same as measuring every segment in turn. The previous row's
//! nearest segment, measured again, bounds the distance, and only the segments whose box could
//! be as near are measured, so the far walls cost nothing. The copies of a wall that a sliced
//! column stacks in the plane are all measured: of near-equal distances only measuring tells
//! the least.
//!
//! This is verify's own code, not the planner's [`crate::check::Clearance2d`]: a fault in the
//! planner's clearance cannot hide from the check that re-checks it.

use nalgebra::Point2;
use rstar::{AABB, RTree, RTreeObject, SelectionFunction};

use crate::geometry::polyline::Polyline;
use crate::geometry::trig::sin_cos;
use crate::kinematics::BasePose;
use crate::types::{Contour, Sample};

/// Relative slack of the bound within which segments are measured: far above the rounding of
/// a distance between points of the query's magnitude, so no segment as near as the bound is
/// passed over.
const SLACK: f64 = 1e-9;

/// A segment in the tree, and its index.
struct Leaf {
    ends: [Point2<f64>; 2],
    index: usize,
}

impl RTreeObject for Leaf {
    type Envelope = AABB<[f64; 2]>;

    fn envelope(&self) -> AABB<[f64; 2]> {
        let [a, b] = self.ends;
        AABB::from_corners([a.x, a.y], [b.x, b.y])
    }
}

/// Segments between two points each, in an R-tree of their boxes.
struct Segments {
    tree: RTree<Leaf>,
    ends: Vec<[Point2<f64>; 2]>,
}

/// The boxes and segments that lower bounds on their distance from the query put within
/// `bound`.
struct Within<F, G> {
    parent: F,
    leaf: G,
    bound: f64,
}

impl<F, G> SelectionFunction<Leaf> for Within<F, G>
where
    F: Fn(&AABB<[f64; 2]>) -> f64,
    G: Fn(&[Point2<f64>; 2]) -> f64,
{
    fn should_unpack_parent(&self, envelope: &AABB<[f64; 2]>) -> bool {
        (self.parent)(envelope) <= self.bound
    }

    fn should_unpack_leaf(&self, leaf: &Leaf) -> bool {
        (self.leaf)(&leaf.ends) <= self.bound
    }
}

impl Segments {
    fn new(ends: Vec<[Point2<f64>; 2]>) -> Segments {
        let leaves = ends
            .iter()
            .enumerate()
            .map(|(index, &ends)| Leaf { ends, index })
            .collect();
        Segments {
            tree: RTree::bulk_load(leaves),
            ends,
        }
    }

    /// Into `out`, the segments within `bound` of a query of magnitude `scale`, by lower bounds
    /// on the distance from the query to anything in a box (`parent`) and to a segment
    /// (`leaf`).
    fn near(
        &self,
        parent: impl Fn(&AABB<[f64; 2]>) -> f64,
        leaf: impl Fn(&[Point2<f64>; 2]) -> f64,
        bound: f64,
        scale: f64,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let bound = bound + SLACK * (1.0 + scale.abs() + bound.abs());
        let within = Within {
            parent,
            leaf,
            bound,
        };
        out.extend(
            self.tree
                .locate_with_selection_function(within)
                .map(|l| l.index),
        );
    }
}

/// Each row's distance along its nearest contour: of the least distance the first contour,
/// and on it the first segment, as [`Polyline::project`] over every contour in turn finds (0
/// where no contour has a segment).
pub(super) fn along_nearest(samples: &[Sample], polylines: &[Polyline]) -> Vec<f64> {
    let mut ends = Vec::new();
    let mut owner = Vec::new();
    for (c, poly) in polylines.iter().enumerate() {
        for (i, w) in poly.points().windows(2).enumerate() {
            ends.push([w[0], w[1]]);
            owner.push((c, i));
        }
    }
    if ends.is_empty() {
        return vec![0.0; samples.len()];
    }
    let segments = Segments::new(ends);
    let mut near = Vec::new();
    let mut last = 0;
    samples
        .iter()
        .map(|s| {
            let p = s.nozzle.xy();
            let project = |k: usize| {
                let (c, i) = owner[k];
                polylines[c].project_on(i, &p)
            };
            let (along, d) = project(last);
            let lower = |e: &AABB<[f64; 2]>| e.distance_2(&[p.x, p.y]).sqrt();
            let leaf =
                |[a, b]: &[Point2<f64>; 2]| lower(&AABB::from_corners([a.x, a.y], [b.x, b.y]));
            segments.near(lower, leaf, d, p.x.abs() + p.y.abs(), &mut near);
            // Indices run in the order of contours, then segments: the least index of the
            // least distance is the one the contours in turn find.
            let mut best = (d, last, along);
            for &k in &near {
                let (along, d) = project(k);
                if d < best.0 || (d == best.0 && k < best.1) {
                    best = (d, k, along);
                }
            }
            last = best.1;
            best.2
        })
        .collect()
}

/// The base footprint's clearance from the walls: a rectangle centred on the base pose against
/// the walls' centrelines widened by half the bead.
pub(super) struct Walls {
    segments: Segments,
    /// Half the footprint's length and width, m.
    half: [f64; 2],
    half_bead: f64,
    /// The nearest segment at the last pose.
    last: usize,
    near: Vec<usize>,
}

impl Walls {
    /// The walls of `contours` (a closed one with its closing segment), beads `bead_width`
    /// wide, against a footprint `length × width`.
    pub(super) fn new(contours: &[Contour], bead_width: f64, length: f64, width: f64) -> Walls {
        let mut ends = Vec::new();
        for c in contours {
            let closing = c.points.first().filter(|_| c.closed);
            let points: Vec<_> = c.points.iter().chain(closing).collect();
            ends.extend(points.windows(2).map(|w| [*w[0], *w[1]]));
        }
        Walls {
            segments: Segments::new(ends),
            half: [0.5 * length, 0.5 * width],
            half_bead: 0.5 * bead_width,
            last: 0,
            near: Vec::new(),
        }
    }

    /// The gap between the footprint at `pose` and the bead's edge (negative: overlap), and the
    /// nearest wall point: of walls equally near, the one nearest the base centre (infinite,
    /// at the base centre, without walls).
    pub(super) fn clearance(&mut self, pose: &BasePose) -> (f64, Point2<f64>) {
        let ends = &self.segments.ends;
        if ends.is_empty() {
            return (f64::INFINITY, Point2::new(pose.x, pose.y));
        }
        let frame = Frame::at(pose, self.half);
        let measure = |k: usize| {
            let (d2, f) = frame.distance2(&ends[k]);
            (d2, f, k)
        };
        // The last pose's nearest, measured again, bounds the distance. (The base orbiting a
        // column moves too far in a period for a list of walls kept from row to row to pay.)
        let first = measure(self.last);
        let scale = pose.x.abs() + pose.y.abs();
        let parent = |e: &AABB<[f64; 2]>| frame.lower_bound(e);
        let leaf = |ends: &[Point2<f64>; 2]| frame.apart(ends);
        (self.segments).near(parent, leaf, first.0.sqrt(), scale, &mut self.near);
        let mut best = (first, frame.centre_distance2(&ends[self.last]));
        for &k in &self.near {
            let m = measure(k);
            if m.0 > best.0.0 {
                continue;
            }
            let centre = frame.centre_distance2(&ends[k]);
            let tied = m.0 == best.0.0 && (centre < best.1 || (centre == best.1 && k < best.0.2));
            if m.0 < best.0.0 || tied {
                best = (m, centre);
            }
        }
        let (d2, f, k) = best.0;
        self.last = k;
        let [a, b] = ends[k];
        let wall = Point2::new(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y));
        (d2.sqrt() - self.half_bead, wall)
    }
}

/// A base footprint: the rectangle `|u| ≤ half[0], |v| ≤ half[1]` in the base's frame.
struct Frame {
    x: f64,
    y: f64,
    sin: f64,
    cos: f64,
    half: [f64; 2],
    /// Half the footprint's extent along world x and y.
    extent: [f64; 2],
}

impl Frame {
    fn at(pose: &BasePose, half: [f64; 2]) -> Frame {
        let (sin, cos) = sin_cos(pose.theta);
        let (s, c) = (sin.abs(), cos.abs());
        Frame {
            x: pose.x,
            y: pose.y,
            sin,
            cos,
            half,
            extent: [half[0] * c + half[1] * s, half[0] * s + half[1] * c],
        }
    }

    /// A world point in the base's frame.
    #[inline]
    fn local(&self, p: &Point2<f64>) -> [f64; 2] {
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        [
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
        ]
    }

    /// The squared distance from the footprint to segment `ends`, and the segment's parameter
    /// at the point nearest it (where it enters the footprint when they meet).
    fn distance2(&self, ends: &[Point2<f64>; 2]) -> (f64, f64) {
        let (a, b) = (self.local(&ends[0]), self.local(&ends[1]));
        let h = self.half;
        if let Some(f) = entry(a, b, h) {
            return (0.0, f);
        }
        // Apart, the nearest pair has an end of the segment or a corner of the footprint.
        let outside = |p: [f64; 2]| {
            let dx = (p[0].abs() - h[0]).max(0.0);
            let dy = (p[1].abs() - h[1]).max(0.0);
            dx * dx + dy * dy
        };
        let mut best = (outside(a), 0.0);
        let at_b = outside(b);
        if at_b < best.0 {
            best = (at_b, 1.0);
        }
        for corner in [[h[0], h[1]], [h[0], -h[1]], [-h[0], h[1]], [-h[0], -h[1]]] {
            if let Some(m) = point_segment2(corner, a, b)
                && m.0 < best.0
            {
                best = m;
            }
        }
        best
    }

    /// The squared distance from the base centre to segment `ends`.
    fn centre_distance2(&self, ends: &[Point2<f64>; 2]) -> f64 {
        let (a, b) = (self.local(&ends[0]), self.local(&ends[1]));
        point_segment2([0.0, 0.0], a, b).map_or_else(|| a[0] * a[0] + a[1] * a[1], |m| m.0)
    }

    /// A lower bound on the distance from the footprint to segment `ends`: the larger gap
    /// between their shadows on the footprint's axes.
    #[inline]
    fn apart(&self, ends: &[Point2<f64>; 2]) -> f64 {
        let (a, b) = (self.local(&ends[0]), self.local(&ends[1]));
        let h = self.half;
        let gap = |k: usize| (a[k].min(b[k]) - h[k]).max(-h[k] - a[k].max(b[k]));
        gap(0).max(gap(1))
    }

    /// A lower bound on the distance from the footprint to anything in `aabb`: the largest gap
    /// between their shadows on the world's axes and on the footprint's.
    fn lower_bound(&self, aabb: &AABB<[f64; 2]>) -> f64 {
        let (lo, hi) = (aabb.lower(), aabb.upper());
        let r = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1])];
        let dx = 0.5 * (lo[0] + hi[0]) - self.x;
        let dy = 0.5 * (lo[1] + hi[1]) - self.y;
        let (s, c) = (self.sin.abs(), self.cos.abs());
        let world = (dx.abs() - r[0] - self.extent[0]).max(dy.abs() - r[1] - self.extent[1]);
        let u = (self.cos * dx + self.sin * dy).abs() - (r[0] * c + r[1] * s) - self.half[0];
        let v = (-self.sin * dx + self.cos * dy).abs() - (r[0] * s + r[1] * c) - self.half[1];
        world.max(u).max(v)
    }
}

/// The squared distance from `p` to segment `a–b` and the parameter of its nearest point;
/// `None` for a segment of no length.
#[inline]
fn point_segment2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<(f64, f64)> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    if len2 <= 0.0 {
        return None;
    }
    let f = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0);
    let (ex, ey) = (a[0] + f * d[0] - p[0], a[1] + f * d[1] - p[1]);
    Some((ex * ex + ey * ey, f))
}

/// Where segment `a → b` enters the box `|x| ≤ h[0], |y| ≤ h[1]` (its parameter; 0 when it
/// starts inside), if it meets the box at all.
#[inline]
fn entry(a: [f64; 2], b: [f64; 2], h: [f64; 2]) -> Option<f64> {
    let (mut enter, mut leave) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k].abs() > h[k] {
                return None;
            }
            continue;
        }
        let (near, far) = ((-h[k] - a[k]) / d, (h[k] - a[k]) / d);
        enter = enter.max(near.min(far));
        leave = leave.min(near.max(far));
    }
    (enter <= leave).then_some(enter)
}
