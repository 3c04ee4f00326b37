//! Pictures of a plan: a top view like the paper's Fig. 3, joint and base motion against their
//! limits, and margins over time, each as an SVG and a PNG.
//!
//! A [`Recorder`] takes the samples (while planning, or read back from a trajectory file) and
//! keeps what the charts need in bounded memory; [`write_plots`] draws the recording with
//! plotters. Text uses DejaVu Sans, shipped in `assets/fonts`, so nothing depends on the
//! system's fonts.
//!
//! # Files
//!
//! - `record.rs`: the [`Recorder`] sink and its [`Recording`];
//! - `figure.rs`: rendering to SVG and PNG, the shared time-series panel;
//! - `top_view.rs`: the top view;
//! - `corridor.rs`: the searched base path's corridor, and where it breaks;
//! - `charts.rs`: the charts over time;
//! - `simulation.rs`: a simulated execution (true against planned paths, deposition error);
//! - `sim_sides.rs`: the same, each straight side zoomed to millimetres (the paper's Fig. 4).

mod charts;
mod corridor;
mod figure;
mod record;
mod sim_sides;
mod simulation;
mod top_view;

pub use corridor::{BREAK, BREAK_RING, FAILURE_CROSS};
pub use record::{BUCKETS, Channel, CollisionNote, PathPoint, Recorder, Recording};
pub use simulation::{SIM_FIGURES, write_simulation_plots};

use std::path::{Path, PathBuf};

use serde_json::Value;
use thiserror::Error;

use crate::check::Clearance2d;
use crate::check::collision::CollisionChecker;
use crate::pipeline::base_path::corridor::CorridorSurvey;
use crate::plan::SearchFailure;
use crate::robot::Robot;
use crate::types::Contour;
use crate::types::OutputError;

/// Why plots could not be made.
#[derive(Debug, Error)]
pub enum PlotError {
    /// Drawing a figure failed.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// The figure file.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The report file is unreadable or not a pwm-plan report.
    #[error("{path}: {message}")]
    Report {
        /// The report file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The trajectory was not planned for this robot.
    #[error(
        "{path}: the trajectory's joints ({found}) are not the robot's ({expected}); pass the \
         robot file it was planned with (--robot)"
    )]
    Robot {
        /// The trajectory file.
        path: PathBuf,
        /// The trajectory's moving joints.
        found: String,
        /// The robot's.
        expected: String,
    },
    /// The output directory or a file in it cannot be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Where one margin is worst, as the report gives it.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstPoint {
    /// What and how much, e.g. `joint velocity 12.3 % (joint_3, 41.2 s)`.
    pub label: String,
    /// Nozzle position then, world m.
    pub x: f64,
    /// Nozzle position then, world m.
    pub y: f64,
}

/// Everything drawn besides the recording.
pub struct PlotContext<'a> {
    /// The robot the plan is for (limits, footprint).
    pub robot: &'a Robot,
    /// The moving joints' names, chain order (the trajectory's columns).
    pub joint_names: &'a [String; 9],
    /// The specimen's name, for titles.
    pub specimen: String,
    /// The specimen's contours, drawn in the top view (none when unknown).
    pub contours: &'a [Contour],
    /// Where each margin is worst.
    pub worst: Vec<WorstPoint>,
    /// Fiducial markers on the floor (the simulator's marker layout), if any.
    pub markers: Vec<crate::simulate::Marker>,
}

impl PlotContext<'_> {
    /// A figure title naming the specimen and the robot.
    fn title(&self, what: &str) -> String {
        format!("{}, {}: {what}", self.specimen, self.robot.name)
    }
}

/// A recorder for a plan of `robot`; with the specimen's contours, the base footprint's
/// clearance to the bead is measured as the planner does. With the plan's `layer_height`, the
/// collision clearance of every pair class is recorded too: the planner's collision checks are
/// replayed on the samples (arm, base, floor, and the specimen as the extruding samples lay it).
pub fn recorder<'a>(
    robot: &'a Robot,
    contours: Option<&[Contour]>,
    layer_height: Option<f64>,
) -> Recorder<'a> {
    let clearance = contours.map(|c| {
        Clearance2d::new(
            c,
            robot.process.bead_width,
            robot.base.length,
            robot.base.width,
        )
    });
    let rec = Recorder::new(&robot.arm, clearance, robot.base.length);
    match layer_height {
        Some(h) => rec.with_collisions(CollisionChecker::new(
            &robot.collision,
            &robot.arm,
            robot.base.link_height,
            robot.process.bead_width,
            h,
        )),
        None => rec,
    }
}

/// A folder of figures being drawn beside their folder, moved into it only when every one
/// is written: a run that fails while drawing (a full disk) leaves no figure behind, and no
/// half-written one. Dropped uncommitted, it is removed with what it holds.
#[derive(Debug)]
pub struct Staged {
    staging: PathBuf,
    dir: PathBuf,
}

impl Staged {
    /// A new, empty folder beside `dir` to draw the figures into ([`Staged::path`]).
    pub fn new(dir: &Path) -> Result<Staged, PlotError> {
        let name = dir
            .file_name()
            .map_or_else(|| "plots".into(), |n| n.to_string_lossy().into_owned());
        let staging = dir.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        // Left by a run of the same process number that was killed: stale.
        let _ = std::fs::remove_dir_all(&staging);
        create_dir(&staging)?;
        Ok(Staged {
            staging,
            dir: dir.to_path_buf(),
        })
    }

    /// Where to draw.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Moves `files` (drawn into [`Staged::path`]) into the folder, made if missing, and
    /// returns their paths there. A move that fails takes back the ones made before it.
    pub fn commit(self, files: &[PathBuf]) -> Result<Vec<PathBuf>, PlotError> {
        create_dir(&self.dir)?;
        let mut moved = Vec::with_capacity(files.len());
        for f in files {
            let to = self.dir.join(f.file_name().unwrap_or_default());
            if let Err(source) = std::fs::rename(f, &to) {
                for m in &moved {
                    let _ = std::fs::remove_file(m);
                }
                return Err(OutputError::Io { path: to, source }.into());
            }
            moved.push(to);
        }
        Ok(moved)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}

/// File stems of the figures, in the order they are written.
pub const FIGURES: [&str; 6] = [
    "top-view",
    "joint-positions",
    "joint-velocities",
    "joint-accelerations",
    "base-motion",
    "margins",
];

/// Writes every figure into `dir` (created if missing) as SVG and PNG; returns the files.
pub fn write_plots(
    rec: &Recording,
    ctx: &PlotContext,
    dir: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    create_dir(dir)?;
    let mut files = Vec::new();
    files.extend(figure::write_figure(
        dir,
        FIGURES[0],
        &top_view::TopView { rec, ctx },
    )?);
    files.extend(figure::write_figure(
        dir,
        FIGURES[1],
        &charts::joint_positions(rec, ctx),
    )?);
    files.extend(figure::write_figure(
        dir,
        FIGURES[2],
        &charts::joint_velocities(rec, ctx),
    )?);
    files.extend(figure::write_figure(
        dir,
        FIGURES[3],
        &charts::joint_accelerations(rec, ctx),
    )?);
    files.extend(figure::write_figure(
        dir,
        FIGURES[4],
        &charts::base_motion(rec, ctx),
    )?);
    files.extend(figure::write_figure(
        dir,
        FIGURES[5],
        &charts::margins(rec, ctx),
    )?);
    Ok(files)
}

/// File stem of the corridor figure.
pub const CORRIDOR_FIGURE: &str = "corridor";

/// Writes the searched base path's corridor of a plan of `specimen` on `robot` into `dir`
/// (created if missing) as SVG and PNG, over the drawing's `contours`; returns the files.
/// `survey` is the search's candidate `number`: the one that passed, or on a refused plan
/// the one whose `failure` got furthest.
pub fn write_corridor_plot(
    survey: &CorridorSurvey,
    contours: &[Contour],
    (specimen, robot): (&str, &Robot),
    (number, failure): (usize, Option<&SearchFailure>),
    dir: &Path,
) -> Result<Vec<PathBuf>, PlotError> {
    create_dir(dir)?;
    let view = corridor::CorridorView {
        survey,
        contours,
        title: format!(
            "{specimen}, {}: the searched base path's corridor, candidate {number}",
            robot.name
        ),
        failure,
    };
    figure::write_figure(dir, CORRIDOR_FIGURE, &view)
}

/// Creates `dir` if missing.
fn create_dir(dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(())
}

/// How a margin of the report is shown: name, display scale and unit.
fn margin_display(key: &str) -> (String, f64, &'static str) {
    let (name, scale, unit) = match key {
        "joint_position_margin" => ("joint position margin", 1.0, "rad"),
        "joint_velocity_fraction" => ("joint velocity", 100.0, "% of limit"),
        "joint_acceleration_fraction" => ("joint acceleration", 100.0, "% of limit"),
        "peak_joint_jerk" => ("joint jerk", 1.0, "rad/s³"),
        "base_velocity_fraction" => ("base velocity", 100.0, "% of limit"),
        "base_acceleration_fraction" => ("base acceleration", 100.0, "% of limit"),
        "peak_base_acceleration" => ("base linear acceleration", 1.0, "m/s²"),
        "peak_base_angular_acceleration" => ("base angular acceleration", 1.0, "rad/s²"),
        "tracking_position_error" => ("tracking error", 1e3, "mm"),
        "tracking_axis_error" => ("nozzle tilt", 1e3, "mrad"),
        "base_clearance" => ("base clearance", 1e3, "mm"),
        "manipulability" => ("manipulability", 1.0, ""),
        "wrist_singularity" => ("wrist margin", 1.0, "rad"),
        "elbow_singularity" => ("elbow margin", 1.0, "rad"),
        "shoulder_singularity" => ("shoulder margin", 1.0, "m"),
        // A margin added later (a collision pair class, say) is shown by its key, in SI.
        other => return (other.replace('_', " "), 1.0, ""),
    };
    (name.to_string(), scale, unit)
}

/// The worst places from a report's (or a serialised `PlanSummary`'s) `margins` object: one
/// per margin that has a location, whatever margins the report holds.
pub fn worst_points(margins: &Value) -> Vec<WorstPoint> {
    let Some(map) = margins.as_object() else {
        return Vec::new();
    };
    map.iter()
        .filter_map(|(key, e)| {
            let value = e.get("value")?.as_f64()?;
            let at = e.get("at")?;
            let (x, y, t) = (
                at.get("x")?.as_f64()?,
                at.get("y")?.as_f64()?,
                at.get("t")?.as_f64()?,
            );
            let (name, scale, unit) = margin_display(key);
            let joint = at
                .get("joint")
                .and_then(Value::as_str)
                .map(|j| format!("{j}, "))
                .unwrap_or_default();
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Some(WorstPoint {
                label: format!("{name} {:.3}{unit} ({joint}{t:.1} s)", value * scale),
                x,
                y,
            })
        })
        .collect()
}

/// The worst places from a report file written by `pwm-plan plan --report`.
pub fn read_report_worst(path: &Path) -> Result<(Vec<WorstPoint>, Value), PlotError> {
    let fail = |message: String| PlotError::Report {
        path: path.to_path_buf(),
        message,
    };
    crate::input::note_read(path);
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let report: Value = serde_json::from_str(&text).map_err(|e| fail(format!("not JSON: {e}")))?;
    let margins = report
        .pointer("/plan/margins")
        .ok_or_else(|| fail("not a pwm-plan report: no `plan.margins`".into()))?;
    Ok((worst_points(margins), report))
}
