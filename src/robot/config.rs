//! The sections of the robot TOML file, parsed strictly (`deny_unknown_fields`).

use super::error::RobotError;
use crate::kinematics::{IkClass, OpwParams};
use crate::robot::CollisionParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The mobile base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseSpec {
    /// Footprint length along base x (m), rectangle centred on `base_link`.
    pub length: f64,
    /// Footprint width along base y (m).
    pub width: f64,
    /// `[vx, vy, ω]` limits in the base frame (m/s, m/s, rad/s).
    pub max_velocity: Vector3<f64>,
    /// `[ax, ay, α]` limits in the base frame (m/s², m/s², rad/s²).
    pub max_acceleration: Vector3<f64>,
    /// Height of `base_link` above the floor (m), from the URDF base joints.
    pub link_height: f64,
    /// Steepest floor the base may stand on (`--floor`), degrees.
    pub max_floor_tilt_deg: f64,
}

/// Default process parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessDefaults {
    /// Layer height (m).
    pub layer_height: f64,
    /// Nozzle speed along the contour (m/s).
    pub speed: f64,
    /// Output sample rate (Hz).
    pub rate: f64,
    /// Width of the laid bead (m).
    pub bead_width: f64,
    /// Density of the fresh material (kg/m³), for the mass a print takes.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Length of contour (m) over which the nozzle climbs one layer.
    pub layer_ramp: f64,
    /// Radius (m) by which sharp corners of the drawing are blended at the nozzle.
    pub corner_radius: f64,
    /// Duration (s) of the lead-in from rest to the print speed, and of the lead-out.
    pub lead_time: f64,
    /// Height (m) above the layer from which the nozzle descends during the lead-in and to
    /// which it rises during the lead-out.
    pub lead_lift: f64,
    /// The most turns the hose may wind around the specimen when the pump is placed
    /// (`--hose-anchor`), unless `--max-hose-turns` says otherwise.
    #[serde(default = "default_max_hose_turns")]
    pub max_hose_turns: f64,
    /// On an uneven floor (`--floor`), how much thicker than a layer height a bead may be
    /// laid, as a fraction of it, while the layers level out: it sets how fast they do.
    #[serde(default = "default_floor_bead_growth")]
    pub floor_bead_growth: f64,
}

/// A fifth of a layer, when the robot file says nothing: a bead 20 % thicker is still
/// squeezed by the nozzle riding on it.
fn default_floor_bead_growth() -> f64 {
    0.2
}

/// One turn, when the robot file gives no hose limit (the reason: the built-in robot file).
fn default_max_hose_turns() -> f64 {
    1.0
}

/// A fresh printable mortar's density, kg/m³, when the robot file gives none.
fn default_density() -> f64 {
    2200.0
}

/// How fast the arm may change its motion, and where it rests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmMotion {
    /// Joint acceleration limits (rad/s²).
    pub max_acceleration: crate::kinematics::Joints,
    /// Joint jerk limits (rad/s³), used for the moves to and from the park configuration.
    pub max_jerk: crate::kinematics::Joints,
    /// The park configuration the plan starts and ends in, at rest (rad).
    pub park: crate::kinematics::Joints,
}

/// Planning parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanningParams {
    /// Lateral distance base centre ↔ nozzle path (m); `None`: chosen from the arm's reach.
    #[serde(default)]
    pub base_offset: Option<f64>,
    /// Minimum gap between base footprint and the bead's edge (m).
    pub base_clearance: f64,
    /// Nozzle travel over which the base turns a corner (m).
    pub sync_window: f64,
    /// Radius rounding concave corners of the base ring (m).
    pub corner_fillet: f64,
    /// Rate (1/s) of the null-space pull toward mid-range joints.
    pub ik_centring_rate: f64,
    /// Damped-least-squares damping λ².
    pub ik_damping: f64,
    /// Largest accepted nozzle position error (m).
    pub max_tracking_error: f64,
    /// Largest accepted tool-axis tilt (rad).
    pub max_orientation_error: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBase {
    length: f64,
    width: f64,
    max_velocity: [f64; 3],
    max_acceleration: [f64; 3],
    #[serde(default = "default_max_floor_tilt")]
    max_floor_tilt: f64,
}

/// Degrees, when the robot file says nothing: a few degrees is what a wheeled base on a site
/// slab is expected to meet.
fn default_max_floor_tilt() -> f64 {
    3.0
}

impl RawBase {
    pub(super) fn into_spec(self, link_height: f64) -> BaseSpec {
        BaseSpec {
            length: self.length,
            width: self.width,
            max_velocity: Vector3::from(self.max_velocity),
            max_acceleration: Vector3::from(self.max_acceleration),
            link_height,
            max_floor_tilt_deg: self.max_floor_tilt,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawArm {
    pub ik_class: IkClass,
    pub opw: OpwParams,
    pub max_acceleration: [f64; 6],
    pub max_jerk: [f64; 6],
    pub park: [f64; 6],
}

impl RawArm {
    pub(super) fn motion(&self) -> ArmMotion {
        ArmMotion {
            max_acceleration: self.max_acceleration.into(),
            max_jerk: self.max_jerk.into(),
            park: self.park.into(),
        }
    }
}

/// The `[collision]` table: the allowed-pairs file and the thresholds, each optional (the
/// defaults of [`CollisionParams`]).
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCollision {
    /// The allowed-pairs file, relative to the TOML file.
    pub allowed_pairs: Option<String>,
    /// Which `<collision>` elements make the bodies (the meshes when absent).
    #[serde(default)]
    pub shapes: crate::robot::Shapes,
    self_clearance: Option<f64>,
    arm_base_clearance: Option<f64>,
    arm_specimen_clearance: Option<f64>,
    base_specimen_clearance: Option<f64>,
    nozzle_layer_clearance: Option<f64>,
    floor_clearance: Option<f64>,
    fresh_bead_length: Option<f64>,
}

impl RawCollision {
    pub(super) fn params(&self) -> CollisionParams {
        let d = CollisionParams::default();
        CollisionParams {
            self_clearance: self.self_clearance.unwrap_or(d.self_clearance),
            arm_base_clearance: self.arm_base_clearance.unwrap_or(d.arm_base_clearance),
            arm_specimen_clearance: self
                .arm_specimen_clearance
                .unwrap_or(d.arm_specimen_clearance),
            base_specimen_clearance: self
                .base_specimen_clearance
                .unwrap_or(d.base_specimen_clearance),
            nozzle_layer_clearance: self
                .nozzle_layer_clearance
                .unwrap_or(d.nozzle_layer_clearance),
            floor_clearance: self.floor_clearance.unwrap_or(d.floor_clearance),
            fresh_bead_length: self.fresh_bead_length.unwrap_or(d.fresh_bead_length),
        }
    }
}

/// How contours are conditioned before planning (`crate::pipeline::condition`): the gaps
/// bridged, the pieces dropped and the simplification tolerance, all in metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ConditioningParams {
    /// An open piece whose ends are at most this far apart is closed into a loop.
    pub close_gap: f64,
    /// Open pieces whose ends are at most this far apart are joined into one.
    pub join_gap: f64,
    /// Pieces shorter than this, once joined, are dropped.
    pub min_length: f64,
    /// Largest distance between a simplified contour and its input (Hausdorff); a contour
    /// repeating an earlier layer's within it is replaced by that one, so a conditioned
    /// contour is within twice this of its input.
    pub simplify_tolerance: f64,
}

/// The largest simplification tolerance a robot file may set, m: 0.025 mm, so that
/// conditioning (simplifying, then taking an earlier layer's repeat of the wall, each within
/// the tolerance) never moves a wall by more than 0.05 mm, the readers' chord tolerance.
pub const MAX_SIMPLIFY_TOLERANCE: f64 = 2.5e-5;

/// The `[conditioning]` table, each field optional: the gaps and the shortest piece default
/// to the bead width, the tolerance to 0.02 mm.
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawConditioning {
    close_gap: Option<f64>,
    join_gap: Option<f64>,
    min_length: Option<f64>,
    simplify_tolerance: Option<f64>,
}

/// The default simplification tolerance, m.
const DEFAULT_SIMPLIFY_TOLERANCE: f64 = 2e-5;

impl RawConditioning {
    pub(super) fn params(&self, bead_width: f64) -> ConditioningParams {
        ConditioningParams {
            close_gap: self.close_gap.unwrap_or(bead_width),
            join_gap: self.join_gap.unwrap_or(bead_width),
            min_length: self.min_length.unwrap_or(bead_width),
            simplify_tolerance: self
                .simplify_tolerance
                .unwrap_or(DEFAULT_SIMPLIFY_TOLERANCE),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRobot {
    pub name: String,
    pub urdf: String,
    pub base: RawBase,
    pub arm: RawArm,
    pub process: ProcessDefaults,
    pub planning: PlanningParams,
    #[serde(default)]
    pub simulation: super::SimConfig,
    pub collision: RawCollision,
    #[serde(default)]
    pub conditioning: RawConditioning,
}

pub(super) fn parse(text: &str, file: &str) -> Result<RawRobot, RobotError> {
    toml::from_str(text).map_err(|e| RobotError::Toml {
        file: file.to_owned(),
        message: e.to_string(),
    })
}

#[derive(Clone, Copy)]
enum Range {
    Positive,
    NonNegative,
    Finite,
}

impl RawRobot {
    /// Checks every number against its range.
    ///
    /// Long because it is a table: one row per field of the file, with its range, so that a new
    /// field is one line and the whole table reads at a glance.
    pub(super) fn validate(&self, file: &str) -> Result<(), RobotError> {
        use Range::*;
        let b = &self.base;
        let p = &self.process;
        let g = &self.planning;
        let o = &self.arm.opw;
        let mut checks: Vec<(String, f64, Range)> = vec![
            ("base.length".into(), b.length, Positive),
            ("base.width".into(), b.width, Positive),
            ("base.max_floor_tilt".into(), b.max_floor_tilt, Positive),
            ("process.layer_height".into(), p.layer_height, Positive),
            ("process.speed".into(), p.speed, Positive),
            ("process.rate".into(), p.rate, Positive),
            ("process.bead_width".into(), p.bead_width, Positive),
            ("process.density".into(), p.density, Positive),
            ("process.layer_ramp".into(), p.layer_ramp, Positive),
            ("process.corner_radius".into(), p.corner_radius, NonNegative),
            ("process.lead_time".into(), p.lead_time, Positive),
            ("process.lead_lift".into(), p.lead_lift, NonNegative),
            ("process.max_hose_turns".into(), p.max_hose_turns, Positive),
            (
                "process.floor_bead_growth".into(),
                p.floor_bead_growth,
                Positive,
            ),
            (
                "planning.base_clearance".into(),
                g.base_clearance,
                NonNegative,
            ),
            ("planning.sync_window".into(), g.sync_window, Positive),
            (
                "planning.corner_fillet".into(),
                g.corner_fillet,
                NonNegative,
            ),
            (
                "planning.ik_centring_rate".into(),
                g.ik_centring_rate,
                NonNegative,
            ),
            ("planning.ik_damping".into(), g.ik_damping, NonNegative),
            (
                "planning.max_tracking_error".into(),
                g.max_tracking_error,
                Positive,
            ),
            (
                "planning.max_orientation_error".into(),
                g.max_orientation_error,
                Positive,
            ),
            ("arm.opw.c2".into(), o.c2, Positive),
            ("arm.opw.c3".into(), o.c3, Positive),
        ];
        for (name, v) in [
            ("a1", o.a1),
            ("a2", o.a2),
            ("b", o.b),
            ("c1", o.c1),
            ("c4", o.c4),
        ] {
            if !v.is_finite() {
                checks.push((format!("arm.opw.{name}"), v, Finite));
            }
        }
        for (name, v) in self.collision.params().fields() {
            checks.push((name.into(), v, NonNegative));
        }
        if let Some(off) = g.base_offset {
            checks.push(("planning.base_offset".into(), off, Positive));
        }
        for i in 0..6 {
            let a = &self.arm;
            checks.push((
                format!("arm.max_acceleration[{i}]"),
                a.max_acceleration[i],
                Positive,
            ));
            checks.push((format!("arm.max_jerk[{i}]"), a.max_jerk[i], Positive));
            checks.push((format!("arm.park[{i}]"), a.park[i], Finite));
        }
        for i in 0..3 {
            checks.push((
                format!("base.max_velocity[{i}]"),
                b.max_velocity[i],
                Positive,
            ));
            checks.push((
                format!("base.max_acceleration[{i}]"),
                b.max_acceleration[i],
                Positive,
            ));
        }
        let c = self.conditioning.params(p.bead_width);
        checks.extend([
            ("conditioning.close_gap".into(), c.close_gap, NonNegative),
            ("conditioning.join_gap".into(), c.join_gap, NonNegative),
            ("conditioning.min_length".into(), c.min_length, NonNegative),
            (
                "conditioning.simplify_tolerance".into(),
                c.simplify_tolerance,
                Positive,
            ),
        ]);
        for (field, value, range) in checks {
            let (ok, reason) = match range {
                Positive => (value.is_finite() && value > 0.0, "must be finite and > 0"),
                NonNegative => (value.is_finite() && value >= 0.0, "must be finite and >= 0"),
                Finite => (value.is_finite(), "must be finite"),
            };
            if !ok {
                return Err(RobotError::InvalidValue {
                    file: file.to_owned(),
                    field,
                    value,
                    reason,
                });
            }
        }
        if b.max_floor_tilt >= 90.0 {
            return Err(RobotError::InvalidValue {
                file: file.to_owned(),
                field: "base.max_floor_tilt".into(),
                value: b.max_floor_tilt,
                reason: "must be below 90 (degrees): at 90° the base would stand on its side",
            });
        }
        if c.simplify_tolerance > MAX_SIMPLIFY_TOLERANCE {
            return Err(RobotError::InvalidValue {
                file: file.to_owned(),
                field: "conditioning.simplify_tolerance".into(),
                value: c.simplify_tolerance,
                reason: "must be at most 2.5e-5 m (0.025 mm): conditioning, which simplifies \
                         and then takes a wall's repeat on an earlier layer, each within the \
                         tolerance, may not move a wall further than the readers' 0.05 mm \
                         chord tolerance",
            });
        }
        Ok(())
    }
}
