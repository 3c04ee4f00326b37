//! `pwm-plan simulate TRAJECTORY.csv`: runs the plan through the execution simulator and
//! writes the simulated poses and the paper's precision metrics.

use std::path::PathBuf;

use clap::Args;

use super::args::{load_robot, specimen_name, trajectory_stem};
use super::{Failure, say};
use crate::cli::exit;
use crate::io::trajectory::{Trajectory, read_trajectory};
use crate::io::{AtomicFile, same_file};
use crate::plot::{PlotContext, PlotError, Staged, write_simulation_plots};
use crate::progress::Progress;
use crate::robot::Robot;
use crate::simulate::{self, PlannedSample};

/// Raw arguments of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The trajectory to execute (a `pwm-plan` CSV or MCAP).
    pub trajectory: PathBuf,
    /// Robot file (TOML) whose `[simulation]` table sets the camera, noise and controller
    /// [default: the built-in robot].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
    /// Marker poses (CSV `id,x,y,theta`, docs/simulator.md) [default: placed along the base path].
    #[arg(long, value_name = "FILE")]
    pub markers: Option<PathBuf>,
    /// Seed of every noise source; the same seed gives the same bytes.
    #[arg(long, default_value_t = 0, conflicts_with = "seeds")]
    pub seed: u64,
    /// Run several seeds (`A..B`, inclusive, or `A,B,C`): the metrics JSON gets their median and
    /// spread (`seeds`), and the CSV, the rest of the JSON and the plots are those of the seed
    /// whose deposition RMS is the median.
    #[arg(long, value_name = "A..B", value_parser = parse_seeds)]
    pub seeds: Option<Seeds>,
    /// Repeat the first layer this many times, like the paper's 15-lap air print (1 to 1000).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub laps: Option<u32>,
    /// Let the arm correct the nozzle for the estimated base error (the paper's future work).
    #[arg(long)]
    pub compensate: bool,
    /// Image-processing delay, s [default: the robot file's, 0.05].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub delay: Option<f64>,
    /// Simulated poses CSV [default: TRAJECTORY-STEM.sim.csv].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Metrics JSON [default: TRAJECTORY-STEM.sim.json].
    #[arg(long, value_name = "FILE")]
    pub metrics: Option<PathBuf>,
    /// Also draw the simulation's plots (SVG and PNG) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print nothing on success, and show no progress.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Runs `simulate`.
pub fn run(args: SimulateArgs) -> Result<(), Failure> {
    let robot = load_robot(args.robot.as_deref())?;
    let traj = read_trajectory(&args.trajectory).map_err(|e| Failure::new(exit::TRAJECTORY, &e))?;
    warn_of_limits(&args.trajectory, &traj, &robot);
    let stem = trajectory_stem(&args.trajectory);
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}.sim.csv")));
    let metrics_path = args
        .metrics
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}.sim.json")));
    if let Some(dir) = &args.plot {
        super::args::usable_dir(dir, &[&output, &metrics_path])?;
    }
    if output == metrics_path || same_file(&output, &metrics_path) {
        return Err(Failure {
            code: exit::USAGE,
            message: format!(
                "the simulated poses and the metrics would both be written to {}",
                output.display()
            ),
        });
    }
    for out in [&output, &metrics_path] {
        if same_file(out, &args.trajectory) {
            return Err(Failure {
                code: exit::OUTPUT,
                message: format!(
                    "{}: the output would overwrite the trajectory",
                    out.display()
                ),
            });
        }
    }
    let mut cfg = robot.simulation.clone();
    cfg.seed = args.seed;
    cfg.compensate = args.compensate;
    cfg.max_velocity = robot.base.max_velocity.into();
    cfg.max_acceleration = robot.base.max_acceleration.into();
    if let Some(l) = args.laps {
        cfg.laps = l;
    }
    if let Some(d) = args.delay {
        cfg.delay = d;
    }
    let sim_error = |e: simulate::SimError| Failure {
        code: exit::USAGE,
        message: format!("{}: {e}", args.trajectory.display()),
    };
    cfg.validate().map_err(|e| sim_error(e.into()))?;
    let laps = cfg.laps;
    let mut plan: Vec<PlannedSample> = traj.samples.iter().map(PlannedSample::from).collect();
    if cfg.laps > 1 {
        plan = laps_of_first_layer(&plan, cfg.laps);
        cfg.laps = 1;
    }
    let markers = match &args.markers {
        Some(p) => simulate::read_markers(p).map_err(|e| Failure {
            code: exit::SPECIMEN,
            message: e.to_string(),
        })?,
        None => simulate::auto_markers(&plan, &cfg),
    };
    let arm = simulate::ArmModel {
        arm: &robot.arm,
        class: robot.ik_class,
        max_acceleration: robot.motion.max_acceleration,
    };
    let outcome = match &args.seeds {
        Some(seeds) => run_seeds(&plan, &markers, &cfg, arm, &seeds.0, args.quiet),
        None => run_one(&plan, &markers, &cfg, arm, args.quiet),
    }
    .map_err(sim_error)?;
    if cfg.compensate
        && let Some(v) = outcome.metrics.compensation.arm.first_violation
    {
        return Err(Failure {
            code: exit::INFEASIBLE,
            message: format!(
                "{}: the compensating arm would break a limit at t = {:.2} s: {}{} ({:.3}); \
                 {} step(s) in all. Nothing was written.",
                args.trajectory.display(),
                v.t,
                v.what,
                if v.joint > 0 {
                    format!(" of joint_{}", v.joint)
                } else {
                    String::new()
                },
                v.value,
                outcome.metrics.compensation.arm.violations
            ),
        });
    }
    let write = |path: &PathBuf, bytes: Vec<u8>| -> Result<(), Failure> {
        AtomicFile::write_all(path, &bytes).map_err(|e| Failure::from(crate::Error::from(e)))
    };
    let mut csv = Vec::new();
    simulate::write_csv(&outcome, &mut csv).map_err(sim_error)?;
    let mut json = Vec::new();
    simulate::write_metrics_json(&outcome.metrics, &mut json).map_err(sim_error)?;
    // The figures are drawn first, beside their folder, and moved in last: a run that
    // fails on any output leaves none of them.
    let plot_error = |e: PlotError| Failure::new(exit::OUTPUT, &e);
    let figures = match &args.plot {
        Some(dir) => {
            let ctx = PlotContext {
                robot: &robot,
                joint_names: &traj.joint_names,
                specimen: specimen_name(&args.trajectory),
                contours: &[],
                worst: Vec::new(),
                markers: Vec::new(),
            };
            let staged = Staged::new(dir).map_err(plot_error)?;
            let files = write_simulation_plots(&outcome, &markers, &ctx, staged.path())
                .map_err(plot_error)?;
            Some((staged, files))
        }
        None => None,
    };
    write(&output, csv)?;
    write(&metrics_path, json).inspect_err(|_| crate::io::take_back(&[&output]))?;
    if let Some((staged, files)) = figures {
        staged
            .commit(&files)
            .map_err(plot_error)
            .inspect_err(|_| crate::io::take_back(&[&output, &metrics_path]))?;
    }
    if !args.quiet {
        let mut text = String::new();
        let m = &outcome.metrics;
        say!(
            text,
            "simulated {} ({} markers, {} lap(s), seed {}, compensation {}):",
            args.trajectory.display(),
            markers.len(),
            laps,
            outcome.metrics.seed,
            if cfg.compensate { "on" } else { "off" }
        );
        match (m.precision.e_max, m.precision.e_rms, m.precision.accuracy) {
            (Some(e_max), Some(e_rms), Some(accuracy)) => say!(
                text,
                "  precision: e_max {:.1} mm, RMS {:.1} mm (paper: 9.9, 2.2); accuracy {:.1} mm (paper: 9.8)",
                e_max * 1e3,
                e_rms * 1e3,
                accuracy * 1e3
            ),
            _ => say!(
                text,
                "  precision, accuracy: not measured (the base path has no straight stretch of \
                 {:.2} m or more to fit a line to)",
                cfg.min_segment_length
            ),
        }
        if m.nozzle.error.samples == 0 {
            say!(
                text,
                "  nozzle deposition error: not measured (no row of the file extrudes)"
            );
        } else {
            say!(
                text,
                "  nozzle deposition error: max {:.1} mm, RMS {:.1} mm; largest layer offset {:.1} mm \
                 (collapse threshold {:.0} mm)",
                m.nozzle.error.max * 1e3,
                m.nozzle.error.rms * 1e3,
                m.nozzle.layer_offset_max * 1e3,
                m.collapse_threshold * 1e3
            );
        }
        let c = &m.compensation;
        let compensation = if c.uncompensated.samples == 0 {
            "not measured (no row of the file extrudes)".to_owned()
        } else {
            format!(
                "deposition RMS {:.2} -> {:.2} mm (x{:.2}), largest layer offset {:.2} -> {:.2} mm \
                 (x{:.2})",
                c.uncompensated.rms * 1e3,
                c.compensated.rms * 1e3,
                c.rms_ratio,
                c.uncompensated_layer_offset * 1e3,
                c.compensated_layer_offset * 1e3,
                c.layer_offset_ratio
            )
        };
        say!(
            text,
            "  estimator error: RMS {:.2} mm, max {:.1} mm; compensation: {compensation}",
            m.estimator.position.rms * 1e3,
            m.estimator.position.max * 1e3,
        );
        if let Some(s) = &m.seeds {
            text.push_str(&seeds_text(s));
        }
        if outcome.blind_stretches.is_empty() {
            say!(text, "  a marker was in view at every instant");
        } else {
            for (a, b) in &outcome.blind_stretches {
                say!(text, "  no marker in view from t = {a:.2} s to {b:.2} s");
            }
        }
        say!(
            text,
            "  wrote {} and {}",
            output.display(),
            metrics_path.display()
        );
        super::emit(&text)?;
    }
    Ok(())
}

/// Warns of each limit the trajectory breaks: it is simulated as written, where a robot
/// would stop. (A file that is not the robot's, or too short to have a period, is refused by
/// the simulation itself.) And of a file that ends with the flow on: every plan ends at rest
/// with the flow off, so it was cut short.
fn warn_of_limits(path: &std::path::Path, traj: &Trajectory, robot: &Robot) {
    if let Some(last) = traj.samples.last().filter(|s| s.extruding) {
        log::warn!(
            "{}: the file ends with the flow on (layer {}, t = {:.3} s): a plan ends at rest \
             with the flow off, so it looks cut short; simulated as written (`pwm-plan verify` \
             checks the whole file)",
            path.display(),
            last.layer,
            last.t
        );
    }
    for check in crate::verify::limits(traj, robot).unwrap_or_default() {
        if let crate::verify::Status::Failed { rows, detail, at } = &check.status {
            log::warn!(
                "{}: {} broken, simulated as written (a robot would stop there; `pwm-plan \
                 verify` checks the whole file): {detail} ({at}); {rows} row(s)",
                path.display(),
                check.check
            );
        }
    }
}

/// One seed, with a bar over simulated time.
fn run_one(
    plan: &[PlannedSample],
    markers: &[simulate::Marker],
    cfg: &simulate::SimConfig,
    arm: simulate::ArmModel,
    quiet: bool,
) -> Result<simulate::SimOutcome, simulate::SimError> {
    // The bar's length, estimated from the plan's span, is set exactly by the first step.
    let progress = Progress::simulated_time(plan_steps(plan, cfg), cfg.dt(), "simulating", quiet);
    let mut last = 0;
    let mut step = |done: usize, total: usize| {
        if done == 1 {
            progress.set_length(total as u64);
        }
        // The bar is cheap, but a simulator step is cheaper still at high rates: every 64th.
        if done % 64 == 0 || done == total {
            progress.inc((done - last) as u64);
            last = done;
        }
    };
    let out = simulate::simulate_with(plan, markers, cfg, Some(arm), &mut step);
    progress.finish();
    out
}

/// Several seeds in parallel, with a bar over their simulated time together.
fn run_seeds(
    plan: &[PlannedSample],
    markers: &[simulate::Marker],
    cfg: &simulate::SimConfig,
    arm: simulate::ArmModel,
    seeds: &[u64],
    quiet: bool,
) -> Result<simulate::SimOutcome, simulate::SimError> {
    let total = plan_steps(plan, cfg) * seeds.len() as u64;
    let progress = Progress::simulated_time(total, cfg.dt(), "simulating", quiet);
    let out = simulate::simulate_seeds(plan, markers, cfg, Some(arm), seeds, &|n| {
        progress.inc(n as u64)
    });
    progress.finish();
    out
}

/// The control steps a plan takes, from its span.
fn plan_steps(plan: &[PlannedSample], cfg: &simulate::SimConfig) -> u64 {
    let span = match (plan.first(), plan.last()) {
        (Some(a), Some(b)) => b.t - a.t,
        _ => 0.0,
    };
    (span / cfg.dt()).max(0.0) as u64 + 1
}

/// The seeds of `--seeds`, in the order given (one value to clap, not a list of values).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Seeds(pub Vec<u64>);

/// `A..B` (inclusive) or `A,B,C`.
fn parse_seeds(text: &str) -> Result<Seeds, String> {
    let bad = || format!("`{text}` is not a seed range `A..B` nor a list `A,B,C`");
    let seeds: Vec<u64> = if let Some((a, b)) = text.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if a > b || b - a >= 10_000 {
            return Err(format!(
                "`{text}`: the range must be increasing and hold at most 10000 seeds"
            ));
        }
        (a..=b).collect()
    } else {
        text.split(',')
            .map(|s| s.trim().parse().map_err(|_| bad()))
            .collect::<Result<_, _>>()?
    };
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    sorted.dedup();
    if sorted.len() != seeds.len() {
        return Err(format!("`{text}`: a seed appears twice"));
    }
    Ok(Seeds(seeds))
}

/// The seeds' summary for the terminal.
fn seeds_text(s: &simulate::SeedSummary) -> String {
    let r = |x: &simulate::SeedStats| {
        format!(
            "{:.2} mm (range {:.2}-{:.2})",
            x.median * 1e3,
            x.min * 1e3,
            x.max * 1e3
        )
    };
    format!(
        "  over {} seeds (median, the files are seed {}): deposition RMS {} -> {} compensated \
         (x{:.2}); largest layer offset {} -> {} (x{:.2}, larger on {} seed(s))\n",
        s.seeds.len(),
        s.representative_seed,
        r(&s.uncompensated_rms),
        r(&s.compensated_rms),
        s.median_rms_ratio,
        r(&s.uncompensated_layer_offset),
        r(&s.compensated_layer_offset),
        s.median_layer_offset_ratio,
        s.seeds_with_larger_layer_offset
    )
}

/// The paper's air print: the plan's approach (park and lead-in, flow off) once, then the first
/// layer's printing stretch `laps` times, each lap numbered as a layer so the metrics pool them.
///
/// A plan starts and ends at rest, off the print; repeating its whole first layer would jump
/// from the end of a lap back to the park pose. The printing stretch of a closed contour ends
/// where it starts (heading one turn on), so laps join without a jump.
fn laps_of_first_layer(plan: &[PlannedSample], laps: u32) -> Vec<PlannedSample> {
    let first = plan.iter().position(|s| s.extruding).unwrap_or(0);
    let lap: Vec<PlannedSample> = plan[first..]
        .iter()
        .take_while(|s| s.layer == 0 && s.extruding)
        .copied()
        .collect();
    let mut out: Vec<PlannedSample> = plan[..first].to_vec();
    let (Some(a), Some(b)) = (lap.first(), lap.last()) else {
        return plan.to_vec();
    };
    let dt = if lap.len() > 1 {
        lap[1].t - lap[0].t
    } else {
        0.0
    };
    let period = b.t - a.t + dt;
    let turn = b.base[2] - a.base[2] + dt * b.base_vel[2];
    for k in 0..laps {
        for s in &lap {
            let mut s = *s;
            s.t += k as f64 * period;
            s.base[2] += k as f64 * turn;
            s.layer = k;
            out.push(s);
        }
    }
    out
}
