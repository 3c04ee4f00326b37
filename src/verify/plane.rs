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
use crate::types::Contour;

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

/// Each point's distance along its nearest contour: of the least distance the first contour,
/// and on it the first segment, as [`Polyline::project`] over every contour in turn finds (0
/// where no contour has a segment).
pub(super) fn along_nearest(
    points: impl ExactSizeIterator<Item = Point2<f64>>,
    polylines: &[Polyline],
) -> Vec<f64> {
    let mut ends = Vec::new();
    let mut owner = Vec::new();
    for (c, poly) in polylines.iter().enumerate() {
        for (i, w) in poly.points().windows(2).enumerate() {
            ends.push([w[0], w[1]]);
            owner.push((c, i));
        }
    }
    if ends.is_empty() {
        return vec![0.0; points.len()];
    }
    let segments = Segments::new(ends);
    let mut near = Vec::new();
    let mut last = 0;
    points
        .map(|p| {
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
    /// nearest wall point (where the wall enters the footprint, if it does): of walls equally
    /// near, the one nearest the base centre, and of those the point nearest it (infinite, at
    /// the base centre, without walls).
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
        let from_centre = |m: (f64, f64, usize)| {
            let p = point_of(&ends[m.2], m.1);
            (p.x - pose.x).powi(2) + (p.y - pose.y).powi(2)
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
            let tied = m.0 == best.0.0
                && (centre < best.1
                    || (centre == best.1 && {
                        let (this, that) = (from_centre(m), from_centre(best.0));
                        this < that || (this == that && k < best.0.2)
                    }));
            if m.0 < best.0.0 || tied {
                best = (m, centre);
            }
        }
        let (d2, f, k) = best.0;
        self.last = k;
        (d2.sqrt() - self.half_bead, point_of(&ends[k], f))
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

/// The point at parameter `f` of segment `ends`.
fn point_of([a, b]: &[Point2<f64>; 2], f: f64) -> Point2<f64> {
    Point2::new(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y))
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A sliced column's walls: `layers` loops of a 64-gon, each point moved by up to 50 µm (as
    /// the layers of a slicer's column differ), every other one drawn clockwise, the first
    /// repeated exactly, and an open wall beside them.
    fn stacked(layers: usize, rng: &mut ChaCha8Rng) -> Vec<Contour> {
        let mut out: Vec<Contour> = (0..layers)
            .map(|k| {
                let mut points: Vec<Point2<f64>> = (0..64)
                    .map(|i| {
                        let a = i as f64 * std::f64::consts::TAU / 64.0;
                        let r = 0.08 + rng.random_range(-5e-5..5e-5);
                        Point2::new(1.0 + r * a.cos(), 0.5 + r * a.sin())
                    })
                    .collect();
                if k % 2 == 1 {
                    points.reverse();
                }
                Contour {
                    points,
                    closed: true,
                }
            })
            .collect();
        out.push(out[0].clone());
        out.push(Contour {
            points: vec![
                Point2::new(1.5, 0.0),
                Point2::new(1.5, 0.3),
                Point2::new(1.6, 0.6),
            ],
            closed: false,
        });
        out
    }

    /// Points near the walls: a walk round the column (near points in turn, as rows come),
    /// jumps anywhere, and the walls' own vertices (where two segments tie).
    fn queries(contours: &[Contour], rng: &mut ChaCha8Rng) -> Vec<Point2<f64>> {
        let mut out: Vec<Point2<f64>> = (0..400)
            .map(|i| {
                let a = i as f64 * 0.02;
                let r = 0.08 + 0.01 * (i as f64 * 0.3).sin();
                Point2::new(1.0 + r * a.cos(), 0.5 + r * a.sin())
            })
            .collect();
        out.extend(
            (0..200).map(|_| Point2::new(rng.random_range(0.0..2.0), rng.random_range(-0.5..1.5))),
        );
        out.extend(
            contours
                .iter()
                .flat_map(|c| c.points.iter().step_by(7).copied()),
        );
        out
    }

    #[test]
    fn the_nearest_contour_point_is_the_one_every_contour_in_turn_finds() {
        let mut rng = ChaCha8Rng::seed_from_u64(19);
        let contours = stacked(12, &mut rng);
        let polylines: Vec<Polyline> = contours.iter().map(Polyline::new).collect();
        let points = queries(&contours, &mut rng);
        let fast = along_nearest(points.iter().copied(), &polylines);
        for (p, along) in points.iter().zip(fast) {
            let every = polylines
                .iter()
                .map(|c| c.project(p))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(along, _)| along);
            assert_eq!(Some(along), every, "at {p}");
        }
        assert_eq!(
            along_nearest(points.iter().copied(), &[]),
            vec![0.0; points.len()]
        );
    }

    /// The least distance over every segment, of equal ones the nearest the base centre, then
    /// the one whose point is nearest it, then the first: what [`Walls::clearance`] must find
    /// without measuring them all.
    fn every_wall(walls: &Walls, pose: &BasePose) -> (f64, Point2<f64>) {
        let frame = Frame::at(pose, walls.half);
        let ends = &walls.segments.ends;
        let key = |k: usize| {
            let (d2, f) = frame.distance2(&ends[k]);
            let p = point_of(&ends[k], f);
            let from = (p.x - pose.x).powi(2) + (p.y - pose.y).powi(2);
            (d2, frame.centre_distance2(&ends[k]), from, f)
        };
        let k = (0..ends.len())
            .min_by(|&i, &j| {
                let (a, b) = (key(i), key(j));
                (a.0.total_cmp(&b.0))
                    .then(a.1.total_cmp(&b.1))
                    .then(a.2.total_cmp(&b.2))
            })
            .unwrap();
        let (d2, _, _, f) = key(k);
        (d2.sqrt() - walls.half_bead, point_of(&ends[k], f))
    }

    #[test]
    fn the_base_clearance_is_that_of_every_wall_and_the_planners() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let contours = stacked(12, &mut rng);
        let mut walls = Walls::new(&contours, 0.03, 0.96, 0.793);
        let planner = crate::check::Clearance2d::new(&contours, 0.03, 0.96, 0.793);
        // An orbit round the column with the base's side to it, then poses anywhere near,
        // some standing on the walls.
        let mut poses: Vec<BasePose> = (0..600)
            .map(|i| {
                let a = i as f64 * 0.011;
                let r = 0.08 + 0.015 + 0.07 + 0.3965 + 0.02 * (i as f64 * 0.05).sin();
                BasePose {
                    x: 1.0 + r * a.cos(),
                    y: 0.5 + r * a.sin(),
                    theta: a + std::f64::consts::FRAC_PI_2,
                }
            })
            .collect();
        poses.extend((0..300).map(|_| BasePose {
            x: rng.random_range(-0.5..2.5),
            y: rng.random_range(-1.0..2.0),
            theta: rng.random_range(-7.0..7.0),
        }));
        let mut overlaps = 0;
        for pose in &poses {
            let (gap, wall) = walls.clearance(pose);
            assert_eq!((gap, wall), every_wall(&walls, pose), "at {pose:?}");
            // The planner's own measure, written apart, agrees to rounding.
            let (theirs, their_wall) = planner.clearance(pose);
            assert!(
                (gap - theirs).abs() < 1e-12,
                "{gap} against {theirs} at {pose:?}"
            );
            // Where the footprint stands on two walls that meet nearest its centre, the wall
            // point it names is either wall's entry: the planner's R-tree takes one of them.
            let standing = gap < -0.015 + 1e-12;
            assert!(
                standing || (wall - their_wall).norm() < 1e-9,
                "{wall} against {their_wall}"
            );
            overlaps += usize::from(standing);
        }
        assert!(overlaps > 10, "some poses stand on the walls: {overlaps}");
    }
}
