//! `pwm-plan`: the offline motion-planning compiler for *printing-while-moving*.
//!
//! A 6-DoF arm on a holonomic base extrudes while the base drives. This crate turns a
//! layer-sliced nozzle path into a timed joint-and-base trajectory and proves, before anyone
//! pours concrete, that the trajectory is feasible.
//!
//! The modules follow the pipeline, and data flows one way:
//!
//! ```text
//! specimen ─► nozzle_path ─► base_path ─► timeline ─► diff_ik ─► checks ─► trajectory + report
//!   (drawing)   (layers at      (a ring that   (one clock)  (joints in one  (limits, class,  (CSV, JSON)
//!               constant speed)  clears the wall)             IK class)      clearance)
//! ```
//!
//! [`robot`] and [`kinematics`] describe the machine; [`plan`] drives the stages; [`cli`] is the
//! command-line edge, which the `pwm-plan` binary only calls.
#![warn(missing_docs)]

pub mod check;
pub mod cli;
pub mod diagnose;
pub mod error;
pub mod floor;
pub mod geometry;
pub mod input;
pub mod io;
pub mod kinematics;
pub mod memo;
pub mod pipeline;
pub mod plan;
pub mod plot;
pub mod progress;
pub mod robot;
pub mod run;
pub mod simulate;
pub mod types;
pub mod verify;

pub use error::Error;

/// An open S wall for unit tests: two half circles of radius 0.4 m about (0.5, 0.5) and
/// (1.3, 0.5), the first bending left and the second right, `chords` chords each.
#[cfg(test)]
pub(crate) fn s_wall(chords: usize) -> Vec<nalgebra::Point2<f64>> {
    let half = |k: usize| std::f64::consts::PI * k as f64 / chords as f64;
    let first = (0..=chords)
        .map(|k| nalgebra::Point2::new(0.5 - 0.4 * half(k).cos(), 0.5 + 0.4 * half(k).sin()));
    let second = (1..=chords)
        .map(|k| nalgebra::Point2::new(1.3 - 0.4 * half(k).cos(), 0.5 - 0.4 * half(k).sin()));
    first.chain(second).collect()
}

/// A fixed pseudo-random sweep for unit tests (xorshift): uniform in [0, 1), the same on
/// every run.
#[cfg(test)]
pub(crate) fn sweep(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}
