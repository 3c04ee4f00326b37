//! Polyline simplification with a proven bound on the Hausdorff distance to the input.
//!
//! # The algorithm and its bound
//!
//! Douglas–Peucker, with the distance of a point to a *segment* (not to its line): a run of
//! points `p_i … p_j` is replaced by the chord `p_i p_j` when every point of the run is within
//! the tolerance `ε` of that segment; otherwise the run is split at its farthest point and
//! each half is treated the same way. The end points of every chord are input points.
//!
//! The result is within `ε` of the input and the input within `ε` of the result (Hausdorff
//! distance ≤ `ε`), span by span:
//!
//! - *input → result*: the distance to a segment is a convex function of the point, so along
//!   each input segment it is largest at an end, and the ends are input points, each within
//!   `ε` of its span's chord;
//! - *result → input*: a chord point `q = p_i + t·(p_j − p_i)` with `t ∈ [0, 1]`. Along the
//!   run, the parameter of the projection of the input path onto the chord's line goes
//!   continuously from 0 (at `p_i`) to 1 (at `p_j`), so some input point `x` projects at `t`
//!   exactly: then `|x − q|` is the distance of `x` to the line, which (its projection lying on
//!   the segment) is its distance to the segment, at most `ε`.
//!
//! A drawing's contour is then settled on its corners ([`simplify_contour`]): each kept point
//! moves to the input point between its kept neighbours farthest from their chord, where both
//! new chords stay within `ε`; the argument above holds for each new span.
//!
//! The largest distance of a removed point to its chord is therefore the Hausdorff distance
//! itself (the first part says it is reached at input points), and [`Simplified::deviation`]
//! reports it. Collinear and repeated points are at distance 0 and always go.
//!
//! The cost is O(n log n) for the curves drawings and slicers produce (each split halves the
//! run) and O(n²) at worst; the work is iterative, so no input overflows the stack.

use nalgebra::Point2;

/// A simplified polyline and how far it is from its input.
#[derive(Clone, Debug, PartialEq)]
pub struct Simplified {
    /// The kept points, in input order.
    pub points: Vec<Point2<f64>>,
    /// The Hausdorff distance between the input and the result, m (≤ the tolerance).
    pub deviation: f64,
}

/// Where the kept points of a corner sampled densely stand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Corners {
    /// Where splitting and pruning leave them: enough for a polyline whose sampling is ours
    /// (the base ring's buffer), the same for every input.
    AsSplit,
    /// On the corners themselves: for a drawing's or a slicer's contours, so that the
    /// simplified contour, and the corner blends that follow it, do not move with the
    /// input's sampling (see `relocate`).
    Sought,
}

/// Distance from `p` to the segment `a–b`.
pub fn segment_distance(p: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    super::polyline::segment_projection(p, a, b).1
}

/// Simplifies a drawn or sliced contour within `tolerance` as [`simplify_open`] or
/// [`simplify_closed`] do, then moves each kept point onto the corner it stands for, so that
/// the result does not depend on how densely the input was sampled.
pub fn simplify_contour(points: &[Point2<f64>], closed: bool, tolerance: f64) -> Simplified {
    if closed {
        closed_run(points, tolerance, Corners::Sought)
    } else {
        open_run(points, tolerance, Corners::Sought)
    }
}

/// Simplifies the open polyline `points` within `tolerance`, keeping both ends.
pub fn simplify_open(points: &[Point2<f64>], tolerance: f64) -> Simplified {
    open_run(points, tolerance, Corners::AsSplit)
}

/// Simplifies the closed polyline `points` (the closing edge from the last point back to the
/// first is implied) within `tolerance`. The first point is kept, so is the point farthest
/// from it: the two halves between them are simplified as open polylines. A loop whose
/// simplification would have fewer than 3 points (a sliver narrower than twice the
/// tolerance) is returned unchanged.
pub fn simplify_closed(points: &[Point2<f64>], tolerance: f64) -> Simplified {
    closed_run(points, tolerance, Corners::AsSplit)
}

fn open_run(points: &[Point2<f64>], tolerance: f64, corners: Corners) -> Simplified {
    let n = points.len();
    if n <= 2 {
        return Simplified {
            points: points.to_vec(),
            deviation: 0.0,
        };
    }
    let mut keep = vec![false; n];
    let deviation = mark(points, 0, n - 1, tolerance, corners, &mut keep);
    Simplified {
        points: points
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect(),
        deviation,
    }
}

fn closed_run(points: &[Point2<f64>], tolerance: f64, corners: Corners) -> Simplified {
    let n = points.len();
    let unchanged = || Simplified {
        points: points.to_vec(),
        deviation: 0.0,
    };
    if n <= 3 {
        return unchanged();
    }
    let far = (1..n)
        .max_by(|&i, &j| {
            let (di, dj) = (
                (points[i] - points[0]).norm_squared(),
                (points[j] - points[0]).norm_squared(),
            );
            di.total_cmp(&dj).then(j.cmp(&i))
        })
        .unwrap_or(1);
    // The loop as an open run from the first point back to itself.
    let mut ring = points.to_vec();
    ring.push(points[0]);
    let mut keep = vec![false; n + 1];
    let a = mark(&ring, 0, far, tolerance, corners, &mut keep);
    let b = mark(&ring, far, n, tolerance, corners, &mut keep);
    let kept: Vec<Point2<f64>> = ring[..n]
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    if kept.len() < 3 {
        return unchanged();
    }
    Simplified {
        points: kept,
        deviation: a.max(b),
    }
}

/// Marks the points Douglas–Peucker keeps on `points[first..=last]` (both ends included);
/// returns the largest distance of a dropped point to its chord.
fn mark(
    points: &[Point2<f64>],
    first: usize,
    last: usize,
    tolerance: f64,
    corners: Corners,
    keep: &mut [bool],
) -> f64 {
    keep[first] = true;
    keep[last] = true;
    let mut stack = vec![(first, last)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (worst, at) = farthest(points, i, j);
        if worst > tolerance {
            keep[at] = true;
            stack.push((at, j));
            stack.push((i, at));
        }
    }
    prune(points, first, last, tolerance, keep);
    if corners == Corners::Sought {
        // A point moved onto its corner can let a neighbour go, and a point dropped changes
        // its neighbours' chords: both until nothing moves. Settled, every kept point is
        // the farthest from its neighbours' chord and beyond the tolerance from it, so
        // simplifying the result again keeps it as it is. Two or three rounds settle the
        // cases met; the cap keeps the cost linear whatever the input, and a result it cuts
        // short is still within the tolerance, only perhaps not settled.
        for _ in 0..8 {
            if !relocate(points, first, last, tolerance, keep) {
                break;
            }
            prune(points, first, last, tolerance, keep);
        }
    }
    // The bound, span by span, of what was finally kept.
    let kept: Vec<usize> = (first..=last).filter(|&k| keep[k]).collect();
    kept.windows(2)
        .map(|w| farthest(points, w[0], w[1]).0)
        .fold(0.0, f64::max)
}

/// The point of `points[i + 1..j]` farthest from the segment `points[i]–points[j]` (the
/// first of ties), and its distance; `(-1, i + 1)` when there is none.
fn farthest(points: &[Point2<f64>], i: usize, j: usize) -> (f64, usize) {
    let (a, b) = (points[i], points[j]);
    let (mut worst, mut at) = (-1.0, i + 1);
    for (k, p) in points.iter().enumerate().take(j).skip(i + 1) {
        let d = segment_distance(p, &a, &b);
        if d > worst {
            (worst, at) = (d, k);
        }
    }
    (worst, at)
}

/// Drops the kept points of `points[first..=last]` (not its ends) whose two chords can be one
/// within `tolerance` of every input point between their neighbours: Douglas–Peucker splits
/// a run at its farthest point, and where points tie within rounding (an edge parallel to the
/// chord, cut into collinear points) that can be a point inside an edge, which would stay as
/// a vertex of no turn.
fn prune(points: &[Point2<f64>], first: usize, last: usize, tolerance: f64, keep: &mut [bool]) {
    let mut prev = first;
    let mut k = first + 1;
    while k < last {
        if !keep[k] {
            k += 1;
            continue;
        }
        let next = (k + 1..=last).find(|&j| keep[j]).unwrap_or(last);
        let (worst, _) = farthest(points, prev, next);
        if worst <= tolerance {
            keep[k] = false;
        } else {
            prev = k;
        }
        k = next;
    }
}

/// Moves each kept point of `points[first..=last]` (not its ends) to the input point between
/// its kept neighbours farthest from their chord, where both new chords stay within
/// `tolerance`; whether any moved. Splitting and pruning decide among points whose distances
/// tie within the input's rounding (a corner of a few degrees cut into points a few tens of
/// micrometres apart), and can keep a point up to a tolerance's worth of turn beside the
/// corner instead of it; the corner blend downstream then sees a corner that moves with the
/// sampling. The farthest point from the neighbours' chord is the corner itself, whatever the
/// sampling.
fn relocate(
    points: &[Point2<f64>],
    first: usize,
    last: usize,
    tolerance: f64,
    keep: &mut [bool],
) -> bool {
    let kept: Vec<usize> = (first..=last).filter(|&k| keep[k]).collect();
    let mut moved = false;
    let mut prev = first;
    for w in kept.windows(3) {
        let (k, next) = (w[1], w[2]);
        let (_, at) = farthest(points, prev, next);
        if at != k
            && farthest(points, prev, at).0 <= tolerance
            && farthest(points, at, next).0 <= tolerance
        {
            keep[k] = false;
            keep[at] = true;
            moved = true;
            prev = at;
        } else {
            prev = k;
        }
    }
    moved
}

/// Whether the polylines `a` and `b` (closed: the closing edge implied) trace the same path
/// within `tolerance`: every vertex and edge midpoint of each is within it of the other.
/// Sampling vertices and midpoints bounds the true Hausdorff distance to within a quarter of
/// the longest edge; the paths compared here (a wall repeated on the next layer, another seam)
/// cross each other at most at that scale. Each point's nearest edge is looked for next to
/// the previous point's first, so paths that run alike cost O(n).
pub fn same_within(
    a: &[Point2<f64>],
    a_closed: bool,
    b: &[Point2<f64>],
    b_closed: bool,
    tolerance: f64,
) -> bool {
    lies_along(a, a_closed, b, b_closed, tolerance)
        && lies_along(b, b_closed, a, a_closed, tolerance)
}

/// The edges of a polyline, the closing one included when `closed`.
fn edge_list(p: &[Point2<f64>], closed: bool) -> Vec<(Point2<f64>, Point2<f64>)> {
    let n = p.len();
    let count = match (closed, n) {
        (_, 0) => 0,
        (_, 1) => return vec![(p[0], p[0])],
        (true, _) => n,
        (false, _) => n - 1,
    };
    (0..count).map(|i| (p[i], p[(i + 1) % n])).collect()
}

/// Whether every vertex and edge midpoint of `from` is within `tolerance` of `to`.
pub fn lies_along(
    from: &[Point2<f64>],
    from_closed: bool,
    to: &[Point2<f64>],
    to_closed: bool,
    tolerance: f64,
) -> bool {
    let targets = edge_list(to, to_closed);
    if targets.is_empty() || from.is_empty() {
        return false;
    }
    let m = targets.len();
    let mut hint = 0;
    let mut near = |x: &Point2<f64>| {
        // The neighbourhood of the last match first, then every edge.
        for k in 0..m.min(8) {
            let j = (hint + 2 * m + k - 2) % m;
            if segment_distance(x, &targets[j].0, &targets[j].1) <= tolerance {
                hint = j;
                return true;
            }
        }
        match targets
            .iter()
            .position(|(u, v)| segment_distance(x, u, v) <= tolerance)
        {
            Some(j) => {
                hint = j;
                true
            }
            None => false,
        }
    };
    edge_list(from, from_closed)
        .iter()
        .all(|(u, v)| near(u) && near(&nalgebra::center(u, v)))
        && near(&from[from.len() - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    /// Hausdorff distance between two polylines, both ways, by dense sampling of each
    /// (an independent measure: it does not use the algorithm's own distances).
    fn hausdorff(a: &[Point2<f64>], b: &[Point2<f64>]) -> f64 {
        let dense = |pts: &[Point2<f64>]| -> Vec<Point2<f64>> {
            let mut out = Vec::new();
            for w in pts.windows(2) {
                for k in 0..20 {
                    out.push(w[0] + (w[1] - w[0]) * (k as f64 / 20.0));
                }
            }
            out.extend(pts.last());
            out
        };
        let one_way = |from: &[Point2<f64>], to: &[Point2<f64>]| {
            dense(from)
                .iter()
                .map(|q| {
                    to.windows(2)
                        .map(|w| segment_distance(q, &w[0], &w[1]))
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        };
        one_way(a, b).max(one_way(b, a))
    }

    #[test]
    fn collinear_and_repeated_points_go() {
        let line: Vec<_> = (0..=100).map(|k| p(k as f64 * 0.01, 0.0)).collect();
        let mut with_repeats = line.clone();
        with_repeats.insert(50, line[50]);
        let s = simplify_contour(&with_repeats, false, 1e-9);
        assert_eq!(s.points, vec![p(0.0, 0.0), p(1.0, 0.0)]);
        assert_eq!(s.deviation, 0.0);
    }

    #[test]
    fn a_polygon_cut_into_points_rounded_to_a_micrometre_gives_back_its_vertices() {
        // A 100-gon inscribed in an ellipse, every edge cut in 10 to 1,000, written to 1 µm:
        // points inside an edge tie with its ends as the farthest from a chord parallel to
        // the edge, and at 1,000 a cut (31–63 µm long) turns the 3.6° corners by less than
        // the tolerance, so a point beside a corner can stand for it.
        let vertex = |k: usize| {
            let t = std::f64::consts::TAU * k as f64 / 100.0;
            p(1.1 + t.cos(), 0.6 + 0.5 * t.sin())
        };
        let round = |q: Point2<f64>| p((q.x * 1e6).round() / 1e6, (q.y * 1e6).round() / 1e6);
        let vertices: Vec<_> = (0..100).map(|k| round(vertex(k))).collect();
        for per_edge in [10, 100, 1_000] {
            let mut cut = Vec::new();
            for k in 0..100 {
                let (a, b) = (vertex(k), vertex(k + 1));
                for j in 0..per_edge {
                    cut.push(round(a + (b - a) * (j as f64 / per_edge as f64)));
                }
            }
            let s = simplify_contour(&cut, true, 2e-5);
            assert_eq!(s.points, vertices, "{per_edge} points an edge");
            assert!(s.deviation <= 2e-6, "{per_edge}: {}", s.deviation);
        }
    }

    #[test]
    fn a_noisy_wiggly_line_stays_within_the_tolerance_both_ways() {
        let mut u = crate::sweep(0x5eed_1234_abcd_0001);
        let pts: Vec<_> = (0..4000)
            .map(|k| {
                let x = k as f64 * 1e-3;
                p(x, 0.05 * (7.0 * x).sin() + 2e-5 * (u() - 0.5))
            })
            .collect();
        for tol in [1e-6, 2e-5, 5e-5, 1e-3] {
            let s = simplify_contour(&pts, false, tol);
            assert!(s.points.len() < pts.len());
            assert_eq!(s.points.first(), pts.first());
            assert_eq!(s.points.last(), pts.last());
            assert!(s.deviation <= tol);
            let h = hausdorff(&pts, &s.points);
            assert!(h <= tol * (1.0 + 1e-9), "tol {tol}: {h}");
            // The reported deviation is the Hausdorff distance (sampling only underestimates).
            assert!(
                h <= s.deviation + 1e-12 && s.deviation - h < 0.05 * tol,
                "{h} {}",
                s.deviation
            );
        }
    }

    #[test]
    fn a_path_that_turns_back_keeps_its_turning_point() {
        // Out and back along the same line: distance to the infinite line is 0 everywhere,
        // to the segment it is not, so the far end stays.
        let pts = vec![p(0.0, 0.0), p(1.0, 0.0), p(2.0, 0.0), p(0.5, 0.0)];
        let s = simplify_contour(&pts, false, 1e-3);
        assert_eq!(s.points, vec![p(0.0, 0.0), p(2.0, 0.0), p(0.5, 0.0)]);
    }

    #[test]
    fn a_dense_circle_keeps_its_first_point_and_its_bound() {
        let n = 10_000;
        let pts: Vec<_> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64 + 0.3;
                p(0.3 * a.cos(), 0.3 * a.sin())
            })
            .collect();
        let tol = 2e-5;
        let s = simplify_contour(&pts, true, tol);
        assert_eq!(s.points[0], pts[0]);
        // Chords of sagitta ≤ tol: at least π / sqrt(2·tol/r) = 272 of them; halving the
        // half circles gives chords of π/256, the largest power-of-two part that fits.
        assert_eq!(s.points.len(), 512);
        let close = |v: &[Point2<f64>]| {
            let mut v = v.to_vec();
            v.push(v[0]);
            v
        };
        let h = hausdorff(&close(&pts), &close(&s.points));
        assert!(h <= tol * (1.0 + 1e-9), "{h}");
    }

    #[test]
    fn a_sliver_loop_is_left_alone() {
        let pts = vec![p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1e-6), p(0.0, 1e-6)];
        assert_eq!(simplify_contour(&pts, true, 1e-3).points, pts);
    }

    #[test]
    fn the_same_loop_from_another_seam_is_the_same_within_the_tolerance() {
        let circle = |n: usize, phase: f64, r: f64| -> Vec<Point2<f64>> {
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64 + phase;
                    p(r * a.cos(), r * a.sin())
                })
                .collect()
        };
        let a = circle(400, 0.0, 0.3);
        // Another seam and sampling: the chords' sagitta is 0.3·(2π/400)²/8 = 9 µm.
        let b = circle(390, 1.0, 0.3);
        assert!(same_within(&a, true, &b, true, 2e-5));
        // 30 µm larger: not the same within 20 µm, the same within 50 µm.
        let c = circle(400, 0.5, 0.30003);
        assert!(!same_within(&a, true, &c, true, 2e-5));
        assert!(same_within(&a, true, &c, true, 5e-5));
        // Half the loop is covered by the loop but does not cover it.
        assert!(!same_within(&a[..200], false, &a, true, 2e-5));
    }
}
