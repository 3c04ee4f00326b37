//! The edges of the pipeline: specimen readers, trajectory and report files, and the atomic
//! writer under all of them.

mod atomic;
pub mod report;
pub mod specimen;
pub mod trajectory;

pub use atomic::{AtomicFile, BUFFER, Rewind, remove_temporaries_on_signals, same_file, take_back};
