//! `pwm-plan batch PATH…`: plan many specimens in parallel; a table, a JSON summary and a
//! JUnit XML file; non-zero exit if any fails.

use std::io::Write as _;
use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::ProcessArgs;
mod run;

use crate::cli::exit;
use crate::io::{AtomicFile, same_file};
pub use run::*;

/// Raw arguments of the batch command.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// Specimen files, folders (every drawing and G-code file inside, recursively: `.svg`,
    /// `.svgz`, `.gcode`, `.gco`, `.g`, `.nc`) or globs (`*`, `?`, `**`).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<String>,
    /// Process options and robot, the same for every specimen.
    #[command(flatten)]
    pub process: ProcessArgs,
    /// Parallel jobs [default: one per core].
    #[arg(short, long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Plan only the K-th of N deterministic shares of the sorted list (1-based), as
    /// `cargo nextest --partition count:K/N` does.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// JSON summary to write.
    #[arg(long, value_name = "FILE", default_value = "pwm-plan-batch.json")]
    pub json: PathBuf,
    /// JUnit XML to write.
    #[arg(long, value_name = "FILE", default_value = "pwm-plan-batch.junit.xml")]
    pub junit: PathBuf,
    /// Also write each specimen's trajectory and report into this folder (an existing one).
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Search for hints on each infeasible specimen (re-plans several times each).
    #[arg(long)]
    pub hints: bool,
    /// Print nothing but failures.
    #[arg(short, long)]
    pub quiet: bool,
}

fn usage(message: String) -> Failure {
    Failure {
        code: exit::USAGE,
        message,
    }
}

/// Runs the batch command.
pub fn run(raw: RawArgs) -> Result<(), Failure> {
    let (paths, shard_of) = checked_paths(&raw)?;
    let (robot, options) = raw.process.resolve()?;
    let opts = BatchOptions {
        jobs: raw.jobs.unwrap_or(0),
        hints: raw.hints,
        out_dir: raw.out_dir.clone(),
    };
    // One step per specimen, ticked by the worker that finished it.
    let progress =
        crate::progress::Progress::counting(paths.len() as u64, "planning", "specimens", raw.quiet);
    let tick = |_: &crate::cli::batch::SpecimenResult| progress.inc(1);
    let results = run_batch_with(&paths, &robot, &options, &opts, &tick).map_err(|e| Failure {
        code: exit::INTERNAL,
        message: format!("cannot start the worker threads: {e}"),
    })?;
    progress.finish();
    let failed: Vec<_> = results
        .iter()
        .filter(|r| r.outcome != Outcome::Passed)
        .collect();
    // The table first: the results are not lost if a summary file cannot be written.
    if !raw.quiet || !failed.is_empty() {
        crate::cli::emit(&crate::cli::batch::table(&results))?;
    }
    write_summaries(&raw, &results, shard_of)?;
    if failed.is_empty() {
        return Ok(());
    }
    let mut message = format!("{} of {} specimen(s) failed:", failed.len(), results.len());
    for r in failed {
        let text = r.message.as_deref().unwrap_or("failed");
        let name = r.specimen.display().to_string();
        if text.starts_with(&name) {
            message.push_str(&format!("\n{text}"));
        } else {
            message.push_str(&format!("\n{name}: {text}"));
        }
    }
    Err(Failure {
        code: exit::BATCH_FAILED,
        message,
    })
}

/// The specimens to plan (this shard's share of the expanded list) and the shard, once the
/// command line is known to be consistent: no summary overwrites an input or the other summary,
/// and `--out-dir` is a folder whose outputs overwrite no input.
fn checked_paths(raw: &RawArgs) -> Result<(Vec<PathBuf>, Option<Shard>), Failure> {
    if raw.jobs == Some(0) {
        return Err(usage("--jobs must be at least 1".into()));
    }
    let shard_of = match &raw.shard {
        Some(s) => Some(s.parse::<Shard>().map_err(|e| usage(e.to_string()))?),
        None => None,
    };
    let all = expand(&raw.paths).map_err(|e| usage(e.to_string()))?;
    let paths = match shard_of {
        Some(s) => shard(&all, s),
        None => all,
    };
    if raw.json == raw.junit {
        return Err(usage(format!(
            "the JSON summary and the JUnit XML would both be written to {}",
            raw.json.display()
        )));
    }
    for out in [&raw.json, &raw.junit] {
        if let Some(p) = paths.iter().find(|p| *p == out || same_file(p, out)) {
            return Err(Failure {
                code: exit::OUTPUT,
                message: format!("{}: the output path is an input", p.display()),
            });
        }
    }
    if let Some(dir) = &raw.out_dir {
        if !dir.is_dir() {
            let why = if dir.exists() {
                "is not a folder"
            } else {
                "does not exist (make it first)"
            };
            return Err(Failure {
                code: exit::OUTPUT,
                message: format!("{}: --out-dir {why}", dir.display()),
            });
        }
        check_outputs(&paths, dir).map_err(|e| usage(e.to_string()))?;
    }
    Ok((paths, shard_of))
}

/// Writes the JSON summary and the JUnit XML: both or neither.
fn write_summaries(
    raw: &RawArgs,
    results: &[SpecimenResult],
    shard_of: Option<Shard>,
) -> Result<(), Failure> {
    let out = |e: crate::types::OutputError| Failure::new(exit::OUTPUT, &e);
    let mut json = AtomicFile::create(&raw.json).map_err(out)?;
    let mut junit = AtomicFile::create(&raw.junit).map_err(out)?;
    for (file, path, text) in [
        (
            &mut json,
            &raw.json,
            crate::cli::batch::to_json(results, shard_of),
        ),
        (&mut junit, &raw.junit, crate::cli::batch::to_junit(results)),
    ] {
        file.write_all(text.as_bytes()).map_err(|source| {
            out(crate::types::OutputError::Io {
                path: path.clone(),
                source,
            })
        })?;
    }
    AtomicFile::commit_both(json, junit).map_err(out)
}
