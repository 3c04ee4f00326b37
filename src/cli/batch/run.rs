//! Planning many specimens: expanding paths, sharding, running in parallel, and summarising
//! for people (a table) and for CI dashboards (JSON and JUnit XML).
//!
//! Each specimen is planned on its own rayon task and caught whole: a bad file, an infeasible
//! plan or even a panic in one specimen becomes that specimen's failed row and never stops the
//! others. The list is sorted before sharding, so `--shard K/N` picks the same specimens on
//! every machine, and the results come back in that order whatever the scheduling.

use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;

use globset::GlobBuilder;
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;
use walkdir::WalkDir;

use crate::cli::args::specimen_options;
use crate::cli::exit;
use crate::diagnose::{cause_of, diagnose};
use crate::plan::{PlanError, PlanSummary};
use crate::robot::Robot;
use crate::run::{Outputs, Request};
use crate::types::{Extreme, Location, PlanOptions};

/// File extensions taken from a folder: drawings and G-code (see [`crate::io::specimen::is_gcode`]).
const SPECIMEN_EXTENSIONS: [&str; 6] = ["svg", "svgz", "gcode", "gco", "g", "nc"];

/// Why the list of specimens cannot be made.
#[derive(Debug, Error)]
pub enum BatchError {
    /// A glob matched no file.
    #[error("`{0}` matches no file")]
    NoMatch(String),
    /// A folder holds no specimen (a wrong or empty folder would pass as zero specimens).
    #[error(
        "{}: the folder holds no specimen (no .svg, .svgz, .gcode, .gco, .g or .nc file)",
        .0.display()
    )]
    EmptyFolder(PathBuf),
    /// A folder cannot be listed.
    #[error("{}: cannot list the folder: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A glob does not parse.
    #[error("invalid glob `{pattern}`: {reason}")]
    Pattern {
        /// The glob.
        pattern: String,
        /// What is wrong.
        reason: String,
    },
    /// `--shard` is not `K/N` with 1 ≤ K ≤ N.
    #[error("invalid shard `{0}`: expected K/N with 1 <= K <= N, e.g. 2/4")]
    Shard(String),
    /// Two specimens would write the same output file.
    #[error("{} and {} would both write {}", a.display(), b.display(), out.display())]
    SameOutput {
        /// One specimen.
        a: PathBuf,
        /// The other.
        b: PathBuf,
        /// The file.
        out: PathBuf,
    },
}

/// A deterministic share of a list: the `k`-th (1-based) of `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which share, 1-based.
    pub k: usize,
    /// How many shares.
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = BatchError;
    fn from_str(s: &str) -> Result<Shard, BatchError> {
        let bad = || BatchError::Shard(s.to_owned());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

/// Files, folders (every specimen inside, recursively) and globs (`*`, `?`, `**`, `[..]`,
/// `{a,b}`) to a sorted list without duplicates, a file named twice (by two spellings or a
/// link) kept once. A plain path that does not exist is kept, so
/// it fails as that specimen's row; a glob that matches nothing, or a folder that holds no
/// specimen, is an error (most likely a typo).
pub fn expand(inputs: &[String]) -> Result<Vec<PathBuf>, BatchError> {
    let mut out = Vec::new();
    for input in inputs {
        let p = PathBuf::from(input);
        if input.contains(['*', '?', '[', '{']) {
            let found = glob(input)?;
            if found.is_empty() {
                return Err(BatchError::NoMatch(input.clone()));
            }
            out.extend(found);
        } else if p.is_dir() {
            let before = out.len();
            out.extend(files_under(&p)?.into_iter().filter(|f| is_specimen(f)));
            if out.len() == before {
                return Err(BatchError::EmptyFolder(p));
            }
        } else {
            out.push(p);
        }
    }
    out.sort();
    out.dedup();
    // Two spellings of one file (`c.svg`, `./c.svg`, a link) are one specimen: the first in
    // order is kept.
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| std::fs::canonicalize(p).map_or(true, |c| seen.insert(c)));
    Ok(out)
}

/// The specimens of shard `s` of the sorted list: every `n`-th from the `k`-th.
pub fn shard(paths: &[PathBuf], s: Shard) -> Vec<PathBuf> {
    paths
        .iter()
        .enumerate()
        .filter(|(i, _)| i % s.n == s.k - 1)
        .map(|(_, p)| p.clone())
        .collect()
}

fn is_specimen(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| SPECIMEN_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Every file under `dir`, in sorted order, hidden files and folders (`.name`) left out.
fn files_under(dir: &Path) -> Result<Vec<PathBuf>, BatchError> {
    let hidden =
        |e: &walkdir::DirEntry| e.depth() > 0 && e.file_name().to_string_lossy().starts_with('.');
    let mut out = Vec::new();
    for entry in WalkDir::new(dir)
        .sort_by_file_name()
        .into_iter()
        .filter_entry(|e| !hidden(e))
    {
        let entry = entry.map_err(|e| BatchError::Folder {
            path: e.path().unwrap_or(dir).to_path_buf(),
            source: e.into(),
        })?;
        if entry.file_type().is_file() {
            out.push(entry.into_path());
        }
    }
    Ok(out)
}

/// The files a glob matches: those under its literal leading folders whose path matches it
/// (`*` and `?` stay within one folder name, `**` spans folders).
fn glob(pattern: &str) -> Result<Vec<PathBuf>, BatchError> {
    let matcher = GlobBuilder::new(pattern)
        .literal_separator(true)
        .build()
        .map_err(|e| BatchError::Pattern {
            pattern: pattern.to_owned(),
            reason: e.kind().to_string(),
        })?
        .compile_matcher();
    // The folders before the first component with a wildcard are where the walk starts.
    let root: PathBuf = Path::new(pattern)
        .components()
        .take_while(|c| {
            !c.as_os_str()
                .to_string_lossy()
                .contains(['*', '?', '[', '{'])
        })
        .collect();
    let (walk_from, strip) = if root.as_os_str().is_empty() {
        (PathBuf::from("."), true)
    } else {
        (root, false)
    };
    if !walk_from.is_dir() {
        return Ok(Vec::new());
    }
    Ok(files_under(&walk_from)?
        .into_iter()
        .map(|p| match (strip, p.strip_prefix(".")) {
            (true, Ok(rel)) => rel.to_path_buf(),
            _ => p,
        })
        .filter(|p| matcher.is_match(p))
        .collect())
}

/// The check closest to its limit in a successful plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorstMargin {
    /// The check.
    pub check: &'static str,
    /// Headroom left as a fraction of the limit: 1 is far from it, 0 at it.
    pub headroom: f64,
    /// The measure's value.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
    /// Where.
    pub at: Location,
}

impl fmt::Display for WorstMargin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {:.4} {} ({:.0}% headroom) at {}",
            self.check,
            self.value,
            self.unit,
            self.headroom * 100.0,
            self.at
        )
    }
}

/// The limited measure of `s` with the least headroom (each measure normalised by its limit:
/// joint positions by half their range, speeds by their limit, tracking by its tolerance, the
/// base gap by its distance beyond the minimum clearance).
pub fn worst_margin(s: &PlanSummary, robot: &Robot) -> Option<WorstMargin> {
    let m = &s.margins;
    let p = &robot.planning;
    let arm = &robot.arm;
    let half_range = |e: &Extreme| {
        let j =
            e.at.joint
                .as_ref()
                .and_then(|j| robot.joint_names.iter().position(|n| n == j))
                .filter(|&j| j >= 3)
                .map(|j| j - 3)?;
        Some(0.5 * (arm.upper()[j] - arm.lower()[j]))
    };
    let mut candidates: Vec<WorstMargin> = Vec::new();
    let mut push =
        |check, unit, e: &Option<Extreme>, headroom: &dyn Fn(&Extreme) -> Option<f64>| {
            if let Some(e) = e
                && let Some(h) = headroom(e)
            {
                candidates.push(WorstMargin {
                    check,
                    headroom: h,
                    value: e.value,
                    unit,
                    at: e.at.clone(),
                });
            }
        };
    push(
        "joint position margin",
        "rad",
        &m.joint_position_margin,
        &|e| half_range(e).map(|h| e.value / h),
    );
    push(
        "joint velocity",
        "of limit",
        &m.joint_velocity_fraction,
        &|e| Some(1.0 - e.value),
    );
    push(
        "base velocity",
        "of limit",
        &m.base_velocity_fraction,
        &|e| Some(1.0 - e.value),
    );
    push("tracking error", "m", &m.tracking_position_error, &|e| {
        Some(1.0 - e.value / p.max_tracking_error)
    });
    push("nozzle tilt", "rad", &m.tracking_axis_error, &|e| {
        Some(1.0 - e.value / p.max_orientation_error)
    });
    push("base clearance", "m", &m.base_clearance, &|e| {
        Some(if e.value > 0.0 {
            1.0 - p.base_clearance / e.value
        } else {
            0.0
        })
    });
    candidates
        .into_iter()
        .min_by(|a, b| a.headroom.total_cmp(&b.headroom))
}

/// How a batch runs.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// Worker threads; 0 = one per core.
    pub jobs: usize,
    /// Search for hints on failures (several dry-run plans each).
    pub hints: bool,
    /// Write each specimen's trajectory and report into this folder (`STEM.trajectory.csv`,
    /// `STEM.report.json`); `None` checks only.
    pub out_dir: Option<PathBuf>,
}

/// Whether a specimen passed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Planned, every check passed.
    Passed,
    /// The plan is infeasible (exit code 5).
    Infeasible,
    /// The input could not be used (specimen, option, output file) or a bug.
    Error,
}

/// One specimen's row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpecimenResult {
    /// The specimen file (in the summary as text, a name that is not UTF-8 with its bad
    /// bytes replaced).
    #[serde(serialize_with = "lossy_path")]
    pub specimen: PathBuf,
    /// Passed or not.
    pub outcome: Outcome,
    /// The exit code `pwm-plan check` would give it.
    pub exit_code: u8,
    /// Wall-clock time, s.
    pub duration: f64,
    /// For a pass: the check with the least headroom.
    pub worst_margin: Option<WorstMargin>,
    /// For a failure: the cause.
    pub cause: Option<String>,
    /// For a failure: where.
    pub at: Option<Location>,
    /// For a failure: the whole message (with hints).
    pub message: Option<String>,
}

/// A path as text, whatever its bytes: serde refuses a path that is not UTF-8.
fn lossy_path<S: serde::Serializer>(path: &Path, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&path.to_string_lossy())
}

/// The outputs one specimen would write in `out_dir`.
pub fn outputs_of(specimen: &Path, out_dir: &Path) -> (PathBuf, PathBuf) {
    let stem = specimen
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "specimen".into());
    (
        out_dir.join(format!("{stem}.trajectory.csv")),
        out_dir.join(format!("{stem}.report.json")),
    )
}

/// Refuses a batch in which two specimens would write the same files.
pub fn check_outputs(paths: &[PathBuf], out_dir: &Path) -> Result<(), BatchError> {
    let mut seen: Vec<(PathBuf, &PathBuf)> = Vec::new();
    for p in paths {
        let (csv, _) = outputs_of(p, out_dir);
        if let Some((_, other)) = seen.iter().find(|(c, _)| *c == csv) {
            return Err(BatchError::SameOutput {
                a: (*other).clone(),
                b: p.clone(),
                out: csv,
            });
        }
        seen.push((csv, p));
    }
    Ok(())
}

/// Plans one specimen (writing its files if `out_dir` is set); never panics out.
pub fn plan_one(
    specimen: &Path,
    robot: &Robot,
    options: &PlanOptions,
    opts: &BatchOptions,
) -> SpecimenResult {
    let start = Instant::now();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        plan_inner(specimen, robot, options, opts)
    }));
    let mut result = match run {
        Ok(r) => r,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            failed(
                specimen,
                exit::INTERNAL,
                "internal error".into(),
                None,
                format!("internal error (a bug: please report it): {what}"),
            )
        }
    };
    result.duration = start.elapsed().as_secs_f64();
    result
}

fn failed(
    specimen: &Path,
    code: u8,
    cause: String,
    at: Option<Location>,
    message: String,
) -> SpecimenResult {
    SpecimenResult {
        specimen: specimen.to_path_buf(),
        outcome: if code == exit::INFEASIBLE {
            Outcome::Infeasible
        } else {
            Outcome::Error
        },
        exit_code: code,
        duration: 0.0,
        worst_margin: None,
        cause: Some(cause),
        at,
        message: Some(message),
    }
}

fn plan_inner(
    specimen: &Path,
    robot: &Robot,
    options: &PlanOptions,
    opts: &BatchOptions,
) -> SpecimenResult {
    let read = crate::io::specimen::read_file(specimen)
        .map_err(crate::Error::from)
        .and_then(|mut d| specimen_options(specimen, &mut d, options, robot).map(|o| (d, o)));
    let (drawing, options) = match read {
        Ok(d) => d,
        Err(e) => return input_failure(specimen, &e),
    };
    let options = &options;
    let request = Request {
        path: specimen,
        specimen: &drawing,
        robot,
        options,
    };
    let outputs = Outputs {
        files: opts.out_dir.as_ref().map(|dir| outputs_of(specimen, dir)),
        ..Outputs::default()
    };
    let planned = crate::run::run(&request, outputs);
    match planned {
        Ok(outcome) => SpecimenResult {
            specimen: specimen.to_path_buf(),
            outcome: Outcome::Passed,
            exit_code: exit::SUCCESS,
            duration: 0.0,
            worst_margin: worst_margin(&outcome.summary, robot),
            cause: None,
            at: None,
            message: None,
        },
        Err(crate::Error::Plan(refused)) => {
            let e = &refused.error;
            let (cause, at) = cause_of(e);
            let cause = match (&e, cause) {
                (PlanError::Output(_), _) => "output file".to_string(),
                (PlanError::InvalidOption(_), _) => "option".to_string(),
                (PlanError::Empty(_) | PlanError::NothingLeft(_), _) => "specimen file".to_string(),
                (_, c) => c.to_string(),
            };
            let code = exit::plan_code(e);
            let message = if opts.hints && code == exit::INFEASIBLE {
                diagnose(&refused, &drawing, robot, options).to_string()
            } else {
                e.to_string()
            };
            failed(specimen, code, cause, at, message)
        }
        Err(e) => input_failure(specimen, &e),
    }
}

/// A failure that is not the plan's own: the file or option it names is the cause.
fn input_failure(specimen: &Path, e: &crate::Error) -> SpecimenResult {
    let cause = match e {
        crate::Error::Specimen(_) => "specimen file",
        crate::Error::Robot(_) => "robot file",
        crate::Error::Output(_) => "output file",
        crate::Error::Floor(crate::floor::FloorError::TooSteep { .. }) => "floor tilt",
        crate::Error::Floor(_) => "floor file",
        crate::Error::Plan(_) => "option",
    };
    failed(
        specimen,
        exit::code_of(e),
        cause.into(),
        None,
        e.to_string(),
    )
}

/// Plans every specimen in parallel on `opts.jobs` threads; results in the order given.
pub fn run_batch(
    paths: &[PathBuf],
    robot: &Robot,
    options: &PlanOptions,
    opts: &BatchOptions,
) -> Result<Vec<SpecimenResult>, rayon::ThreadPoolBuildError> {
    run_batch_with(paths, robot, options, opts, &|_| {})
}

/// As [`run_batch`], calling `done` on the worker thread as each specimen finishes (passed,
/// failed or panicked), in whatever order they finish: for a progress bar.
pub fn run_batch_with(
    paths: &[PathBuf],
    robot: &Robot,
    options: &PlanOptions,
    opts: &BatchOptions,
    done: &(dyn Fn(&SpecimenResult) + Sync),
) -> Result<Vec<SpecimenResult>, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs)
        .build()?;
    Ok(pool.install(|| {
        paths
            .par_iter()
            .map(|p| {
                let r = plan_one(p, robot, options, opts);
                done(&r);
                r
            })
            .collect()
    }))
}

/// The summary table: one row per specimen, then the totals.
pub fn table(results: &[SpecimenResult]) -> String {
    let mut out = String::new();
    let width = results
        .iter()
        .map(|r| r.specimen.display().to_string().chars().count())
        .max()
        .unwrap_or(8)
        .max(8);
    let _ = writeln!(
        out,
        "{:<width$}  {:<10}  {:>8}  worst margin / cause",
        "specimen", "status", "time"
    );
    for r in results {
        let status = match r.outcome {
            Outcome::Passed => "ok".to_string(),
            Outcome::Infeasible => "INFEASIBLE".to_string(),
            Outcome::Error => format!("ERROR({})", r.exit_code),
        };
        let detail = match (&r.worst_margin, &r.cause) {
            (Some(w), _) => format!(
                "{} {:.0}% headroom ({}, t = {:.2} s)",
                w.check,
                w.headroom * 100.0,
                match &w.at.joint {
                    Some(j) => format!("{j}, layer {}", w.at.layer),
                    None => format!("layer {}", w.at.layer),
                },
                w.at.t
            ),
            (None, Some(c)) => match &r.at {
                Some(at) => format!(
                    "{c} at layer {}, t = {:.2} s, ({:.3}, {:.3}) m",
                    at.layer, at.t, at.x, at.y
                ),
                None => c.clone(),
            },
            (None, None) => String::new(),
        };
        let _ = writeln!(
            out,
            "{:<width$}  {:<10}  {:>7.2}s  {detail}",
            r.specimen.display().to_string(),
            status,
            r.duration
        );
    }
    let passed = results
        .iter()
        .filter(|r| r.outcome == Outcome::Passed)
        .count();
    let _ = writeln!(
        out,
        "{} specimen(s): {passed} passed, {} failed",
        results.len(),
        results.len() - passed
    );
    out
}

/// The JSON summary: tool, totals and every row.
pub fn to_json(results: &[SpecimenResult], shard: Option<Shard>) -> String {
    #[derive(Serialize)]
    struct Summary<'a> {
        tool: &'static str,
        version: &'static str,
        shard: Option<String>,
        specimens: usize,
        passed: usize,
        failed: usize,
        results: &'a [SpecimenResult],
    }
    let passed = results
        .iter()
        .filter(|r| r.outcome == Outcome::Passed)
        .count();
    let s = Summary {
        tool: env!("CARGO_PKG_NAME"),
        version: env!("CARGO_PKG_VERSION"),
        shard: shard.map(|s| format!("{}/{}", s.k, s.n)),
        specimens: results.len(),
        passed,
        failed: results.len() - passed,
        results,
    };
    let mut text = serde_json::to_string_pretty(&s).expect("the summary is plain data");
    text.push('\n');
    text
}

/// Escapes text for an XML attribute or element; drops characters XML 1.0 cannot hold.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\t' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

/// JUnit XML, one test case per specimen: an infeasible plan is a `<failure>`, anything else
/// that went wrong an `<error>`.
pub fn to_junit(results: &[SpecimenResult]) -> String {
    let failures = results
        .iter()
        .filter(|r| r.outcome == Outcome::Infeasible)
        .count();
    let errors = results
        .iter()
        .filter(|r| r.outcome == Outcome::Error)
        .count();
    let time: f64 = results.iter().map(|r| r.duration).sum();
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<testsuites name="pwm-plan" tests="{}" failures="{failures}" errors="{errors}" time="{time:.3}">"#,
        results.len()
    );
    let _ = writeln!(
        out,
        r#"  <testsuite name="pwm-plan batch" tests="{}" failures="{failures}" errors="{errors}" time="{time:.3}">"#,
        results.len()
    );
    for r in results {
        let name = xml_escape(&r.specimen.display().to_string());
        let _ = write!(
            out,
            r#"    <testcase classname="pwm-plan" name="{name}" time="{:.3}""#,
            r.duration
        );
        match r.outcome {
            Outcome::Passed => {
                let _ = writeln!(out, "/>");
            }
            Outcome::Infeasible | Outcome::Error => {
                let tag = if r.outcome == Outcome::Infeasible {
                    "failure"
                } else {
                    "error"
                };
                let cause = xml_escape(r.cause.as_deref().unwrap_or(""));
                let message = xml_escape(r.message.as_deref().unwrap_or(""));
                let _ = writeln!(out, ">");
                let _ = writeln!(
                    out,
                    r#"      <{tag} type="{cause}" message="{cause} (exit code {})">{message}</{tag}>"#,
                    r.exit_code
                );
                let _ = writeln!(out, "    </testcase>");
            }
        }
    }
    let _ = writeln!(out, "  </testsuite>");
    let _ = writeln!(out, "</testsuites>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_globs_expand_to_sorted_files() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        for f in [
            "a.svg",
            "b.gcode",
            "notes.txt",
            "text/readme.txt",
            "sub/c.svg",
            "sub/deep/d.SVG",
            "sub/deep/e.svg",
            ".hidden/f.svg",
            "sub/.g.svg",
        ] {
            let p = root.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, "").unwrap();
        }
        let at = |rel: &[&str]| -> Vec<PathBuf> { rel.iter().map(|r| root.join(r)).collect() };
        let expand_one = |pattern: &str| expand(&[root.join(pattern).to_string_lossy().into()]);
        // A folder: every specimen under it, hidden ones left out.
        assert_eq!(
            expand_one("").unwrap(),
            at(&[
                "a.svg",
                "b.gcode",
                "sub/c.svg",
                "sub/deep/d.SVG",
                "sub/deep/e.svg"
            ])
        );
        // `*` stays within a folder name; `**` spans zero or more folders.
        assert_eq!(expand_one("*.svg").unwrap(), at(&["a.svg"]));
        assert_eq!(
            expand_one("**/*.svg").unwrap(),
            at(&["a.svg", "sub/c.svg", "sub/deep/e.svg"])
        );
        assert_eq!(expand_one("sub/*/?.svg").unwrap(), at(&["sub/deep/e.svg"]));
        assert_eq!(
            expand_one("{a,sub/c}.svg").unwrap(),
            at(&["a.svg", "sub/c.svg"])
        );
        assert!(matches!(expand_one("*.stl"), Err(BatchError::NoMatch(_))));
        // A folder of no specimen is an error, not zero specimens.
        assert!(matches!(
            expand_one("text"),
            Err(BatchError::EmptyFolder(_))
        ));
        assert!(matches!(
            expand_one("[.svg"),
            Err(BatchError::Pattern { .. })
        ));
        // One file by two spellings, and by a folder and a glob, is one specimen; a missing
        // file is kept to fail as its row.
        let a = root.join("a.svg").to_string_lossy().into_owned();
        let dotted = root.join("sub/../a.svg").to_string_lossy().into_owned();
        let missing = root.join("none.svg").to_string_lossy().into_owned();
        assert_eq!(
            expand(&[dotted.clone(), a.clone(), missing.clone()]).unwrap(),
            [root.join("a.svg"), root.join("none.svg")]
        );
        let sub = root.join("sub").to_string_lossy().into_owned();
        let glob = root.join("sub/**/*.svg").to_string_lossy().into_owned();
        assert_eq!(
            expand(&[sub, glob]).unwrap(),
            at(&["sub/c.svg", "sub/deep/d.SVG", "sub/deep/e.svg"])
        );
    }

    #[test]
    fn shards_partition_the_list() {
        let paths: Vec<PathBuf> = (0..10).map(|i| PathBuf::from(format!("{i}.svg"))).collect();
        let mut all: Vec<PathBuf> = (1..=3)
            .flat_map(|k| shard(&paths, Shard { k, n: 3 }))
            .collect();
        all.sort();
        assert_eq!(all, paths);
        assert_eq!(shard(&paths, Shard { k: 1, n: 3 }).len(), 4);
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!("2/3".parse::<Shard>().unwrap(), Shard { k: 2, n: 3 });
    }

    #[test]
    fn xml_is_escaped() {
        assert_eq!(xml_escape("a<b & \"c\"\u{1}"), "a&lt;b &amp; &quot;c&quot;");
    }
}
