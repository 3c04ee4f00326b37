//! The union of many convex pieces: one overlay, or past [`ONE_OVERLAY`] of them (or of
//! [`ONE_OVERLAY_WORK`]) a balanced tree of overlays whose seams' slits are taken out.

use geo::{BooleanOps, LineString, MultiPolygon, Polygon};
use nalgebra::Point2;

use crate::geometry::convert;
use crate::geometry::simplify::segment_distance;

/// Pieces united at once at the leaves of [`union_in_tree`].
const LEAF: usize = 16;

/// Up to this many pieces are united in one overlay, as before the tree, so that the rings
/// planned so far stay the same to the bit. The tree's outline is one overlay's only within
/// [`SLIT`]: each overlay snaps to a grid of its own, so its seams fall elsewhere by
/// nanometres, and a plan's margins move in their last digits (docs/architecture.md). Past
/// this count one overlay's cost grows with the square of the crossings.
pub(super) const ONE_OVERLAY: usize = 1024;

/// The union of `pieces`, beyond [`ONE_OVERLAY`] of them taken in a balanced tree of
/// neighbouring pieces (in the order given, which follows the walls). One overlay of every
/// piece splits each edge at every crossing: the strokes' rectangles are a metre wide and
/// centimetres long, so along a curved wall each one's ends cross those of all its
/// neighbours, quadratic in their number (most of the time of an S wall). A union of
/// neighbours keeps only their outline, so each level of the tree crosses outlines whose size
/// is that of the walls, not of the pieces. The set is the same: union is associative and
/// commutative.
pub(super) fn union_in_tree(pieces: Vec<Polygon<f64>>) -> MultiPolygon<f64> {
    if pieces.len() <= ONE_OVERLAY && crossings_within(&pieces, ONE_OVERLAY_WORK) {
        return geo::unary_union(&pieces);
    }
    tree_union(pieces)
}

/// The most work, as [`crossings_within`] counts it, given to one overlay. The slicers'
/// fixtures and the examples take at most 1.3·10⁷ (Cura's thin walls); a 10 cm zigzag of 200
/// teeth 2 mm high, all of whose pieces overlap, 4.1·10⁸: more than a minute in one overlay,
/// 5 s in the tree.
const ONE_OVERLAY_WORK: usize = 50_000_000;

/// Whether the pairs of `pieces` whose bounding boxes meet, each counted as the product of
/// their edge counts (the crossings an overlay may have to split), come to at most `limit`.
fn crossings_within(pieces: &[Polygon<f64>], limit: usize) -> bool {
    use geo::BoundingRect;
    let mut boxes: Vec<(geo::Rect<f64>, usize)> = pieces
        .iter()
        .filter_map(|p| Some((p.bounding_rect()?, p.exterior().0.len())))
        .collect();
    boxes.sort_by(|a, b| a.0.min().x.total_cmp(&b.0.min().x));
    let mut work = 0;
    for (i, (a, m)) in boxes.iter().enumerate() {
        for (b, n) in boxes[i + 1..]
            .iter()
            .take_while(|(b, _)| b.min().x <= a.max().x)
        {
            if b.min().y <= a.max().y && a.min().y <= b.max().y {
                work += m * n;
                if work > limit {
                    return false;
                }
            }
        }
    }
    true
}

/// The union of `pieces` in the balanced tree of [`union_in_tree`], whatever their count.
///
/// Each overlay snaps to an integer grid scaled to its own input's extent, so where two
/// neighbouring unions share an edge (a segment's rectangle in one, the wedge at its end in
/// the other) the two copies no longer coincide at the next level: their union keeps the
/// nanometre gap between them as a slit, an outline that runs centimetres into the shape
/// and back (a turn of π; over a thousand of them on a 300-point ellipse's dilation).
/// [`without_slits`] takes them out after every union.
pub(super) fn tree_union(pieces: Vec<Polygon<f64>>) -> MultiPolygon<f64> {
    let mut level: Vec<MultiPolygon<f64>> = pieces.chunks(LEAF).map(geo::unary_union).collect();
    while level.len() > 1 {
        level = level
            .chunks(2)
            .map(|pair| match pair {
                [a, b] => without_slits(&a.union(b)),
                _ => pair[0].clone(),
            })
            .collect();
    }
    level.pop().unwrap_or_else(|| MultiPolygon::new(vec![]))
}

/// How close an outline's vertex may come to the chord of its neighbours (or to its
/// neighbour) and still be dropped as a slit's or a grid's artefact, m: 0.1 µm, far below
/// the ring input's 0.25 mm simplification and its arcs' 12.5 µm sagitta, so no drawn feature is touched.
pub(super) const SLIT: f64 = 1e-7;

/// `mp` with every ring's zero-width slits and spikes taken out: a vertex within [`SLIT`]
/// of its predecessor, of the segment between its neighbours, or whose successor comes back
/// within [`SLIT`] of its predecessor (the tip of a slit), is dropped, until none is left.
/// Each drop moves the outline by at most [`SLIT`] from the outline before it; drops may
/// follow one another along a slit, so a slit's width is what the set loses, never a drawn
/// feature's (every one is far wider).
fn without_slits(mp: &MultiPolygon<f64>) -> MultiPolygon<f64> {
    let ring = |ls: &LineString<f64>| -> Option<LineString<f64>> {
        let mut pts: Vec<Point2<f64>> = ls.coords().map(|c| convert::coord_to_point(*c)).collect();
        if pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        let pts = despiked(pts);
        (pts.len() >= 3).then(|| {
            let mut coords: Vec<geo::Coord<f64>> =
                pts.iter().map(convert::point_to_coord).collect();
            coords.push(coords[0]);
            LineString::from(coords)
        })
    };
    MultiPolygon::new(
        mp.0.iter()
            .filter_map(|p| {
                let outer = ring(p.exterior())?;
                Some(Polygon::new(
                    outer,
                    p.interiors().iter().filter_map(ring).collect(),
                ))
            })
            .collect(),
    )
}

/// The closed list `pts` without the vertices [`without_slits`] drops.
fn despiked(mut pts: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    let dropped = |a: Point2<f64>, b: Point2<f64>, c: Point2<f64>| {
        (b - a).norm() <= SLIT || (c - a).norm() <= SLIT || segment_distance(&b, &a, &c) <= SLIT
    };
    loop {
        let before = pts.len();
        let mut out: Vec<Point2<f64>> = Vec::with_capacity(pts.len());
        for p in pts {
            out.push(p);
            while let [.., a, b, c] = out[..] {
                if !dropped(a, b, c) {
                    break;
                }
                out.remove(out.len() - 2);
            }
        }
        // Across the ring's seam: the last vertex and the first.
        while out.len() >= 3 {
            let n = out.len();
            if dropped(out[n - 2], out[n - 1], out[0]) {
                out.pop();
            } else if dropped(out[n - 1], out[0], out[1]) {
                out.remove(0);
            } else {
                break;
            }
        }
        pts = out;
        if pts.len() == before || pts.len() < 3 {
            return pts;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_swept_crossing_work_is_every_meeting_pair_s() {
        // Against every pair compared: regular polygons of 3 to 40 edges, some far apart,
        // some touching exactly at their bounding boxes' edges.
        let mut uniform = crate::sweep(0x6a09_e667_f3bc_c908);
        for _ in 0..20 {
            let pieces: Vec<Polygon<f64>> = (0..60)
                .map(|k| {
                    let (cx, cy) = (4.0 * uniform(), 4.0 * uniform());
                    let r = if k % 7 == 0 { 0.5 } else { 0.5 * uniform() };
                    let n = 3 + (37.0 * uniform()) as usize;
                    let ring: Vec<(f64, f64)> = (0..n)
                        .map(|i| {
                            let a = std::f64::consts::TAU * i as f64 / n as f64;
                            (cx + r * a.cos(), cy + r * a.sin())
                        })
                        .collect();
                    Polygon::new(LineString::from(ring), vec![])
                })
                .collect();
            let meet = |a: &Polygon<f64>, b: &Polygon<f64>| {
                use geo::BoundingRect;
                let (a, b) = (a.bounding_rect().unwrap(), b.bounding_rect().unwrap());
                a.min().x <= b.max().x
                    && b.min().x <= a.max().x
                    && a.min().y <= b.max().y
                    && b.min().y <= a.max().y
            };
            let mut work = 0;
            for (i, a) in pieces.iter().enumerate() {
                for b in &pieces[i + 1..] {
                    if meet(a, b) {
                        work += a.exterior().0.len() * b.exterior().0.len();
                    }
                }
            }
            assert!(work > 0);
            assert!(crossings_within(&pieces, work));
            assert!(!crossings_within(&pieces, work - 1));
        }
    }
}
