//! Corners blended with exact arcs: a contour as straight lines and circular arcs, evaluated
//! by arc length.

use nalgebra::{Point2, Vector2};

use crate::geometry::polyline::{Cursor, wrap_length};
use crate::pipeline::job::Job;
use crate::types::Contour;

/// One piece of a blended contour.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Piece {
    /// A straight segment from `a` in direction `dir` (unit).
    Line { a: Point2<f64>, dir: Vector2<f64> },
    /// An arc around `centre` of `radius`, from angle `start`, turning by `sweep` (signed).
    Arc {
        centre: Point2<f64>,
        radius: f64,
        start: f64,
        sweep: f64,
    },
}

/// A contour made of straight lines and exact arcs: the drawing with its corners blended.
#[derive(Clone, Debug)]
pub struct BlendedContour {
    pieces: Vec<Piece>,
    /// Arc length at the start of each piece, and the total at the end.
    cum: Vec<f64>,
    /// For the search of `cum`.
    cursor: Cursor,
    closed: bool,
    deviation: f64,
    /// When this is one stretch of an open wall (printed from one side of it): which.
    view: Option<View>,
}

/// A stretch `from..to` of an open wall (arc lengths along it), possibly taken the other way
/// round. Beyond a cut end (inside the wall) the stretch continues along the wall, so the
/// leads there follow the drawing with the flow off; beyond the wall's own ends, straight on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct View {
    from: f64,
    to: f64,
    reversed: bool,
}

/// Chord tolerance of [`BlendedContour::flatten`], m.
const FLATTEN_TOLERANCE: f64 = 1e-5;

/// One corner of a contour: where its blend enters and leaves, the arc between (none for a
/// straight), and how far the arc passes from the corner.
struct Corner {
    enter: Point2<f64>,
    exit: Point2<f64>,
    arc: Option<Piece>,
    dev: f64,
}

impl Corner {
    /// A corner kept as drawn (an open wall's ends, or no blend).
    fn sharp(p: Point2<f64>) -> Corner {
        Corner {
            enter: p,
            exit: p,
            arc: None,
            dev: 0.0,
        }
    }

    /// The blend at point `i` of `pts` (cyclic): the nominal `radius`, or larger where the
    /// turn is gentle enough to stay within `budget` of the corner, and never longer than
    /// half of either neighbouring segment.
    fn blend(pts: &[Point2<f64>], i: usize, radius: f64, budget: f64) -> Corner {
        let n = pts.len();
        let seg = |i: usize| pts[(i + 1) % n] - pts[i];
        let (d1, d2) = (seg((i + n - 1) % n), seg(i));
        let (l1, l2) = (d1.norm(), d2.norm());
        let (u1, u2) = (d1 / l1, d2 / l2);
        let turn = u1.perp(&u2).atan2(u1.dot(&u2));
        let half = 0.5 * turn.abs();
        // A turn this small is a straight for any purpose (a 0.02 m/s² kink at 1 kHz),
        // and its blend would be an arc of kilometres whose evaluation loses precision.
        if radius <= 0.0 || half < 1e-4 {
            return Corner::sharp(pts[i]);
        }
        let by_budget = budget / (1.0 / half.cos() - 1.0);
        let fit = 0.5 * l1.min(l2) / half.tan();
        let r = radius.max(by_budget).min(fit);
        let t = r * half.tan();
        let enter = pts[i] - u1 * t;
        let exit = pts[i] + u2 * t;
        let side = turn.signum();
        let normal = Vector2::new(-u1.y, u1.x) * side;
        let centre = enter + normal * r;
        let start = (enter - centre).y.atan2((enter - centre).x);
        Corner {
            enter,
            exit,
            arc: Some(Piece::Arc {
                centre,
                radius: r,
                start,
                sweep: turn,
            }),
            dev: r * (1.0 / half.cos() - 1.0),
        }
    }
}

impl BlendedContour {
    /// Blends every corner of `contour` with an arc of radius `radius` (or the largest that
    /// fits between the neighbouring segments' midpoints, or, for small turns, the one that
    /// keeps the deviation of a right-angle corner).
    pub fn new(contour: &Contour, radius: f64) -> BlendedContour {
        let pts = &contour.points;
        let n = pts.len();
        let closed = contour.closed;
        // Deviation budget: what a right-angle corner costs at the nominal radius.
        let budget = radius * (std::f64::consts::SQRT_2 - 1.0);
        let corners: Vec<Corner> = (0..n)
            .map(|i| {
                if closed || (i > 0 && i + 1 < n) {
                    Corner::blend(pts, i, radius, budget)
                } else {
                    Corner::sharp(pts[i])
                }
            })
            .collect();
        let mut pieces = Vec::with_capacity(2 * n);
        let mut deviation = 0.0f64;
        let line = |a: Point2<f64>, b: Point2<f64>| Piece::Line {
            a,
            dir: (b - a).normalize(),
        };
        let segments = if closed { n } else { n - 1 };
        for i in 0..segments {
            let j = (i + 1) % n;
            let (a, b) = (corners[i].exit, corners[j].enter);
            if (b - a).norm() > 1e-12 {
                pieces.push(line(a, b));
            }
            if let Some(arc) = corners[j].arc
                && (closed || j + 1 < n)
            {
                pieces.push(arc);
                deviation = deviation.max(corners[j].dev);
            }
        }
        let mut cum = Vec::with_capacity(pieces.len() + 1);
        let mut acc = 0.0;
        for (k, p) in pieces.iter().enumerate() {
            cum.push(acc);
            acc += match *p {
                Piece::Line { a, .. } => {
                    let next = if k + 1 < pieces.len() {
                        start_of(&pieces[k + 1])
                    } else if closed {
                        start_of(&pieces[0])
                    } else {
                        corners[n - 1].enter
                    };
                    (next - a).norm()
                }
                Piece::Arc { radius, sweep, .. } => radius * sweep.abs(),
            };
        }
        cum.push(acc);
        BlendedContour {
            pieces,
            cum,
            cursor: Cursor::default(),
            closed,
            deviation,
            view: None,
        }
    }

    /// The stretch `from..to` of this open wall (arc lengths, clamped to it), taken the other
    /// way round when `reversed`: a contour of its own whose leads at a cut follow the wall.
    pub fn stretch(&self, from: f64, to: f64, reversed: bool) -> BlendedContour {
        let whole = self.whole_length();
        let (from, to) = (from.clamp(0.0, whole), to.clamp(0.0, whole));
        BlendedContour {
            view: Some(View {
                from: from.min(to),
                to: from.max(to),
                reversed,
            }),
            ..self.clone()
        }
    }

    /// Whether each end (the start, then the end, in the direction it is printed) is a cut
    /// inside a wall rather than the wall's own end.
    pub fn cut_ends(&self) -> (bool, bool) {
        match self.view {
            None => (false, false),
            Some(v) => {
                let (inner_from, inner_to) = (v.from > 1e-9, v.to < self.whole_length() - 1e-9);
                if v.reversed {
                    (inner_to, inner_from)
                } else {
                    (inner_from, inner_to)
                }
            }
        }
    }

    /// Length of the whole contour, stretch or not, m.
    fn whole_length(&self) -> f64 {
        *self.cum.last().unwrap()
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        match self.view {
            Some(v) => v.to - v.from,
            None => self.whole_length(),
        }
    }

    /// Whether the contour is a loop.
    pub fn is_closed(&self) -> bool {
        self.closed && self.view.is_none()
    }

    /// Largest distance between the blended path and the drawing's corners, m.
    pub fn deviation(&self) -> f64 {
        self.deviation
    }

    /// Point and unit tangent at arc length `s`. A closed contour wraps; an open one is
    /// continued in a straight line beyond its ends.
    pub fn at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        match self.view {
            Some(View {
                to, reversed: true, ..
            }) => {
                let (p, t) = self.whole_at(to - s);
                (p, -t)
            }
            Some(View { from, .. }) => self.whole_at(from + s),
            None => self.whole_at(s),
        }
    }

    /// [`BlendedContour::at`] on the whole contour.
    fn whole_at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        let len = self.whole_length();
        let s = if self.closed { wrap_length(s, len) } else { s };
        let k = self.cursor.upper(&self.cum, s).clamp(1, self.pieces.len()) - 1;
        let local = s - self.cum[k];
        match self.pieces[k] {
            Piece::Line { a, dir } => (a + dir * local, dir),
            Piece::Arc {
                centre,
                radius,
                start,
                sweep,
            } => {
                let local = local.clamp(0.0, radius * sweep.abs());
                let ang = start + sweep.signum() * local / radius;
                let (sn, cs) = ang.sin_cos();
                let p = centre + Vector2::new(cs, sn) * radius;
                let t = Vector2::new(-sn, cs) * sweep.signum();
                (p, t)
            }
        }
    }

    /// The contour flattened with chords within 0.01 mm of the arcs, for geometry that
    /// works on polygons (base ring, clearance, plots).
    pub fn flatten(&self) -> Contour {
        let mut points: Vec<(f64, Point2<f64>)> = Vec::new();
        for (k, p) in self.pieces.iter().enumerate() {
            match *p {
                Piece::Line { a, .. } => points.push((self.cum[k], a)),
                Piece::Arc { radius, sweep, .. } => {
                    let step = 2.0 * (1.0 - FLATTEN_TOLERANCE / radius).clamp(-1.0, 1.0).acos();
                    let m = ((sweep.abs() / step.max(1e-6)).ceil() as usize).clamp(1, 10_000);
                    for j in 0..m {
                        let s = self.cum[k] + (self.cum[k + 1] - self.cum[k]) * j as f64 / m as f64;
                        points.push((s, self.whole_at(s).0));
                    }
                }
            }
        }
        if !self.closed {
            let end = self.whole_length();
            points.push((end, self.whole_at(end).0));
        }
        let mut points: Vec<Point2<f64>> = match self.view {
            None => points.into_iter().map(|(_, p)| p).collect(),
            Some(v) => {
                let inside = points.into_iter().filter(|(s, _)| *s > v.from && *s < v.to);
                let mut out = vec![self.whole_at(v.from).0];
                out.extend(inside.map(|(_, p)| p));
                out.push(self.whole_at(v.to).0);
                if v.reversed {
                    out.reverse();
                }
                out
            }
        };
        points.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
        Contour {
            points,
            closed: self.is_closed(),
        }
    }
}

fn start_of(p: &Piece) -> Point2<f64> {
    match *p {
        Piece::Line { a, .. } => a,
        Piece::Arc {
            centre,
            radius,
            start,
            ..
        } => centre + Vector2::new(start.cos(), start.sin()) * radius,
    }
}

/// Every contour with its corners blended by `radius`.
pub fn blend_all(contours: &[Contour], radius: f64) -> Vec<BlendedContour> {
    contours
        .iter()
        .map(|c| BlendedContour::new(c, radius))
        .collect()
}

/// Contour `i` of `job` blended at `radius` (a stretch of a wall at the wall's own radius,
/// from the whole wall).
pub fn blend_one(job: &Job, i: usize, radius: f64) -> BlendedContour {
    match &job.stretches[i] {
        Some(s) => BlendedContour::new(&s.wall, s.corner_radius).stretch(s.from, s.to, s.reversed),
        None => BlendedContour::new(&job.contours[i], radius),
    }
}

/// Every contour of `job` blended at `radius` (see [`blend_one`]).
pub fn blend_job(job: &Job, radius: f64) -> Vec<BlendedContour> {
    (0..job.contours.len())
        .map(|i| blend_one(job, i, radius))
        .collect()
}

/// The contours blended by `radius`, as polylines: the walls the base must keep clear of.
pub fn footprint(contours: &[Contour], radius: f64) -> Vec<Contour> {
    blend_all(contours, radius)
        .iter()
        .map(BlendedContour::flatten)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Contour {
        Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(1.0, 0.0),
                Point2::new(1.0, 1.0),
                Point2::new(0.0, 1.0),
            ],
            closed: true,
        }
    }

    #[test]
    fn corners_are_blended_with_arcs_of_the_given_radius() {
        let b = BlendedContour::new(&square(), 0.1);
        // Each right-angle corner loses 2r of straight and gains a quarter circle.
        let expect = 4.0 - 8.0 * 0.1 + 4.0 * 0.1 * std::f64::consts::FRAC_PI_2;
        assert!((b.length() - expect).abs() < 1e-12, "{}", b.length());
        assert!((b.deviation() - 0.1 * (2f64.sqrt() - 1.0)).abs() < 1e-12);
        // The point halfway round the first corner (at (1, 0)) is r(√2 − 1) inside it.
        let mid = 0.8 + 0.1 * std::f64::consts::FRAC_PI_4;
        let (p, t) = b.at(mid);
        let inside = 0.1 - 0.1 / 2f64.sqrt();
        assert!(
            (p - Point2::new(1.0 - inside, inside)).norm() < 1e-12,
            "{p}"
        );
        assert!((t - Vector2::new(1.0, 1.0).normalize()).norm() < 1e-12);
    }

    #[test]
    fn a_stretch_is_its_part_of_the_wall_and_its_leads_at_a_cut_follow_the_wall() {
        // An L: (0, 0) → (2, 0) → (2, 2), its corner blended at 0.1 m.
        let wall = Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(2.0, 0.0),
                Point2::new(2.0, 2.0),
            ],
            closed: false,
        };
        let b = BlendedContour::new(&wall, 0.1);
        let len = b.length();
        let (first, second) = (b.stretch(0.0, 1.5, false), b.stretch(1.5, len, true));
        assert_eq!((first.length(), second.length()), (1.5, len - 1.5));
        // The second is printed from the wall's end back to the cut: both end at the cut.
        assert_eq!(
            (first.cut_ends(), second.cut_ends()),
            ((false, true), (false, true))
        );
        assert!(!first.is_closed() && !second.is_closed());
        // Both end at the cut, on the wall, the second heading back along it.
        let (p1, t1) = first.at(1.5);
        let (p2, t2) = second.at(second.length());
        assert!((p1 - Point2::new(1.5, 0.0)).norm() < 1e-12 && (p1 - p2).norm() < 1e-12);
        assert!((t1 + t2).norm() < 1e-12);
        assert!((second.at(0.0).0 - Point2::new(2.0, 2.0)).norm() < 1e-12);
        // Past the cut, the first runs on round the blended corner, as the wall does, and the
        // second back along the straight; past the wall's own ends, straight on.
        for s in [1.6, 1.95, 2.2, 2.6] {
            assert!((first.at(s).0 - b.at(s).0).norm() < 1e-12, "{s}");
        }
        assert!(first.at(2.2).0.y > 0.0);
        let past = second.length() + 0.3;
        assert!((second.at(past).0 - Point2::new(1.2, 0.0)).norm() < 1e-12);
        assert!((second.at(-0.3).0 - Point2::new(2.0, 2.3)).norm() < 1e-12);
        assert!((first.at(-0.2).0 - Point2::new(-0.2, 0.0)).norm() < 1e-12);
        // Flattened, each is its part of the wall's polyline, in its direction.
        let (f1, f2) = (first.flatten(), second.flatten());
        assert!((f1.points[0] - Point2::new(0.0, 0.0)).norm() < 1e-12);
        assert!((f1.points.last().unwrap() - Point2::new(1.5, 0.0)).norm() < 1e-12);
        assert!((f2.points[0] - Point2::new(2.0, 2.0)).norm() < 1e-12);
        assert!((f2.points.last().unwrap() - Point2::new(1.5, 0.0)).norm() < 1e-12);
        let whole = b.flatten().points.len();
        assert_eq!(f1.points.len() + f2.points.len(), whole + 2);
    }
}
