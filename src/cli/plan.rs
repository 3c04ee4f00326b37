//! `pwm-plan [plan] SPECIMEN`: plan a specimen and write its trajectory and report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::Failure;
use super::args::{ProcessArgs, load_robot, specimen_name};
use super::summary::{headroom_text, plan_summary};
use crate::cli::exit;
use crate::io::same_file;
use crate::io::trajectory::Format;
use crate::pipeline::condition::condition;
use crate::plan::{SearchFailure, corridor_survey};
use crate::plot::{PlotContext, PlotError, Staged, worst_points, write_corridor_plot, write_plots};
use crate::robot::Robot;
use crate::run::{Outcome, Outputs, Request};
use crate::types::{OutputError, PlanOptions, Specimen};

/// Raw arguments of the plan command, as clap parses them.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The specimen: an SVG drawing of the walls' centrelines, or a slicer's G-code (`.gcode`,
    /// `.gco`, `.g`, `.nc`), whose layers and feed rate it brings.
    #[arg(required = true)]
    pub specimen: Option<PathBuf>,
    /// Process options and robot.
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Trajectory to write, CSV or MCAP by its extension (`.mcap`) [default:
    /// SPECIMEN-STEM.trajectory.csv, or .mcap with `--format mcap`].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// The trajectory's format, whatever the extension [default: from the extension].
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// JSON report to write [default: SPECIMEN-STEM.report.json].
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Also draw the plan's plots (SVG and PNG) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Skip the search for the highest feasible nozzle speed (it re-plans a few times at the
    /// plan's rate).
    #[arg(long)]
    pub no_speed_search: bool,
    /// Print nothing on success, and show no progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

/// A checked planning job.
#[derive(Debug)]
pub struct PlanJob {
    /// The specimen.
    pub specimen: PathBuf,
    /// The robot file, or `None` for the built-in one.
    pub robot: Option<PathBuf>,
    /// Trajectory path.
    pub output: PathBuf,
    /// Trajectory format.
    pub format: Format,
    /// Report path.
    pub report: PathBuf,
    /// Command-line overrides of the robot's process defaults.
    pub overrides: RawArgs,
}

impl RawArgs {
    /// Checks the raw arguments into a job.
    pub fn into_job(self) -> Result<PlanJob, Failure> {
        let Some(specimen) = self.specimen.clone() else {
            return Err(Failure {
                code: exit::USAGE,
                message: "no specimen given: pwm-plan SPECIMEN.svg [options]".into(),
            });
        };
        let stem = specimen
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "specimen".into());
        let output = self.output.clone().unwrap_or_else(|| {
            let extension = match self.format {
                Some(Format::Mcap) => "mcap",
                _ => "csv",
            };
            PathBuf::from(format!("{stem}.trajectory.{extension}"))
        });
        let format = self.format.unwrap_or_else(|| Format::of(&output));
        let report = self
            .report
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("{stem}.report.json")));
        let mut inputs = vec![specimen.clone()];
        inputs.extend(self.process.robot.clone());
        for out in [&output, &report] {
            if let Some(input) = inputs.iter().find(|i| same_file(i, out) || *i == out) {
                let e = OutputError::SameAsInput {
                    path: input.clone(),
                };
                return Err(Failure::new(exit::OUTPUT, &e));
            }
        }
        if output == report {
            return Err(Failure {
                code: exit::USAGE,
                message: format!(
                    "the trajectory and the report would both be written to {}",
                    output.display()
                ),
            });
        }
        Ok(PlanJob {
            specimen,
            robot: self.process.robot.clone(),
            output,
            format,
            report,
            overrides: self,
        })
    }
}

/// A plan's inputs, read and checked.
pub struct Loaded {
    /// The robot.
    pub robot: Robot,
    /// The specimen, as read.
    pub specimen: Specimen,
    /// The options it is planned with.
    pub options: PlanOptions,
}

impl PlanJob {
    /// Plans, writes the trajectory and the report atomically; with `record`, also records
    /// what the plots need. A progress bar is shown on stderr unless `quiet` (or stderr is no
    /// terminal).
    pub fn run(&self, quiet: bool, record: bool) -> Result<(Robot, Outcome), crate::Error> {
        let loaded = self.load(quiet)?;
        let outcome = self.plan(&loaded, quiet, record)?;
        Ok((loaded.robot, outcome))
    }

    /// Reads the robot and the specimen, and checks the options.
    pub fn load(&self, quiet: bool) -> Result<Loaded, crate::Error> {
        let robot = load_robot(self.robot.as_deref())?;
        let options = self.overrides.process.validated(&robot)?;
        let (specimen, options) =
            self.overrides
                .process
                .load(&self.specimen, &options, &robot, quiet)?;
        Ok(Loaded {
            robot,
            specimen,
            options,
        })
    }

    /// Plans what was loaded (see [`PlanJob::run`]).
    pub fn plan(
        &self,
        loaded: &Loaded,
        quiet: bool,
        record: bool,
    ) -> Result<Outcome, crate::Error> {
        crate::run::run(
            &Request {
                path: &self.specimen,
                specimen: &loaded.specimen,
                robot: &loaded.robot,
                options: &loaded.options,
            },
            Outputs {
                files: Some((self.output.clone(), self.report.clone())),
                format: self.format,
                record,
                speed_search: !self.overrides.no_speed_search,
                progress: !quiet,
                extra: None,
            },
        )
    }
}

/// Runs the plan command.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let quiet = raw.quiet;
    let job = raw.into_job()?;
    let plot_dir = job.overrides.plot.clone();
    if let Some(dir) = &plot_dir {
        super::args::usable_dir(dir, &[&job.output, &job.report])?;
    }
    let loaded = job.load(quiet)?;
    let robot = &loaded.robot;
    let planned = job.plan(&loaded, quiet, plot_dir.is_some()).map_err(|e| {
        let infeasible = exit::code_of(&e) == exit::INFEASIBLE;
        let searched = match &e {
            crate::Error::Plan(r) => r.search.as_deref().cloned(),
            _ => None,
        };
        // A refusal of the plan names the specimen, as `check` does (a batch's log holds
        // many); the readers' errors name their files themselves.
        let of_the_plan = matches!(
            &e,
            crate::Error::Plan(_) | crate::Error::Floor(crate::floor::FloorError::TooSteep { .. })
        );
        let mut f = Failure::from(e);
        if of_the_plan {
            f.message = format!("{}: {}", job.specimen.display(), f.message);
        }
        if infeasible {
            f.message.push_str(
                "\n  hint: `pwm-plan check SPECIMEN` with the same process options names the cause and searches \
                 for a speed or base offset that works",
            );
            // Where the search may take over, the corridor of its candidate that got furthest
            // shows where it breaks (the first, when it tried none).
            if let Some(dir) = plot_dir.as_ref().filter(|_| searches(&loaded.options)) {
                let number = searched.as_ref().map_or(1, |s| s.candidate);
                let plotted = corridor_plot(&job, &loaded, dir, (number, searched.as_ref()));
                f.message.push_str(&match plotted {
                    Ok(files) => format!(
                        "\n  plotted the searched base path's corridor (candidate {number}) into {}",
                        files[0].display()
                    ),
                    Err(e) => format!("\n  the corridor could not be plotted: {}", e.message),
                });
            }
        }
        f
    })?;
    let mut text = plan_summary(
        &job.specimen,
        robot,
        &planned.summary,
        planned.extent,
        (&job.output, &job.report),
    );
    if let Some(h) = &planned.headroom {
        text.push_str(&headroom_text(h));
    }
    if let (Some(dir), Some(rec)) = (&plot_dir, &planned.recording) {
        let margins =
            serde_json::to_value(&planned.summary.margins).expect("the margins are plain data");
        let ctx = PlotContext {
            robot,
            joint_names: &robot.joint_names,
            specimen: specimen_name(&job.specimen),
            contours: &planned.footprint,
            worst: worst_points(&margins),
            markers: Vec::new(),
        };
        // The trajectory and report are in place: a figure that cannot be written takes
        // them back, so a failed run leaves nothing.
        let drawn = (|| {
            let output = |e: PlotError| Failure::new(exit::OUTPUT, &e);
            let staged = Staged::new(dir).map_err(output)?;
            let mut files = write_plots(rec, &ctx, staged.path()).map_err(output)?;
            if planned.summary.base_path == "search" {
                files.extend(corridor_plot(
                    &job,
                    &loaded,
                    staged.path(),
                    (planned.summary.base_candidate, None),
                )?);
            }
            staged.commit(&files).map_err(output)
        })();
        let files = drawn.inspect_err(|_| crate::io::take_back(&[&job.output, &job.report]))?;
        let _ = writeln!(
            text,
            "  plotted {} figures (SVG and PNG) into {}",
            files.len() / 2,
            dir.display()
        );
    }
    if !quiet {
        super::emit(&text)?;
    }
    Ok(())
}

/// Whether the plan's options let the search find the base path.
fn searches(options: &PlanOptions) -> bool {
    options
        .base_path
        .given_offset(options.base_offset)
        .allows("search")
}

/// Draws the searched base path's corridor of `loaded` at candidate `number` into `dir`,
/// with that candidate's `failure` on a refused plan; returns the files.
fn corridor_plot(
    job: &PlanJob,
    loaded: &Loaded,
    dir: &Path,
    (number, failure): (usize, Option<&SearchFailure>),
) -> Result<Vec<PathBuf>, Failure> {
    let (robot, specimen) = (&loaded.robot, &loaded.specimen);
    let survey = corridor_survey(specimen, robot, &loaded.options, number)
        .map_err(|e| Failure::from(crate::Error::from(e)))?;
    let contours = condition(specimen, &robot.conditioning)
        .map(|c| c.specimen.footprint())
        .unwrap_or_default();
    let name = specimen_name(&job.specimen);
    write_corridor_plot(&survey, &contours, (&name, robot), (number, failure), dir)
        .map_err(|e| Failure::new(exit::OUTPUT, &e))
}
