//! The trajectory file: one CSV row per sample, streamed while planning ([`CsvSink`]), on a
//! thread of its own in the command ([`BackgroundCsv`]).
//!
//! The format is documented for executor writers in `docs/trajectory-format.md`. Floats are
//! written in their shortest round-trip form (zmij), so a reader gets back the exact values the
//! planner computed and a rerun gives identical bytes.

mod background;
mod read;
mod write;

pub use background::{BackgroundCsv, Closing};

pub use read::{Trajectory, read_trajectory, read_trajectory_from};
pub use write::CsvSink;

use crate::types::MOVING_JOINTS;

/// The CSV header for a robot whose moving joints are `joints` (URDF names, chain order).
pub fn header(joints: &[String; MOVING_JOINTS]) -> Vec<String> {
    let mut h = vec![
        "t".to_string(),
        "layer".into(),
        "extruding".into(),
        "contour".into(),
    ];
    h.extend(joints.iter().cloned());
    h.extend(joints.iter().map(|j| format!("{j}_vel")));
    h.extend(["nozzle_x", "nozzle_y", "nozzle_z"].map(String::from));
    h
}
