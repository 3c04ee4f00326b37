//! Corners blended with exact arcs: a contour as straight lines and circular arcs, evaluated
//! by arc length.

use nalgebra::{Point2, Vector2};

use crate::geometry::polyline::{Cursor, wrap_length};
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
        }
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        *self.cum.last().unwrap()
    }

    /// Whether the contour is a loop.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Largest distance between the blended path and the drawing's corners, m.
    pub fn deviation(&self) -> f64 {
        self.deviation
    }

    /// Point and unit tangent at arc length `s`. A closed contour wraps; an open one is
    /// continued in a straight line beyond its ends.
    pub fn at(&self, s: f64) -> (Point2<f64>, Vector2<f64>) {
        let len = self.length();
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
        let mut points = Vec::new();
        for (k, p) in self.pieces.iter().enumerate() {
            match *p {
                Piece::Line { a, .. } => points.push(a),
                Piece::Arc { radius, sweep, .. } => {
                    let step = 2.0 * (1.0 - FLATTEN_TOLERANCE / radius).clamp(-1.0, 1.0).acos();
                    let m = ((sweep.abs() / step.max(1e-6)).ceil() as usize).clamp(1, 10_000);
                    for j in 0..m {
                        let s = self.cum[k] + (self.cum[k + 1] - self.cum[k]) * j as f64 / m as f64;
                        points.push(self.at(s).0);
                    }
                }
            }
        }
        if !self.closed {
            points.push(self.at(self.length()).0);
        }
        points.dedup_by(|a, b| (*a - *b).norm() < 1e-9);
        Contour {
            points,
            closed: self.closed,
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
}
