//! [`RobotError`]: everything that can be wrong with a robot description.

use std::path::PathBuf;

/// A robot description (TOML or URDF) that cannot be read or is inconsistent. Every variant
/// names the file and the field or joint at fault.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A file could not be read.
    #[error("cannot read {what} `{}`", path.display())]
    Io {
        /// "robot file" or "URDF".
        what: &'static str,
        /// The path tried.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The TOML does not parse or does not have the expected fields and types.
    #[error("robot file `{file}`: {message}")]
    Toml {
        /// The TOML file.
        file: String,
        /// The parser's message (names the field, with line and column).
        message: String,
    },
    /// A TOML value has the right type but an impossible value.
    #[error("robot file `{file}`: field `{field}` = {value}: {reason}")]
    InvalidValue {
        /// The TOML file.
        file: String,
        /// Dotted field name, e.g. `planning.ik_centring_rate`.
        field: String,
        /// The value found.
        value: f64,
        /// What it should be.
        reason: &'static str,
    },
    /// The park configuration is in another IK class than the print's: the moves from and to
    /// park would have to change class, which the plan never does.
    #[error(
        "robot file `{file}`: arm.park is in IK class {park}, not the printing class \
         {printing} (arm.ik_class): the moves from and to park would change class"
    )]
    ParkClass {
        /// The TOML file.
        file: String,
        /// The park configuration's class.
        park: crate::kinematics::IkClass,
        /// The printing class.
        printing: crate::kinematics::IkClass,
    },
    /// The `[simulation]` table is inconsistent.
    #[error("robot file `{file}`: [simulation]: {message}")]
    Simulation {
        /// The TOML file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The URDF is not valid XML / URDF.
    #[error("URDF `{file}`: {message}")]
    Urdf {
        /// The URDF file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A link or joint name is defined twice: urdf-rs would keep both and every lookup by
    /// name would find only the first.
    #[error(
        "URDF `{file}`: {kind} `{name}` is defined twice, at lines {} and {}: give each {kind} \
         its own name (lookups by name would find only the first)",
        lines[0],
        lines[1]
    )]
    Duplicate {
        /// The URDF file.
        file: String,
        /// `link` or `joint`.
        kind: &'static str,
        /// The name.
        name: String,
        /// The 1-based lines of the two definitions.
        lines: [usize; 2],
    },
    /// A required link is missing.
    #[error("URDF `{file}`: no link named `{link}`")]
    MissingLink {
        /// The URDF file.
        file: String,
        /// The link name.
        link: String,
    },
    /// The chain from `world` to `nozzle_tip` is malformed.
    #[error("URDF `{file}`: chain world → nozzle_tip: {reason}")]
    Chain {
        /// The URDF file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A joint on the chain has the wrong name (base joints are required by name).
    #[error(
        "URDF `{file}`: moving joint #{position} on the chain is `{found}`, expected `{expected}`"
    )]
    JointName {
        /// The URDF file.
        file: String,
        /// Index among the moving joints of the chain (0-based).
        position: usize,
        /// The name required.
        expected: &'static str,
        /// The name found.
        found: String,
    },
    /// A joint has the wrong type.
    #[error("URDF `{file}`: joint `{joint}` is {found}, expected {expected}")]
    JointType {
        /// The URDF file.
        file: String,
        /// The joint.
        joint: String,
        /// The type required.
        expected: &'static str,
        /// The type found.
        found: String,
    },
    /// A joint has the wrong axis (base joints) or a zero axis.
    #[error("URDF `{file}`: joint `{joint}` axis {found:?}: {reason}")]
    JointAxis {
        /// The URDF file.
        file: String,
        /// The joint.
        joint: String,
        /// The axis found.
        found: [f64; 3],
        /// What it should be.
        reason: &'static str,
    },
    /// A base joint's origin is not a pure vertical offset.
    #[error("URDF `{file}`: joint `{joint}` origin: {reason}")]
    BaseFrame {
        /// The URDF file.
        file: String,
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// The chain does not have exactly six arm joints after the base.
    #[error("URDF `{file}`: expected 6 revolute arm joints after base_theta, found {found}")]
    ArmJointCount {
        /// The URDF file.
        file: String,
        /// How many moving joints follow `base_theta`.
        found: usize,
    },
    /// A joint limit is missing, not finite, or empty.
    #[error(
        "URDF `{file}`: joint `{joint}` limit: {reason} (lower {lower}, upper {upper}, velocity {velocity})"
    )]
    Limit {
        /// The URDF file.
        file: String,
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: &'static str,
        /// Lower position limit found.
        lower: f64,
        /// Upper position limit found.
        upper: f64,
        /// Velocity limit found.
        velocity: f64,
    },
    /// The TOML's OPW parameters do not describe the URDF chain.
    #[error(
        "robot file `{file}`: [arm].opw does not match the URDF chain: flange differs by {position_error:.3e} m and {rotation_error:.3e} rad at q = {at:?}"
    )]
    OpwMismatch {
        /// The TOML file.
        file: String,
        /// Worst flange position difference (m).
        position_error: f64,
        /// Worst flange rotation difference (rad).
        rotation_error: f64,
        /// Where (joint vector, rad).
        at: [f64; 6],
    },
    /// The collision description (the URDF's `<collision>` elements, the allowed-pairs file or
    /// the `[collision]` table) is unusable.
    #[error("{file}: {field}: {reason}")]
    Collision {
        /// The file at fault.
        file: String,
        /// The element or field.
        field: String,
        /// What is wrong.
        reason: String,
    },
}
