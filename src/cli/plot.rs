//! `pwm-plan plot TRAJECTORY.csv`: draw a trajectory file's plots (SVG and PNG).

use std::path::{Path, PathBuf};

use clap::Args;

use super::args::{load_robot, specimen_name};
use super::{Failure, say};
use crate::cli::exit;
use crate::io::trajectory::read_trajectory;
use crate::plot::{PlotContext, PlotError, Staged, read_report_worst, recorder, write_plots};
use crate::progress::{Counted, Progress};
use crate::simulate::read_markers;
use crate::types::SampleSink;
use crate::verify::layer_height_of;

/// Raw arguments of the plot command.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The trajectory written by `pwm-plan plan` (CSV or MCAP).
    pub trajectory: PathBuf,
    /// Robot file (TOML) the trajectory was planned with [default: the built-in one].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
    /// The specimen (SVG or G-code): drawn in the top view, and the base clearance is plotted.
    #[arg(long, value_name = "FILE")]
    pub specimen: Option<PathBuf>,
    /// The plan's JSON report: marks where each margin is worst.
    #[arg(long, value_name = "JSON")]
    pub report: Option<PathBuf>,
    /// Fiducial marker layout (CSV `id,x,y,theta`, as the simulator reads it): drawn in the
    /// top view.
    #[arg(long, value_name = "CSV")]
    pub markers: Option<PathBuf>,
    /// Directory for the figures [default: TRAJECTORY-STEM.plots].
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// Print nothing on success, and show no progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The default output directory: beside the trajectory, named after it.
fn default_dir(trajectory: &Path) -> PathBuf {
    let name = trajectory
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "trajectory".into());
    let stem = name.strip_suffix(".csv").unwrap_or(&name);
    let stem = stem.strip_suffix(".trajectory").unwrap_or(stem);
    trajectory.with_file_name(format!("{stem}.plots"))
}

fn output_failure(e: &PlotError) -> Failure {
    Failure::new(exit::OUTPUT, e)
}

/// Warns when `trajectory` does not print `specimen` (another drawing, or a file cut or
/// edited): the plots still draw the two together, as asked.
fn warn_unless_printed(
    path: &Path,
    specimen: &crate::types::Specimen,
    trajectory: &crate::io::trajectory::Trajectory,
    robot: &crate::robot::Robot,
) {
    let Ok(against) = crate::verify::Against::new(specimen, robot) else {
        return;
    };
    for check in crate::verify::prints(trajectory, robot, &against).unwrap_or_default() {
        if let crate::verify::Status::Failed { rows, detail, at } = &check.status {
            log::warn!(
                "{}: the trajectory does not print this specimen, and is plotted with it as \
                 given ({}: {detail} ({at}); {rows} in all)",
                path.display(),
                check.check
            );
        }
    }
}

/// Runs the plot command.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let dir = raw
        .output
        .clone()
        .unwrap_or_else(|| default_dir(&raw.trajectory));
    super::args::usable_dir(&dir, &[])?;
    let robot = load_robot(raw.robot.as_deref())?;
    let specimen_read = match &raw.specimen {
        Some(p) => Some((
            p,
            crate::io::specimen::read_file(p).map_err(crate::Error::from)?,
        )),
        None => None,
    };
    let footprint = specimen_read.as_ref().map(|(_, s)| s.footprint());
    let (worst, report) = match &raw.report {
        Some(p) => {
            // An input beside the trajectory: unreadable, it is the trajectory's error (exit 8).
            let (w, r) = read_report_worst(p).map_err(|e| Failure::new(exit::TRAJECTORY, &e))?;
            (w, Some(r))
        }
        None => (Vec::new(), None),
    };
    let markers = match &raw.markers {
        Some(p) => read_markers(p).map_err(|e| Failure::new(exit::SPECIMEN, &e))?,
        None => Vec::new(),
    };
    let trajectory = read_trajectory(&raw.trajectory)
        .map_err(|e| Failure::new(crate::cli::exit::TRAJECTORY, &e))?;
    if trajectory.joint_names != robot.joint_names {
        return Err(output_failure(&PlotError::Robot {
            path: raw.trajectory.clone(),
            found: trajectory.joint_names.join(", "),
            expected: robot.joint_names.join(", "),
        }));
    }
    // The margins a report marks are another plan's if its samples are not the file's.
    if let (Some(path), Some(r)) = (&raw.report, &report)
        && let Some(n) = r
            .pointer("/plan/samples")
            .and_then(serde_json::Value::as_u64)
        && n != trajectory.samples.len() as u64
    {
        let e = PlotError::Report {
            path: path.clone(),
            message: format!(
                "the report of another plan: it has {n} samples, {} has {}",
                raw.trajectory.display(),
                trajectory.samples.len()
            ),
        };
        return Err(Failure::new(exit::TRAJECTORY, &e));
    }
    if let Some((path, read)) = &specimen_read {
        warn_unless_printed(path, read, &trajectory, &robot);
    }
    let specimen = match (&raw.specimen, &report) {
        (Some(p), _) => specimen_name(p),
        (None, Some(r)) => match r.pointer("/inputs/specimen").and_then(|v| v.as_str()) {
            Some(s) => specimen_name(Path::new(s)),
            None => specimen_name(&raw.trajectory),
        },
        (None, None) => specimen_name(&raw.trajectory),
    };

    let progress = Progress::new(trajectory.samples.len() as u64, "recording", raw.quiet);
    // The collision checks are replayed as `verify` does, the layer height read off the file.
    let layer_height = layer_height_of(&trajectory.samples, robot.process.layer_height);
    let mut rec = recorder(&robot, footprint.as_deref(), Some(layer_height));
    {
        let mut counted = Counted::new(&mut rec, &progress);
        for s in &trajectory.samples {
            counted.push(s).map_err(crate::Error::from)?;
        }
    }
    progress.finish();
    let recording = rec
        .finish()
        .expect("read_trajectory refuses a file without samples");
    let ctx = PlotContext {
        robot: &robot,
        joint_names: &trajectory.joint_names,
        specimen,
        contours: footprint.as_deref().unwrap_or_default(),
        worst,
        markers,
    };
    // Drawn beside the folder and moved in whole: a failure leaves no figure behind.
    let staged = Staged::new(&dir).map_err(|e| output_failure(&e))?;
    let drawn = write_plots(&recording, &ctx, staged.path()).map_err(|e| output_failure(&e))?;
    let files = staged.commit(&drawn).map_err(|e| output_failure(&e))?;
    if !raw.quiet {
        let mut text = String::new();
        say!(
            text,
            "plotted {} ({} samples, {:.1} s) into {}:",
            raw.trajectory.display(),
            recording.samples,
            recording.duration,
            dir.display()
        );
        for f in &files {
            say!(text, "  {}", f.display());
        }
        super::emit(&text)?;
    }
    Ok(())
}
