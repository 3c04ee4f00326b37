//! `pwm-plan check SPECIMEN`: plan and run every check, write nothing; on failure, say why,
//! where, and what would work.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::Failure;
use super::plan::load_robot;
use crate::cli::exit;
use crate::diagnose::diagnose;
use crate::pipeline::condition::condition;
use crate::plan::{PlanError, PlanSummary, plan};
use crate::robot::Robot;
use crate::types::Specimen;
use crate::types::{InvalidOption, PlanOptions, SpeedSource};

/// The process options and robot, shared by `plan`, `check` and `batch`.
#[derive(Clone, Debug, Args)]
pub struct ProcessArgs {
    /// Number of layers of a drawing [default: 1]; a G-code file brings its own.
    #[arg(long, allow_negative_numbers = true)]
    pub layers: Option<u32>,
    /// Layer height, m [default: the robot file's, 0.01].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub layer_height: Option<f64>,
    /// Nozzle speed while extruding, m/s [default: the robot file's, 0.10].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Output sample rate, Hz [default: the robot file's, 100].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Lateral distance from the nozzle path to the base centre, m [default: chosen from the
    /// arm's reach].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub base_offset: Option<f64>,
    /// Radius of the blend at the drawing's sharp corners, m; 0 keeps them sharp [default:
    /// the robot file's, 0.002].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub corner_radius: Option<f64>,
    /// How far the nozzle rises above the layer to travel between contours, m [default: the
    /// robot file's `lead_lift`, 0.02].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub hop: Option<f64>,
    /// Robot file (TOML) [default: the built-in Ridgeback + VS-087].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
}

impl ProcessArgs {
    /// The robot's process defaults with these overrides (not yet validated).
    pub fn options(&self, robot: &Robot) -> PlanOptions {
        let d = PlanOptions::defaults(robot, self.layers.unwrap_or(1));
        PlanOptions {
            layers: d.layers,
            layer_height: self.layer_height.unwrap_or(d.layer_height),
            speed: self.speed.unwrap_or(d.speed),
            speed_source: if self.speed.is_some() {
                SpeedSource::Option
            } else {
                SpeedSource::Robot
            },
            rate: self.rate.unwrap_or(d.rate),
            base_offset: self.base_offset.or(d.base_offset),
            corner_radius: self.corner_radius.unwrap_or(d.corner_radius),
            hop: self.hop.unwrap_or(d.hop),
        }
    }

    /// Loads the robot and applies the overrides to its defaults; refuses bad values before any
    /// specimen is read.
    pub fn resolve(&self) -> Result<(Robot, PlanOptions), Failure> {
        let robot = load_robot(self.robot.as_deref()).map_err(Failure::from)?;
        let options = self.options(&robot);
        options
            .validate()
            .map_err(|e| Failure::from(crate::Error::from(e)))?;
        Ok((robot, options))
    }
}

impl ProcessArgs {
    /// Reads the specimen at `path` and the options it is planned with: a G-code file
    /// brings its layers (so `--layers` and `--layer-height` are refused with it) and its
    /// feed rate, unless `--speed` is given. The reader's warnings, and what conditioning
    /// for `robot` drops, go to stderr unless `quiet`.
    pub fn load(
        &self,
        path: &Path,
        robot: &Robot,
        options: &PlanOptions,
        quiet: bool,
    ) -> Result<(Specimen, PlanOptions), crate::Error> {
        let specimen = crate::io::specimen::read_file(path)?;
        if !quiet {
            // The planner conditions the specimen itself; this is only for the warnings.
            let conditioned = condition(&specimen, &robot.conditioning).map_err(PlanError::from)?;
            for w in conditioned.summary.warnings() {
                eprintln!("warning: {}: {w}", path.display());
            }
        }
        if let Specimen::Sliced(s) = &specimen {
            let given = [
                ("layers", self.layers.map(f64::from)),
                ("layer height", self.layer_height),
            ];
            if let Some((name, Some(value))) = given.into_iter().find(|(_, v)| v.is_some()) {
                return Err(PlanError::from(InvalidOption {
                    name,
                    value,
                    reason: "a G-code file brings its own layers: leave the option out",
                })
                .into());
            }
            if !quiet {
                for w in &s.warnings {
                    eprintln!("warning: {}: {w}", path.display());
                }
            }
        }
        let options = options.for_specimen(&specimen);
        options.validate()?;
        Ok((specimen, options))
    }
}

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

/// Plans `specimen` (read from `path`) without writing anything. On an infeasible plan the
/// message carries the diagnosis (with hints, searched by re-planning, when `hints`).
pub fn check_specimen(
    path: &Path,
    specimen: &Specimen,
    robot: &Robot,
    options: &PlanOptions,
    hints: bool,
) -> Result<PlanSummary, Failure> {
    crate::diagnose::check_size(specimen, options)
        .map_err(|e| Failure::from(crate::Error::from(e)))?;
    plan(specimen, robot, options, &mut ()).map_err(|e| {
        let code = exit::plan_code(&e);
        let message = if hints {
            diagnose(&e, specimen, robot, options).to_string()
        } else {
            let (cause, _) = crate::diagnose::cause_of(&e);
            format!("{e}\n  cause: {cause}")
        };
        Failure {
            code,
            message: format!("{}: {message}", path.display()),
        }
    })
}

/// Fails when the planned base poses leave the camera without a marker in view.
fn check_markers(
    specimen_path: &Path,
    specimen: &Specimen,
    path: &Path,
    robot: &Robot,
    options: &PlanOptions,
) -> Result<(), Failure> {
    use crate::simulate::{PlannedSample, nominal_blind_stretches, read_markers};
    let markers = read_markers(path).map_err(|e| Failure {
        code: crate::cli::exit::SPECIMEN,
        message: e.to_string(),
    })?;
    let mut samples: Vec<crate::types::Sample> = Vec::new();
    plan(specimen, robot, options, &mut samples)
        .map_err(|e| Failure::from(crate::Error::from(e)))?;
    let planned: Vec<PlannedSample> = samples.iter().map(PlannedSample::from).collect();
    let blind = nominal_blind_stretches(&planned, &markers, &robot.simulation);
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
        code: crate::cli::exit::INFEASIBLE,
        message,
    })
}

/// The human summary of a successful check.
pub fn summary_text(specimen: &Path, robot: &Robot, s: &PlanSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "ok {} on {}: {} layers, {:.1} s, {} samples at {} Hz, nozzle {:.4} m/s, base offset {:.3} m",
        specimen.display(),
        robot.name,
        s.layers.len(),
        s.duration,
        s.samples,
        s.rate,
        s.speed,
        s.base.offset
    );
    if let Some(c) = s.conditioning.describe() {
        let _ = writeln!(out, "  conditioning: {c}");
    }
    if let Some(w) = crate::cli::batch::worst_margin(s, robot) {
        let _ = writeln!(out, "  worst margin: {w}");
    }
    out
}

/// Runs the check command.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let (robot, options) = raw.process.resolve()?;
    let (specimen, options) = raw
        .process
        .load(&raw.specimen, &robot, &options, raw.quiet)
        .map_err(Failure::from)?;
    let summary = check_specimen(&raw.specimen, &specimen, &robot, &options, !raw.no_hints)?;
    if let Some(path) = &raw.markers {
        check_markers(&raw.specimen, &specimen, path, &robot, &options)?;
    }
    if !raw.quiet {
        print!("{}", summary_text(&raw.specimen, &robot, &summary));
        if !raw.no_hints {
            let h = crate::diagnose::speed_headroom(&specimen, &robot, &options);
            print!("{}", super::plan::headroom_text(&h));
        }
    }
    Ok(())
}
