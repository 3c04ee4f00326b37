//! The pipeline driver: drawing → nozzle path → base path → timeline → IK → checks → sink.
//!
//! Samples are produced, checked and handed to the sink one at a time, with a window of three
//! so velocities are central differences. Memory is bounded by the contour, never by the length
//! of the print.

use nalgebra::{Point3, Vector3};
use serde::Serialize;
use thiserror::Error;

use crate::base_path::{BasePath, BasePathError, BasePathParams};
use crate::checks::{
    Checker, Clearance2d, Location, Margins, SampleContext, Thresholds, Violation, joint_velocity,
};
use crate::diff_ik::{DiffIk, IkParams, IkSample, IkStartError, nozzle_down};
use crate::error::exit_code;
use crate::kinematics::{BasePose, IkClass, Joints, base_transform};
use crate::nozzle_path::{LayerPlan, NozzlePath};
use crate::robot::Robot;
use crate::specimen::{Contour, Drawing};
use crate::timeline::{Setpoint, Timeline, base_velocity};
use crate::trajectory::{OutputError, Sample, SampleSink};

/// What to plan. Every field has a default in the robot file's `[process]` table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PlanOptions {
    /// Number of layers.
    pub layers: u32,
    /// Layer height, m.
    pub layer_height: f64,
    /// Nozzle speed while extruding, m/s.
    pub speed: f64,
    /// Output sample rate, Hz.
    pub rate: f64,
    /// Lateral distance from the nozzle path to the base centre, m; `None` chooses it from the
    /// arm's reach.
    pub base_offset: Option<f64>,
}

impl PlanOptions {
    /// The robot's process defaults, for `layers` layers.
    pub fn defaults(robot: &Robot, layers: u32) -> PlanOptions {
        PlanOptions {
            layers,
            layer_height: robot.process.layer_height,
            speed: robot.process.speed,
            rate: robot.process.rate,
            base_offset: robot.planning.base_offset,
        }
    }

    /// Rejects values that cannot describe a print.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(PlanError::InvalidOption {
                name,
                value,
                reason,
            })
        };
        if self.layers == 0 {
            return bad("layers", 0.0, "at least one layer is needed");
        }
        if self.layers > 100_000 {
            return bad("layers", self.layers as f64, "more than 100000 layers is not a print");
        }
        if !(self.layer_height > 0.0 && self.layer_height <= 0.2) {
            return bad("layer height", self.layer_height, "must be in (0, 0.2] m");
        }
        if !(self.speed > 0.0 && self.speed <= 2.0) {
            return bad("speed", self.speed, "must be in (0, 2] m/s");
        }
        if !(self.rate >= 1.0 && self.rate <= 10_000.0) {
            return bad("rate", self.rate, "must be in [1, 10000] Hz");
        }
        if let Some(d) = self.base_offset
            && !(d > 0.0 && d < 5.0)
        {
            return bad("base offset", d, "must be in (0, 5) m");
        }
        Ok(())
    }
}

/// Why a plan failed.
#[derive(Debug, Error)]
pub enum PlanError {
    /// An option is out of range.
    #[error("invalid {name} {value}: {reason}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The planner prints exactly one contour.
    #[error("the drawing has {count} contours; this planner prints exactly one")]
    ContourCount {
        /// How many there are.
        count: usize,
    },
    /// No base path clears the specimen.
    #[error("base path: {0}")]
    BasePath(#[from] BasePathError),
    /// No base offset puts the print inside the arm's reach.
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
    /// The first sample cannot be reached.
    #[error("start of the print ({at}): {source}")]
    Start {
        /// The IK failure.
        source: IkStartError,
        /// Where.
        at: Location,
    },
    /// A check failed.
    #[error("{0}")]
    Violation(Box<Violation>),
    /// The sink failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl PlanError {
    /// The documented exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            PlanError::InvalidOption { .. } => exit_code::USAGE,
            PlanError::ContourCount { .. } => exit_code::SPECIMEN,
            PlanError::Output(_) => exit_code::OUTPUT,
            _ => exit_code::INFEASIBLE,
        }
    }
}

/// Start and end of one layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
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

/// Where the base offset came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OffsetSource {
    /// Chosen from the arm's reach.
    Reach,
    /// Given by the robot file or the command line.
    Given,
}

/// What a successful plan found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanSummary {
    /// Duration, s.
    pub duration: f64,
    /// Number of samples.
    pub samples: usize,
    /// Sample rate, Hz.
    pub rate: f64,
    /// Nozzle speed used, m/s.
    pub speed: f64,
    /// Lateral base offset, m.
    pub base_offset: f64,
    /// Where it came from.
    pub base_offset_source: OffsetSource,
    /// Contour length, m.
    pub contour_length: f64,
    /// Whether the contour is closed.
    pub contour_closed: bool,
    /// Length of the base ring or side path, m.
    pub base_path_length: f64,
    /// The IK class printed in.
    pub ik_class: IkClass,
    /// Arm joints at the first sample, rad.
    pub start_joints: [f64; 6],
    /// Per-layer timing.
    pub layers: Vec<LayerTiming>,
    /// Worst margins.
    pub margins: Margins,
}

/// Plans `drawing` on `robot`, streaming every checked sample into `sink`.
///
/// Nothing is reported as a success unless every sample passed every check; on error the
/// sink has received a prefix of the samples and must be discarded.
pub fn plan(
    drawing: &Drawing,
    robot: &Robot,
    opts: &PlanOptions,
    sink: &mut dyn SampleSink,
) -> Result<PlanSummary, PlanError> {
    opts.validate()?;
    let contour = single_contour(drawing)?;
    let layers = LayerPlan {
        layers: opts.layers,
        layer_height: opts.layer_height,
        speed: opts.speed,
        ramp: robot.process.layer_ramp,
    };
    let nozzle = NozzlePath::new(&contour, layers);
    let (offset, source) = match opts.base_offset {
        Some(d) => (d, OffsetSource::Given),
        None => (
            comfortable_offset(robot, nozzle.layer_z(0), nozzle.layer_z(opts.layers - 1))?,
            OffsetSource::Reach,
        ),
    };
    let base = BasePath::new(
        &contour,
        BasePathParams {
            offset,
            fillet: robot.planning.corner_fillet,
            window: robot.planning.sync_window,
        },
    )?;
    let timeline = Timeline::new(nozzle, base, opts.speed, opts.rate);
    let clearance = Clearance2d::new(
        timeline.nozzle_path().contour().points(),
        robot.process.bead_width,
        robot.base.length,
        robot.base.width,
    );
    let mut checker = Checker::new(
        &robot.arm,
        &robot.joint_names,
        robot.ik_class,
        robot.base.max_velocity,
        Thresholds {
            max_tracking_error: robot.planning.max_tracking_error,
            max_axis_error: robot.planning.max_orientation_error,
            min_base_clearance: robot.planning.base_clearance,
        },
        &clearance,
    );
    let params = IkParams {
        damping: robot.planning.ik_damping,
        centring_rate: robot.planning.ik_gain,
        dt: timeline.dt(),
    };
    let to_base = |sp: &Setpoint| -> Point3<f64> {
        base_transform(&sp.base, robot.base.link_height).inverse_transform_point(&sp.nozzle)
    };

    let first = timeline.setpoint(0);
    let mut ik = DiffIk::start(&robot.arm, robot.ik_class, &to_base(&first), params).map_err(
        |source| PlanError::Start {
            source,
            at: Location {
                t: 0.0,
                sample: 0,
                layer: 0,
                along: first.s,
                x: first.nozzle.x,
                y: first.nozzle.y,
                joint: None,
            },
        },
    )?;
    let start_joints = *ik.joints();
    let n = timeline.len();
    // Window of three (setpoint, IK result): previous, current, next.
    let mut prev = (first, ik.evaluate(&to_base(&first)));
    let mut cur = prev;
    let mut layer_times: Vec<LayerTiming> = Vec::new();
    for i in 0..n {
        let next = if i + 1 < n {
            let sp = timeline.setpoint(i + 1);
            (sp, ik.step(&to_base(&sp)))
        } else {
            cur
        };
        let sample = assemble(&prev, &cur, &next);
        checker
            .check(
                &sample,
                &SampleContext {
                    index: i,
                    along: cur.0.s,
                    position_error: cur.1.position_error,
                    axis_error: cur.1.axis_error,
                    manipulability: cur.1.manipulability,
                },
            )
            .map_err(PlanError::Violation)?;
        sink.push(&sample)?;
        match layer_times.last_mut() {
            Some(l) if l.layer == sample.layer => l.end = sample.t,
            _ => layer_times.push(LayerTiming {
                layer: sample.layer,
                start: sample.t,
                end: sample.t,
                z: timeline.nozzle_path().layer_z(sample.layer),
            }),
        }
        prev = cur;
        cur = next;
    }
    Ok(PlanSummary {
        duration: timeline.duration(),
        samples: n,
        rate: timeline.rate(),
        speed: timeline.speed(),
        base_offset: offset,
        base_offset_source: source,
        contour_length: timeline.nozzle_path().contour().length(),
        contour_closed: contour.closed,
        base_path_length: timeline.base_path().length(),
        ik_class: robot.ik_class,
        start_joints: start_joints.into(),
        layers: layer_times,
        margins: checker.into_margins(),
    })
}

/// The sample at the middle of a window, with central-difference velocities.
fn assemble(
    prev: &(Setpoint, IkSample),
    cur: &(Setpoint, IkSample),
    next: &(Setpoint, IkSample),
) -> Sample {
    let span = next.0.t - prev.0.t;
    let (base_vel, arm_vel) = if span > 0.0 {
        (
            base_velocity(&prev.0.base, &next.0.base, span),
            joint_velocity(&prev.1.q, &next.1.q, span),
        )
    } else {
        (Vector3::zeros(), Joints::zeros())
    };
    Sample {
        t: cur.0.t,
        layer: cur.0.layer,
        extruding: cur.0.extruding,
        base: cur.0.base,
        arm: cur.1.q,
        base_vel,
        arm_vel,
        nozzle: cur.0.nozzle,
    }
}

/// The one contour to print, closed contours turned counter-clockwise so the base runs
/// outside them.
fn single_contour(drawing: &Drawing) -> Result<Contour, PlanError> {
    let [contour] = drawing.contours.as_slice() else {
        return Err(PlanError::ContourCount {
            count: drawing.contours.len(),
        });
    };
    let mut contour = contour.clone();
    if contour.closed && !contour.is_ccw() {
        contour.points.reverse();
    }
    Ok(contour)
}

/// The lateral base offset at which the arm is most dexterous over the print's heights.
///
/// Offsets start at the smallest that keeps the footprint clear of the bead (plus a 2 cm
/// allowance for the corners) and run outward in 1 cm steps, while the arm can still reach.
/// Each is scored by the smallest manipulability over the lowest and highest layer, with the
/// nozzle abeam and up to a synchronisation window ahead or behind (where it is at corners),
/// and the best score wins. The offset therefore follows from the robot's geometry, not from a
/// constant.
pub fn comfortable_offset(robot: &Robot, z_low: f64, z_high: f64) -> Result<f64, PlanError> {
    let from = 0.5 * robot.base.width
        + 0.5 * robot.process.bead_width
        + robot.planning.base_clearance
        + 0.02;
    let to = from + 1.0;
    let w = robot.planning.sync_window;
    let base = base_transform(
        &BasePose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        robot.base.link_height,
    );
    let score = |d: f64| -> f64 {
        let mut worst = f64::INFINITY;
        for z in [z_low, z_high] {
            for along in [-w, 0.0, w] {
                let target = base.inverse_transform_point(&Point3::new(along, d, z));
                let best = (0..36)
                    .filter_map(|k| {
                        let psi = k as f64 * std::f64::consts::TAU / 36.0;
                        robot.arm.inverse(&nozzle_down(&target, psi))[robot.ik_class.index()]
                    })
                    .map(|q| {
                        let (_, j) = robot.arm.tip_pose_and_jacobian(&q);
                        let jt = j.fixed_rows::<5>(0).into_owned();
                        (jt * jt.transpose()).determinant().max(0.0).sqrt()
                    })
                    .fold(0.0, f64::max);
                worst = worst.min(best);
            }
        }
        worst
    };
    let mut best = (0.0, from);
    let mut d = from;
    while d <= to + 1e-9 {
        let s = score(d);
        if s > best.0 {
            best = (s, d);
        }
        d += 0.01;
    }
    if best.0 <= 0.0 {
        return Err(PlanError::NoReach {
            from,
            to,
            class: robot.ik_class,
            z_low,
            z_high,
        });
    }
    Ok((best.1 * 1000.0).round() / 1000.0)
}
