//! Running one job: a specimen on a robot with its options, planned once into every output it
//! asks for (the trajectory and report files, a recording for the plots, any other sink), the
//! files committed together or not at all. `plan`, `check` and `batch` all run jobs here.

use std::path::{Path, PathBuf};

use crate::diagnose::{SearchAhead, SpeedHeadroom, check_size};
use crate::io::AtomicFile;
use crate::io::report::Report;
use crate::io::specimen::SpecimenError;
use crate::io::trajectory::{BackgroundWriter, Format, TrajectoryWriter};
use crate::pipeline::condition::condition;
use crate::plan::{PlanError, PlanSummary, plan};
use crate::plot::{Recording, recorder};
use crate::progress::{Counted, Progress};
use crate::robot::Robot;
use crate::types::{Contour, Fanout, OutputError, PlanOptions, SampleSink, Specimen, SpeedSource};

/// What to plan.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    /// The specimen's file, as the report names it.
    pub path: &'a Path,
    /// The specimen, as read.
    pub specimen: &'a Specimen,
    /// The robot.
    pub robot: &'a Robot,
    /// The options, checked.
    pub options: &'a PlanOptions,
}

/// What to make of the plan.
#[derive(Default)]
pub struct Outputs<'s> {
    /// The trajectory and the JSON report: both appear, or neither.
    pub files: Option<(PathBuf, PathBuf)>,
    /// The trajectory's format.
    pub format: Format,
    /// Record what the plots need.
    pub record: bool,
    /// Search for the highest feasible speed (it plans a few times more, at the plan's rate).
    pub speed_search: bool,
    /// Show a progress bar on stderr (when it is a terminal).
    pub progress: bool,
    /// Another sink fed in the same pass.
    pub extra: Option<&'s mut dyn SampleSink>,
}

/// A successful job.
#[derive(Debug)]
pub struct Outcome {
    /// What the plan found.
    pub summary: PlanSummary,
    /// The specimen's bounding box, world metres (`min`, `max`).
    pub extent: Option<(nalgebra::Point2<f64>, nalgebra::Point2<f64>)>,
    /// The speed search, when asked for.
    pub headroom: Option<SpeedHeadroom>,
    /// What the plots need, when asked for.
    pub recording: Option<Recording>,
    /// The specimen's distinct contours.
    pub footprint: Vec<Contour>,
}

/// Plans `request` into `outputs`. On any error nothing is written: the temporary files are
/// dropped, and a trajectory already renamed into place is taken back if its report fails.
pub fn run(request: &Request, outputs: Outputs) -> Result<Outcome, crate::Error> {
    let Request {
        path,
        specimen,
        robot,
        options,
    } = *request;
    check_size(specimen, options).map_err(|e| match options.speed_source {
        // The speed came from the file's feed rate: the file is what to fix (exit 3).
        SpeedSource::File => crate::Error::from(SpecimenError::Limit {
            origin: path.display().to_string(),
            place: None,
            what: format!(
                "its extrusion feed rate, {:.3e} m/s, makes more than 10^9 samples of this print",
                options.speed
            ),
            why: "a print is not months long: check the file's F words, or give --speed",
        }),
        _ => e.into(),
    })?;
    // Both temporary files exist before planning starts, so an unwritable report cannot
    // leave a trajectory without its report.
    let files = match &outputs.files {
        Some((csv, report)) => {
            for p in [csv, report] {
                refuse_folder(p)?;
            }
            let sink = TrajectoryWriter::new(outputs.format, AtomicFile::create(csv)?, robot, csv)?
                .on_floor(options.floor.as_ref(), robot)?;
            Some((
                BackgroundWriter::spawn(sink, csv)?,
                AtomicFile::create(report)?,
            ))
        }
        None => None,
    };
    // What the planner prints: the contours once conditioned (as `plan` conditions them).
    let printed = condition(specimen, &robot.conditioning).map_err(PlanError::from)?;
    let footprint = printed.specimen.footprint();
    let progress = Progress::new(
        expected_samples(&printed.specimen, robot, options),
        "planning",
        !outputs.progress,
    );
    let mut recording = outputs
        .record
        .then(|| recorder(robot, Some(&footprint), None));
    let (mut csv, report_file) = match files {
        Some((csv, report)) => (Some(csv), Some(report)),
        None => (None, None),
    };
    // The speed search runs ahead on a thread of its own while the plan is made, from the
    // plan's first layer (see diagnose::SearchAhead); the scope waits for it, whatever
    // happens to the plan.
    let (summary, csv, headroom) = std::thread::scope(|scope| {
        let mut ahead = outputs
            .speed_search
            .then(|| SearchAhead::spawn(scope, specimen, robot, options));
        let summary = {
            let mut sinks = Fanout(Vec::new());
            if let Some(a) = ahead.as_mut() {
                sinks.0.push(a);
            }
            if let Some(s) = csv.as_mut() {
                sinks.0.push(s);
            }
            if let Some(r) = recording.as_mut() {
                sinks.0.push(r);
            }
            if let Some(e) = outputs.extra {
                sinks.0.push(e);
            }
            let mut counted = Counted::new(&mut sinks, &progress);
            plan(specimen, robot, options, &mut counted)?
        };
        progress.finish();
        // The writer finishes the file while the speed search plans.
        let csv = csv.map(BackgroundWriter::close);
        // Faster plans on the same kind of base path, and on the ring at the same offset.
        let headroom = ahead.map(|a| a.finish(specimen, robot, options, &summary));
        Ok::<_, crate::Error>((summary, csv, headroom))
    })?;
    let recording = recording.and_then(|r| r.finish()).map(|mut r| {
        // The planner's own minima: the recorder took its clearances from the planner.
        r.clearances = Some(summary.clearances.clone());
        r
    });
    if let (Some(csv), Some(mut report_file), Some((csv_path, report_path))) =
        (csv, report_file, &outputs.files)
    {
        // The reader's warnings, then conditioning's.
        let warnings: Vec<String> = specimen
            .warnings()
            .iter()
            .cloned()
            .chain(printed.summary.warnings())
            .collect();
        let specimen_name = path.to_string_lossy();
        let csv_name = csv_path.to_string_lossy();
        let report = Report::new(
            &specimen_name,
            options,
            robot,
            &summary,
            headroom.as_ref(),
            Some(&csv_name),
        )
        .with_warnings(&warnings)
        .with_extent(specimen.extent());
        std::io::Write::write_all(&mut report_file, report.to_json().as_bytes()).map_err(
            |source| OutputError::Io {
                path: report_path.clone(),
                source,
            },
        )?;
        AtomicFile::commit_both(csv.join()?, report_file)?;
    }
    Ok(Outcome {
        summary,
        extent: specimen.extent(),
        headroom,
        recording,
        footprint,
    })
}

/// An output path that is a folder is refused before anything is planned.
fn refuse_folder(path: &Path) -> Result<(), OutputError> {
    if path.is_dir() {
        return Err(OutputError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a folder, not a file",
            ),
        });
    }
    Ok(())
}

/// The progress bar's length, estimated before planning: the nozzle travels every contour at
/// the nozzle speed, plus a lead-in and lead-out per pass (the moves from and to park and the
/// travel moves are short and not counted).
fn expected_samples(specimen: &Specimen, robot: &Robot, options: &PlanOptions) -> u64 {
    let sliced = specimen.sliced(options.layers, options.layer_height);
    let footprint = specimen.footprint();
    let passes = if footprint.len() == 1 && footprint[0].closed {
        1
    } else {
        sliced
            .layers
            .iter()
            .map(|l| l.contours.len())
            .sum::<usize>()
    };
    let time = sliced.length() / options.speed + 2.0 * passes as f64 * robot.process.lead_time;
    (time * options.rate) as u64 + 1
}
