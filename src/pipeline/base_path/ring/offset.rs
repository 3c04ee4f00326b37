//! The ring's polygon: `∂ erode(dilate(S, offset + r), r)`, `S` the union of every contour
//! (closed contours filled), built as unions of convex pieces.
//!
//! # Why not a polygon buffer
//!
//! `geo`'s `Buffer` (i_overlay's outline and stroke) offsets every segment by the distance and
//! keeps the region the offset curve winds around positively. That is the Minkowski sum only
//! when the offset segments of neighbouring edges meet cleanly. On densely sampled input the
//! edges are a fraction of a millimetre long while the offset is about a metre, and their
//! directions carry the rounding of the file's decimals (a 0.06 mm edge written to 1 µm turns
//! by up to 0.02 rad): offset by a metre, neighbouring edges land up to 20 mm apart and cross
//! each other thousands of times. The winding count of that tangle leaves specks outside the
//! shape and holes inside it (the ring "is not one loop (406 pieces)"), the crossings make it
//! slow (minutes for a 100,000-point ellipse), and when an extracted hole has lost its outer
//! contour the hole binding indexes past its end (the panic in `bind/solver.rs`).
//!
//! # What is done instead
//!
//! The dilation of a polyline by `R` is the union of a rectangle of half-width `R` around each
//! segment, a disk of radius `R` at each vertex, and, for a closed contour, its interior.
//! Every point within `R` of the polyline is in one of them (its nearest point is inside a
//! segment, in whose rectangle it lies, or a vertex, in whose disk it lies), and every point
//! of them is within `R`. At a vertex the neighbouring rectangles already cover the disk but
//! for the wedge between their normals on the outer side of the turn, so only that wedge is
//! added (a half disk at the ends of an open polyline). The arcs are inscribed polygons whose
//! vertices sit at fixed directions (multiples of [`JOIN_ANGLE`]), so the arcs of nearby
//! vertices are parallel and do not cross. The pieces are convex and counter-clockwise, so the
//! region where their winding count is positive is exactly their union, whatever their
//! overlaps: `geo`'s boolean union (i_overlay's exact integer overlay) computes it. The erosion
//! by `r` is the polygon minus the dilation of its boundary by `r`, by the same pieces.
//!
//! Before that, each contour is simplified within [`INPUT_TOLERANCE`] and a contour that lies
//! within it of one already kept (the same wall on another layer, with another seam) is left
//! out: either moves the ring by at most the tolerance, so the work stays that of the distinct
//! walls, not of their sampling or their repetition.
//!
//! A failure inside the geometry crate (a panic) is caught and returned as
//! [`BasePathError::Geometry`]: the construction above is meant never to reach one.

use std::f64::consts::{PI, TAU};

use geo::algorithm::bool_ops::FillRule;
use geo::{Area, BooleanOps, LineString, MultiPolygon, Polygon};
use nalgebra::{Point2, Vector2};

use super::BasePathParams;
use super::union::{ONE_OVERLAY, tree_union, union_in_tree};
use crate::geometry::convert;
use crate::geometry::simplify::{segment_distance, simplify_closed, simplify_open};
use crate::memo::{Memo, contour_bits};
use crate::pipeline::base_path::BasePathError;
use crate::types::Contour;

/// Angle between the vertices of the pieces' arcs, rad: an arc of radius 1 m is then within
/// 12.5 µm of its circle (R·θ²/8).
const JOIN_ANGLE: f64 = 0.01;

/// Tolerance of the simplification of the ring's input, m: 0.25 mm. The ring is resampled
/// every 5 mm and smoothed over ±2 cm, which moves it by up to 0.1 mm, so detail below this
/// cannot show in it; the base's clearance is checked against the walls themselves.
const INPUT_TOLERANCE: f64 = 2.5e-4;

/// How far a one-sided stroke reaches across its polyline, m: 1 µm, so that it overlaps the
/// interior it is united with (or the polygon it is taken from) instead of meeting it along a
/// shared edge.
const OVERLAP: f64 = 1e-6;

/// Largest dent (m) into the ring that still counts as convex: 10 µm. The overlay snaps
/// vertices to a grid of nanometres, and the walls of different layers, written to a
/// micrometre, cross at angles of a micro-radian, which dents their union by a fraction of a
/// micrometre; a fillet changes a ring by no more than its dents, here far below the 0.1 mm
/// by which the smoothing moves it.
const STRAIGHT: f64 = 1e-5;

/// The ring `∂ erode(dilate(S, offset + r), r)` as a closed list of points (no repeat),
/// counter-clockwise, `S` the union of every contour (closed contours filled).
pub(super) fn ring_around(
    contours: &[Contour],
    params: BasePathParams,
) -> Result<Vec<Point2<f64>>, BasePathError> {
    let guarded = std::panic::catch_unwind(|| ring_unguarded(contours, params));
    guarded.unwrap_or_else(|panic| {
        Err(BasePathError::Geometry {
            offset: params.offset,
            cause: crate::error::panic_cause(panic.as_ref()),
        })
    })
}

fn ring_unguarded(
    contours: &[Contour],
    params: BasePathParams,
) -> Result<Vec<Point2<f64>>, BasePathError> {
    let walls = distinct_walls(contours);
    let dilate = |r: f64| {
        if walls.len() > 1 {
            // Each wall's dilation first, then their outlines: walls a metre or less apart,
            // dilated by the base's offset, overlap everywhere, and one overlay of all their
            // pieces crosses every wall's arcs with every other's (nine 5 cm squares 10 cm
            // apart: 0.1-0.7 s a ring, against 5-10 ms so).
            let outlines = walls.iter().flat_map(|c| {
                let mut pieces = Vec::new();
                dilation_pieces(c, r, &mut pieces);
                union_in_tree(pieces).0
            });
            return tree_union(outlines.collect());
        }
        let mut pieces = Vec::new();
        for c in &walls {
            dilation_pieces(c, r, &mut pieces);
        }
        union_in_tree(pieces)
    };
    // The plain offset (no fillet) is the ring of fillet 0, and every other fillet's first
    // test: the closing of a convex set is itself, so when it is convex no fillet changes
    // it, and the erosion (most of the work) is not needed.
    let plain = plain_offset(contours, params.offset, || {
        one_polygon(dilate(params.offset), params.offset).map(|p| ccw(exterior(&p)))
    });
    if params.fillet == 0.0 {
        return plain;
    }
    if let Some(pts) = plain.ok().filter(|pts| is_convex(pts)) {
        return Ok(pts);
    }
    let dilated = dilate(params.offset + params.fillet);
    let shape = {
        let outer = one_polygon(dilated, params.offset)?;
        // Simplifying the boundary moves the erosion by at most the tolerance.
        let boundary = Contour {
            points: ccw(simplify_closed(&exterior(&outer), INPUT_TOLERANCE).points),
            closed: true,
        };
        let mut stroke = Vec::new();
        // Inside a simple polygon the points within `fillet` of its boundary are those on
        // the inner side of an edge or in the inner wedge of a concave vertex.
        stroke_pieces(&boundary, params.fillet, Sides::Left, &mut stroke);
        let outer = polygon(&boundary.points);
        // Non-zero: a point is in the stroke if any of its pieces holds it, so many pieces'
        // union may be taken first, quicker than one overlay of every overlapping piece.
        let stroke = if stroke.len() <= ONE_OVERLAY {
            MultiPolygon::new(stroke)
        } else {
            union_in_tree(stroke)
        };
        outer.difference_with_fill_rule(&stroke, FillRule::NonZero)
    };
    let shape = one_polygon(shape, params.offset)?;
    Ok(ccw(exterior(&shape)))
}

/// The plain offset of `contours` at `offset` (`compute`'s), kept per thread for the same
/// walls: every fillet tried at an offset starts from it, and the ring strategy's first test
/// ([`super::search`]) is it. The same computation each time, so the same bits.
fn plain_offset(
    contours: &[Contour],
    offset: f64,
    compute: impl FnOnce() -> Result<Vec<Point2<f64>>, BasePathError>,
) -> Result<Vec<Point2<f64>>, BasePathError> {
    thread_local! {
        /// Up to 250,000 points, as the rings' memo.
        static PLAIN: Memo<Vec<u64>, u64, Result<Vec<Point2<f64>>, BasePathError>> =
            const { Memo::new(250_000) };
    }
    let walls = contour_bits(contours);
    let weight = |r: &Result<Vec<Point2<f64>>, BasePathError>| r.as_ref().map_or(1, Vec::len);
    PLAIN.with(|memo| memo.get_or(walls, offset.to_bits(), weight, compute))
}

/// `pts` turned counter-clockwise if they are not.
fn ccw(mut pts: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    pts
}

/// Which sides of a polyline a stroke covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sides {
    /// Both: a round-ended stroke.
    Both,
    /// The left side only (with the wedges of right turns, which open on the left).
    Left,
    /// The right side only (with the wedges of left turns).
    Right,
}

/// The contours simplified within [`INPUT_TOLERANCE`], without those that lie within it of
/// what is kept before them: an open one within it of the kept walls, a closed one within it
/// of one kept closed wall (a closed curve near a closed curve winds only round what that one
/// encloses, so its interior adds nothing more). Either way the dilation moves by at most the
/// tolerance.
fn distinct_walls(contours: &[Contour]) -> Vec<Contour> {
    let mut kept: Vec<Contour> = Vec::new();
    let mut kept_edges: Vec<(Point2<f64>, Point2<f64>)> = Vec::new();
    for c in contours {
        let points = if c.closed {
            simplify_closed(&c.points, INPUT_TOLERANCE).points
        } else {
            simplify_open(&c.points, INPUT_TOLERANCE).points
        };
        let c = Contour {
            points,
            closed: c.closed,
        };
        let repeat = if c.closed {
            kept.iter()
                .filter(|k| k.closed)
                .any(|k| within(&edges(k), &c, INPUT_TOLERANCE))
        } else {
            within(&kept_edges, &c, INPUT_TOLERANCE)
        };
        if !repeat {
            kept_edges.extend(edges(&c));
            kept.push(c);
        }
    }
    kept
}

/// Whether every point of `c` is within `tol` of the segments `segs`.
fn within(segs: &[(Point2<f64>, Point2<f64>)], c: &Contour, tol: f64) -> bool {
    !segs.is_empty()
        && edges(c)
            .iter()
            .all(|&(p, q)| covered_segment(segs, p, q, tol, 0))
}

/// Whether the segment `p–q` is within `tol` of `segs`. It is if both ends are within `tol`
/// of one segment (the distance to a segment is convex along a segment); else each half is
/// tried, down to halves no longer than `tol`, which are if both ends are within `tol / 2`.
fn covered_segment(
    segs: &[(Point2<f64>, Point2<f64>)],
    p: Point2<f64>,
    q: Point2<f64>,
    tol: f64,
    depth: u32,
) -> bool {
    if segs
        .iter()
        .any(|(a, b)| segment_distance(&p, a, b) <= tol && segment_distance(&q, a, b) <= tol)
    {
        return true;
    }
    if depth >= 30 || (q - p).norm() <= tol {
        let near = |x: &Point2<f64>| {
            segs.iter()
                .any(|(a, b)| segment_distance(x, a, b) <= 0.5 * tol)
        };
        return near(&p) && near(&q);
    }
    let m = nalgebra::center(&p, &q);
    covered_segment(segs, p, m, tol, depth + 1) && covered_segment(segs, m, q, tol, depth + 1)
}

/// The segments of a contour, the closing one included.
fn edges(c: &Contour) -> Vec<(Point2<f64>, Point2<f64>)> {
    let n = c.points.len();
    let count = if c.closed { n } else { n - 1 };
    (0..count)
        .map(|i| (c.points[i], c.points[(i + 1) % n]))
        .collect()
}

/// Appends the convex pieces whose union is the dilation of `c` by `r` (see the module doc).
/// A closed convex contour needs only its outer side: a point outside it is nearest to an
/// edge it lies beyond or to a vertex whose outer wedge holds it, and inside it is the
/// interior. The outer strips of a convex loop fan out and barely overlap, so the union is
/// quick; both sides of a dense curve overlap everywhere near its centre.
fn dilation_pieces(c: &Contour, r: f64, out: &mut Vec<Polygon<f64>>) {
    if c.closed && c.points.len() >= 3 {
        let interior = ccw(c.points.clone());
        out.push(polygon(&interior));
        if is_convex(&interior) {
            let oriented = Contour {
                points: interior,
                closed: true,
            };
            stroke_pieces(&oriented, r, Sides::Right, out);
            return;
        }
    }
    stroke_pieces(c, r, Sides::Both, out);
}

/// Appends the convex pieces whose union is the set of points within `r` of the polyline `c`
/// on `sides` (its interior aside): a rectangle per segment (half of it for one side) and, at
/// each vertex and end, the polygon through the rectangles' corners there and the arc between
/// them on the outer side of the turn (round the outside at an end), all on the circle of
/// radius `r` about the vertex; one side keeps only the vertices that turn away from it.
/// Neighbouring pieces share their corners as the same floating point numbers, so the
/// overlay sees them meet exactly, never across a crack.
fn stroke_pieces(c: &Contour, r: f64, sides: Sides, out: &mut Vec<Polygon<f64>>) {
    let segs: Vec<(Point2<f64>, Point2<f64>)> =
        edges(c).into_iter().filter(|(a, b)| b != a).collect();
    if segs.is_empty() {
        if let Some(&p) = c.points.first() {
            out.push(polygon(&round(p, r, &[], None)));
        }
        return;
    }
    // Each segment's corners: start left, start right, end left, end right (a one-sided
    // stroke puts the other side's just across the segment).
    let (left, right) = match sides {
        Sides::Both => (r, r),
        Sides::Left => (r, OVERLAP),
        Sides::Right => (OVERLAP, r),
    };
    let corners: Vec<[Point2<f64>; 4]> = segs
        .iter()
        .map(|&(a, b)| {
            let d = (b - a).normalize();
            let n = Vector2::new(-d.y, d.x);
            [a + n * left, a - n * right, b + n * left, b - n * right]
        })
        .collect();
    for k in &corners {
        out.push(polygon(&[k[1], k[3], k[2], k[0]]));
    }
    let m = segs.len();
    let joints = if c.closed { m } else { m - 1 };
    for i in 0..joints {
        let (s0, s1) = (segs[i], segs[(i + 1) % m]);
        let (k0, k1) = (&corners[i], &corners[(i + 1) % m]);
        let turn = (s0.1 - s0.0).perp(&(s1.1 - s1.0));
        // A left turn opens on the right, from the incoming right corner round to the
        // outgoing one; a right turn on the left; a reversal (no turn, going back) round
        // the front.
        let back = (s0.1 - s0.0).dot(&(s1.1 - s1.0)) < 0.0;
        let (arc, opens_right) = if turn > 0.0 || turn == 0.0 && back {
            (Some((k0[3], k1[1])), true)
        } else if turn < 0.0 {
            (Some((k1[0], k0[2])), false)
        } else {
            (None, true)
        };
        let wanted = match sides {
            Sides::Both => true,
            Sides::Left => arc.is_some() && !opens_right,
            Sides::Right => arc.is_some() && opens_right,
        };
        if wanted {
            // The centre is inside the hull of these points, so their order round it is the
            // hull's.
            let quad = [k0[2], k0[3], k1[0], k1[1]];
            out.push(polygon(&round(s0.1, r, &quad, arc)));
        }
    }
    if !c.closed {
        let (k0, k1) = (&corners[0], &corners[m - 1]);
        out.push(polygon(&round(
            segs[0].0,
            r,
            &k0[..2],
            Some((k0[0], k0[1])),
        )));
        out.push(polygon(&round(
            segs[m - 1].1,
            r,
            &k1[2..],
            Some((k1[3], k1[2])),
        )));
    }
}

/// The convex polygon, counter-clockwise, through `corners` (points about `centre`, at
/// distance `r` or, for a one-sided stroke, just across it) and the points of the circle
/// counter-clockwise from `arc.0` to `arc.1` at the directions that are multiples of
/// [`JOIN_ANGLE`]; no corners: the whole circle. The centre is inside their hull, so in the
/// order of their directions from it they make a convex polygon.
fn round(
    centre: Point2<f64>,
    r: f64,
    corners: &[Point2<f64>],
    arc: Option<(Point2<f64>, Point2<f64>)>,
) -> Vec<Point2<f64>> {
    let angle = |p: &Point2<f64>| (p.y - centre.y).atan2(p.x - centre.x);
    let at = |a: f64| centre + Vector2::new(a.cos(), a.sin()) * r;
    let mut pts: Vec<(f64, Point2<f64>)> = corners.iter().map(|p| (angle(p), *p)).collect();
    let (first, last) = match arc {
        _ if corners.is_empty() => (0, (TAU / JOIN_ANGLE).ceil() as i64 - 1),
        Some((p, q)) => {
            let (a0, mut a1) = (angle(&p), angle(&q));
            if a1 <= a0 {
                a1 += TAU;
            }
            (
                (a0 / JOIN_ANGLE).floor() as i64 + 1,
                (a1 / JOIN_ANGLE).ceil() as i64 - 1,
            )
        }
        None => (1, 0),
    };
    for k in first..=last {
        let a = k as f64 * JOIN_ANGLE;
        pts.push((wrap(a), at(a)));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Point2<f64>> = Vec::with_capacity(pts.len());
    for (_, p) in pts {
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// An angle in (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

/// A polygon of `pts`, closed.
fn polygon(pts: &[Point2<f64>]) -> Polygon<f64> {
    let mut coords: Vec<geo::Coord<f64>> = pts.iter().map(convert::point_to_coord).collect();
    coords.push(coords[0]);
    Polygon::new(LineString::from(coords), vec![])
}

/// The exterior of `p` as points, without the repeated first point.
fn exterior(p: &Polygon<f64>) -> Vec<Point2<f64>> {
    let mut pts: Vec<Point2<f64>> = p
        .exterior()
        .coords()
        .map(|c| convert::coord_to_point(*c))
        .collect();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    pts
}

/// Pieces of an overlay's result smaller than this are specks of its integer grid, m²
/// (100 µm²): where the strips of a boundary's neighbouring edges meet at a convex vertex,
/// the difference leaves triangles of 10⁻¹⁵ m².
const SPECK: f64 = 1e-10;

/// The one polygon of `mp`, specks aside.
fn one_polygon(mp: MultiPolygon<f64>, offset: f64) -> Result<Polygon<f64>, BasePathError> {
    let kept: Vec<Polygon<f64>> =
        mp.0.into_iter()
            .filter(|p| p.unsigned_area() >= SPECK)
            .collect();
    let pieces = kept.len();
    match <[Polygon<f64>; 1]>::try_from(kept) {
        Ok([p]) if p.unsigned_area() > 0.0 => Ok(p),
        _ => Err(BasePathError::NotOneLoop { offset, pieces }),
    }
}

/// Whether the closed counter-clockwise polygon `pts` never turns clockwise: no vertex dents
/// more than [`STRAIGHT`] into the polygon from the chord of its neighbours.
pub(super) fn is_convex(pts: &[Point2<f64>]) -> bool {
    let n = pts.len();
    (0..n).all(|i| {
        let (a, b, c) = (pts[i], pts[(i + 1) % n], pts[(i + 2) % n]);
        let (u, v) = (b - a, c - b);
        let chord = (u + v).norm();
        chord == 0.0 || u.perp(&v) >= -STRAIGHT * chord
    })
}

fn signed_area(pts: &[Point2<f64>]) -> f64 {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polyline;

    fn params(offset: f64, fillet: f64) -> BasePathParams {
        BasePathParams {
            offset,
            fillet,
            window: 0.25,
            heading_window: 0.25,
            lead: 0.0,
        }
    }

    /// Several walls are each dilated alone, then united: the same ring as one overlay of
    /// every piece, to the seams' snapping.
    #[test]
    fn several_walls_give_the_ring_of_one_overlay() {
        let square = |x: f64, y: f64| Contour {
            points: [(0.0, 0.0), (0.05, 0.0), (0.05, 0.05), (0.0, 0.05)]
                .map(|(dx, dy)| Point2::new(x + dx, y + dy))
                .to_vec(),
            closed: true,
        };
        for count in [2, 9, 12] {
            let walls: Vec<Contour> = (0..count)
                .map(|k| square(0.15 * (k % 4) as f64, 0.15 * (k / 4) as f64))
                .collect();
            same_ring_as_one_overlay(&walls);
        }
    }

    fn same_ring_as_one_overlay(walls: &[Contour]) {
        let ring = ring_unguarded(walls, params(0.6, 0.0)).unwrap();
        let mut pieces = Vec::new();
        for c in &distinct_walls(walls) {
            dilation_pieces(c, 0.6, &mut pieces);
        }
        let one = one_polygon(geo::unary_union(&pieces), 0.6).unwrap();
        let one = ccw(exterior(&one));
        let area = |pts: &[Point2<f64>]| {
            let line = LineString::from(pts.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>());
            Polygon::new(line, vec![]).unsigned_area()
        };
        let (a, b) = (area(&ring), area(&one));
        assert!((a - b).abs() < 1e-9 * b, "{a} against {b}");
        for p in &ring {
            let d = one
                .iter()
                .zip(one.iter().cycle().skip(1))
                .map(|(u, v)| segment_distance(p, u, v))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-6, "{p} is {d} m off the one overlay's ring");
        }
    }

    /// A closed polygon with `n` points on the ellipse of semi-axes `a`, `b`, each coordinate
    /// rounded to `decimals` decimals of a millimetre.
    fn ellipse(n: usize, a: f64, b: f64, decimals: i32) -> Contour {
        let q = 10f64.powi(decimals) * 1e3;
        Contour {
            points: (0..n)
                .map(|k| {
                    let t = TAU * k as f64 / n as f64;
                    Point2::new(
                        ((1.15 + a * t.cos()) * q).round() / q,
                        ((0.4 + b * t.sin()) * q).round() / q,
                    )
                })
                .collect(),
            closed: true,
        }
    }

    #[test]
    fn the_offset_of_a_convex_shape_is_one_loop_at_any_sampling() {
        for n in [100, 1_000, 10_000, 100_000] {
            let e = ellipse(n, 1.0, 0.3, 3);
            for fillet in [0.0, 0.5] {
                let ring = ring_around(std::slice::from_ref(&e), params(0.482, fillet))
                    .unwrap_or_else(|err| panic!("{n} points, fillet {fillet}: {err}"));
                assert!(is_convex(&ring), "{n} points, fillet {fillet}");
                // Every ring point is the offset away from the ellipse polygon, within the
                // arcs' and the input simplification's tolerances.
                let poly = Polyline::new(&e);
                for p in ring.iter().step_by(7) {
                    let (_, d) = poly.project(p);
                    assert!((d - 0.482).abs() < 5e-4, "{n} points: {p} at {d}");
                }
            }
        }
    }

    #[test]
    fn a_dense_open_wall_and_its_repeats_give_one_ring() {
        // A 5 m open loop of 0.1 mm steps with a 4.5 mm seam gap, on ten layers with the
        // seam moved: the same ring as the plain rectangle.
        let mut layers = Vec::new();
        for k in 0..10 {
            let mut pts = Vec::new();
            let corners = [(0.0, 0.0), (2.1, 0.0), (2.1, 0.45), (0.0, 0.45), (0.0, 0.0)];
            for w in corners.windows(2) {
                let (a, b) = (Point2::new(w[0].0, w[0].1), Point2::new(w[1].0, w[1].1));
                let steps = ((b - a).norm() / 1e-4) as usize;
                for s in 0..steps {
                    let p = a + (b - a) * (s as f64 / steps as f64);
                    pts.push(Point2::new(
                        (p.x * 1e6).round() / 1e6,
                        (p.y * 1e6).round() / 1e6,
                    ));
                }
            }
            pts.rotate_left(1000 * k);
            pts.truncate(pts.len() - 45);
            layers.push(Contour {
                points: pts,
                closed: false,
            });
        }
        let ring = ring_around(&layers, params(0.482, 0.5)).unwrap();
        let rect = Contour {
            points: vec![
                Point2::new(0.0, 0.0),
                Point2::new(2.1, 0.0),
                Point2::new(2.1, 0.45),
                Point2::new(0.0, 0.45),
            ],
            closed: true,
        };
        let plain = ring_around(&[rect], params(0.482, 0.5)).unwrap();
        let length = |r: &[Point2<f64>]| {
            let mut c = r.to_vec();
            c.push(r[0]);
            c.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>()
        };
        assert!((length(&ring) - length(&plain)).abs() < 1e-3);
        assert!(is_convex(&ring));
    }

    #[test]
    fn concave_corners_are_filleted_and_a_narrow_neck_splits() {
        // An L: the fillet shortens the ring.
        let l = Contour {
            points: [
                (0.0, 0.0),
                (3.0, 0.0),
                (3.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (0.0, 3.0),
            ]
            .map(|(x, y)| Point2::new(x, y))
            .to_vec(),
            closed: true,
        };
        let sharp = ring_around(std::slice::from_ref(&l), params(0.5, 0.0)).unwrap();
        let round = ring_around(std::slice::from_ref(&l), params(0.5, 1.0)).unwrap();
        assert!(!is_convex(&sharp) && !is_convex(&round));
        assert!(signed_area(&round) > signed_area(&sharp));
        // Two squares 3 m apart: their dilations by 1 m do not meet.
        let square = |x: f64| Contour {
            points: [(x, 0.0), (x + 1.0, 0.0), (x + 1.0, 1.0), (x, 1.0)]
                .map(|(x, y)| Point2::new(x, y))
                .to_vec(),
            closed: true,
        };
        let e = ring_around(&[square(0.0), square(4.0)], params(0.5, 0.5)).unwrap_err();
        assert_eq!(
            e,
            BasePathError::NotOneLoop {
                offset: 0.5,
                pieces: 2
            }
        );
    }

    /// Whether the union of `pieces` holds exactly the points within `r` of `c` (and its
    /// interior when closed), by 20,000 random points in `[x0, x1] × [y0, y1]` against the
    /// distance to the polyline (the interior by its winding, from geo, on the input alone).
    fn covers_exactly(c: &Contour, r: f64, pieces: &[Polygon<f64>], area: [f64; 4]) {
        use geo::Contains;
        let union = geo::unary_union(pieces);
        let poly = Polyline::new(c);
        let inside = polygon(&c.points);
        let mut u = crate::sweep(7);
        for _ in 0..20_000 {
            let p = Point2::new(
                area[0] + (area[1] - area[0]) * u(),
                area[2] + (area[3] - area[2]) * u(),
            );
            let (_, d) = poly.project(&p);
            let enclosed = c.closed && inside.contains(&geo::Point::new(p.x, p.y));
            let held = union.contains(&geo::Point::new(p.x, p.y));
            if d < 0.99 * r || enclosed {
                assert!(held, "{p} at {d}");
            } else if d > r {
                assert!(!held, "{p} at {d}");
            }
        }
    }

    #[test]
    fn a_convex_loop_is_dilated_by_its_outer_side_alone() {
        // A dense, slightly irregular convex loop (an ellipse written to 1 µm) and a square.
        let e = ellipse(400, 0.3, 0.2, 0);
        let r = 0.45;
        let mut pieces = Vec::new();
        dilation_pieces(&e, r, &mut pieces);
        covers_exactly(&e, r, &pieces, [0.2, 2.1, -0.4, 1.2]);
        let square = Contour {
            points: [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)]
                .map(|(x, y)| Point2::new(x, y))
                .to_vec(),
            closed: true,
        };
        let mut pieces = Vec::new();
        dilation_pieces(&square, r, &mut pieces);
        covers_exactly(&square, r, &pieces, [-0.6, 1.6, -0.6, 1.6]);
    }

    #[test]
    fn pieces_cover_the_disk_at_every_kind_of_vertex() {
        // A zigzag with sharp left and right turns and a U-turn: every point within 0.99·r
        // of the polyline is inside the union of the pieces, every point beyond r outside.
        let zig = Contour {
            points: [
                (0.0, 0.0),
                (1.0, 0.0),
                (0.2, 0.3),
                (1.2, 0.6),
                (1.2, 0.6001),
                (0.0, 0.6),
            ]
            .map(|(x, y)| Point2::new(x, y))
            .to_vec(),
            closed: false,
        };
        let r = 0.3;
        let mut pieces = Vec::new();
        stroke_pieces(&zig, r, Sides::Both, &mut pieces);
        let union = geo::unary_union(&pieces);
        use geo::Contains;
        let poly = Polyline::new(&zig);
        let mut u = crate::sweep(7);
        for _ in 0..20_000 {
            let p = Point2::new(-0.5 + 2.2 * u(), -0.5 + 1.6 * u());
            let (_, d) = poly.project(&p);
            let inside = union.contains(&geo::Point::new(p.x, p.y));
            if d < 0.99 * r {
                assert!(inside, "{p} at {d}");
            } else if d > r {
                assert!(!inside, "{p} at {d}");
            }
        }
    }

    /// The tree's union is one overlay's: the same outline within `union::SLIT`, without
    /// the slits its seams leave (before `union::without_slits`, 1,141 vertices of this one turned by
    /// more than 0.05 rad, the slits' tips by π), on the dilation of a 300-point ellipse
    /// (601 pieces, so 38 leaves and 6 levels).
    #[test]
    fn the_tree_union_has_no_slits_and_is_one_overlays_outline() {
        let e = ellipse(300, 1.0, 0.5, 6);
        let mut pieces = Vec::new();
        dilation_pieces(&e, 0.482, &mut pieces);
        let one = one_polygon(geo::unary_union(&pieces), 0.482).unwrap();
        let tree = one_polygon(super::super::union::tree_union(pieces), 0.482).unwrap();
        let (one, tree) = (ccw(exterior(&one)), ccw(exterior(&tree)));
        let n = tree.len();
        for i in 0..n {
            let (a, b, c) = (tree[i], tree[(i + 1) % n], tree[(i + 2) % n]);
            let (u, v) = (b - a, c - b);
            let turn = u.perp(&v).atan2(u.dot(&v));
            assert!(
                (0.0..=1.001 * JOIN_ANGLE).contains(&turn),
                "{b}: turns {turn}"
            );
        }
        let edges = |pts: &[Point2<f64>]| -> Vec<(Point2<f64>, Point2<f64>)> {
            (0..pts.len())
                .map(|i| (pts[i], pts[(i + 1) % pts.len()]))
                .collect()
        };
        let apart = |pts: &[Point2<f64>], outline: &[Point2<f64>]| {
            let outline = edges(outline);
            pts.iter()
                .map(|p| {
                    outline
                        .iter()
                        .map(|(a, b)| segment_distance(p, a, b))
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let slit = super::super::union::SLIT;
        assert!(apart(&tree, &one) < slit, "{}", apart(&tree, &one));
        assert!(apart(&one, &tree) < slit, "{}", apart(&one, &tree));
    }
}
