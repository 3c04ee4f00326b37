//! `pwm-plan check SPECIMEN`: plan and run every check, write nothing; on failure, say why,
//! where, and what would work.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::Failure;
use super::args::ProcessArgs;
use super::summary::{check_summary, headroom_text};
use crate::cli::exit;
use crate::diagnose::diagnose;
use crate::plan::Refusal;
use crate::robot::Robot;
use crate::run::{Outputs, Request};
use crate::simulate::{Marker, PlannedSample, nominal_blind_stretches, read_markers};
use crate::types::{PlanOptions, Sample, SampleSink, Specimen};

/// Raw arguments of the check command.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The specimen: an SVG drawing, or G-code (`.gcode`, `.gco`, `.g`, `.nc`).
    pub specimen: PathBuf,
    /// Process options and robot.
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Do not search for hints on failure (the searches re-plan several times).
    #[arg(long)]
    pub no_hints: bool,
    /// A marker layout (CSV `id,x,y,theta`, docs/simulator.md): fail if at any instant no
    /// marker lies wholly in the camera's view at the planned base poses.
    #[arg(long, value_name = "FILE.csv")]
    pub markers: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Runs the check command: one plan, into nothing but the marker check when one is asked
/// for; on an infeasible plan the message carries the diagnosis (with hints, searched by
/// re-planning, unless `--no-hints`).
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let (robot, options) = raw.process.resolve()?;
    let (specimen, options) = raw
        .process
        .load(&raw.specimen, &options, &robot, raw.quiet)
        .map_err(Failure::from)?;
    let hints = !raw.no_hints;
    let markers = match &raw.markers {
        Some(path) => Some(read_markers(path).map_err(|e| Failure {
            code: exit::SPECIMEN,
            message: e.to_string(),
        })?),
        None => None,
    };
    let mut samples: Vec<Sample> = Vec::new();
    let outcome = crate::run::run(
        &Request {
            path: &raw.specimen,
            specimen: &specimen,
            robot: &robot,
            options: &options,
        },
        Outputs {
            speed_search: hints,
            extra: markers
                .is_some()
                .then_some(&mut samples as &mut dyn SampleSink),
            ..Outputs::default()
        },
    )
    .map_err(|e| match e {
        crate::Error::Plan(e) => explain(&raw.specimen, &e, &specimen, &robot, &options, hints),
        e => Failure::from(e),
    })?;
    if let (Some(markers), Some(path)) = (&markers, &raw.markers) {
        check_markers(&raw.specimen, &samples, markers, path, &robot)?;
    }
    if !raw.quiet {
        let mut text = check_summary(&raw.specimen, &robot, &outcome.summary, outcome.extent);
        if let Some(h) = &outcome.headroom {
            text.push_str(&headroom_text(h));
        }
        super::emit(&text)?;
    }
    Ok(())
}

/// A failed plan of `specimen` (read from `path`), explained: the cause and place, and with
/// `hints` what would work.
fn explain(
    path: &Path,
    refusal: &Refusal,
    specimen: &Specimen,
    robot: &Robot,
    options: &PlanOptions,
    hints: bool,
) -> Failure {
    let e = &refusal.error;
    let code = exit::plan_code(e);
    let message = if code != exit::INFEASIBLE {
        e.to_string()
    } else if hints {
        diagnose(refusal, specimen, robot, options).to_string()
    } else {
        let (cause, _) = crate::diagnose::cause_of(e);
        format!("{e}\n  cause: {cause}")
    };
    Failure {
        code,
        message: format!("{}: {message}", path.display()),
    }
}

/// Fails when the planned base poses leave the camera without a marker in view.
fn check_markers(
    specimen_path: &Path,
    samples: &[Sample],
    markers: &[Marker],
    path: &Path,
    robot: &Robot,
) -> Result<(), Failure> {
    let planned: Vec<PlannedSample> = samples.iter().map(PlannedSample::from).collect();
    let blind = nominal_blind_stretches(&planned, markers, &robot.simulation);
    if blind.is_empty() {
        return Ok(());
    }
    let mut message = format!(
        "{}: with the markers of {}, the camera sees none during {} stretch(es):",
        specimen_path.display(),
        path.display(),
        blind.len()
    );
    for (a, b) in blind.iter().take(10) {
        let _ = write!(message, "\n  t = {a:.2} s to {b:.2} s");
    }
    Err(Failure {
        code: exit::INFEASIBLE,
        message,
    })
}
