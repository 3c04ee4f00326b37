//! What to plan: the process options, after the robot's defaults and the command line.

use serde::Serialize;
use thiserror::Error;

use crate::robot::Robot;
use crate::types::Specimen;

/// An option out of its range.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
#[error("invalid {name} {value}: {reason}")]
pub struct InvalidOption {
    /// Which option.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// Why it is refused.
    pub reason: &'static str,
}

/// What to plan. Every field has a default in the robot file's `[process]` table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanOptions {
    /// Number of layers.
    pub layers: u32,
    /// Layer height, m.
    pub layer_height: f64,
    /// Nozzle speed while extruding, m/s.
    pub speed: f64,
    /// Output sample rate, Hz.
    pub rate: f64,
    /// Lateral distance from the nozzle path to the base centre, m; `None` chooses it from the
    /// arm's reach.
    pub base_offset: Option<f64>,
    /// Radius of the blend at the drawing's sharp corners, m (0: sharp).
    pub corner_radius: f64,
    /// Where the speed came from.
    pub speed_source: SpeedSource,
    /// How far the nozzle rises above the layer to travel between contours (and comes down
    /// from at the start of the print and rises to at its end), m.
    pub hop: f64,
    /// Which base-path strategies may be used (`auto`: the ring, then the search). Left out
    /// of the report when `auto`, so reports of the default keep their form.
    #[serde(skip_serializing_if = "BasePathChoice::is_default")]
    pub base_path: BasePathChoice,
    /// How the searched base path follows its lattice path (`--corridor-method`, hidden: the
    /// second method is there to be compared). Left out of the report when the default.
    #[serde(skip_serializing_if = "CorridorMethod::is_default")]
    pub corridor_method: CorridorMethod,
    /// Where the hose's pump stands, world x, y, m (`--hose-anchor`): the winding is measured
    /// from its direction. Left out of the report when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hose_anchor: Option<[f64; 2]>,
    /// The most turns the hose may wind around the specimen (none: not limited, the winding
    /// only reported). Left out of the report when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_hose_turns: Option<f64>,
    /// The floor the print and the base stand on (`--floor`); none: flat at z = 0. The
    /// report says what it did under `plan.floor`.
    #[serde(skip)]
    pub floor: Option<std::sync::Arc<crate::floor::Floor>>,
}

/// Which base-path strategies a plan may use (`--base-path`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum BasePathChoice {
    /// The offset ring where it serves, else the searched path, else the base standing
    /// still: the default.
    #[default]
    Auto,
    /// The offset ring only.
    Ring,
    /// The searched path only.
    Search,
    /// The base standing still beside the specimen, the arm alone printing it, only.
    Stand,
}

impl BasePathChoice {
    /// Whether it is the default.
    pub fn is_default(&self) -> bool {
        *self == BasePathChoice::default()
    }

    /// The strategy named `name` alone (`Auto` for a name it does not know).
    pub fn only(name: &str) -> BasePathChoice {
        match name {
            "ring" => BasePathChoice::Ring,
            "search" => BasePathChoice::Search,
            "stand" => BasePathChoice::Stand,
            _ => BasePathChoice::Auto,
        }
    }

    /// The choice with a given base offset, the ring's own parameter: with one, `auto` is
    /// the ring alone.
    pub fn given_offset(self, base_offset: Option<f64>) -> BasePathChoice {
        match (self, base_offset) {
            (BasePathChoice::Auto, Some(_)) => BasePathChoice::Ring,
            (choice, _) => choice,
        }
    }

    /// Whether the strategy named `name` may be used.
    pub fn allows(&self, name: &str) -> bool {
        match self {
            BasePathChoice::Auto => true,
            BasePathChoice::Ring => name == "ring",
            BasePathChoice::Search => name == "search",
            BasePathChoice::Stand => name == "stand",
        }
    }
}

/// How the searched base path turns its lattice path into the base's path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum CorridorMethod {
    /// The lattice's poses averaged by a triangular kernel, then checked: the default.
    #[default]
    Kernel,
    /// The lattice's poses relaxed toward their neighbours' mean, each step kept only where
    /// the pose stays admissible, then checked.
    Relax,
}

impl CorridorMethod {
    /// Whether it is the default.
    pub fn is_default(&self) -> bool {
        *self == CorridorMethod::default()
    }
}

/// Where the nozzle speed came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpeedSource {
    /// The robot file's process default.
    Robot,
    /// The command line (`--speed`).
    Option,
    /// The slicer's extrusion feed rate in the specimen file.
    File,
}

/// The most layers a print may have.
pub const MAX_LAYERS: u32 = 100_000;

impl PlanOptions {
    /// The robot's process defaults, for `layers` layers.
    pub fn defaults(robot: &Robot, layers: u32) -> PlanOptions {
        PlanOptions {
            layers,
            layer_height: robot.process.layer_height,
            speed: robot.process.speed,
            rate: robot.process.rate,
            base_offset: robot.planning.base_offset,
            corner_radius: robot.process.corner_radius,
            speed_source: SpeedSource::Robot,
            hop: robot.process.lead_lift,
            base_path: BasePathChoice::Auto,
            corridor_method: CorridorMethod::Kernel,
            hose_anchor: None,
            max_hose_turns: None,
            floor: None,
        }
    }

    /// The options for `specimen`: a sliced path brings its own layers (and its tallest
    /// layer's height, for the bead model) and, unless the speed was set
    /// (`speed_source` is not [`SpeedSource::Robot`]), its extrusion feed rate.
    pub fn for_specimen(&self, specimen: &Specimen) -> PlanOptions {
        let Specimen::Sliced(s) = specimen else {
            return self.clone();
        };
        let (speed, speed_source) = match (self.speed_source, s.feed_rate) {
            (SpeedSource::Robot, Some(f)) => (f, SpeedSource::File),
            _ => (self.speed, self.speed_source),
        };
        PlanOptions {
            layers: s.layers.len().min(u32::MAX as usize) as u32,
            layer_height: s.layer_height(),
            speed,
            speed_source,
            ..self.clone()
        }
    }

    /// Rejects values that cannot describe a print.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(InvalidOption {
                name,
                value,
                reason,
            })
        };
        if self.layers == 0 {
            return bad("layers", 0.0, "at least one layer is needed");
        }
        if self.layers > MAX_LAYERS {
            return bad(
                "layers",
                self.layers as f64,
                "more than 100000 layers is not a print",
            );
        }
        if !(self.layer_height > 0.0 && self.layer_height <= 0.2) {
            return bad("layer height", self.layer_height, "must be in (0, 0.2] m");
        }
        if !(self.speed > 0.0 && self.speed <= 2.0) {
            return bad("speed", self.speed, "must be in (0, 2] m/s");
        }
        if !(self.rate >= 1.0 && self.rate <= 10_000.0) {
            return bad("rate", self.rate, "must be in [1, 10000] Hz");
        }
        if !(self.corner_radius >= 0.0 && self.corner_radius <= 0.5) {
            return bad("corner radius", self.corner_radius, "must be in [0, 0.5] m");
        }
        if !(self.hop >= 0.0 && self.hop <= 0.5) {
            return bad("hop", self.hop, "must be in [0, 0.5] m");
        }
        if let Some(d) = self.base_offset
            && !(d > 0.0 && d < 5.0)
        {
            return bad("base offset", d, "must be in (0, 5) m");
        }
        if let Some(d) = self.base_offset
            && self.base_path == BasePathChoice::Search
        {
            return bad(
                "base offset",
                d,
                "the searched base path chooses its own distances to the walls: a given \
                 offset is the ring's (and the standing base's); leave it out, or give \
                 --base-path ring",
            );
        }
        if let Some(&c) = self
            .hose_anchor
            .iter()
            .flatten()
            .find(|c| c.is_nan() || c.abs() > 1000.0)
        {
            return bad("hose anchor", c, "must be within 1000 m of the origin");
        }
        if let Some(n) = self.max_hose_turns
            && !(n > 0.0 && n <= 1000.0)
        {
            return bad("max hose turns", n, "must be in (0, 1000] turns");
        }
        Ok(())
    }
}
