//! Argument groups and loading shared by the commands.

use std::path::{Path, PathBuf};

use clap::Args;

use super::Failure;
use crate::pipeline::condition::condition;
use crate::plan::PlanError;
use crate::robot::Robot;
use crate::types::{
    BasePathChoice, CorridorMethod, InvalidOption, MAX_LAYERS, PlanOptions, Specimen, SpeedSource,
};

/// The process options and robot, shared by `plan`, `check` and `batch`.
#[derive(Clone, Debug, Args)]
pub struct ProcessArgs {
    /// Number of layers of a drawing [default: 1]; a G-code file brings its own.
    #[arg(long, allow_negative_numbers = true)]
    pub layers: Option<u32>,
    /// Layer height, m [default: the robot file's, 0.01].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub layer_height: Option<f64>,
    /// Nozzle speed while extruding, m/s [default: the robot file's, 0.10].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Output sample rate, Hz [default: the robot file's, 100].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Lateral distance from the nozzle path to the base centre, m [default: chosen from the
    /// arm's reach].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub base_offset: Option<f64>,
    /// Radius of the blend at the drawing's sharp corners, m; 0 keeps them sharp [default:
    /// the robot file's, 0.002].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub corner_radius: Option<f64>,
    /// How far the nozzle rises above the layer to travel between contours, m [default: the
    /// robot file's `lead_lift`, 0.02].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub hop: Option<f64>,
    /// Base path: the offset ring where it serves, the search where it does not, and the base
    /// standing still where neither does (the default); the offset ring only, the searched
    /// path only, or the base standing still only.
    #[arg(long, value_enum, default_value_t = BasePathChoice::Auto)]
    pub base_path: BasePathChoice,
    /// How the searched base path follows its lattice path: a triangular kernel (the
    /// default) or a relaxation kept inside the corridor (to compare; see benches/corridor.rs).
    #[arg(long, value_enum, default_value_t = CorridorMethod::Kernel, hide = true)]
    pub corridor_method: CorridorMethod,
    /// Where the hose's pump stands, world X,Y in m: the hose's winding around the specimen is
    /// kept within --max-hose-turns, closed loops printed the other way round on alternate
    /// layers (or runs of layers) where that is needed; the pump must stand clear of every
    /// wall and of the base's footprint.
    #[arg(long, value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
    pub hose_anchor: Option<[f64; 2]>,
    /// The most turns the hose may wind around the specimen [default: with --hose-anchor the
    /// robot file's, 1; without it no limit]. Without an anchor the winding counts from where
    /// the base starts.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub max_hose_turns: Option<f64>,
    /// The floor's height, a regular grid `x,y,z` in world metres (docs/floor.md) [default:
    /// flat at z = 0]: the first layer follows it, the base stands on it.
    #[arg(long, value_name = "FLOOR.csv")]
    pub floor: Option<PathBuf>,
    /// Robot file (TOML) [default: the built-in Ridgeback + VS-087].
    #[arg(long, value_name = "FILE.toml")]
    pub robot: Option<PathBuf>,
}

impl ProcessArgs {
    /// The robot's process defaults with these overrides (not yet validated).
    pub fn options(&self, robot: &Robot) -> PlanOptions {
        let d = PlanOptions::defaults(robot, self.layers.unwrap_or(1));
        PlanOptions {
            layers: d.layers,
            layer_height: self.layer_height.unwrap_or(d.layer_height),
            speed: self.speed.unwrap_or(d.speed),
            speed_source: if self.speed.is_some() {
                SpeedSource::Option
            } else {
                SpeedSource::Robot
            },
            rate: self.rate.unwrap_or(d.rate),
            base_offset: self.base_offset.or(d.base_offset),
            corner_radius: self.corner_radius.unwrap_or(d.corner_radius),
            hop: self.hop.unwrap_or(d.hop),
            base_path: self.base_path,
            corridor_method: self.corridor_method,
            hose_anchor: self.hose_anchor,
            max_hose_turns: self
                .max_hose_turns
                .or(self.hose_anchor.map(|_| robot.process.max_hose_turns)),
            floor: None,
        }
    }

    /// Loads the robot and applies the overrides to its defaults; refuses bad values before any
    /// specimen is read.
    pub fn resolve(&self) -> Result<(Robot, PlanOptions), Failure> {
        let robot = load_robot(self.robot.as_deref()).map_err(Failure::from)?;
        let options = self.validated(&robot).map_err(Failure::from)?;
        Ok((robot, options))
    }

    /// The robot's defaults with these overrides, checked. A bad value is the command line's
    /// error (exit 2) when it was given there, and the robot file's (exit 4, naming its field)
    /// when it is the file's default.
    pub fn validated(&self, robot: &Robot) -> Result<PlanOptions, crate::Error> {
        let mut options = self.options(robot);
        options
            .validate()
            .and_then(|()| thick_enough(&options, robot))
            .map_err(|e| {
                let (field, given) = match e.name {
                    "layer height" => ("process.layer_height", self.layer_height.is_some()),
                    "speed" => ("process.speed", self.speed.is_some()),
                    "rate" => ("process.rate", self.rate.is_some()),
                    "corner radius" => ("process.corner_radius", self.corner_radius.is_some()),
                    "hop" => ("process.lead_lift", self.hop.is_some()),
                    "base offset" => ("planning.base_offset", self.base_offset.is_some()),
                    "max hose turns" => ("process.max_hose_turns", self.max_hose_turns.is_some()),
                    _ => return crate::Error::from(e),
                };
                if given {
                    return crate::Error::from(e);
                }
                crate::robot::RobotError::InvalidValue {
                    file: robot.source.clone(),
                    field: field.to_owned(),
                    value: e.value,
                    reason: e.reason,
                }
                .into()
            })?;
        options.floor = load_floor(self.floor.as_deref())?;
        Ok(options)
    }
}

/// Why a layer must rise at least the nozzle–layer clearance above the one under it.
const THIN_LAYER: &str = "must be at least the robot's collision.nozzle_layer_clearance: the \
                          nozzle rides on its own layer, one rise above the layer under it";

/// Refuses a layer height under the nozzle–layer clearance when layers stack.
fn thick_enough(options: &PlanOptions, robot: &Robot) -> Result<(), InvalidOption> {
    let minimum = robot.collision.params.nozzle_layer_clearance;
    if options.layers >= 2 && options.layer_height < minimum - 1e-9 {
        return Err(InvalidOption {
            name: "layer height",
            value: options.layer_height,
            reason: THIN_LAYER,
        });
    }
    Ok(())
}

/// The floor at `path`, if one is given.
pub fn load_floor(
    path: Option<&Path>,
) -> Result<Option<std::sync::Arc<crate::floor::Floor>>, crate::Error> {
    Ok(path
        .map(crate::floor::read_floor)
        .transpose()?
        .map(std::sync::Arc::new))
}

impl ProcessArgs {
    /// Reads the specimen at `path` and the options it is planned with: a G-code file
    /// brings its layers (so `--layers` and `--layer-height` are refused with it) and its
    /// feed rate, unless `--speed` is given. The reader's warnings, and what conditioning
    /// for `robot` drops, go to stderr unless `quiet`.
    pub fn load(
        &self,
        path: &Path,
        options: &PlanOptions,
        robot: &Robot,
        quiet: bool,
    ) -> Result<(Specimen, PlanOptions), crate::Error> {
        let mut specimen = crate::io::specimen::read_file(path)?;
        if specimen.has_layers() {
            let given = [
                ("layers", self.layers.map(f64::from)),
                ("layer height", self.layer_height),
            ];
            if let Some((name, Some(value))) = given.into_iter().find(|(_, v)| v.is_some()) {
                return Err(PlanError::from(InvalidOption {
                    name,
                    value,
                    reason: "a G-code file brings its own layers: leave the option out",
                })
                .into());
            }
        }
        let options = specimen_options(path, &mut specimen, options, robot)?;
        if !quiet {
            for w in specimen.warnings() {
                eprintln!("warning: {}: {w}", path.display());
            }
            // The planner conditions the specimen itself; this is only for the warnings.
            let conditioned = condition(&specimen, &robot.conditioning).map_err(PlanError::from)?;
            for w in conditioned.summary.warnings() {
                eprintln!("warning: {}: {w}", path.display());
            }
        }
        Ok((specimen, options))
    }
}

/// The options `specimen` (read from `path`) is planned with, checked, and its extent checked
/// ([`crate::io::specimen::check_extent`], which may add a warning). A value the file brings
/// (a G-code file's layer count, tallest layer or feed rate) out of range is the file's error
/// (exit 3), not the command line's.
pub fn specimen_options(
    path: &Path,
    specimen: &mut Specimen,
    options: &PlanOptions,
    robot: &Robot,
) -> Result<PlanOptions, crate::Error> {
    let origin = path.display().to_string();
    crate::io::specimen::check_extent(specimen, &origin, robot.process.bead_width)?;
    let options = options.for_specimen(specimen);
    if let Err(e) = options.validate() {
        let from_file = match e.name {
            "layers" | "layer height" => specimen.has_layers(),
            "speed" => options.speed_source == SpeedSource::File,
            _ => false,
        };
        if !from_file {
            return Err(e.into());
        }
        let sliced = match &*specimen {
            Specimen::Sliced(s) => Some(s),
            Specimen::Drawing(_) => None,
        };
        // Where in the file: the first layer past the count, the tallest layer, the first
        // extrusion at the feed rate.
        let layer = |k: Option<usize>| k.zip(sliced).map(|(k, s)| s.layer_place(k));
        let (field, at) = match e.name {
            "layers" => ("layer count", layer(Some(MAX_LAYERS as usize))),
            "layer height" => (
                "tallest layer (the largest rise of Z from one layer to the next), m",
                layer(sliced.and_then(|s| s.tallest_layer()).map(|(k, _)| k)),
            ),
            _ => (
                "extrusion feed rate (F), m/s",
                sliced
                    .and_then(|s| s.feed_rate_line)
                    .map(|l| format!("its first extrusion at line {l}")),
            ),
        };
        return Err(crate::io::specimen::SpecimenError::Value {
            origin,
            field: field.to_owned(),
            at,
            value: crate::types::digits::significant(e.value),
            reason: e.reason,
        }
        .into());
    }
    if let Specimen::Sliced(s) = &*specimen
        && let Some((k, rise)) = crate::plan::thin_layer(
            s.layers.iter().map(|l| l.z),
            robot.collision.params.nozzle_layer_clearance,
        )
    {
        return Err(crate::io::specimen::SpecimenError::Value {
            origin,
            field: "layer's rise of Z above the layer under it, m".to_owned(),
            // To the nanometre: a difference of two heights read to the micrometre.
            value: (rise * 1e9).round() / 1e9,
            at: Some(s.layer_place(k)),
            reason: THIN_LAYER,
        }
        .into());
    }
    Ok(options)
}

/// A point given as `X,Y` (metres).
fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("expected X,Y in metres (such as 3.5,-1), got {s:?}");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let num = |v: &str| v.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    Ok([num(x).ok_or_else(bad)?, num(y).ok_or_else(bad)?])
}

/// Loads the robot file, or the built-in robot.
pub fn load_robot(path: Option<&Path>) -> Result<Robot, crate::Error> {
    Ok(match path {
        Some(p) => Robot::from_file(p)?,
        None => Robot::builtin()?,
    })
}

/// Refuses, before anything is made, a folder for figures that cannot be one: a path that is
/// a file, or under one, or one of the run's own `outputs` (exit 6). The figures come last,
/// so this is what keeps a bad `--plot` from failing the run after its files are written.
pub fn usable_dir(dir: &Path, outputs: &[&Path]) -> Result<(), Failure> {
    let refuse = |why: &str| {
        Err(Failure {
            code: super::exit::OUTPUT,
            message: format!("{}: {why}", dir.display()),
        })
    };
    if outputs
        .iter()
        .any(|o| *o == dir || crate::io::same_file(o, dir))
    {
        return refuse("the folder for the figures is another output of the run");
    }
    // The nearest part of the path that exists must be a folder (the rest is made); the
    // empty path that ends a relative one is the working folder.
    match dir
        .ancestors()
        .find(|a| a.as_os_str().is_empty() || a.exists())
    {
        Some(a) if a.as_os_str().is_empty() || a.is_dir() => Ok(()),
        Some(a) if a == dir => refuse("not a folder"),
        Some(a) => refuse(&format!("{} is not a folder", a.display())),
        // Every path's ancestors end at a root or the empty path, found above.
        None => Ok(()),
    }
}

/// What files derived from the trajectory at `path` are named after: its stem without
/// `.trajectory` (`wall.trajectory.csv` → `wall`).
pub fn trajectory_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| {
            s.to_string_lossy()
                .trim_end_matches(".trajectory")
                .to_owned()
        })
        .unwrap_or_else(|| "trajectory".into())
}

/// A specimen's name for plot titles: its file name.
pub fn specimen_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}
