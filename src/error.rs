//! The crate's top-level error.
//!
//! Each stage has its own small error enum; this one only gathers them so that the command-line
//! edge can print the whole chain of causes and pick a documented exit code
//! ([`crate::cli::exit`]).

use thiserror::Error;

/// Any failure of the pipeline, tagged by the stage that raised it.
#[derive(Debug, Error)]
pub enum Error {
    /// The specimen drawing.
    #[error(transparent)]
    Specimen(#[from] crate::io::specimen::SpecimenError),
    /// The robot description.
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    /// Planning or checking: the error, and the searched candidate that got furthest.
    #[error(transparent)]
    Plan(#[from] crate::plan::Refusal),
    /// The floor file (`--floor`).
    #[error(transparent)]
    Floor(#[from] crate::floor::FloorError),
    /// Writing or reading a trajectory or report file.
    #[error(transparent)]
    Output(#[from] crate::types::OutputError),
}

/// A plan's error, with no searched candidate behind it.
impl From<crate::plan::PlanError> for Error {
    fn from(e: crate::plan::PlanError) -> Error {
        Error::Plan(e.into())
    }
}

/// An option out of range is the plan's usage error.
impl From<crate::types::InvalidOption> for Error {
    fn from(e: crate::types::InvalidOption) -> Error {
        Error::Plan(crate::plan::PlanError::from(e).into())
    }
}

/// The message of a caught panic's payload (a `&str` or a `String`, as `panic!` makes them).
pub fn panic_cause(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}
