//! Re-checking a trajectory file from the file alone, for files from another version of the
//! planner or edited by hand.
//!
//! The planner's own checks ([`crate::check`]) see the IK solver's internals; these see only
//! the CSV columns and the robot, so they must rebuild every quantity from them:
//!
//! - **period**: row `i` is at `t = i · dt`, one fixed `dt` (a dropped row shows here);
//! - **joint position** and **joint velocity** limits (the URDF's), **base velocity** limits
//!   (the robot file's, in the base frame);
//! - **continuity**: no joint or base axis moves further in one period than its velocity limit
//!   allows, and the layer never goes back or skips;
//! - **velocity columns**: they are the central differences of the positions, as the format
//!   says (a value edited by hand breaks this at its neighbours);
//! - **IK class**: [`Arm::class_of`](crate::kinematics::Arm::class_of) at every row is the
//!   robot's printing class;
//! - **nozzle speed**: while extruding the nozzle covers the same 3D distance every period on
//!   straight stretches and never more anywhere (a chord is never longer than its arc); on an
//!   uneven floor the same in the plane, where the path keeps its timing over a flat floor;
//! - **tip position**: the nine joint columns replayed through the kinematics put the tip on
//!   the `nozzle_*` columns within the robot's tracking tolerance, nozzle pointing down;
//! - **base clearance**: needs the specimen drawing; without one it is reported as not
//!   checked, never as passed;
//! - **walls printed**, **bead on walls** and **layer heights**, with the specimen too: every
//!   wall of every layer lies under the bead of an extruding row of that layer, and every
//!   extruding row is on a wall of its layer, at its layer's height (`coverage`);
//! - on an uneven floor, the base's stance, the first layer's height and every later bead's
//!   (`floor`).
//!
//! Each check is one function from a [`Context`] to a [`CheckOutcome`], and [`verify`] calls
//! them in turn; collisions are replayed with the planner's own checker, the base clearance
//! measured by verify's own geometry (`plane`), each row's place along its contour found
//! there with the shared polyline projection (`geometry::polyline`).

mod coverage;
mod floor;
mod plane;
mod speed;

pub use floor::OnFloor;

use std::fmt;
use std::sync::Arc;

use nalgebra::{Point2, Vector3};
use serde::Serialize;
use thiserror::Error;

use crate::check::collision::CollisionChecker;
use crate::floor::Floor;
use crate::geometry::polyline::Polyline;
use crate::io::trajectory::Trajectory;
use crate::kinematics::{Stance, base_transform_at};
use crate::pipeline::condition::{ConditionError, condition};
use crate::robot::ClearanceClass;
use crate::robot::Robot;
use crate::types::Breach;
use crate::types::Sample;
use crate::types::digits::versus;
use crate::types::{Contour, Specimen};
use crate::types::{Extreme, Location};

/// Relative tolerance on the period: the writer puts row `i` at `i / rate` exactly, so only
/// rounding separates it from `i · dt`.
const PERIOD_TOLERANCE: f64 = 1e-6;

/// Relative tolerance on quantities the file must reproduce exactly up to rounding (the
/// velocity columns, the per-period nozzle travel).
const EXACT_TOLERANCE: f64 = 1e-6;

/// How far from its park configuration a plan's arm may start or end, rad: the planner's
/// moves to and from park end on it exactly.
const PARK_TOLERANCE: f64 = 1e-6;

/// Why a trajectory cannot be verified at all (as opposed to failing a check).
#[derive(Debug, Error)]
pub enum VerifyError {
    /// The file's joint columns are not the robot's joints.
    #[error(
        "the trajectory's joint columns {found:?} are not the robot's joints {expected:?}: \
         verify it with the robot that planned it (--robot)"
    )]
    JointNames {
        /// The robot's moving joints.
        expected: Vec<String>,
        /// The file's.
        found: Vec<String>,
    },
    /// A trajectory needs two rows to have a period.
    #[error("the trajectory has {0} row(s); at least 2 are needed to verify it")]
    TooShort(usize),
    /// The file has the floor's columns and no floor was given, or the other way round.
    #[error(
        "{}",
        if *.0 {
            "the trajectory was planned on an uneven floor (its base_z, base_roll, base_pitch \
             columns): verify it with that floor (--floor)"
        } else {
            "--floor was given, but the trajectory has no base_z, base_roll, base_pitch columns: \
             it was planned on a flat floor"
        }
    )]
    Floor(bool),
}

/// The result of one check.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// Every row passed.
    Passed,
    /// At least one row failed; the first failure is kept.
    Failed {
        /// How many rows failed.
        rows: usize,
        /// What the first failing row measured against what.
        detail: String,
        /// Where.
        at: Location,
    },
    /// The check could not be run from what was given.
    NotChecked {
        /// Why, and what would allow it.
        reason: String,
    },
}

/// One check over the whole file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckOutcome {
    /// The check's name.
    pub check: &'static str,
    /// Its result.
    #[serde(flatten)]
    pub status: Status,
    /// The worst value of its measure over the file, and where.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst: Option<Extreme>,
    /// Unit of `worst`.
    pub unit: &'static str,
}

impl CheckOutcome {
    /// A check the file (or what came with it) does not allow, and why.
    pub(crate) fn not_checked(check: &'static str, unit: &'static str, reason: &str) -> Self {
        CheckOutcome {
            check,
            status: Status::NotChecked {
                reason: reason.into(),
            },
            worst: None,
            unit,
        }
    }
}

/// The verification of one trajectory file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// Number of rows.
    pub samples: usize,
    /// The period found, s.
    pub period: f64,
    /// Duration, s.
    pub duration: f64,
    /// Every check, in the order run.
    pub checks: Vec<CheckOutcome>,
}

impl Verification {
    /// True when no check failed (checks not run do not fail, and are listed).
    pub fn passed(&self) -> bool {
        !self
            .checks
            .iter()
            .any(|c| matches!(c.status, Status::Failed { .. }))
    }

    /// The checks that failed.
    pub fn failures(&self) -> impl Iterator<Item = &CheckOutcome> {
        self.checks
            .iter()
            .filter(|c| matches!(c.status, Status::Failed { .. }))
    }
}

impl fmt::Display for CheckOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.status {
            Status::Passed => write!(f, "ok      {}", self.check)?,
            Status::Failed { rows, detail, at } => write!(
                f,
                "FAILED  {}: {detail} ({at}); {rows} row(s) fail",
                self.check
            )?,
            Status::NotChecked { reason } => {
                write!(f, "skipped {}: {reason}", self.check)?;
            }
        }
        if let (Some(w), Status::Passed) = (&self.worst, &self.status) {
            write!(f, " (worst {:.6} {} at {})", w.value, self.unit, w.at)?;
        }
        Ok(())
    }
}

/// What every check reads: the rows, the robot, the period and where each row is.
pub struct Context<'a> {
    /// The rows.
    pub samples: &'a [Sample],
    /// Column names of the moving joints.
    pub names: &'a [String; 9],
    /// The robot.
    pub robot: &'a Robot,
    /// The period, s (median of the row intervals).
    pub dt: f64,
    /// Distance along the contour of each row's nozzle, m: projected on the specimen when one
    /// is given, else the nozzle's planar travel since its layer began.
    pub along: Vec<f64>,
    /// The specimen's contours, when given.
    pub contours: Option<Vec<Contour>>,
    /// The walls the planner prints, layer by layer, when the specimen is given.
    printed: Option<coverage::Printed>,
    /// The base's stance at each row, on an uneven floor.
    pub stances: Option<&'a [Stance]>,
    /// The floor, when the file was planned on one.
    pub floor: Option<&'a Arc<Floor>>,
    /// On a floor, what the rows say of their layers.
    floor_rows: Option<floor::Rows>,
}

impl Context<'_> {
    /// The base's stance at row `i`, on an uneven floor.
    fn stance(&self, i: usize) -> Option<&Stance> {
        self.stances.map(|s| &s[i])
    }
}

impl Context<'_> {
    /// The location of row `i`, naming `joint` (an index into the moving joints) if given.
    pub fn at(&self, i: usize, joint: Option<usize>) -> Location {
        let s = &self.samples[i];
        Location {
            t: s.t,
            sample: i,
            layer: s.layer,
            along: self.along[i],
            x: s.nozzle.x,
            y: s.nozzle.y,
            joint: joint.map(|j| self.names[j].clone()),
            during: None,
        }
    }
}

/// Accumulates one check's failures and its worst value.
struct Tally {
    check: &'static str,
    unit: &'static str,
    rows: usize,
    first: Option<(String, Location)>,
    worst: Option<Extreme>,
    /// Whether larger values are worse.
    larger_is_worse: bool,
}

impl Tally {
    fn new(check: &'static str, unit: &'static str, larger_is_worse: bool) -> Tally {
        Tally {
            check,
            unit,
            rows: 0,
            first: None,
            worst: None,
            larger_is_worse,
        }
    }

    fn measure(&mut self, value: f64, at: impl FnOnce() -> Location) {
        let worse = match &self.worst {
            None => true,
            Some(w) if self.larger_is_worse => value > w.value,
            Some(w) => value < w.value,
        };
        if worse {
            self.worst = Some(Extreme { value, at: at() });
        }
    }

    fn fail(&mut self, detail: impl FnOnce() -> String, at: impl FnOnce() -> Location) {
        self.rows += 1;
        if self.first.is_none() {
            self.first = Some((detail(), at()));
        }
    }

    fn outcome(self) -> CheckOutcome {
        let status = match self.first {
            None => Status::Passed,
            Some((detail, at)) => Status::Failed {
                rows: self.rows,
                detail,
                at,
            },
        };
        CheckOutcome {
            check: self.check,
            status,
            worst: self.worst,
            unit: self.unit,
        }
    }
}

/// The specimen a trajectory is verified against: as its file draws it (the walls the base
/// keeps clear of) and as the planner prints it (the walls each layer must lay).
#[derive(Clone, Debug)]
pub struct Against {
    /// Every distinct contour as drawn.
    pub footprint: Vec<Contour>,
    /// The specimen conditioned by the robot file's rules, as `plan` conditions it.
    pub printed: Specimen,
    /// A drawing's layer height, m, when stated (`plan --layer-height`): its layer `k` is
    /// checked at `(k + 1)` times it. Without it, the file's first layer's is taken.
    pub layer_height: Option<f64>,
}

impl Against {
    /// `specimen` as drawn, and as `robot`'s conditioning rules make it for the planner.
    pub fn new(specimen: &Specimen, robot: &Robot) -> Result<Against, ConditionError> {
        Ok(Against {
            footprint: specimen.footprint(),
            printed: condition(specimen, &robot.conditioning)?.specimen,
            layer_height: None,
        })
    }
}

/// What every check reads, of `trajectory` on `robot`, with the specimen and floor given.
fn context<'a>(
    trajectory: &'a Trajectory,
    robot: &'a Robot,
    specimen: Option<&Against>,
    on_floor: Option<OnFloor<'a>>,
) -> Result<Context<'a>, VerifyError> {
    let floor = on_floor.map(|f| f.floor);
    if trajectory.joint_names != robot.joint_names {
        return Err(VerifyError::JointNames {
            expected: robot.joint_names.to_vec(),
            found: trajectory.joint_names.to_vec(),
        });
    }
    let samples = &trajectory.samples;
    if samples.len() < 2 {
        return Err(VerifyError::TooShort(samples.len()));
    }
    let mut steps: Vec<f64> = samples.windows(2).map(|w| w[1].t - w[0].t).collect();
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    // The planner measures distance along a closed contour run counter-clockwise.
    let polylines = specimen.map(|a| {
        a.footprint
            .iter()
            .map(|c| {
                let mut c = c.clone();
                if c.closed && !c.is_ccw() {
                    c.points.reverse();
                }
                Polyline::new(&c)
            })
            .collect::<Vec<_>>()
    });
    let along = along_contour(samples, polylines.as_deref());
    Ok(Context {
        samples,
        names: &trajectory.joint_names,
        robot,
        dt,
        along,
        contours: specimen.map(|a| a.footprint.clone()),
        printed: specimen.map(|a| coverage::Printed::new(&a.printed, a.layer_height)),
        stances: trajectory.stances.as_deref(),
        floor,
        floor_rows: on_floor.map(|f| {
            floor::Rows::new(
                samples,
                f.layer_height,
                robot.process.bead_width,
                robot.process.layer_ramp,
            )
        }),
    })
}

/// The limit checks of [`verify`] alone (joint positions, joint velocities, base velocity), for
/// a command that runs a trajectory and should say when it breaks one.
pub fn limits(trajectory: &Trajectory, robot: &Robot) -> Result<Vec<CheckOutcome>, VerifyError> {
    let ctx = context(trajectory, robot, None, None)?;
    Ok(vec![
        check_joint_positions(&ctx),
        check_joint_velocities(&ctx),
        check_base_velocity(&ctx),
    ])
}

/// The checks of [`verify`] that the file prints `specimen` (walls printed, bead on walls)
/// alone, for a command that draws a trajectory with a specimen and should say when the two
/// do not belong together.
pub fn prints(
    trajectory: &Trajectory,
    robot: &Robot,
    specimen: &Against,
) -> Result<Vec<CheckOutcome>, VerifyError> {
    let ctx = context(trajectory, robot, Some(specimen), None)?;
    Ok(vec![
        coverage::check_walls_printed(&ctx),
        coverage::check_bead_on_walls(&ctx),
    ])
}

/// Verifies `trajectory` on `robot`; `specimen` enables the base clearance check and the
/// checks that the walls are printed. A file planned on an uneven floor is verified on that
/// floor, at the layer height `on_floor` states.
pub fn verify(
    trajectory: &Trajectory,
    robot: &Robot,
    specimen: Option<&Against>,
    on_floor: Option<OnFloor>,
) -> Result<Verification, VerifyError> {
    let floor = on_floor.map(|f| f.floor);
    if trajectory.stances.is_some() != floor.is_some() {
        return Err(VerifyError::Floor(floor.is_none()));
    }
    let ctx = context(trajectory, robot, specimen, on_floor)?;
    let samples = ctx.samples;
    let mut checks = vec![
        check_period(&ctx),
        check_ends(&ctx),
        check_joint_positions(&ctx),
        check_joint_velocities(&ctx),
        check_base_velocity(&ctx),
        check_continuity(&ctx),
        check_velocity_columns(&ctx),
        check_ik_class(&ctx),
        speed::check_nozzle_speed(&ctx),
        check_tip_position(&ctx),
        check_base_clearance(&ctx),
        coverage::check_walls_printed(&ctx),
        coverage::check_bead_on_walls(&ctx),
        coverage::check_layer_heights(&ctx),
        check_collisions(&ctx),
    ];
    if let (Some(f), Some(rows)) = (floor, &ctx.floor_rows) {
        checks.push(floor::check_stance(&ctx, f));
        checks.push(floor::check_first_layer(&ctx, f, rows));
        checks.push(floor::check_beads(&ctx, rows));
    }
    Ok(Verification {
        samples: samples.len(),
        period: ctx.dt,
        duration: samples[samples.len() - 1].t - samples[0].t,
        checks,
    })
}

/// Distance along the contour of each row (see [`Context::along`]).
fn along_contour(samples: &[Sample], contours: Option<&[Polyline]>) -> Vec<f64> {
    let planar = |s: &Sample| Point2::new(s.nozzle.x, s.nozzle.y);
    match contours {
        // On the nearest contour.
        Some(cs) => plane::along_nearest(samples.iter().map(|s| s.nozzle.xy()), cs),
        None => {
            let mut out = Vec::with_capacity(samples.len());
            let mut acc = 0.0;
            for (i, s) in samples.iter().enumerate() {
                if i > 0 {
                    if s.layer != samples[i - 1].layer {
                        acc = 0.0;
                    } else {
                        acc += (planar(s) - planar(&samples[i - 1])).norm();
                    }
                }
                out.push(acc);
            }
            out
        }
    }
}

fn check_period(ctx: &Context) -> CheckOutcome {
    let mut t = Tally::new("period", "s", true);
    let s = ctx.samples;
    if ctx.dt <= 0.0 {
        t.fail(
            || {
                format!(
                    "the rows' median period is {} s: time does not advance",
                    ctx.dt
                )
            },
            || ctx.at(1, None),
        );
    }
    if s[0].t != 0.0 {
        t.fail(
            || format!("the first row is at t = {} s, not 0", s[0].t),
            || ctx.at(0, None),
        );
    }
    for i in 1..s.len() {
        let step = s[i].t - s[i - 1].t;
        let off = (step - ctx.dt).abs();
        t.measure(off, || ctx.at(i, None));
        if off > PERIOD_TOLERANCE * ctx.dt {
            t.fail(
                || {
                    format!(
                        "{step:.6} s since the previous row where the period is {:.6} s \
                         (row missing, repeated or out of order)",
                        ctx.dt
                    )
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// A plan starts and ends in the arm's park configuration with no material flowing: a file
/// cut short (a copy that stopped, a plan truncated by hand) must not pass, as the robot would
/// stop dead wherever it ends. (The velocity columns of the ends do not say it: they are
/// differences to the next row, and a move out of park at 20 Hz gives a tenth of a radian per
/// second.) The worst value is the arm's distance from park at either end.
fn check_ends(ctx: &Context) -> CheckOutcome {
    let mut t = Tally::new(
        "starts and ends in park, not printing",
        "rad from park",
        true,
    );
    let park = &ctx.robot.motion.park;
    let last = ctx.samples.len() - 1;
    for (i, end) in [(0, "first"), (last, "last")] {
        let s = &ctx.samples[i];
        let (j, off) = (0..6)
            .map(|j| (j, (s.arm[j] - park[j]).abs()))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        t.measure(off, || ctx.at(i, Some(j + 3)));
        let why = if s.extruding {
            Some((format!("material flows at the {end} row"), None))
        } else if off > PARK_TOLERANCE {
            let what =
                format!("the {end} row has the arm {off:.6} rad from its park configuration");
            Some((what, Some(j + 3)))
        } else {
            None
        };
        if let Some((what, joint)) = why {
            t.fail(
                || format!("{what} (a file cut short?)"),
                || ctx.at(i, joint),
            );
        }
    }
    t.outcome()
}

fn check_joint_positions(ctx: &Context) -> CheckOutcome {
    let arm = &ctx.robot.arm;
    let (lo, hi) = (arm.lower(), arm.upper());
    let mut t = Tally::new("joint position limits", "rad of margin", false);
    for (i, s) in ctx.samples.iter().enumerate() {
        for j in 0..6 {
            let margin = (s.arm[j] - lo[j]).min(hi[j] - s.arm[j]);
            t.measure(margin, || ctx.at(i, Some(j + 3)));
            if margin < 0.0 {
                let (value, lower, upper) = (s.arm[j], lo[j], hi[j]);
                t.fail(
                    || {
                        Breach::JointPosition {
                            value,
                            lower,
                            upper,
                        }
                        .to_string()
                    },
                    || ctx.at(i, Some(j + 3)),
                );
            }
        }
    }
    t.outcome()
}

fn check_joint_velocities(ctx: &Context) -> CheckOutcome {
    let vmax = ctx.robot.arm.max_velocity();
    let mut t = Tally::new("joint velocity limits", "of the limit", true);
    for (i, s) in ctx.samples.iter().enumerate() {
        for j in 0..6 {
            let frac = s.arm_vel[j].abs() / vmax[j];
            t.measure(frac, || ctx.at(i, Some(j + 3)));
            if frac > 1.0 {
                let (value, limit) = (s.arm_vel[j].abs(), vmax[j]);
                t.fail(
                    || Breach::JointVelocity { value, limit }.to_string(),
                    || ctx.at(i, Some(j + 3)),
                );
            }
        }
    }
    t.outcome()
}

/// A world-frame planar vector `(x, y, ω)` in the frame of a base at heading `theta`.
fn in_base_frame(v: &Vector3<f64>, theta: f64) -> Vector3<f64> {
    let (sn, cs) = theta.sin_cos();
    Vector3::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y, v.z)
}

fn check_base_velocity(ctx: &Context) -> CheckOutcome {
    let vmax = ctx.robot.base.max_velocity;
    let mut t = Tally::new("base velocity limits", "of the limit", true);
    for (i, s) in ctx.samples.iter().enumerate() {
        let local = in_base_frame(&s.base_vel, s.base.theta);
        for a in 0..3 {
            let frac = local[a].abs() / vmax[a];
            t.measure(frac, || ctx.at(i, Some(a)));
            if frac > 1.0 {
                let (value, limit) = (local[a].abs(), vmax[a]);
                t.fail(
                    || {
                        Breach::BaseVelocity {
                            axis: a,
                            value,
                            limit,
                        }
                        .to_string()
                    },
                    || ctx.at(i, Some(a)),
                );
            }
        }
    }
    t.outcome()
}

fn check_continuity(ctx: &Context) -> CheckOutcome {
    let arm_max = ctx.robot.arm.max_velocity();
    let base_max = ctx.robot.base.max_velocity;
    // The limit over one period, with rounding room.
    let allowed = |limit: f64| limit * ctx.dt * (1.0 + EXACT_TOLERANCE);
    let mut t = Tally::new("continuity", "of the one-period limit", true);
    for i in 1..ctx.samples.len() {
        let (a, b) = (&ctx.samples[i - 1], &ctx.samples[i]);
        if b.layer < a.layer || b.layer > a.layer + 1 {
            t.fail(
                || format!("the layer goes from {} to {}", a.layer, b.layer),
                || ctx.at(i, None),
            );
        }
        for j in 0..6 {
            let jump = (b.arm[j] - a.arm[j]).abs();
            t.measure(jump / (arm_max[j] * ctx.dt), || ctx.at(i, Some(j + 3)));
            if jump > allowed(arm_max[j]) {
                t.fail(
                    || {
                        let [jump, most] = versus(jump, arm_max[j] * ctx.dt, 4);
                        format!("jumps {jump} rad in one period; its velocity limit allows {most}")
                    },
                    || ctx.at(i, Some(j + 3)),
                );
            }
        }
        let moved = Vector3::new(
            b.base.x - a.base.x,
            b.base.y - a.base.y,
            b.base.theta - a.base.theta,
        );
        let local = in_base_frame(&moved, 0.5 * (a.base.theta + b.base.theta));
        for k in 0..3 {
            let jump = local[k].abs();
            t.measure(jump / (base_max[k] * ctx.dt), || ctx.at(i, Some(k)));
            if jump > allowed(base_max[k]) {
                t.fail(
                    || {
                        let [jump, most] = versus(jump, base_max[k] * ctx.dt, 4);
                        let units = ["m along x", "m along y", "rad"][k];
                        format!(
                            "the base jumps {jump} ({units}) in one period; its limit allows {most}"
                        )
                    },
                    || ctx.at(i, Some(k)),
                );
            }
        }
    }
    t.outcome()
}

fn check_velocity_columns(ctx: &Context) -> CheckOutcome {
    let s = ctx.samples;
    let n = s.len();
    let mut t = Tally::new("velocity columns", "abs. difference", true);
    for i in 0..n {
        // The format: central differences, one-sided at the first and last rows.
        let (p, q) = (&s[i.saturating_sub(1)], &s[(i + 1).min(n - 1)]);
        let span = q.t - p.t;
        if span <= 0.0 {
            continue; // the period check reports this row
        }
        let pos = |r: &Sample| -> [f64; 9] {
            let mut v = [
                r.base.x,
                r.base.y,
                r.base.theta,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ];
            v[3..].copy_from_slice(r.arm.as_slice());
            v
        };
        let vel = |r: &Sample| -> [f64; 9] {
            let mut v = [0.0; 9];
            v[..3].copy_from_slice(r.base_vel.as_slice());
            v[3..].copy_from_slice(r.arm_vel.as_slice());
            v
        };
        let (pp, pq, given) = (pos(p), pos(q), vel(&s[i]));
        for j in 0..9 {
            let expected = (pq[j] - pp[j]) / span;
            let diff = (given[j] - expected).abs();
            t.measure(diff, || ctx.at(i, Some(j)));
            if diff > EXACT_TOLERANCE * expected.abs().max(1.0) {
                t.fail(
                    || {
                        format!(
                            "{}_vel is {:.6} but the positions around it give {expected:.6}: \
                             a position or velocity was changed",
                            ctx.names[j], given[j]
                        )
                    },
                    || ctx.at(i, Some(j)),
                );
            }
        }
    }
    t.outcome()
}

fn check_ik_class(ctx: &Context) -> CheckOutcome {
    let arm = &ctx.robot.arm;
    let class = ctx.robot.ik_class;
    let mut t = Tally::new("IK class", "wrist |q5| margin, rad", false);
    for (i, s) in ctx.samples.iter().enumerate() {
        let (found, margins) = arm.class_and_margins(&s.arm);
        t.measure(margins.wrist, || ctx.at(i, Some(7)));
        if found != class {
            // Name the singularity crossed, and the joint that crossed it.
            let (what, joint) = if found.wrist != class.wrist {
                ("wrist", 7)
            } else if found.elbow != class.elbow {
                ("elbow", 5)
            } else {
                ("shoulder", 3)
            };
            t.fail(
                || {
                    format!(
                        "the arm is in class {found}, not the printing class {class}: it crossed \
                         the {what} singularity"
                    )
                },
                || ctx.at(i, Some(joint)),
            );
        }
    }
    t.outcome()
}

fn check_tip_position(ctx: &Context) -> CheckOutcome {
    let r = ctx.robot;
    let tol = r.planning.max_tracking_error;
    let tilt_tol = r.planning.max_orientation_error;
    let mut t = Tally::new("tip position (forward kinematics)", "m", true);
    for (i, s) in ctx.samples.iter().enumerate() {
        let tip =
            base_transform_at(&s.base, ctx.stance(i), r.base.link_height) * r.arm.tip_pose(&s.arm);
        let err = (tip.translation.vector - s.nozzle.coords).norm();
        let axis = tip.rotation * Vector3::z();
        let tilt = axis.angle(&-Vector3::z());
        t.measure(err, || ctx.at(i, None));
        if err > tol {
            t.fail(
                || {
                    let [err, tol] = versus(err * 1e3, tol * 1e3, 3);
                    format!(
                        "the joints put the tip {err} mm from the nozzle columns (tolerance \
                         {tol} mm)"
                    )
                },
                || ctx.at(i, None),
            );
        } else if s.extruding && tilt > tilt_tol {
            // Only printing needs the nozzle straight down; the moves to and from park do not.
            t.fail(
                || {
                    let [tilt, most] = versus(tilt, tilt_tol, 4);
                    format!("the nozzle axis is tilted {tilt} rad from down (limit {most} rad)")
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}

/// The layer height a trajectory was planned with, read off its rows (a bead's height is not a
/// column): the median nozzle height of layer 0's extruding rows, `fallback` if none extrudes.
pub fn layer_height_of(samples: &[Sample], fallback: f64) -> f64 {
    let mut z0: Vec<f64> = samples
        .iter()
        .filter(|s| s.extruding && s.layer == 0)
        .map(|s| s.nozzle.z)
        .collect();
    z0.sort_by(f64::total_cmp);
    z0.get(z0.len() / 2).copied().unwrap_or(fallback)
}

/// The collision checks of planning, replayed on the file's rows: arm, base, floor and the
/// specimen as the file's own extruding rows lay it. The layer height is read off the file
/// (layer 0's extruding tip height), since a bead's height is not a column; on a floor it is
/// the stated one, the bead boxes as tall as the thickest bead the beads check allows, and
/// the rows tell where the nozzle climbs out of the layer below.
fn check_collisions(ctx: &Context) -> CheckOutcome {
    let r = ctx.robot;
    let layer_height = match &ctx.floor_rows {
        None => layer_height_of(ctx.samples, r.process.layer_height),
        Some(rows) => rows.layer_height,
    };
    let mut checker = CollisionChecker::new(
        &r.collision,
        &r.arm,
        r.base.link_height,
        r.process.bead_width,
        layer_height,
    );
    if let (Some(f), Some(rows)) = (ctx.floor, &ctx.floor_rows) {
        checker = floor::on_floor(checker, ctx, f, rows);
    }
    let mut t = Tally::new("collisions", "m of clearance", false);
    let mut run = Ok(());
    for (i, s) in ctx.samples.iter().enumerate() {
        run = checker.check(s, i, ctx.along[i]);
        if let Some(e) = checker.take_off_floor() {
            // The checker's state is not defined past it: the first is reported.
            t.fail(|| e.to_string(), || ctx.at(i, None));
            return t.outcome();
        }
        if run.is_err() {
            break;
        }
    }
    if let Err(v) = run.and_then(|()| checker.finish()) {
        // The checker's state is not defined past a collision: report the first.
        t.fail(|| v.breach.to_string(), || v.at.clone());
    }
    if let Some(e) = checker.take_off_floor() {
        t.fail(|| e.to_string(), || ctx.at(ctx.samples.len() - 1, None));
        return t.outcome();
    }
    let clearances = checker.clearances();
    for class in ClearanceClass::ALL {
        if let Some(e) = clearances.get(class) {
            t.measure(e.value, || {
                ctx.at(e.sample.min(ctx.samples.len() - 1), None)
            });
        }
    }
    t.outcome()
}

fn check_base_clearance(ctx: &Context) -> CheckOutcome {
    let Some(contours) = &ctx.contours else {
        return CheckOutcome::not_checked(
            "base clearance",
            "m",
            "needs the specimen (--specimen FILE.svg or FILE.gcode)",
        );
    };
    let r = ctx.robot;
    let mut walls = plane::Walls::new(contours, r.process.bead_width, r.base.length, r.base.width);
    let min = r.planning.base_clearance;
    let mut t = Tally::new("base clearance", "m", false);
    for (i, s) in ctx.samples.iter().enumerate() {
        let (gap, wall) = walls.clearance(&s.base);
        t.measure(gap, || ctx.at(i, None));
        if gap < min {
            let (wall, base) = ([wall.x, wall.y], [s.base.x, s.base.y]);
            t.fail(
                || {
                    let minimum = min;
                    Breach::BaseClearance {
                        gap,
                        minimum,
                        wall,
                        base,
                    }
                    .to_string()
                },
                || ctx.at(i, None),
            );
        }
    }
    t.outcome()
}
