//! Collision checking along the whole trajectory, with parry: the arm against itself, the base
//! and the mount, the floor, and the printed specimen as it grows.
//!
//! # Files
//!
//! - `specimen.rs`: [`Specimen`], the printed beads as boxes in a BVH, grown sample by sample;
//! - `checker.rs`: [`CollisionChecker`], the per-sample check: what is measured when; its
//!   files `checker/motion.rs` (the motion bounds), `checker/bounds.rs` (cheap lower bounds and
//!   written-out distances), `checker/exact.rs` (the exact queries, a mesh by its convex
//!   pieces) and `checker/certify.rs` (the between-samples certification);
//! - `near.rs`: each body's list of the bead boxes near it.
//!
//! All conversions between nalgebra (the pipeline) and parry's glamx types are in
//! [`crate::geometry::convert`]. Why no collision is missed between samples is argued in
//! `docs/collision.md`.

mod checker;
mod near;
mod specimen;

pub use checker::{CollisionChecker, Config, motion_bound, pair_distances};
pub use specimen::{BeadBox, Specimen};
