//! The JSON report written beside a trajectory.
//!
//! It holds what was asked, which robot did it, what the plan found (worst margins with their
//! locations, per-layer timing) and which files were written. It holds no wall-clock time or
//! host data, so the same inputs give byte-identical reports.

use serde::Serialize;

use crate::diagnose::SpeedHeadroom;
use crate::plan::PlanSummary;
use crate::robot::Robot;
use crate::types::PlanOptions;

/// Schema version of the report; bumped on any incompatible change.
pub const REPORT_VERSION: u32 = 1;

/// The report of one successful plan.
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    /// Report schema version.
    pub report_version: u32,
    /// The tool and its version.
    pub tool: Tool,
    /// What was asked.
    pub inputs: Inputs<'a>,
    /// The robot.
    pub robot: RobotInfo<'a>,
    /// What the plan found.
    pub plan: &'a PlanSummary,
    /// The highest nozzle speed that still meets every limit, and what binds above it (absent
    /// when the search was not run).
    pub speed_headroom: Option<&'a SpeedHeadroom>,
    /// Files written.
    pub outputs: Outputs<'a>,
}

/// The tool that wrote a report.
#[derive(Debug, Serialize)]
pub struct Tool {
    /// Always `pwm-plan`.
    pub name: &'static str,
    /// Crate version.
    pub version: &'static str,
}

/// What was asked.
#[derive(Debug, Serialize)]
pub struct Inputs<'a> {
    /// The specimen file, as given.
    pub specimen: &'a str,
    /// The plan options after defaults were applied.
    pub options: &'a PlanOptions,
    /// The specimen's bounding box, world metres (absent for a specimen without points).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extent: Option<Extent>,
    /// What the specimen's reader passed over (G-code commands that do not change the path,
    /// invisible shapes) and what looks unusual (the extent).
    #[serde(skip_serializing_if = "<[String]>::is_empty")]
    pub warnings: &'a [String],
}

/// A specimen's bounding box, world metres: its corners and its size, so that a drawing read
/// in the wrong units shows at a glance.
#[derive(Debug, Serialize)]
pub struct Extent {
    /// Smallest x and y.
    pub min: [f64; 2],
    /// Largest x and y.
    pub max: [f64; 2],
    /// Width (x) and depth (y).
    pub size: [f64; 2],
}

/// The robot used.
#[derive(Debug, Serialize)]
pub struct RobotInfo<'a> {
    /// Robot name.
    pub name: &'a str,
    /// `built-in` or the robot file.
    pub source: &'a str,
    /// Moving joints, chain order (the trajectory's columns).
    pub joints: &'a [String; 9],
}

/// Files written.
#[derive(Debug, Serialize)]
pub struct Outputs<'a> {
    /// The trajectory CSV, if one was written.
    pub trajectory: Option<&'a str>,
}

impl<'a> Report<'a> {
    /// Gathers a report.
    pub fn new(
        specimen: &'a str,
        options: &'a PlanOptions,
        robot: &'a Robot,
        plan: &'a PlanSummary,
        speed_headroom: Option<&'a SpeedHeadroom>,
        trajectory: Option<&'a str>,
    ) -> Report<'a> {
        Report {
            report_version: REPORT_VERSION,
            tool: Tool {
                name: env!("CARGO_PKG_NAME"),
                version: env!("CARGO_PKG_VERSION"),
            },
            inputs: Inputs {
                specimen,
                options,
                extent: None,
                warnings: &[],
            },
            robot: RobotInfo {
                name: &robot.name,
                source: &robot.source,
                joints: &robot.joint_names,
            },
            plan,
            speed_headroom,
            outputs: Outputs { trajectory },
        }
    }

    /// The same report with the specimen reader's warnings.
    pub fn with_warnings(mut self, warnings: &'a [String]) -> Report<'a> {
        self.inputs.warnings = warnings;
        self
    }

    /// The same report with the specimen's bounding box (`min`, `max`).
    pub fn with_extent(
        mut self,
        extent: Option<(nalgebra::Point2<f64>, nalgebra::Point2<f64>)>,
    ) -> Report<'a> {
        self.inputs.extent = extent.map(|(lo, hi)| Extent {
            min: [lo.x, lo.y],
            max: [hi.x, hi.y],
            size: [hi.x - lo.x, hi.y - lo.y],
        });
        self
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("the report is plain data");
        s.push('\n');
        s
    }
}
