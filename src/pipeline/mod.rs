//! The stages, in the order data flows through them: each is a function from one plain data
//! type to the next, and none calls a later one. [`crate::plan`] drives them.
//!
//! ```text
//! Specimen ─► condition ─► job ─► nozzle_path ─► base_path ─► timeline ─► diff_ik ─► (crate::check)
//!          (loops closed,  (distinct  (constant-speed (where the    (one clock)  (joints in one
//!           pieces joined,  contours)  passes)         base drives)               IK class)
//!           crumbs dropped,
//!           simplified)
//! ```

pub mod base_path;
pub mod condition;
pub mod diff_ik;
pub mod hose;
pub mod job;
pub mod joint_move;
pub mod nozzle_path;
pub mod timeline;
