//! The driver: specimen → conditioning → job → nozzle path → base path → timeline → IK →
//! checks → sink.
//!
//! It is the only module that knows the order of the stages. The base path is searched by a
//! [`BaseStrategy`](crate::pipeline::base_path::BaseStrategy); each candidate it proposes is
//! planned through every check (`search::Search`), and the first that passes is the plan.

mod execute;
mod orient;
mod park;
mod search;

use std::sync::Arc;

use serde::ser::{Serialize, SerializeStruct, Serializer};
use thiserror::Error;

use crate::io::specimen::mm;
use crate::kinematics::IkClass;
use crate::pipeline::base_path::corridor::{CorridorSurvey, survey};
use crate::pipeline::base_path::{
    BaseMemo, BaseMotion, BasePathError, BaseSummary, STRATEGIES, Setup,
};
use crate::pipeline::condition::{ConditionError, ConditionSummary, NothingLeft, condition};
use crate::pipeline::diff_ik::IkStartError;
use crate::pipeline::hose::{Direction, HoseError, HoseSummary, anchor_outside};
use crate::pipeline::job::{EmptyPrint, Job};
use crate::pipeline::nozzle_path::{BlendedContour, LayerPlan, NozzlePath, blend_job};
use crate::pipeline::timeline::{Timeline, TravelSummary};
use crate::robot::Robot;
use crate::types::{
    Clearances, InvalidOption, Location, Margins, OutputError, PlanOptions, SampleSink, Specimen,
    Violation,
};

use execute::travel_limits;
use search::{Passed, Search};

/// Why a plan failed.
#[derive(Debug, Error)]
pub enum PlanError {
    /// An option is out of range.
    #[error(transparent)]
    InvalidOption(#[from] InvalidOption),
    /// The sliced path has no layer, or a layer without contours.
    #[error(transparent)]
    Empty(#[from] EmptyPrint),
    /// Conditioning left nothing to print.
    #[error(transparent)]
    NothingLeft(#[from] NothingLeft),
    /// A layer rises less above the one under it than the nozzle must keep clear of the
    /// layers under its own: the nozzle rides on its own layer, one rise above that one.
    #[error(
        "layer {layer} rises {} mm above the one under it, less than the {} mm the nozzle \
         keeps clear of the layers under its own (collision.nozzle_layer_clearance)",
        mm(*rise),
        mm(*minimum)
    )]
    ThinLayer {
        /// The layer, as planned.
        layer: usize,
        /// Its rise above the layer under it, m.
        rise: f64,
        /// The nozzle–layer clearance, m.
        minimum: f64,
    },
    /// Conditioning failed inside (a bug), with the cause.
    #[error("{cause}")]
    Conditioning {
        /// What failed.
        cause: String,
    },
    /// No base path clears the specimen, or none puts the print inside the arm's reach.
    #[error("{}", prefixed(.0))]
    BasePath(#[from] BasePathError),
    /// The first sample cannot be reached.
    #[error("start of the print ({at}): {source}")]
    Start {
        /// The IK failure.
        source: IkStartError,
        /// Where.
        at: Box<Location>,
    },
    /// A check failed.
    #[error("{0}")]
    Violation(Box<Violation>),
    /// The hose winds around the specimen beyond its limit.
    #[error(transparent)]
    Hose(#[from] HoseError),
    /// The floor does not cover the print or the base, or tilts too much under the base.
    #[error(transparent)]
    Floor(#[from] crate::floor::FloorError),
    /// The sink failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl From<ConditionError> for PlanError {
    fn from(e: ConditionError) -> PlanError {
        match e {
            ConditionError::NothingLeft(n) => PlanError::NothingLeft(n),
            failed @ ConditionError::Failed { .. } => PlanError::Conditioning {
                cause: failed.to_string(),
            },
        }
    }
}

/// A refused plan: the error reported and, when the searched base path was tried, the
/// failure of its candidate that got furthest, which the corridor's drawing takes apart
/// (that candidate's corridor, not the search's first).
#[derive(Debug)]
pub struct Refusal {
    /// What the plan reports.
    pub error: PlanError,
    /// The search's furthest failure: the one reported, or under `auto` the search's beside
    /// the ring's.
    pub search: Option<Box<SearchFailure>>,
    /// The last resort whose failure is the one reported, as its place in [`STRATEGIES`]
    /// (kept small: every result of the pipeline carries a `Refusal`'s room).
    last_resort: Option<u8>,
}

impl Refusal {
    /// The last resort whose failure is the one reported (see
    /// [`BaseStrategy::last_resort`](crate::pipeline::base_path::BaseStrategy::last_resort)),
    /// if it is: the others did not get into the print, so the hints re-plan on it alone.
    pub fn last_resort(&self) -> Option<&'static str> {
        self.last_resort.map(|i| STRATEGIES[usize::from(i)].name())
    }
}

/// The searched base path's candidate failure that got furthest (see [`Refusal`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SearchFailure {
    /// Its candidate's number (1: the search's first), as [`corridor_survey`] takes it.
    pub candidate: usize,
    /// Its error, as the plan would report it.
    pub message: String,
    /// Where on the print it failed, when a sample failed a check or the start could not be
    /// reached: a failure the corridor itself does not show.
    pub at: Option<Location>,
    /// Whether it is the error the plan reports (under `auto` the ring's failure is, unless
    /// the ring could not be built).
    pub reported: bool,
}

impl From<PlanError> for Refusal {
    fn from(error: PlanError) -> Refusal {
        Refusal {
            error,
            search: None,
            last_resort: None,
        }
    }
}

/// The refusal reads as its error: the search's failure is for the drawing.
impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

impl std::error::Error for Refusal {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.error.source()
    }
}

/// A base-path failure as the plan reports it: reach speaks for itself, the rest is the base
/// path's.
fn prefixed(e: &BasePathError) -> String {
    match e {
        BasePathError::NoReach { .. } => e.to_string(),
        e => format!("base path: {e}"),
    }
}

/// What a print takes, as a crew plans the pour: the bead's section times the nozzle path
/// extruded in the trajectory (between consecutive extruding samples), the mass at the robot
/// file's density, and the pump rate that lays it in the time the flow is on.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Material {
    /// Width of the bead, m (the robot file's `process.bead_width`).
    pub bead_width_m: f64,
    /// Layer height, m: the option's, or a sliced file's tallest layer.
    pub layer_height_m: f64,
    /// Nozzle path extruded, m.
    pub extruded_length_m: f64,
    /// Bead volume, m³: each layer's extruded length × bead width × that layer's height (on an
    /// uneven floor, the levelling bead's height where it is laid).
    pub volume_m3: f64,
    /// Density the mass is computed at, kg/m³ (the robot file's `process.density`).
    pub density_kg_m3: f64,
    /// Mass of the bead, kg.
    pub mass_kg: f64,
    /// Mean pump rate while the flow is on, L/min.
    pub pump_rate_l_per_min: f64,
    /// From the first bead to the last, s.
    pub print_time_s: f64,
    /// Of it, with the flow on, s.
    pub flow_time_s: f64,
    /// Of it, with the flow off (leads and travel moves), s.
    pub flow_off_time_s: f64,
}

impl Material {
    /// From the metres extruded in each layer (`extruded[k]`) and each layer's height, or on
    /// an uneven floor the same metres times their beads' heights (`section[k]`, m²), and the
    /// flow's times.
    fn new(
        robot: &Robot,
        opts: &PlanOptions,
        (extruded, section): (&[f64], &[f64]),
        heights: impl Fn(u32) -> f64,
        (print_time, flow_time, off_time): (f64, f64, f64),
    ) -> Material {
        let bead = robot.process.bead_width;
        let volume: f64 = if section.is_empty() {
            extruded
                .iter()
                .enumerate()
                .map(|(k, l)| l * bead * heights(k as u32))
                .sum()
        } else {
            section.iter().map(|a| a * bead).sum()
        };
        let density = robot.process.density;
        Material {
            bead_width_m: bead,
            layer_height_m: opts.layer_height,
            extruded_length_m: extruded.iter().sum(),
            volume_m3: volume,
            density_kg_m3: density,
            mass_kg: volume * density,
            pump_rate_l_per_min: if flow_time > 0.0 {
                volume * 1e3 / (flow_time / 60.0)
            } else {
                0.0
            },
            print_time_s: print_time,
            flow_time_s: flow_time,
            flow_off_time_s: off_time,
        }
    }
}

/// Start and end of one layer.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LayerTiming {
    /// Layer, 0-based.
    pub layer: u32,
    /// First sample time, s.
    pub start: f64,
    /// Time of the last sample of the layer, s.
    pub end: f64,
    /// Nozzle tip height, m.
    pub z: f64,
}

/// What a successful plan found.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanSummary {
    /// Duration, s.
    pub duration: f64,
    /// Number of samples.
    pub samples: usize,
    /// Sample rate, Hz.
    pub rate: f64,
    /// Nozzle speed used, m/s.
    pub speed: f64,
    /// Largest distance between the nozzle path and the drawing's corners, from blending, m.
    pub corner_deviation: f64,
    /// What the base-path strategy found.
    pub base: BaseSummary,
    /// The strategy that found the base path (`ring` or `search`).
    pub base_path: &'static str,
    /// Which of that strategy's candidates passed (1: its first; not in the report).
    pub base_candidate: usize,
    /// Why the search found it when the ring might have (`--base-path auto`): the ring's
    /// failure. `None` when the ring served, or the strategy was the only one allowed.
    pub base_path_fallback: Option<String>,
    /// Length of the distinct contours, m (on one layer, for a drawing).
    pub contour_length: f64,
    /// Whether every contour is closed.
    pub contour_closed: bool,
    /// Number of distinct contours (over all layers, for a sliced path).
    pub contours: usize,
    /// The travel moves between contours.
    pub travel: TravelSummary,
    /// Time with the flow off between the first and the last extruding sample, s: the leads
    /// and travel moves between contours (and between the passes of an open wall).
    pub extrusion_off_time: f64,
    /// How far the base backs straight off the print before the move to park, m: 0 unless
    /// that move would come down on the print from where the base stands (see `plan::park`).
    pub park_back_off: f64,
    /// The IK class printed in.
    pub ik_class: IkClass,
    /// Arm joints at the first sample, rad.
    pub start_joints: [f64; 6],
    /// Per-layer timing.
    pub layers: Vec<LayerTiming>,
    /// What the print takes: material, pump rate and time.
    pub material: Material,
    /// The hose: its winding around the specimen, its reach, each layer's direction.
    pub hose: HoseSummary,
    /// Worst margins.
    pub margins: Margins,
    /// Minimum 3D clearance of each pair class, with where it occurred.
    pub clearances: Clearances,
    /// What conditioning did to the contours before planning.
    pub conditioning: ConditionSummary,
    /// The uneven floor (`--floor`): how the layers level out, how the base stands. Left out
    /// of the report without one.
    pub floor: Option<crate::floor::FloorSummary>,
}

/// The report's `plan` object (report version 1): the base fields sit among the others, as
/// `base_offset`, `base_offset_source` and `base_path_length`; `base_path_fallback` only
/// when the search took over from the ring, and `base_path_cuts` only where it cut a wall into
/// stretches printed from different sides, and `park_back_off` only where the base backs off
/// the print before parking, so a report of a plan the ring serves keeps its form.
impl Serialize for PlanSummary {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut s = serializer.serialize_struct("PlanSummary", 25)?;
        s.serialize_field("duration", &self.duration)?;
        s.serialize_field("samples", &self.samples)?;
        s.serialize_field("rate", &self.rate)?;
        s.serialize_field("speed", &self.speed)?;
        s.serialize_field("corner_deviation", &self.corner_deviation)?;
        s.serialize_field("base_offset", &self.base.offset)?;
        s.serialize_field("base_offset_source", &self.base.offset_source)?;
        s.serialize_field("contour_length", &self.contour_length)?;
        s.serialize_field("contour_closed", &self.contour_closed)?;
        s.serialize_field("contours", &self.contours)?;
        s.serialize_field("base_path_length", &self.base.path_length)?;
        s.serialize_field("base_path", &self.base_path)?;
        match &self.base_path_fallback {
            Some(why) => s.serialize_field("base_path_fallback", why)?,
            None => s.skip_field("base_path_fallback")?,
        }
        if self.base.cuts.is_empty() {
            s.skip_field("base_path_cuts")?;
        } else {
            s.serialize_field("base_path_cuts", &self.base.cuts)?;
        }
        s.serialize_field("travel", &self.travel)?;
        s.serialize_field("extrusion_off_time", &self.extrusion_off_time)?;
        if self.park_back_off > 0.0 {
            s.serialize_field("park_back_off", &self.park_back_off)?;
        } else {
            s.skip_field("park_back_off")?;
        }
        s.serialize_field("ik_class", &self.ik_class)?;
        s.serialize_field("start_joints", &self.start_joints)?;
        s.serialize_field("layers", &self.layers)?;
        s.serialize_field("material", &self.material)?;
        s.serialize_field("hose", &self.hose)?;
        s.serialize_field("margins", &self.margins)?;
        s.serialize_field("clearances", &self.clearances)?;
        s.serialize_field("conditioning", &self.conditioning)?;
        match &self.floor {
            Some(f) => s.serialize_field("floor", f)?,
            None => s.skip_field("floor")?,
        }
        s.end()
    }
}

/// Plans `specimen` on `robot`, streaming every checked sample into `sink`.
///
/// Base-path candidates are planned in turn into `sink`, which is restarted after each one
/// that fails. Nothing is reported as a success unless every sample passed every check; on
/// error the sink holds a failed attempt and must be discarded, and the refusal names the
/// searched candidate that got furthest, for the drawing.
pub fn plan(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    sink: &mut dyn SampleSink,
) -> Result<PlanSummary, Refusal> {
    let (
        Passed {
            timeline,
            run,
            base,
            strategy,
            number,
            fallback,
        },
        conditioning,
    ) = first_passing(specimen, robot, opts, sink, false, None)?;
    let contours = timeline.nozzle_path().contours();
    Ok(PlanSummary {
        duration: run.duration,
        samples: run.samples,
        rate: timeline.rate(),
        speed: timeline.speed(),
        corner_deviation: contours
            .iter()
            .map(BlendedContour::deviation)
            .fold(0.0, f64::max),
        base,
        base_path: strategy,
        base_candidate: number,
        base_path_fallback: fallback,
        contour_length: contours.iter().map(BlendedContour::length).sum(),
        contour_closed: contours.iter().all(BlendedContour::is_closed),
        contours: contours.len(),
        travel: timeline.travel_summary(),
        extrusion_off_time: run.extrusion_off_time,
        park_back_off: run.park_back_off,
        ik_class: robot.ik_class,
        start_joints: run.start_joints.into(),
        material: Material::new(
            robot,
            opts,
            (&run.extruded, &run.extruded_section),
            |k| timeline.nozzle_path().layer_height(k),
            (run.print_time, run.flow_time, run.extrusion_off_time),
        ),
        hose: run.winding.summary(directions(timeline.nozzle_path())),
        layers: run.layers,
        margins: run.margins,
        clearances: run.clearances,
        conditioning,
        floor: timeline
            .levelling()
            .map(|l| l.summary(run.floor_tilt, robot.base.max_floor_tilt_deg)),
    })
}

/// Each layer's direction as printed: its closed contours' way round, or open.
fn directions(nozzle: &NozzlePath) -> Vec<Direction> {
    let contours = nozzle.contours();
    nozzle
        .layers()
        .iter()
        .map(|l| {
            if !l.contours.iter().any(|p| contours[p.path].is_closed()) {
                Direction::Open
            } else if l.reversed {
                Direction::Cw
            } else {
                Direction::Ccw
            }
        })
        .collect()
}

/// Whether `opts` plans `specimen`: the same base-path candidates as [`plan`] through every
/// check at `opts.rate`, so the answer is the plan's, with nothing written and collisions
/// looked at for violations only (the minima are not kept). The searches of `diagnose` ask
/// only this, and the speed search the worst margins of a plan that passes (the plan's, but
/// for `base_clearance`, which a dry run keeps only as an upper bound of its minimum; the
/// collision minima are not among them).
pub fn feasible(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
) -> Result<Margins, PlanError> {
    dry_run(specimen, robot, opts, &mut ())
}

/// [`feasible`], keeping in `memo` what does not depend on the nozzle speed, for dry runs
/// of the same specimen by the same robot at other speeds (the searches' dry runs): the
/// answer is the one without it. A memo serves one robot, unchanged, for its whole life
/// ([`BaseMemo`]).
pub fn feasible_in(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    memo: &BaseMemo,
) -> Result<Margins, PlanError> {
    dry_run_in(specimen, robot, opts, &mut (), Some(memo))
}

/// [`feasible`], with every sample handed to `sink` (a sink's error stops the run: that is how
/// a dry run no longer needed is stopped).
pub fn dry_run(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    sink: &mut dyn SampleSink,
) -> Result<Margins, PlanError> {
    dry_run_in(specimen, robot, opts, sink, None)
}

/// [`dry_run`], keeping in `memo` what does not depend on the speed (see [`feasible_in`]).
pub fn dry_run_in(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    sink: &mut dyn SampleSink,
    memo: Option<&BaseMemo>,
) -> Result<Margins, PlanError> {
    first_passing(specimen, robot, opts, sink, true, memo)
        .map(|(p, _)| p.run.margins)
        .map_err(|r| r.error)
}

/// The plan's one clock over `job` and `base`, sampled at `rate`.
fn timeline(job: &Job, base: Arc<dyn BaseMotion>, setup: &Setup, rate: f64) -> Timeline {
    let (robot, opts) = (setup.robot, setup.options);
    let nozzle = NozzlePath::new(
        blend_job(job, opts.corner_radius),
        job.layers.clone(),
        setup.layers,
    );
    Timeline::new(
        nozzle,
        base,
        opts.speed,
        rate,
        robot.process.lead_time,
        &travel_limits(robot, opts.speed),
        setup.levelling.clone(),
    )
}

/// How `job`'s layers level out over the options' floor, if there is one: from the floor
/// under everything the nozzle prints, every layer's contours and their leads (each pass of
/// the nozzle path laid out by `layers`, sampled at a quarter of the grid's spacing), every
/// point of which the floor must cover. From the first layer alone, a later layer or a lead
/// over higher floor would come down on it.
fn levelling(
    job: &Job,
    opts: &PlanOptions,
    robot: &Robot,
    layers: LayerPlan,
) -> Result<Option<crate::floor::Levelling>, PlanError> {
    let Some(floor) = &opts.floor else {
        return Ok(None);
    };
    let (_, spacing) = floor.shape();
    let step = 0.25 * spacing[0].min(spacing[1]);
    let path = NozzlePath::new(
        blend_job(job, opts.corner_radius),
        job.layers.clone(),
        layers,
    );
    let passes = path.passes();
    let mut points = Vec::new();
    for (k, pass) in passes.iter().enumerate() {
        let span = pass.length + 2.0 * pass.lead;
        let parts = (span / step).ceil().max(1.0) as usize;
        for j in 0..=parts {
            let p = path
                .at(pass, -pass.lead + span * (j as f64 / parts as f64))
                .point;
            points.push((nalgebra::Point2::new(p.x, p.y), k));
        }
    }
    Ok(Some(crate::floor::Levelling::new(
        floor.clone(),
        &points,
        |k| {
            let pass = &passes[k];
            format!(
                "{} (layer {}, its leads included)",
                job.names[pass.path], pass.layer
            )
        },
        job.layers[0].z,
        job.layer_height,
        robot.process.floor_bead_growth,
    )?))
}

/// The job of a conditioned `specimen`.
fn job_of(specimen: &Specimen, opts: &PlanOptions) -> Result<Job, PlanError> {
    Ok(Job::new(
        &specimen.sliced(opts.layers, opts.layer_height),
        matches!(specimen, Specimen::Drawing(_)),
    )?)
}

/// What the base-path strategies need to know of `job` besides it.
fn setup_of<'a>(
    job: &Job,
    robot: &'a Robot,
    opts: &'a PlanOptions,
    memo: Option<&'a BaseMemo>,
) -> Result<Setup<'a>, PlanError> {
    let layers = LayerPlan {
        speed: opts.speed,
        ramp: robot.process.layer_ramp,
        lead: 0.5 * opts.speed * robot.process.lead_time,
        lift: opts.hop,
    };
    Ok(Setup {
        robot,
        options: opts,
        layers,
        levelling: levelling(job, opts, robot, layers)?,
        memo,
    })
}

/// The searched base path's corridor for `specimen` (as [`plan`] searches it) at its
/// candidate `number` (the plan's [`PlanSummary::base_candidate`], or a refusal's
/// [`SearchFailure::candidate`]), for the drawing of the path and where it breaks.
pub fn corridor_survey(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    number: usize,
) -> Result<CorridorSurvey, PlanError> {
    opts.validate()?;
    let conditioned = condition(specimen, &robot.conditioning)?;
    let job = job_of(&conditioned.specimen, opts)?;
    Ok(survey(&job, &setup_of(&job, robot, opts, None)?, number))
}

/// The plan of `specimen`, once conditioned, on the first base path that passes (a `dry` run
/// into `sink`, see [`execute`]), and what conditioning did.
fn first_passing(
    specimen: &Specimen,
    robot: &Robot,
    opts: &PlanOptions,
    sink: &mut dyn SampleSink,
    dry: bool,
    memo: Option<&BaseMemo>,
) -> Result<(Passed, ConditionSummary), Refusal> {
    opts.validate().map_err(PlanError::from)?;
    let conditioned = condition(specimen, &robot.conditioning).map_err(PlanError::from)?;
    let job = job_of(&conditioned.specimen, opts)?;
    let minimum = robot.collision.params.nozzle_layer_clearance;
    if let Some((layer, rise)) = thin_layer(job.layers.iter().map(|l| l.z), minimum) {
        return Err(PlanError::ThinLayer {
            layer,
            rise,
            minimum,
        }
        .into());
    }
    anchor_outside(opts.hose_anchor, &job.contours, robot.process.bead_width)
        .map_err(PlanError::from)?;
    let setup = setup_of(&job, robot, opts, memo)?;
    // The strategies in turn (the ring first), until one finds a plan. When none does, the
    // first strategy's failure is the one reported (so a specimen refused today keeps its
    // message), unless it could not even build its base path: then the later strategy's
    // failure says more. A last resort's failure is reported only where it got into the
    // print and the one kept did not start it: a limit met on the fifth column says what to
    // change, the ring's start out of reach does not.
    //
    // A given base offset is the ring's own parameter: with one, `auto` is the ring alone.
    let choice = opts.base_path.given_offset(opts.base_offset);
    //
    // The searched base path's failure is kept for the drawing of its corridor, reported or
    // not.
    // The failure kept, and its strategy's place in `STRATEGIES`.
    let mut first_error: Option<(PlanError, usize)> = None;
    let mut searched: Option<SearchFailure> = None;
    for (at, strategy) in STRATEGIES
        .iter()
        .enumerate()
        .filter(|(_, s)| choice.allows(s.name()))
    {
        let mut search = Search::new(&job, &setup, sink, dry, strategy.name());
        let outcome = match strategy.search(&job, &setup, &mut search) {
            Ok(()) => search.finish(),
            Err(e) => Err((PlanError::from(e), None)),
        };
        match outcome {
            Ok(mut passed) => {
                passed.fallback = first_error.map(|(e, _)| e.to_string());
                return Ok((passed, conditioned.summary));
            }
            Err((e @ PlanError::Output(_), _)) => return Err(e.into()),
            Err((e, number)) => {
                if let (SEARCH, Some(candidate)) = (strategy.name(), number) {
                    searched = Some(SearchFailure {
                        candidate,
                        message: e.to_string(),
                        at: location(&e).cloned(),
                        reported: false,
                    });
                }
                match &first_error {
                    None => first_error = Some((e, at)),
                    Some((kept, _)) if strategy.last_resort() => {
                        if search::reached(&e) > 0.0 && search::reached(kept) <= 0.0 {
                            first_error = Some((e, at))
                        }
                    }
                    Some((PlanError::BasePath(b), _))
                        if !matches!(b, BasePathError::NoReach { .. }) =>
                    {
                        first_error = Some((e, at))
                    }
                    Some(_) => {}
                }
            }
        }
    }
    let (error, at) = first_error.expect("every --base-path choice allows a strategy");
    let by = STRATEGIES[at];
    Err(Refusal {
        error,
        search: searched.map(|s| {
            Box::new(SearchFailure {
                reported: by.name() == SEARCH,
                ..s
            })
        }),
        last_resort: u8::try_from(at).ok().filter(|_| by.last_resort()),
    })
}

/// The first layer that rises less than `minimum` above the one under it, by more than a
/// nanometre (heights are read to the micrometre, and a difference of two of them is not exact
/// in binary), and its rise.
pub fn thin_layer(z: impl IntoIterator<Item = f64>, minimum: f64) -> Option<(usize, f64)> {
    let z: Vec<f64> = z.into_iter().collect();
    z.windows(2)
        .enumerate()
        .map(|(k, w)| (k + 1, w[1] - w[0]))
        .find(|&(_, rise)| rise < minimum - 1e-9)
}

/// The searched base path's strategy name, as [`PlanSummary::base_path`] gives it.
const SEARCH: &str = "search";

/// Where on the print `e` happened, when a sample failed.
fn location(e: &PlanError) -> Option<&Location> {
    match e {
        PlanError::Violation(v) => Some(&v.at),
        PlanError::Start { at, .. } => Some(at),
        _ => None,
    }
}
