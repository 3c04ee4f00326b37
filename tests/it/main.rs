//! The integration tests, one binary with a module per area (as ripgrep and nalgebra do), so
//! the crate and its dependencies are linked once. Plans are checked from their files: against
//! the drawing, the independent `k` kinematics library and closed forms.

mod common;

mod bad_input;
mod batch;
mod cli;
mod collision;
mod corridor_plot;
mod floor;
mod gcode;
mod hose;
mod kinematics;
mod localisation;
mod mcap_export;
mod meshes;
mod plan;
mod plot;
mod reliability;
mod robot;
mod sampling;
mod searched;
mod simulate;
mod simulate_cli;
mod slicers;
mod smooth;
mod specimen;
mod verify;
