//! `pwm-plan verify TRAJECTORY.csv`: re-check a trajectory file from the file alone.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::load_robot;
use crate::cli::exit;
use crate::io::AtomicFile;
use crate::io::trajectory::read_trajectory;
use crate::types::Specimen;
use crate::verify::{Against, OnFloor, Verification, verify};

/// Raw arguments of the verify command.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The trajectory to check (a `pwm-plan` CSV or MCAP).
    pub trajectory: PathBuf,
    /// Robot file (TOML) the trajectory was planned for [default: the built-in robot].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
    /// The specimen (SVG or G-code), to check the base clearance and that every wall is
    /// printed (skipped without it).
    #[arg(long, value_name = "FILE")]
    pub specimen: Option<PathBuf>,
    /// The floor the trajectory was planned on (`plan --floor`): its base columns and first
    /// layer are checked against it.
    #[arg(long, value_name = "FLOOR.csv")]
    pub floor: Option<PathBuf>,
    /// The layer height the trajectory was planned at (`plan --layer-height`), m. On a floor
    /// the first layer must be this high above it, and every later bead at least this thick
    /// [default: the robot file's process.layer_height]; with a drawing as the specimen,
    /// layer k is checked at (k + 1) times it [default: the file's first layer's height].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub layer_height: Option<f64>,
    /// Also write the verification as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Print nothing when the file passes.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The human summary of a verification.
pub fn summary_text(path: &std::path::Path, v: &Verification) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} {}: {} rows at {:.3} Hz, {:.3} s",
        if v.passed() { "verified" } else { "REJECTED" },
        path.display(),
        v.samples,
        1.0 / v.period,
        v.duration
    );
    for c in &v.checks {
        let _ = writeln!(out, "  {c}");
    }
    out
}

/// Runs the verify command.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    if let Some(json) = &raw.json
        && [
            Some(&raw.trajectory),
            raw.robot.as_ref(),
            raw.specimen.as_ref(),
            raw.floor.as_ref(),
        ]
        .into_iter()
        .flatten()
        .any(|i| i == json || crate::io::same_file(i, json))
    {
        return Err(Failure {
            code: exit::OUTPUT,
            message: format!("{}: the output path is an input", json.display()),
        });
    }
    let robot = load_robot(raw.robot.as_deref()).map_err(Failure::from)?;
    let mut against = match &raw.specimen {
        None => None,
        Some(p) => {
            let specimen = crate::io::specimen::read_file(p)
                .map_err(|e| Failure::from(crate::Error::from(e)))?;
            Some(Against::new(&specimen, &robot).map_err(|e| {
                let e = crate::Error::from(crate::plan::PlanError::from(e));
                Failure {
                    code: exit::code_of(&e),
                    message: format!("{}: {e}", p.display()),
                }
            })?)
        }
    };
    let trajectory =
        read_trajectory(&raw.trajectory).map_err(|e| Failure::new(exit::TRAJECTORY, &e))?;
    let floor = super::args::load_floor(raw.floor.as_deref()).map_err(Failure::from)?;
    let layer_height = raw.layer_height.unwrap_or(robot.process.layer_height);
    if !(layer_height.is_finite() && layer_height > 0.0) {
        return Err(Failure {
            code: exit::USAGE,
            message: format!(
                "--layer-height must be a positive number of metres, not {layer_height}"
            ),
        });
    }
    let drawing = matches!(&against, Some(a) if matches!(a.printed, Specimen::Drawing(_)));
    if raw.layer_height.is_some() && floor.is_none() && !drawing {
        return Err(Failure {
            code: exit::USAGE,
            message: "--layer-height is checked on a floor (--floor) or against a drawing \
                      (--specimen FILE.svg); a G-code file brings its own layers' heights"
                .to_owned(),
        });
    }
    if let Some(a) = against.as_mut().filter(|_| floor.is_none()) {
        a.layer_height = raw.layer_height;
    }
    let on_floor = floor.as_ref().map(|floor| OnFloor {
        floor,
        layer_height,
    });
    let v = verify(&trajectory, &robot, against.as_ref(), on_floor).map_err(|e| Failure {
        code: exit::TRAJECTORY,
        message: format!("{}: {e}", raw.trajectory.display()),
    })?;
    if let Some(json) = &raw.json {
        let mut text = serde_json::to_string_pretty(&v).map_err(|e| Failure {
            code: exit::INTERNAL,
            message: format!("verification to JSON: {e}"),
        })?;
        text.push('\n');
        AtomicFile::write_all(json, text.as_bytes()).map_err(|e| Failure::new(exit::OUTPUT, &e))?;
    }
    let text = summary_text(&raw.trajectory, &v);
    if v.passed() {
        if !raw.quiet {
            super::emit(&text)?;
        }
        Ok(())
    } else {
        Err(Failure {
            code: exit::VERIFY_FAILED,
            message: text.trim_end().to_owned(),
        })
    }
}
