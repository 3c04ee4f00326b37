//! Execution simulator: a closed-loop replay of a plan on a simulated robot, to see how well
//! the printed wall would match the drawing before concrete is poured.
//!
//! The loop follows the paper's system (§III-C, §III-D) step by step at the control rate:
//!
//! ```text
//!  plan ─► reference X^d ─► MPC (Clarabel QP) ─► u_k (world frame) ─► base (lag, slip, noise)
//!                              ▲                                          │ true pose
//!                              └── filter ◄── delayed marker poses ◄── camera (pixels, shake)
//! ```
//!
//! The arm is exact: it holds the planned nozzle position in the base frame, so the deposited
//! nozzle is `T_true · T_plan⁻¹ · nozzle_plan`; with `compensate` it adds a correction that
//! follows the estimated base error (`compensation`), at a stated bandwidth and within rate and
//! acceleration limits, checked against the arm's joints. The arm does not move the base, so
//! both policies are computed from the same run and the metrics report what compensation buys.
//!
//! Everything is deterministic for a given seed: one ChaCha8 stream drawn in a fixed order.
//! Models, defaults and metric definitions are in `docs/simulator.md`.

mod camera;
mod compensation;
mod estimator;
mod evaluate;
mod layout;
mod markers;
pub mod metrics;
mod mpc;
mod output;
mod plant;
mod reference;
mod run;
mod seeds;
pub mod sources;
pub mod synthetic;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub use crate::robot::{DelayCompensation, SimConfig};
pub use compensation::{ArmMetrics, ArmModel, ArmViolation, LawStats};
pub use evaluate::{CompensationEffect, Metrics, MpcMetrics, PoseErrors, VisibilityMetrics};
pub use layout::{LayoutError, LayoutReport, LayoutSpec, plan_markers, write_markers};
pub use markers::{
    auto_markers, below_stretches, nominal_blind_stretches, nominal_visibility, parse_markers,
    read_markers,
};
pub use metrics::{ErrorStats, LineFit, NozzleMetrics, PassError, Precision, SegmentMetrics};
pub use output::{write_csv, write_metrics_json};
pub use seeds::{SeedRow, SeedStats, SeedSummary, simulate_seeds};

/// The arm's planned joints at a sample, when the plan carries them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    /// Joint positions (rad), `joint_1` … `joint_6`.
    pub joints: [f64; 6],
    /// Joint velocities (rad/s).
    pub velocities: [f64; 6],
}

/// One sample of the planned trajectory, as the trajectory CSV holds it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlannedSample {
    /// Time (s); strictly increasing.
    pub t: f64,
    /// Layer number.
    pub layer: u32,
    /// The pump is on.
    pub extruding: bool,
    /// Base pose (x, y, theta) in the world.
    pub base: [f64; 3],
    /// Base velocity (vx, vy, omega) in the world frame.
    pub base_vel: [f64; 3],
    /// Nozzle tip position in the world.
    pub nozzle: [f64; 3],
    /// The arm's joints, if the plan has them (a synthetic plan does not): the compensating
    /// arm is checked against its limits from them.
    pub arm: Option<ArmState>,
}

impl From<&crate::types::Sample> for PlannedSample {
    /// A row of a planned trajectory, as the simulator executes it.
    fn from(s: &crate::types::Sample) -> PlannedSample {
        PlannedSample {
            t: s.t,
            layer: s.layer,
            extruding: s.extruding,
            base: s.base.to_array(),
            base_vel: s.base_vel.into(),
            nozzle: s.nozzle.coords.into(),
            arm: Some(ArmState {
                joints: s.arm.into(),
                velocities: s.arm_vel.into(),
            }),
        }
    }
}

/// A square fiducial marker lying on the floor, at its surveyed pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Marker id (unique in a layout).
    pub id: u32,
    /// Centre x (m, world).
    pub x: f64,
    /// Centre y (m, world).
    pub y: f64,
    /// Rotation about the world z axis (rad).
    pub theta: f64,
}

/// One control step of the simulated execution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimSample {
    /// Time (s).
    pub t: f64,
    /// Planned layer.
    pub layer: u32,
    /// Lap (0 unless `laps` > 1).
    pub lap: u32,
    /// The pump is on.
    pub extruding: bool,
    /// Markers wholly in view of the camera at this instant.
    pub visible: u32,
    /// Planned base pose (x, y, theta; theta unwrapped).
    pub planned: [f64; 3],
    /// True base pose.
    pub truth: [f64; 3],
    /// Filter estimate after this step's measurements.
    pub estimate: [f64; 3],
    /// The base's own odometry.
    pub odometry: [f64; 3],
    /// Command sent (vx, vy, omega), world frame.
    pub command: [f64; 3],
    /// Planned nozzle position.
    pub nozzle_planned: [f64; 3],
    /// Nozzle position actually deposited with the configured arm policy.
    pub nozzle_deposited: [f64; 3],
    /// What the other arm policy (compensating or not) would have deposited at this instant.
    pub nozzle_alternative: [f64; 3],
    /// The compensating arm's correction of the nozzle, in the base frame (x, y; m).
    pub correction: [f64; 2],
}

/// The simulated execution.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutcome {
    /// One sample per control step.
    pub samples: Vec<SimSample>,
    /// Evaluation.
    pub metrics: Metrics,
    /// Every stretch `(start, end)` of time (s) with no marker wholly in view.
    pub blind_stretches: Vec<(f64, f64)>,
}

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plan has no samples.
    #[error("the plan is empty")]
    EmptyPlan,
    /// A plan value is NaN or infinite.
    #[error("plan sample {index} (t = {t}): {field} is not finite")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// Its time (may itself be the culprit).
        t: f64,
        /// Which field.
        field: &'static str,
    },
    /// Time does not strictly increase.
    #[error("plan sample {index}: t = {t} does not come after t = {prev}")]
    NonMonotonicTime {
        /// Sample index.
        index: usize,
        /// Its time.
        t: f64,
        /// The previous sample's time.
        prev: f64,
    },
    /// The run would need more control steps than the simulator allows.
    #[error("the run needs {steps} control steps; at most {max} are allowed")]
    TooLong {
        /// Steps needed.
        steps: f64,
        /// Limit.
        max: usize,
    },
    /// A setting is out of range.
    #[error("simulation setting `{field}` {reason}")]
    Config {
        /// The offending field.
        field: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The marker file cannot be read.
    #[error("cannot read marker file {path}")]
    MarkerIo {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The marker file is malformed.
    #[error("marker file {path}, line {line}: {reason}")]
    MarkerFile {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A marker pose is not finite.
    #[error("marker {id} has a non-finite pose")]
    BadMarker {
        /// Marker id.
        id: u32,
    },
    /// The QP solver could not be set up.
    #[error("MPC solver setup failed: {0}")]
    Solver(String),
    /// Writing an output failed.
    #[error("cannot write simulation output")]
    Write(#[from] std::io::Error),
}

impl From<crate::robot::InvalidSetting> for SimError {
    fn from(e: crate::robot::InvalidSetting) -> SimError {
        SimError::Config {
            field: e.field,
            reason: e.reason,
        }
    }
}

/// Runs the closed loop over the plan (or `laps` repetitions of its first layer) and
/// evaluates it. The compensating arm is not checked against joint limits: see
/// [`simulate_with`].
pub fn simulate(
    plan: &[PlannedSample],
    markers: &[Marker],
    cfg: &SimConfig,
) -> Result<SimOutcome, SimError> {
    simulate_with(plan, markers, cfg, None, &mut |_, _| {})
}

/// As [`simulate`], checking the compensating arm against `arm` (when the plan carries
/// joints) and calling `step(done, total)` after each simulator step (of [`SimConfig::dt`]),
/// for a progress bar. The result does not depend on `step`.
pub fn simulate_with(
    plan: &[PlannedSample],
    markers: &[Marker],
    cfg: &SimConfig,
    arm: Option<ArmModel>,
    step: &mut dyn FnMut(usize, usize),
) -> Result<SimOutcome, SimError> {
    cfg.validate()?;
    reference::check_plan(plan)?;
    if let Some(m) = markers
        .iter()
        .find(|m| !(m.x.is_finite() && m.y.is_finite() && m.theta.is_finite()))
    {
        return Err(SimError::BadMarker { id: m.id });
    }
    let rf = reference::build_reference(plan, cfg)?;
    run::Run::new(&rf, markers, cfg, arm)?.execute(step)
}
