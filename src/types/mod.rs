//! The data that crosses stages: the input specimen, the planned sample, and what the checks
//! report. Every stage may use these; none of them knows a stage.

mod clearance;
pub mod digits;
mod options;
mod sample;
mod specimen;
mod violation;

pub use clearance::{ClearanceExtreme, Clearances};
pub use options::{
    BasePathChoice, CorridorMethod, InvalidOption, MAX_LAYERS, PlanOptions, SpeedSource,
};
pub use sample::{Fanout, FirstLayer, MOVING_JOINTS, Measured, OutputError, Sample, SampleSink};
pub use specimen::{Contour, Drawing, Sliced, SlicedLayer, Specimen, bounding_box, points_box};
pub use violation::{Breach, CheckKind, CollisionBreach, Extreme, Location, Margins, Violation};
