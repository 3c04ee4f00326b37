//! The command-line edge, ripgrep-style: clap parses raw arguments, each command checks them
//! into a job and runs it, and every error is printed once, here, with its chain of causes and
//! a documented exit code. One file per command.

pub mod args;
pub mod batch;
pub mod check;
pub mod exit;
pub mod markers;
pub mod plan;
pub mod plot;
pub mod simulate;
mod summary;
pub mod verify;

use std::fmt::Write as _;

use clap::{Parser, Subcommand};

/// The whole command line.
#[derive(Debug, Parser)]
#[command(
    name = "pwm-plan",
    version,
    about = "Plan a printing-while-moving trajectory: a drawing in, a checked joint-and-base trajectory out.",
    after_help = "Without a command, `pwm-plan SPECIMEN …` plans (as `pwm-plan plan SPECIMEN …`).\n\n\
                  Exit codes: 0 success, 1 internal error, 2 usage, 3 specimen file, 4 robot file, \
                  5 infeasible plan, 6 output file, 7 trajectory fails verification, \
                  8 trajectory file unreadable, 9 batch with a failed specimen, \
                  10 hose winds beyond --max-hose-turns, 11 floor tilts beyond the base's limit, \
                  130/143/129 interrupted by Ctrl-C/SIGTERM/SIGHUP (temporary files removed).",
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    /// The command; planning when omitted.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Arguments of the default (plan) command.
    #[command(flatten)]
    pub plan: plan::RawArgs,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan a specimen: write its trajectory and report (the default command).
    Plan(plan::RawArgs),
    /// Draw a trajectory's plots: top view, joint and base motion, margins (SVG and PNG).
    Plot(plot::RawArgs),
    /// Simulate the execution of a trajectory: localisation, EKF, MPC, and the paper's metrics.
    Simulate(simulate::SimulateArgs),
    /// Place the fewest floor markers that keep N in the camera's view along a trajectory.
    Markers(markers::RawArgs),
    /// Plan and run every check, write nothing: a summary, or the cause, place and hints.
    Check(check::RawArgs),
    /// Re-check an existing trajectory file from the file alone.
    Verify(verify::RawArgs),
    /// Plan many specimens in parallel: a table, a JSON summary and JUnit XML.
    Batch(batch::RawArgs),
}

/// An error at the edge: a message with its causes and an exit code.
#[derive(Debug)]
pub struct Failure {
    /// Exit code.
    pub code: u8,
    /// Message, causes included.
    pub message: String,
}

impl Failure {
    /// A failure from any error, with its chain of causes.
    pub fn new(code: u8, error: &(dyn std::error::Error + 'static)) -> Failure {
        let mut message = error.to_string();
        let mut source = error.source();
        while let Some(cause) = source {
            let text = cause.to_string();
            // thiserror's `transparent` and `#[from]` repeat the inner message: print it once.
            if !message.contains(&text) {
                let _ = write!(message, "\n  caused by: {text}");
            }
            source = cause.source();
        }
        Failure { code, message }
    }
}

impl From<crate::Error> for Failure {
    fn from(e: crate::Error) -> Failure {
        Failure::new(exit::code_of(&e), &e)
    }
}

/// Appends a line to a summary being made for [`emit`].
macro_rules! say {
    ($text:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        // Into a `String`: cannot fail.
        let _ = writeln!($text, $($arg)*);
    }};
}
pub(crate) use say;

/// Prints `text` on stdout. A reader that went away (`pwm-plan … | head -1`) ends nothing: the
/// outputs are written by then, and the text was only for it; any other failure (a full
/// disk) is an output error, not a panic.
pub(crate) fn emit(text: &str) -> Result<(), Failure> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure {
            code: exit::OUTPUT,
            message: format!("standard output: {e}"),
        }),
        _ => Ok(()),
    }
}

impl Cli {
    /// Whether the command is to print nothing on success (`-q`).
    fn quiet(&self) -> bool {
        match &self.command {
            None => self.plan.quiet,
            Some(Command::Plan(a)) => a.quiet,
            Some(Command::Plot(a)) => a.quiet,
            Some(Command::Simulate(a)) => a.quiet,
            Some(Command::Markers(a)) => a.quiet,
            Some(Command::Check(a)) => a.quiet,
            Some(Command::Verify(a)) => a.quiet,
            Some(Command::Batch(a)) => a.quiet,
        }
    }
}

/// The library's warnings on stderr, as the specimen's are; the dependencies' are not shown
/// (usvg's are about drawings it reads, which the specimen reader reports itself).
struct Warnings;

impl log::Log for Warnings {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::Level::Warn && metadata.target().starts_with("pwm_plan")
    }

    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprintln!("warning: {}", record.args());
        }
    }

    fn flush(&self) {}
}

/// Runs the command line; returns the process exit code.
pub fn main() -> u8 {
    // Without the handlers a Ctrl-C still ends the process, only with its temporaries left.
    let _ = crate::io::remove_temporaries_on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                exit::USAGE
            } else {
                exit::SUCCESS
            };
        }
    };
    if !cli.quiet() && log::set_logger(&Warnings).is_ok() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    let result = match cli.command {
        None => plan::run(cli.plan),
        Some(Command::Plan(args)) => plan::run(args),
        Some(Command::Plot(args)) => plot::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Markers(args)) => markers::run(args),
        Some(Command::Check(args)) => check::run(args),
        Some(Command::Verify(args)) => verify::run(args),
        Some(Command::Batch(args)) => batch::run(args),
    };
    match result {
        Ok(()) => exit::SUCCESS,
        Err(f) => {
            eprintln!("pwm-plan: error: {}", f.message);
            f.code
        }
    }
}
