//! `pwm-plan markers TRAJECTORY.csv -o MARKERS.csv`: places the fewest markers that keep a
//! stated number in the camera's view at every instant of the plan, off the print and off the
//! base's path, and compares the count with the default placement.

use std::path::PathBuf;

use clap::Args;

use super::args::{load_robot, specimen_name, trajectory_stem};
use super::{Failure, say};
use crate::cli::exit;
use crate::io::trajectory::read_trajectory;
use crate::io::{AtomicFile, same_file};
use crate::simulate::{self, LayoutSpec, PlannedSample};

/// Raw arguments of `markers`.
#[derive(Debug, Args)]
pub struct RawArgs {
    /// The planned trajectory (a `pwm-plan` CSV or MCAP).
    pub trajectory: PathBuf,
    /// Markers that must lie wholly in the camera's view at every instant.
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub min_visible: u32,
    /// Robot file (TOML): camera, marker size and clearance from its `[simulation]` table,
    /// the base footprint and the bead width [default: the built-in robot].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
    /// The marker file to write (CSV `id,x,y,theta`, docs/simulator.md) [default:
    /// TRAJECTORY-STEM.markers.csv].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Runs `markers`.
pub fn run(args: RawArgs) -> Result<(), Failure> {
    if args.min_visible == 0 {
        return Err(Failure {
            code: exit::USAGE,
            message: "--min-visible must be at least 1".into(),
        });
    }
    let robot = load_robot(args.robot.as_deref())?;
    let traj = read_trajectory(&args.trajectory).map_err(|e| Failure::new(exit::TRAJECTORY, &e))?;
    let output = args.output.clone().unwrap_or_else(|| {
        let stem = trajectory_stem(&args.trajectory);
        PathBuf::from(format!("{stem}.markers.csv"))
    });
    if same_file(&output, &args.trajectory) {
        return Err(Failure {
            code: exit::OUTPUT,
            message: format!(
                "{}: the output would overwrite the trajectory",
                output.display()
            ),
        });
    }
    let plan: Vec<PlannedSample> = traj.samples.iter().map(PlannedSample::from).collect();
    let cfg = &robot.simulation;
    let spec = LayoutSpec {
        min_visible: args.min_visible,
        footprint: [robot.base.length, robot.base.width],
        bead_width: robot.process.bead_width,
    };
    let layout = simulate::plan_markers(&plan, cfg, &spec).map_err(|e| Failure {
        code: exit::INFEASIBLE,
        message: format!("{}: {e}", args.trajectory.display()),
    })?;
    let default = simulate::auto_markers(&plan, cfg);
    let default_visible = simulate::nominal_visibility(&plan, &default, cfg, 0.0);
    let default_fewest = default_visible.iter().copied().min().unwrap_or(0);
    let name = specimen_name(&args.trajectory);
    let comment = [
        format!(
            "pwm-plan markers {name}: {} markers, at least {} wholly in view at every planned pose",
            layout.markers.len(),
            layout.fewest_visible
        ),
        format!(
            "{:.3} m or more from the printed bead's edge and from the base footprint",
            layout.print_clearance.min(layout.base_clearance)
        ),
        "world frame: x, y (m) of the marker centre, theta (rad)".into(),
    ];
    let mut bytes = Vec::new();
    simulate::write_markers(&layout.markers, &comment, &mut bytes)
        .map_err(|e| Failure::new(exit::INTERNAL, &e))?;
    AtomicFile::write_all(&output, &bytes).map_err(|e| Failure::new(exit::OUTPUT, &e))?;
    if !args.quiet {
        let mut text = String::new();
        say!(
            text,
            "planned {} markers for {name}: at least {} in view at every instant (mean {:.2}), \
             {:.3} m from the print, {:.3} m from the base footprint",
            layout.markers.len(),
            layout.fewest_visible,
            layout.mean_visible,
            layout.print_clearance,
            layout.base_clearance
        );
        if let Some(lb) = layout.lower_bound {
            say!(
                text,
                "  no layout of the {} candidate spots needs fewer than {} (linear relaxation {lb:.1})",
                layout.candidates,
                (lb - 1e-6).ceil()
            );
        }
        say!(
            text,
            "  the default placement (simulate without --markers) uses {} markers, at least {} in \
             view, and ignores the print and the base's path",
            default.len(),
            default_fewest
        );
        say!(text, "  wrote {}", output.display());
        super::emit(&text)?;
    }
    Ok(())
}
