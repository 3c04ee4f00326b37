//! Process exit codes, and the one place that maps errors to them. They are part of the
//! command-line interface: scripts and CI depend on them, so they never change meaning.

use crate::plan::PlanError;

/// The plan (or check, or verification) succeeded.
pub const SUCCESS: u8 = 0;
/// A bug: an invariant the code relies on did not hold.
pub const INTERNAL: u8 = 1;
/// The command line is wrong (unknown flag, value out of range).
pub const USAGE: u8 = 2;
/// The specimen file cannot be read or describes nothing printable.
pub const SPECIMEN: u8 = 3;
/// The robot file (TOML or URDF) cannot be read or is inconsistent.
pub const ROBOT: u8 = 4;
/// The plan is infeasible: a check (limit, reach, IK class, clearance) failed.
pub const INFEASIBLE: u8 = 5;
/// An output file cannot be written.
pub const OUTPUT: u8 = 6;
/// `verify`: the trajectory file breaks a check (limit, continuity, class, speed, FK,
/// clearance).
pub const VERIFY_FAILED: u8 = 7;
/// `verify`: the trajectory file cannot be read or does not follow the format.
pub const TRAJECTORY: u8 = 8;
/// `batch`: at least one specimen failed (each one's own code is in the summary).
pub const BATCH_FAILED: u8 = 9;
/// The hose would wind around the specimen beyond `--max-hose-turns`, whichever way the
/// closed contours are printed; or the pump (`--hose-anchor`) stands inside or on a wall, or
/// where the base drives.
pub const HOSE: u8 = 10;
/// The floor (`--floor`) tilts under the base beyond the robot file's `base.max_floor_tilt`.
pub const FLOOR_TILT: u8 = 11;

/// The exit code of an error of the pipeline.
pub fn code_of(e: &crate::Error) -> u8 {
    match e {
        crate::Error::Specimen(_) => SPECIMEN,
        crate::Error::Robot(_) => ROBOT,
        crate::Error::Plan(e) => plan_code(&e.error),
        crate::Error::Output(_) => OUTPUT,
        crate::Error::Floor(e) => floor_code(e),
    }
}

/// The exit code of a floor that does not serve: too steep, or (a bad input like the
/// specimen) unreadable or not covering the print.
pub fn floor_code(e: &crate::floor::FloorError) -> u8 {
    match e {
        crate::floor::FloorError::TooSteep { .. } => FLOOR_TILT,
        _ => SPECIMEN,
    }
}

/// The exit code of a failed plan.
pub fn plan_code(e: &PlanError) -> u8 {
    match e {
        PlanError::InvalidOption(_) => USAGE,
        PlanError::Empty(_) | PlanError::NothingLeft(_) | PlanError::ThinLayer { .. } => SPECIMEN,
        PlanError::Output(_) => OUTPUT,
        PlanError::BasePath(crate::pipeline::base_path::BasePathError::Geometry { .. })
        | PlanError::Conditioning { .. } => INTERNAL,
        PlanError::Hose(crate::pipeline::hose::HoseError::Exceeded { .. }) => INTERNAL,
        PlanError::Hose(_) => HOSE,
        PlanError::Floor(e) => floor_code(e),
        _ => INFEASIBLE,
    }
}
