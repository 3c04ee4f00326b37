//! Stage 2: where the base drives while the nozzle prints.
//!
//! The seam between the timeline and the ways of finding a base path has two traits:
//!
//! - [`BaseMotion`] is what the timeline asks of a base path: the base pose while the nozzle is
//!   at a point of a contour, and the moves between contours with the flow off
//!   ([`BaseTravel`]). It is the output of this stage.
//! - [`BaseStrategy`] finds one: it proposes candidate motions for a [`Job`], most promising
//!   first, and the driver ([`crate::plan`]) plans each through every check until one passes
//!   ([`Trial`]). The strategy decides what to try and in which order; the driver decides
//!   whether it passed.
//!
//! The offset ring of the paper ([`ring`]) is the first strategy, the searched path
//! ([`corridor`]) the second, the base standing still ([`stand`]) the last. A new one is a
//! module beside them that implements [`BaseStrategy`], and a line in [`STRATEGIES`].

pub mod corridor;
pub mod ring;
pub mod stand;

use std::fmt;
use std::ops::ControlFlow;
use std::sync::Arc;

use serde::Serialize;
use thiserror::Error;

use super::job::Job;
use super::nozzle_path::LayerPlan;
use crate::kinematics::{BasePose, IkClass};
use crate::robot::Robot;
use crate::types::PlanOptions;

/// The base's motion as the timeline asks for it.
pub trait BaseMotion: fmt::Debug + Send + Sync {
    /// The base pose while the nozzle prints position `s` (m along it) of distinct contour
    /// `path` on lap `lap` (closed contours: −1 during the lead-in). The heading is unwrapped:
    /// a closed contour's laps turn it on and on, never back.
    fn pose(&self, path: usize, lap: i64, s: f64) -> BasePose;

    /// A move with the flow off from pose `from` (the end of one pass) to pose `to` (the start
    /// of the next), clear of the specimen.
    fn travel(&self, from: &BasePose, to: &BasePose) -> Arc<dyn BaseTravel>;
}

/// A base move between two passes, as a path the timeline puts on its own clock.
pub trait BaseTravel: fmt::Debug + Send + Sync {
    /// The pose at fraction `f` of the way (0 at its start, 1 at its end).
    fn pose(&self, f: f64) -> BasePose;

    /// Whole turns the move adds to the heading of the pose it ends at: the timeline adds them
    /// to every later pose, so the heading stays continuous.
    fn turns(&self) -> i64;
}

/// What a strategy says of the base path it found, for the summary and the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaseSummary {
    /// Lateral distance from the nozzle path to the base centre, m.
    pub offset: f64,
    /// Where it came from.
    pub offset_source: OffsetSource,
    /// Length of the path the base drives (one contour: its part of the path), m.
    pub path_length: f64,
    /// Where walls were cut into stretches printed from different sides (none: every wall is
    /// printed whole).
    pub cuts: Vec<WallCut>,
}

/// Where a wall served from neither side all along is cut: the stretch before is printed
/// from one side, the one after from the other.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WallCut {
    /// The wall, as messages name it.
    pub contour: String,
    /// Arc length along the wall (as the job holds it, corners blended), m.
    pub s: f64,
    /// The nozzle there, m.
    pub x: f64,
    /// The nozzle there, m.
    pub y: f64,
}

/// Where the base offset came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OffsetSource {
    /// Chosen from the arm's reach.
    Reach,
    /// Given by the robot file or the command line.
    Given,
}

/// A base path to plan on: the job as the strategy turned it (which way each open wall is
/// printed), the motion, and what the strategy says of it.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The candidate's number: the first wins a tie between failures that got as far.
    pub number: usize,
    /// The job, its open walls turned for this motion.
    pub job: Job,
    /// The base's motion.
    pub motion: Arc<dyn BaseMotion>,
    /// Its summary.
    pub summary: BaseSummary,
}

/// What a strategy needs to know of the print besides the job.
#[derive(Clone, Debug)]
pub struct Setup<'a> {
    /// The robot.
    pub robot: &'a Robot,
    /// The plan's options.
    pub options: &'a PlanOptions,
    /// How the layers are printed.
    pub layers: LayerPlan,
    /// How the layers level out over an uneven floor (`--floor`); none: a flat floor.
    pub levelling: Option<crate::floor::Levelling>,
    /// Where the strategies keep what does not depend on the nozzle speed, across plans of
    /// the same job at other speeds; none: nothing is kept.
    pub memo: Option<&'a BaseMemo>,
}

/// What the base-path strategies keep across plans of one job at other speeds: the
/// searched path's ground and lattices ([`corridor::Memo`]).
pub type BaseMemo = corridor::Memo;

/// The driver's side of a search: it plans what a strategy proposes.
pub trait Trial {
    /// Plans `candidate` through every check. `Break` when the search is over: the candidate
    /// passed, or an output failed. A candidate that fails is kept for the error, should none
    /// pass.
    fn attempt(&mut self, candidate: Candidate) -> ControlFlow<()>;

    /// Whether the base keeps its footprint clearance over the first layer of `candidate`: a
    /// cheap screen that never passes a candidate the checks would fail on it, so that those
    /// which fail there can be planned last.
    fn screen(&mut self, candidate: &Candidate) -> bool;

    /// How long the travel moves of `job` on `motion` take, s: to compare candidates.
    fn travel_time(&mut self, job: &Job, motion: &Arc<dyn BaseMotion>) -> f64;

    /// Keeps the failure of candidate `number`, which could not be built.
    fn unbuildable(&mut self, number: usize, error: BasePathError);
}

/// A way of finding where the base drives.
pub trait BaseStrategy: Sync {
    /// Its name, as the command line and the report give it.
    fn name(&self) -> &'static str;

    /// Proposes candidates for `job` to `trial`, most promising first, until one passes (the
    /// trial says `Break`) or none is left. An error when not even one candidate can be made.
    fn search(&self, job: &Job, setup: &Setup, trial: &mut dyn Trial) -> Result<(), BasePathError>;

    /// Whether it is a last resort, whose failure is reported after another strategy's only
    /// where it got into the print and the other's did not: else what the others found is
    /// what to fix.
    fn last_resort(&self) -> bool {
        false
    }
}

/// The strategies, by name.
///
/// The ring comes first: the driver turns to the next only when no candidate of the one
/// before passed, so every specimen the ring plans keeps that plan; the base standing still
/// comes last, for what only it plans.
pub const STRATEGIES: &[&dyn BaseStrategy] =
    &[&ring::OffsetRing, &corridor::Corridor, &stand::Stand];

/// Why no base path could be built.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum BasePathError {
    /// The ring around a specimen of several contours does not serve one of them.
    #[error("{name}: {source}")]
    Contour {
        /// Which contour, as the user knows it ("contour 1 of layer 0, line 57").
        name: String,
        /// What is wrong.
        source: Box<BasePathError>,
    },
    /// The offset of the walls split into several pieces or vanished.
    #[error(
        "the base ring at offset {offset:.3} m around the specimen is not one loop ({pieces} pieces)"
    )]
    NotOneLoop {
        /// The offset tried.
        offset: f64,
        /// How many polygons the offset produced.
        pieces: usize,
    },
    /// The polygon library failed while building the ring (a panic inside it, caught): a bug
    /// to report with the specimen, not a property of the print.
    #[error(
        "the base ring at offset {offset:.3} m could not be built: the polygon library failed \
         ({cause}); please report this with the specimen"
    )]
    Geometry {
        /// The offset tried.
        offset: f64,
        /// What the library said.
        cause: String,
    },
    /// No lateral offset puts the print inside the arm's reach.
    #[error(
        "base does not fit: no lateral offset between {from:.3} and {to:.3} m puts the nozzle \
         within the arm's reach in class {class} at heights {z_low:.3}–{z_high:.3} m"
    )]
    NoReach {
        /// Smallest offset tried (the footprint's clearance).
        from: f64,
        /// Largest offset tried.
        to: f64,
        /// The class.
        class: IkClass,
        /// Lowest tip height.
        z_low: f64,
        /// Highest tip height.
        z_high: f64,
    },
    /// No place for the base to stand still at serves the print, nor one for each contour.
    #[error("the base cannot print it standing still: {why}")]
    NoStance {
        /// Why not.
        why: &'static str,
    },
    /// The strategy proposed nothing to plan.
    #[error("the {strategy} strategy proposed no base path")]
    NoCandidate {
        /// The strategy.
        strategy: &'static str,
    },
    /// The ring does not run once around the contour: the shape has features narrower than the
    /// base can follow at this offset.
    #[error(
        "the base ring at offset {offset:.3} m does not follow the contour once around \
         (it covers {covered:.d$} m of {length:.d$} m); the specimen has features too narrow for the base",
        d = crate::types::digits::apart(*covered, &[*length], 3)
    )]
    DoesNotFollow {
        /// The offset tried.
        offset: f64,
        /// Contour length covered by the ring's projection.
        covered: f64,
        /// Contour length.
        length: f64,
    },
    /// The searched base path finds no way past a point of a contour.
    #[error(
        "{contour} ({}): no searched base path past {}{} (nozzle at ({x:.3}, {y:.3}) m): \
         {reason}",
        on_layers(*.layers),
        along(*.s, *.length),
        stretch(*.s, *.until)
    )]
    NoCorridor {
        /// Which contour.
        contour: String,
        /// The first and last layers it is printed on: its corridor keeps every layer's walls
        /// and reaches from the lowest tip height to the highest, so it binds on all of them.
        layers: (u32, u32),
        /// Arc length along it where the search is blocked, m: below 0 on an open wall's
        /// lead-in, past `length` on its lead-out.
        s: f64,
        /// The contour's length, m.
        length: f64,
        /// Where the stretch without a way past ends, m (`s` where one point binds).
        until: f64,
        /// The nozzle there, world m.
        x: f64,
        /// The nozzle there, world m.
        y: f64,
        /// What binds: reach, footprint or a limit.
        reason: String,
    },
}

/// The layers a contour is printed on, as the error names them.
fn on_layers((first, last): (u32, u32)) -> String {
    if first == last {
        format!("on layer {first}")
    } else {
        format!("on layers {first} to {last}")
    }
}

/// Where arc length `s` is on a contour `length` long: along it, or on the lead-in before its
/// start or the lead-out past its end.
fn along(s: f64, length: f64) -> String {
    if s < 0.0 {
        format!("a point {:.3} m before its start (on the lead-in)", -s)
    } else if s > length {
        format!(
            "a point {:.3} m beyond its end (on the lead-out)",
            s - length
        )
    } else {
        format!("{s:.3} m along it")
    }
}

/// How far a stretch of a contour without a searched base path runs, when it is longer than
/// a point.
fn stretch(s: f64, until: f64) -> String {
    if until > s {
        format!(" (none from {s:.3} to {until:.3} m)")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall blocked on its lead-in is named before its start, not at a negative distance
    /// along it.
    #[test]
    fn a_blocked_lead_is_named_off_the_wall_s_ends() {
        let blocked = |s: f64| {
            BasePathError::NoCorridor {
                contour: "contour 0".into(),
                layers: (0, 0),
                s,
                length: 2.0,
                until: s,
                x: 0.0,
                y: 0.0,
                reason: "out of reach".into(),
            }
            .to_string()
        };
        assert!(
            blocked(-0.144)
                .contains("past a point 0.144 m before its start (on the lead-in) (nozzle"),
            "{}",
            blocked(-0.144)
        );
        assert!(blocked(2.25).contains("past a point 0.250 m beyond its end (on the lead-out)"));
        assert!(blocked(1.5).contains("past 1.500 m along it (nozzle"));
    }
}
