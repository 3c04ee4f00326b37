//! The ring's polygon: the offset of the walls' union, by `geo`'s buffer (i_overlay).

use geo::algorithm::buffer::{Buffer, BufferStyle, LineCap, LineJoin};
use geo::{BooleanOps, LineString, MultiPolygon, Polygon};
use nalgebra::Point2;

use super::BasePathParams;
use crate::geometry::convert;
use crate::pipeline::base_path::BasePathError;
use crate::types::Contour;

/// Angle per segment of the buffer's round joins, rad.
const JOIN_ANGLE: f64 = 0.01;

/// The ring `∂ erode(dilate(S, offset + r), r)` as a closed list of points (no repeat), `S`
/// the union of every contour (closed contours filled).
pub(super) fn ring_around(
    contours: &[Contour],
    params: BasePathParams,
) -> Result<Vec<Point2<f64>>, BasePathError> {
    let style = |d: f64| {
        BufferStyle::new(d)
            .line_join(LineJoin::Round(JOIN_ANGLE))
            .line_cap(LineCap::Round(JOIN_ANGLE))
    };
    let dilate = |contour: &Contour| -> MultiPolygon<f64> {
        let line = LineString::from(
            contour
                .points
                .iter()
                .map(convert::point_to_coord)
                .collect::<Vec<_>>(),
        );
        if contour.closed {
            Polygon::new(line, vec![]).buffer_with_style(style(params.offset + params.fillet))
        } else {
            line.buffer_with_style(style(params.offset + params.fillet))
        }
    };
    let mut dilated = MultiPolygon::<f64>::new(vec![]);
    for (i, c) in contours.iter().enumerate() {
        dilated = if i == 0 {
            dilate(c)
        } else {
            dilated.union(&dilate(c))
        };
    }
    let shape = if params.fillet > 0.0 {
        let outer = one_polygon(dilated, params.offset)?;
        Polygon::new(outer.exterior().clone(), vec![]).buffer_with_style(style(-params.fillet))
    } else {
        dilated
    };
    let shape = one_polygon(shape, params.offset)?;
    let mut pts: Vec<Point2<f64>> = shape
        .exterior()
        .coords()
        .map(|c| convert::coord_to_point(*c))
        .collect();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    Ok(pts)
}

fn one_polygon(mp: MultiPolygon<f64>, offset: f64) -> Result<Polygon<f64>, BasePathError> {
    let pieces = mp.0.len();
    match <[Polygon<f64>; 1]>::try_from(mp.0) {
        Ok([p]) => Ok(p),
        Err(_) => Err(BasePathError::NotOneLoop { offset, pieces }),
    }
}

/// Whether the closed counter-clockwise polygon `pts` never turns clockwise, beyond a relative
/// 10⁻⁹ for the buffer's nearly collinear vertices.
pub(super) fn is_convex(pts: &[Point2<f64>]) -> bool {
    let n = pts.len();
    (0..n).all(|i| {
        let (a, b, c) = (pts[i], pts[(i + 1) % n], pts[(i + 2) % n]);
        let (u, v) = (b - a, c - b);
        u.perp(&v) >= -1e-9 * u.norm() * v.norm()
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
