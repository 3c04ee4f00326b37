//! Plane geometry shared by the stages, and the one boundary between math crates.

pub mod angle;
pub mod convert;
pub mod polyline;
pub mod profile;
pub mod simplify;
pub(crate) mod trig;

pub use polyline::Polyline;
