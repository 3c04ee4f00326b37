//! The robot description: a TOML file (limits the URDF cannot hold, process and planning
//! parameters, the IK class to print in) that points at a URDF (the kinematic tree).
//!
//! Files: `mod.rs` holds [`Robot`] and its loading, `config.rs` the TOML sections,
//! `urdf_chain.rs` the walk `world` → `nozzle_tip` through the URDF, `error.rs`
//! [`RobotError`].
//!
//! Loading checks everything the planner relies on, so later stages can trust a [`Robot`]:
//! the base joints by name, type and axis; six revolute arm joints with finite limits; the
//! OPW parameters against the URDF chain; every TOML number against its range.

mod collision;
mod config;
pub mod enclose;
mod error;
pub mod hull;
pub mod mesh;
pub mod pieces;
mod pieces_file;
mod simulation;
mod urdf_chain;
mod urdf_xml;

pub use collision::{
    AllowedPair, Body, ClearanceClass, CollisionModel, CollisionParams, FRAMES, FrameIndex, Node,
    Pair, Part, PartShape, Shapes, Side, parse_allowed_pairs,
};
pub use config::{
    ArmMotion, BaseSpec, ConditioningParams, MAX_SIMPLIFY_TOLERANCE, PlanningParams,
    ProcessDefaults,
};
pub use error::RobotError;
pub use simulation::{DelayCompensation, InvalidSetting, KeepOut, SimConfig};
pub use urdf_chain::{ROOT_LINK, TIP_LINK};
pub use urdf_xml::MAX_URDF_DEPTH;

use std::path::Path;

use crate::kinematics::{Arm, IkClass};
use mesh::MeshFiles;

/// The built-in robot file, embedded so the binary works from any directory.
const BUILTIN_TOML: &str = include_str!("../../robots/ridgeback_vs087.toml");
/// The built-in URDF.
const BUILTIN_URDF: &str = include_str!("../../robots/ridgeback_vs087.urdf");
/// The built-in allowed-pairs file (the URDF link pairs the collision check skips).
const BUILTIN_PAIRS: &str = include_str!("../../robots/ridgeback_vs087.collision.toml");

/// The built-in meshes' convex pieces, by the built-in URDF's file names: each piece's
/// vertices, and whether they are their hull's in its order. `build.rs` reads them from the
/// pieces files under `robots/meshes` (the meshes themselves are not needed at run time:
/// `tests/it/meshes.rs` checks the pieces against them).
static BUILTIN_MESHES: mesh::Embedded = include!(concat!(env!("OUT_DIR"), "/builtin_pieces.rs"));

/// Largest disagreement (m, rad) accepted between the OPW model and the URDF chain.
const OPW_TOLERANCE: f64 = 1e-9;

/// Largest robot file, URDF or allowed-pairs file, bytes: 16 MiB. Each is kilobytes (the
/// built-in URDF is 12 KB; meshes are files of their own), and a device or a runaway file must
/// not fill memory.
pub const MAX_ROBOT_FILE_BYTES: u64 = 16 << 20;

/// Reads the text of one of the robot's files, within [`MAX_ROBOT_FILE_BYTES`].
fn read_text(path: &Path, what: &'static str) -> Result<String, RobotError> {
    use crate::input::{ReadError, read_limited, size};
    let io = |source| RobotError::Io {
        what,
        path: path.to_owned(),
        source,
    };
    let bytes = read_limited(path, MAX_ROBOT_FILE_BYTES).map_err(|e| match e {
        ReadError::Io(e) => io(e),
        ReadError::TooLarge { limit } => io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "larger than {}: a robot file, URDF or pairs file is kilobytes",
                size(limit)
            ),
        )),
    })?;
    String::from_utf8(bytes).map_err(|_| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "not UTF-8 text",
        ))
    })
}

/// A loaded, checked robot.
#[derive(Clone, Debug)]
pub struct Robot {
    /// Display name (TOML `name`).
    pub name: String,
    /// `"built-in"` or the TOML path, for reports.
    pub source: String,
    /// Moving URDF joints in chain order: `base_x`, `base_y`, `base_theta`, then the six arm
    /// joints. Trajectory files use these as column names.
    pub joint_names: [String; 9],
    /// The mobile base.
    pub base: BaseSpec,
    /// The arm on its mount, with the nozzle.
    pub arm: Arm,
    /// The IK class to print in.
    pub ik_class: IkClass,
    /// Joint acceleration and jerk limits, and the park configuration.
    pub motion: ArmMotion,
    /// The execution simulator's camera, noise and controller settings.
    pub simulation: SimConfig,
    /// Default process parameters (the command line may override them).
    pub process: ProcessDefaults,
    /// Planning parameters.
    pub planning: PlanningParams,
    /// How contours are conditioned before planning.
    pub conditioning: ConditioningParams,
    /// The parsed URDF, kept for the collision stage (it builds shapes from it).
    pub urdf: urdf_rs::Robot,
    /// The URDF as read, for the exports that carry the robot's description.
    pub urdf_text: std::sync::Arc<str>,
    /// Collision bodies, checked pairs and thresholds.
    pub collision: CollisionModel,
}

impl Robot {
    /// The built-in Ridgeback + VS-087 (TOML and URDF embedded at compile time).
    pub fn builtin() -> Result<Robot, RobotError> {
        Robot::from_strs_with_pairs(BUILTIN_TOML, BUILTIN_URDF, Some(BUILTIN_PAIRS), "built-in")
    }

    /// The built-in robot with the given collision shapes (the boxes, for speed comparisons).
    pub fn builtin_with(shapes: Shapes) -> Result<Robot, RobotError> {
        let mut raw = config::parse(BUILTIN_TOML, "built-in")?;
        raw.collision.shapes = shapes;
        let pairs = Some((BUILTIN_PAIRS, "built-in: ridgeback_vs087.collision.toml"));
        let urdf = "built-in: ridgeback_vs087.urdf";
        Robot::build(
            raw,
            BUILTIN_URDF,
            urdf,
            pairs,
            MeshFiles::Embedded(BUILTIN_MESHES),
            "built-in".into(),
        )
    }

    /// Loads a robot TOML; its `urdf` path is taken relative to the TOML file.
    pub fn from_file(path: &Path) -> Result<Robot, RobotError> {
        let toml_text = read_text(path, "robot file")?;
        let source = path.display().to_string();
        let raw = config::parse(&toml_text, &source)?;
        let urdf_path = path
            .parent()
            .unwrap_or_else(|| Path::new(""))
            .join(&raw.urdf);
        let urdf_text = read_text(&urdf_path, "URDF")?;
        let pairs = match &raw.collision.allowed_pairs {
            Some(p) => {
                let pairs_path = path.parent().unwrap_or_else(|| Path::new("")).join(p);
                let text = read_text(&pairs_path, "allowed-pairs file")?;
                Some((text, pairs_path.display().to_string()))
            }
            None => None,
        };
        let pairs = pairs.as_ref().map(|(t, n)| (t.as_str(), n.as_str()));
        let folder = urdf_path.parent().unwrap_or_else(|| Path::new(""));
        Robot::build(
            raw,
            &urdf_text,
            &urdf_path.display().to_string(),
            pairs,
            MeshFiles::Folder(folder),
            source,
        )
    }

    /// Loads a robot from the text of its TOML and URDF; the TOML's `urdf` and
    /// `collision.allowed_pairs` fields are not followed. When the TOML names an
    /// allowed-pairs file, the built-in robot's list is used (it names the built-in URDF's
    /// links); [`Robot::from_strs_with_pairs`] gives another. Meshes are the built-in robot's
    /// (by the built-in URDF's file names). `source` names the robot in
    /// errors and reports.
    pub fn from_strs(toml: &str, urdf: &str, source: &str) -> Result<Robot, RobotError> {
        let raw = config::parse(toml, source)?;
        let pairs = raw.collision.allowed_pairs.as_ref().map(|_| BUILTIN_PAIRS);
        Robot::from_strs_with_pairs(toml, urdf, pairs, source)
    }

    /// Loads a robot from the text of its TOML, URDF and allowed-pairs file (`None`: every
    /// pair of bodies on different links is checked).
    pub fn from_strs_with_pairs(
        toml: &str,
        urdf: &str,
        pairs: Option<&str>,
        source: &str,
    ) -> Result<Robot, RobotError> {
        let raw = config::parse(toml, source)?;
        let urdf_name = format!("{source}: {}", raw.urdf);
        let pairs_name = format!(
            "{source}: {}",
            raw.collision
                .allowed_pairs
                .as_deref()
                .unwrap_or("allowed pairs")
        );
        Robot::build(
            raw,
            urdf,
            &urdf_name,
            pairs.map(|p| (p, pairs_name.as_str())),
            MeshFiles::Embedded(BUILTIN_MESHES),
            source.to_owned(),
        )
    }

    /// URDF link names of the frames [`Arm::link_frames`] returns, in the same order: the
    /// parent link of the first arm joint (`arm_base_link`), the child links of the six arm
    /// joints (`J1` … `J6`), and `nozzle_tip`. Links attached by fixed joints (such as
    /// `nozzle`, fixed to `J6`) are not listed: fold their joint origin onto these frames.
    pub fn link_frame_names(&self) -> [&str; 8] {
        let joint = |name: &str| {
            self.urdf
                .joints
                .iter()
                .find(|j| j.name == name)
                .expect("loading checked that every chain joint exists")
        };
        let mut out = [TIP_LINK; 8];
        out[0] = joint(&self.joint_names[3]).parent.link.as_str();
        for i in 0..6 {
            out[i + 1] = joint(&self.joint_names[3 + i]).child.link.as_str();
        }
        out
    }

    fn build(
        raw: config::RawRobot,
        urdf_text: &str,
        urdf_name: &str,
        pairs: Option<(&str, &str)>,
        files: MeshFiles,
        source: String,
    ) -> Result<Robot, RobotError> {
        raw.validate(&source)?;
        urdf_xml::check(urdf_text, urdf_name)?;
        let urdf = urdf_rs::read_from_string(urdf_text).map_err(|e| RobotError::Urdf {
            file: urdf_name.to_owned(),
            message: e.to_string(),
        })?;
        let chain = urdf_chain::extract(&urdf, urdf_name, raw.arm.opw)?;
        let arm = Arm::new(chain.arm);
        let motion = raw.arm.motion();
        raw.simulation
            .validate()
            .map_err(|e| RobotError::Simulation {
                file: source.clone(),
                message: e.to_string(),
            })?;
        if let Some(i) = arm.outside_limits(&motion.park) {
            return Err(RobotError::InvalidValue {
                file: source,
                field: format!("arm.park[{i}]"),
                value: motion.park[i],
                reason: "the park configuration is outside the joint limits",
            });
        }
        let park = arm.class_of(&motion.park);
        if park != raw.arm.ik_class {
            return Err(RobotError::ParkClass {
                file: source,
                park,
                printing: raw.arm.ik_class,
            });
        }
        let check = arm.check_opw();
        if !(check.position_error <= OPW_TOLERANCE && check.rotation_error <= OPW_TOLERANCE) {
            return Err(RobotError::OpwMismatch {
                file: source,
                position_error: check.position_error,
                rotation_error: check.rotation_error,
                at: check.at.into(),
            });
        }
        let allowed = match pairs {
            Some((text, name)) => parse_allowed_pairs(text, name)?,
            None => Vec::new(),
        };
        let frame_links = {
            let joint = |name: &str| urdf.joints.iter().find(|j| j.name == name);
            let mut out = [""; FRAMES];
            if let Some(j) = joint(&chain.joint_names[2]) {
                out[0] = j.child.link.as_str();
            }
            if let Some(j) = joint(&chain.joint_names[3]) {
                out[1] = j.parent.link.as_str();
            }
            for i in 0..6 {
                if let Some(j) = joint(&chain.joint_names[3 + i]) {
                    out[2 + i] = j.child.link.as_str();
                }
            }
            out
        };
        let collision = CollisionModel::build(
            &urdf,
            &arm,
            frame_links,
            allowed,
            raw.collision.params(),
            (raw.collision.shapes, files),
            (urdf_name, pairs.map_or("allowed pairs", |(_, n)| n)),
        )?;
        Ok(Robot {
            collision,
            name: raw.name,
            source,
            joint_names: chain.joint_names,
            base: raw.base.into_spec(chain.link_height),
            arm,
            ik_class: raw.arm.ik_class,
            motion,
            simulation: raw.simulation,
            conditioning: raw.conditioning.params(raw.process.bead_width),
            process: raw.process,
            planning: raw.planning,
            urdf,
            urdf_text: urdf_text.into(),
        })
    }
}
