//! The one boundary between math crates.
//!
//! The pipeline works in nalgebra types. `geo` (polygon offsets) and parry (collision queries,
//! on `glamx` types) each have their own; every conversion between them lives here, so no stage
//! depends on another crate's representation.

use nalgebra::Point2;

/// nalgebra point → geo coordinate.
pub fn point_to_coord(p: &Point2<f64>) -> geo::Coord<f64> {
    geo::Coord { x: p.x, y: p.y }
}

/// geo coordinate → nalgebra point.
pub fn coord_to_point(c: geo::Coord<f64>) -> Point2<f64> {
    Point2::new(c.x, c.y)
}
