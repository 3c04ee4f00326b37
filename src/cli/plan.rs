//! `pwm-plan [plan] SPECIMEN`: plan a specimen and write its trajectory and report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use super::Failure;
use crate::cli::exit;
use crate::io::report::Report;
use crate::io::trajectory::CsvSink;
use crate::io::{AtomicFile, same_file};
use crate::pipeline::base_path::OffsetSource;
use crate::pipeline::condition::condition;
use crate::plan::{PlanSummary, plan};
use crate::plot::{PlotContext, Recording, Tee, recorder, worst_points, write_plots};
use crate::progress::{Counted, Progress};
use crate::robot::ClearanceClass;
use crate::robot::Robot;
use crate::types::Contour;
use crate::types::Extreme;
use crate::types::{OutputError, SampleSink};

/// Raw arguments of the plan command, as clap parses them.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The specimen: an SVG drawing of the walls' centrelines, or a slicer's G-code (`.gcode`,
    /// `.gco`, `.g`, `.nc`), whose layers and feed rate it brings.
    #[arg(required = true)]
    pub specimen: Option<PathBuf>,
    /// Process options and robot.
    #[command(flatten)]
    pub process: super::check::ProcessArgs,
    /// Trajectory CSV to write [default: SPECIMEN-STEM.trajectory.csv].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// JSON report to write [default: SPECIMEN-STEM.report.json].
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Also draw the plan's plots (SVG and PNG) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Skip the search for the highest feasible nozzle speed (it re-plans a dozen times at a
    /// coarse rate).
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
        let output = self
            .output
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("{stem}.trajectory.csv")));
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
            report,
            overrides: self,
        })
    }
}

/// Loads the robot file, or the built-in robot.
pub fn load_robot(path: Option<&Path>) -> Result<Robot, crate::Error> {
    Ok(match path {
        Some(p) => Robot::from_file(p)?,
        None => Robot::builtin()?,
    })
}

impl PlanJob {
    /// Plans, writes the trajectory and the report atomically, and returns the summary.
    pub fn run(&self) -> Result<Planned, crate::Error> {
        self.run_with(true, false)
    }

    /// As [`PlanJob::run`], with a progress bar on stderr unless `quiet` (or stderr is no
    /// terminal), and with a recording for the plots if `record`.
    pub fn run_with(&self, quiet: bool, record: bool) -> Result<Planned, crate::Error> {
        let robot = load_robot(self.robot.as_deref())?;
        let options = self.overrides.process.options(&robot);
        options.validate().map_err(crate::Error::from)?;
        let (drawing, options) =
            self.overrides
                .process
                .load(&self.specimen, &robot, &options, quiet)?;
        crate::diagnose::check_size(&drawing, &options).map_err(crate::Error::from)?;
        for path in [&self.output, &self.report] {
            if path.is_dir() {
                return Err(OutputError::Io {
                    path: path.clone(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::IsADirectory,
                        "is a folder, not a file",
                    ),
                }
                .into());
            }
        }
        // Both temporary files exist before planning starts, so an unwritable report cannot
        // leave a trajectory without its report.
        let file = AtomicFile::create(&self.output)?;
        let mut report_file = AtomicFile::create(&self.report)?;
        let mut sink = CsvSink::new(file, &robot.joint_names, &self.output)?;
        // What the planner prints: the contours once conditioned (as `plan` conditions them).
        let printed = condition(&drawing, &robot.conditioning)
            .map_err(crate::plan::PlanError::from)?
            .specimen;
        let footprint = printed.footprint();
        // The bar's length is estimated before planning: the nozzle travels every contour at
        // the nozzle speed, plus a lead-in and lead-out per pass (the moves from and to park
        // and the travel moves are short and not counted).
        let sliced = printed.sliced(options.layers, options.layer_height);
        let passes = sliced
            .layers
            .iter()
            .map(|l| l.contours.len())
            .sum::<usize>();
        let passes = if footprint.len() == 1 && footprint[0].closed {
            1
        } else {
            passes
        };
        let time = sliced.length() / options.speed + 2.0 * passes as f64 * robot.process.lead_time;
        let expected = (time * options.rate) as u64 + 1;
        let progress = Progress::new(expected, "planning", quiet);
        // The recorder replays the collision checks to plot each pair class's clearance (the
        // planner's own checker is internal to `plan`).
        let mut rec =
            record.then(|| recorder(&robot, Some(&footprint), Some(options.layer_height)));
        // On any error the sink (and its temporary file) is dropped: nothing is left behind.
        let summary = {
            let mut tee;
            let inner: &mut dyn SampleSink = match rec.as_mut() {
                Some(r) => {
                    tee = Tee(&mut sink, r);
                    &mut tee
                }
                None => &mut sink,
            };
            let mut counted = Counted::new(inner, &progress);
            plan(&drawing, &robot, &options, &mut counted)?
        };
        progress.finish();
        let recording = rec.and_then(|r| r.finish());
        let headroom = (!self.overrides.no_speed_search)
            .then(|| crate::diagnose::speed_headroom(&drawing, &robot, &options));
        let specimen = self.specimen.to_string_lossy();
        let output = self.output.to_string_lossy();
        let report = Report::new(
            &specimen,
            &options,
            &robot,
            &summary,
            headroom.as_ref(),
            Some(&output),
        )
        .with_warnings(drawing.warnings());
        std::io::Write::write_all(&mut report_file, report.to_json().as_bytes()).map_err(
            |source| OutputError::Io {
                path: self.report.clone(),
                source,
            },
        )?;
        sink.finish()?.commit()?;
        if let Err(e) = report_file.commit() {
            // The trajectory is already in place: take it back rather than leave half a plan.
            let _ = std::fs::remove_file(&self.output);
            return Err(e.into());
        }
        Ok(Planned {
            summary,
            robot,
            headroom,
            footprint,
            recording,
        })
    }
}

/// A successful plan.
#[derive(Debug)]
pub struct Planned {
    /// What the plan found.
    pub summary: PlanSummary,
    /// The robot it was planned for.
    pub robot: Robot,
    /// The speed search, unless skipped.
    pub headroom: Option<crate::diagnose::SpeedHeadroom>,
    /// The specimen's distinct contours.
    pub footprint: Vec<Contour>,
    /// What the plots need, when asked for.
    pub recording: Option<Recording>,
}

/// One line on the speed search.
pub fn headroom_text(h: &crate::diagnose::SpeedHeadroom) -> String {
    match (&h.binding, &h.at) {
        (Some(b), Some(at)) => format!(
            "  highest feasible nozzle speed {:.4} m/s; above it the {b} binds ({at})\n",
            h.speed
        ),
        (Some(b), None) => format!(
            "  highest feasible nozzle speed {:.4} m/s; above it: {b}\n",
            h.speed
        ),
        (None, _) => format!(
            "  every limit holds up to {:.1} m/s, the fastest speed searched\n",
            h.speed
        ),
    }
}

/// The human summary printed after a successful plan.
pub fn summary_text(job: &PlanJob, robot: &Robot, s: &PlanSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "planned {} on {}: {} layers, {:.1} s, {} samples at {} Hz, nozzle {:.4} m/s",
        job.specimen.display(),
        robot.name,
        s.layers.len(),
        s.duration,
        s.samples,
        s.rate,
        s.speed
    );
    let contours = match (s.contours, s.contour_closed) {
        (1, true) => format!("contour {:.3} m (closed)", s.contour_length),
        (1, false) => format!("contour {:.3} m (open)", s.contour_length),
        (n, _) => format!("{n} contours {:.3} m", s.contour_length),
    };
    let _ = writeln!(
        out,
        "  base offset {:.3} m ({}), base path {:.3} m, {contours}, class {}, corner deviation \
         {:.2} mm",
        s.base.offset,
        match s.base.offset_source {
            OffsetSource::Reach => "from the arm's reach",
            OffsetSource::Given => "given",
        },
        s.base.path_length,
        s.ik_class,
        s.corner_deviation * 1e3
    );
    if let Some(c) = s.conditioning.describe() {
        let _ = writeln!(out, "  conditioning: {c}");
    }
    if s.travel.moves > 0 {
        let _ = writeln!(
            out,
            "  {} travel moves, {:.3} m in {:.1} s; flow off for {:.1} s between the first and \
             last bead",
            s.travel.moves, s.travel.distance, s.travel.time, s.extrusion_off_time
        );
    }
    let _ = writeln!(
        out,
        "  {:<24} {:>10} {:<11} where (nozzle position)",
        "worst margins", "value", "unit"
    );
    let m = &s.margins;
    let rows: [(&str, &Option<Extreme>, f64, &str); 15] = [
        (
            "joint position margin",
            &m.joint_position_margin,
            1.0,
            "rad",
        ),
        (
            "joint velocity",
            &m.joint_velocity_fraction,
            100.0,
            "% of limit",
        ),
        (
            "joint acceleration",
            &m.joint_acceleration_fraction,
            100.0,
            "% of limit",
        ),
        ("joint jerk (peak)", &m.peak_joint_jerk, 1.0, "rad/s³"),
        (
            "base velocity",
            &m.base_velocity_fraction,
            100.0,
            "% of limit",
        ),
        (
            "base acceleration",
            &m.base_acceleration_fraction,
            100.0,
            "% of limit",
        ),
        ("base accel. (peak)", &m.peak_base_acceleration, 1.0, "m/s²"),
        (
            "base ang. accel.",
            &m.peak_base_angular_acceleration,
            1.0,
            "rad/s²",
        ),
        ("base clearance", &m.base_clearance, 1e3, "mm"),
        ("tracking error", &m.tracking_position_error, 1e3, "mm"),
        ("nozzle tilt", &m.tracking_axis_error, 1.0, "rad"),
        ("manipulability", &m.manipulability, 1.0, ""),
        ("wrist |q5| margin", &m.wrist_singularity, 1.0, "rad"),
        ("elbow margin", &m.elbow_singularity, 1.0, "rad"),
        ("shoulder margin", &m.shoulder_singularity, 1.0, "m"),
    ];
    for (name, e, scale, unit) in rows {
        if let Some(e) = e {
            let at = &e.at;
            let joint = at
                .joint
                .as_ref()
                .map(|j| format!("{j}, "))
                .unwrap_or_default();
            let _ = writeln!(
                out,
                "    {name:<22} {:>10.4} {unit:<11} {joint}layer {}, t = {:.2} s, ({:.3}, {:.3}) m",
                e.value * scale,
                at.layer,
                at.t,
                at.x,
                at.y
            );
        }
    }
    let _ = writeln!(out, "  minimum clearances (threshold):");
    for class in ClearanceClass::ALL {
        if let Some(c) = s.clearances.get(class) {
            let _ = writeln!(
                out,
                "    {:<22} {:>10.1} mm ({:>4.1})  {} – {}, layer {}, t = {:.3} s, at ({:.3}, {:.3}, {:.3}) m",
                class.to_string(),
                c.value * 1e3,
                c.threshold * 1e3,
                c.bodies[0],
                c.bodies[1],
                c.layer,
                c.t,
                c.point[0],
                c.point[1],
                c.point[2]
            );
        }
    }
    let _ = writeln!(
        out,
        "  wrote {} and {}",
        job.output.display(),
        job.report.display()
    );
    out
}

/// Runs the plan command; returns the exit code.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let quiet = raw.quiet;
    let job = raw.into_job()?;
    let plot_dir = job.overrides.plot.clone();
    let planned = job.run_with(quiet, plot_dir.is_some()).map_err(|e| {
        let infeasible = exit::code_of(&e) == exit::INFEASIBLE;
        let mut f = Failure::from(e);
        if infeasible {
            f.message.push_str(
                "\n  hint: `pwm-plan check SPECIMEN` with the same process options names the cause and searches \
                 for a speed or base offset that works",
            );
        }
        f
    })?;
    let mut text = summary_text(&job, &planned.robot, &planned.summary);
    if let Some(h) = &planned.headroom {
        text.push_str(&headroom_text(h));
    }
    if let (Some(dir), Some(rec)) = (&plot_dir, &planned.recording) {
        let margins =
            serde_json::to_value(&planned.summary.margins).expect("the margins are plain data");
        let ctx = PlotContext {
            robot: &planned.robot,
            joint_names: &planned.robot.joint_names,
            specimen: specimen_name(&job.specimen),
            contours: &planned.footprint,
            worst: worst_points(&margins),
            markers: Vec::new(),
        };
        let files = write_plots(rec, &ctx, dir).map_err(|e| Failure::new(exit::OUTPUT, &e))?;
        let _ = writeln!(
            text,
            "  plotted {} figures (SVG and PNG) into {}",
            files.len() / 2,
            dir.display()
        );
    }
    if !quiet {
        print!("{text}");
    }
    Ok(())
}

/// A specimen's name for plot titles: its file name.
pub fn specimen_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}
