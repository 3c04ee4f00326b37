//! Travel moves of the searched base path: away from the walls, across the free floor by a
//! grid search, and in to the next pass, smoothed into one C¹ curve.
//!
//! The floor is *free* where a disc of the footprint's half diagonal plus the clearance
//! clears every wall: there the base may take any heading. The move backs out of the pass's
//! end pose into the free floor along the direction away from the nearest wall, heading held;
//! crosses it by A* on a grid (straight when the line is clear), turning its heading on the
//! way; and comes in the same way to the next pass. The polyline is averaged (its ends held)
//! and followed by a Catmull–Rom spline at even spacing, so the timeline's quintic clock gives
//! bounded accelerations.

use std::collections::BinaryHeap;
use std::sync::Arc;

use nalgebra::{Point2, Vector2};

use super::field::Walls;
use crate::geometry::profile::{catmull_rom, quintic};
use crate::kinematics::BasePose;
use crate::pipeline::base_path::BaseTravel;

/// Grid step of the search over the free floor, m.
const GRID: f64 = 0.05;

/// Extra room of the free floor beyond the disc, m.
const SLACK: f64 = 0.05;

/// Spacing of the smoothed travel curve, m.
const SPACING: f64 = 0.01;

/// Half-width of the moving average that smooths the travel polyline, in samples (±15 cm).
const AVERAGE: usize = 15;

/// Longest a move backs out of a pass's end, m.
const MAX_RETREAT: f64 = 2.5;

/// The free floor: which grid cells a disc of `radius` leaves clear of every wall.
#[derive(Clone, Debug)]
pub(in crate::pipeline::base_path) struct Floor {
    walls: Arc<Walls>,
    radius: f64,
    /// Footprint clearance the backing out keeps, m.
    need: f64,
    origin: Point2<f64>,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
}

impl Floor {
    /// The free floor around `walls`, reaching `span` beyond the points `around`.
    pub(in crate::pipeline::base_path) fn new(
        walls: Arc<Walls>,
        need: f64,
        around: &[Point2<f64>],
        span: f64,
    ) -> Floor {
        let radius = walls.half_diagonal() + need + SLACK;
        let (mut lo, mut hi) = (around[0], around[0]);
        for p in around {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let origin = lo - Vector2::new(span, span);
        let nx = ((hi.x - lo.x + 2.0 * span) / GRID).ceil() as usize + 1;
        let ny = ((hi.y - lo.y + 2.0 * span) / GRID).ceil() as usize + 1;
        let mut free = vec![false; nx * ny];
        for y in 0..ny {
            for x in 0..nx {
                let p = origin + Vector2::new(x as f64 * GRID, y as f64 * GRID);
                // A cell is free if a disc of radius + half a cell diagonal at its centre is.
                free[y * nx + x] = walls.point_distance(&p, radius + GRID) >= radius + 0.71 * GRID;
            }
        }
        Floor {
            walls,
            radius,
            need,
            origin,
            nx,
            ny,
            free,
        }
    }

    fn cell(&self, p: &Point2<f64>) -> Option<(usize, usize)> {
        let f = (p - self.origin) / GRID;
        let (x, y) = (f.x.round(), f.y.round());
        (x >= 0.0 && y >= 0.0 && (x as usize) < self.nx && (y as usize) < self.ny)
            .then_some((x as usize, y as usize))
    }

    fn centre(&self, c: (usize, usize)) -> Point2<f64> {
        self.origin + Vector2::new(c.0 as f64 * GRID, c.1 as f64 * GRID)
    }

    fn is_free(&self, p: &Point2<f64>) -> bool {
        self.walls.point_distance(p, self.radius + 0.01) >= self.radius
    }

    /// Whether the segment `ab` keeps the disc clear all along.
    fn line_free(&self, a: &Point2<f64>, b: &Point2<f64>) -> bool {
        let n = ((b - a).norm() / (0.5 * GRID)).ceil().max(1.0) as usize;
        (0..=n).all(|k| self.is_free(&(a + (b - a) * (k as f64 / n as f64))))
    }

    /// The way out of pose `p` into the free floor: points from `p` on, heading held.
    fn back_out(&self, p: &BasePose) -> Vec<Point2<f64>> {
        let start = Point2::new(p.x, p.y);
        let mut out = vec![start];
        if self.is_free(&start) {
            return out;
        }
        // Away from the nearest wall, by the distance's gradient.
        let h = 0.01;
        let d = |q: Point2<f64>| self.walls.point_distance(&q, 3.0);
        let g = Vector2::new(
            d(start + Vector2::new(h, 0.0)) - d(start - Vector2::new(h, 0.0)),
            d(start + Vector2::new(0.0, h)) - d(start - Vector2::new(0.0, h)),
        );
        let dir = if g.norm() > 0.0 {
            g.normalize()
        } else {
            Vector2::x()
        };
        let mut t = 0.0;
        while t < MAX_RETREAT {
            t += 0.02;
            let q = start + dir * t;
            let pose = BasePose {
                x: q.x,
                y: q.y,
                theta: p.theta,
            };
            if self.walls.footprint_distance(&pose, self.need, self.need) < self.need {
                break;
            }
            if self.is_free(&q) {
                out.push(q);
                return out;
            }
        }
        out.push(start + dir * t);
        out
    }

    /// A* over the free cells from `a` to `b` (both free), with the path shortened where the
    /// line between its points is free.
    fn cross(&self, a: &Point2<f64>, b: &Point2<f64>) -> Vec<Point2<f64>> {
        if self.line_free(a, b) {
            return vec![*a, *b];
        }
        let (Some(ca), Some(cb)) = (self.cell(a), self.cell(b)) else {
            return vec![*a, *b];
        };
        let idx = |c: (usize, usize)| c.1 * self.nx + c.0;
        let h = |c: (usize, usize)| (self.centre(c) - self.centre(cb)).norm();
        let mut g = vec![f64::INFINITY; self.nx * self.ny];
        let mut parent = vec![usize::MAX; self.nx * self.ny];
        let mut open = BinaryHeap::new();
        g[idx(ca)] = 0.0;
        open.push(Node(-h(ca), idx(ca)));
        let mut found = false;
        while let Some(Node(_, i)) = open.pop() {
            if i == idx(cb) {
                found = true;
                break;
            }
            let c = (i % self.nx, i / self.nx);
            for (dx, dy) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (x, y) = (c.0 as isize + dx, c.1 as isize + dy);
                if x < 0 || y < 0 || x as usize >= self.nx || y as usize >= self.ny {
                    continue;
                }
                let nc = (x as usize, y as usize);
                let j = idx(nc);
                if !self.free[j] && j != idx(cb) {
                    continue;
                }
                let step = GRID * ((dx * dx + dy * dy) as f64).sqrt();
                if g[i] + step < g[j] {
                    g[j] = g[i] + step;
                    parent[j] = i;
                    open.push(Node(-(g[j] + h(nc)), j));
                }
            }
        }
        if !found {
            return vec![*a, *b];
        }
        let mut cells = vec![idx(cb)];
        while let Some(&last) = cells.last() {
            if parent[last] == usize::MAX {
                break;
            }
            cells.push(parent[last]);
        }
        cells.reverse();
        let mut pts: Vec<Point2<f64>> = cells
            .iter()
            .map(|&i| self.centre((i % self.nx, i / self.nx)))
            .collect();
        pts[0] = *a;
        *pts.last_mut().unwrap() = *b;
        // String pulling: from each kept point, the furthest one in sight.
        let mut out = vec![pts[0]];
        let mut i = 0;
        while i + 1 < pts.len() {
            let mut j = pts.len() - 1;
            while j > i + 1 && !self.line_free(&pts[i], &pts[j]) {
                j -= 1;
            }
            out.push(pts[j]);
            i = j;
        }
        out
    }

    /// The travel move from `a` to `b`.
    pub(in crate::pipeline::base_path) fn travel(&self, a: &BasePose, b: &BasePose) -> FloorTravel {
        let out = self.back_out(a);
        let mut back = self.back_out(b);
        back.reverse();
        let mid = self.cross(out.last().unwrap(), &back[0]);
        let mut poly: Vec<Point2<f64>> = out.clone();
        poly.extend(mid.iter().skip(1).take(mid.len().saturating_sub(2)));
        poly.extend(back.iter().copied());
        poly.dedup_by(|p, q| (*p - *q).norm() < 1e-9);
        if poly.len() < 2 {
            poly.push(poly[0]);
        }
        let dense = resample(&poly, SPACING);
        let points = average(&dense, AVERAGE);
        // Where the backing out ends and the coming in starts, as fractions of the way.
        let len_of =
            |seg: &[Point2<f64>]| seg.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>();
        let poly_len = len_of(&poly).max(1e-12);
        let (f1, f2) = (len_of(&out) / poly_len, 1.0 - len_of(&back) / poly_len);
        let tau = std::f64::consts::TAU;
        let turns = ((a.theta - b.theta) / tau).round();
        FloorTravel {
            points,
            theta: (a.theta, b.theta + turns * tau),
            turn_span: if f2 - f1 > 0.05 { (f1, f2) } else { (0.0, 1.0) },
            turns: turns as i64,
        }
    }
}

/// An entry of the A* queue: larger first, so the priority is the negated estimate.
#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
    }
}

/// `poly` resampled at about `spacing`, its ends kept.
fn resample(poly: &[Point2<f64>], spacing: f64) -> Vec<Point2<f64>> {
    let cum = crate::geometry::polyline::cumulative(poly);
    let total = *cum.last().unwrap();
    let n = ((total / spacing).ceil() as usize).max(4);
    let mut seg = 0;
    (0..=n)
        .map(|k| {
            let s = total * k as f64 / n as f64;
            while seg + 2 < poly.len() && cum[seg + 1] < s {
                seg += 1;
            }
            let len = cum[seg + 1] - cum[seg];
            let f = if len > 0.0 {
                ((s - cum[seg]) / len).clamp(0.0, 1.0)
            } else {
                0.0
            };
            poly[seg] + (poly[seg + 1] - poly[seg]) * f
        })
        .collect()
}

/// Moving average of half-width `k`, three times, the sequence continued beyond its ends by
/// point reflection (so the ends stay where they are).
fn average(pts: &[Point2<f64>], k: usize) -> Vec<Point2<f64>> {
    let n = pts.len() as isize;
    let mut cur = pts.to_vec();
    for _ in 0..3 {
        let at = |w: &[Point2<f64>], i: isize| -> Vector2<f64> {
            if i < 0 {
                2.0 * w[0].coords - w[(-i).min(n - 1) as usize].coords
            } else if i >= n {
                2.0 * w[(n - 1) as usize].coords - w[(2 * (n - 1) - i).max(0) as usize].coords
            } else {
                w[i as usize].coords
            }
        };
        let kk = k.min((n as usize - 1) / 2) as isize;
        cur = (0..n)
            .map(|i| {
                let sum = (-kk..=kk).fold(Vector2::zeros(), |acc, j| acc + at(&cur, i + j));
                Point2::from(sum / (2 * kk + 1) as f64)
            })
            .collect();
    }
    cur
}

/// A travel move over the free floor (see the module doc).
#[derive(Clone, Debug)]
pub(in crate::pipeline::base_path) struct FloorTravel {
    points: Vec<Point2<f64>>,
    /// Heading at both ends (the end's with the turns added).
    theta: (f64, f64),
    /// The fractions of the way between which the heading turns.
    turn_span: (f64, f64),
    turns: i64,
}

impl BaseTravel for FloorTravel {
    fn pose(&self, f: f64) -> BasePose {
        let n = self.points.len() as isize;
        let u = f.clamp(0.0, 1.0) * (n - 1) as f64;
        let k = (u.floor() as isize).min(n - 2);
        let t = u - k as f64;
        let at = |i: isize| self.points[i.clamp(0, n - 1) as usize];
        let (p0, p1, p2, p3) = (at(k - 1), at(k), at(k + 1), at(k + 2));
        let c = |a, b, c, d| catmull_rom(a, b, c, d, t);
        let (f1, f2) = self.turn_span;
        let g = quintic(((f - f1) / (f2 - f1)).clamp(0.0, 1.0));
        BasePose {
            x: c(p0.x, p1.x, p2.x, p3.x),
            y: c(p0.y, p1.y, p2.y, p3.y),
            theta: self.theta.0 + (self.theta.1 - self.theta.0) * g,
        }
    }

    fn turns(&self) -> i64 {
        self.turns
    }
}
