//! TEMPORARY contract placeholder (replaced by the specimen reader branch).
use nalgebra::Point2;
/// A contour.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    /// Points.
    pub points: Vec<Point2<f64>>,
    /// Closed.
    pub closed: bool,
}
