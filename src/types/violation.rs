//! What the checks report: which check, where, and the worst margins over a plan.

use std::fmt;

use serde::Serialize;

use super::digits::{apart, versus};
use crate::kinematics::IkClass;
use crate::robot::ClearanceClass;

/// What a check is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckKind {
    /// Arm joint position inside its limits.
    JointPosition,
    /// Arm joint speed under its limit.
    JointVelocity,
    /// Arm joint acceleration under its limit.
    JointAcceleration,
    /// Base speed (x, y in the base frame, and yaw rate) under its limit.
    BaseVelocity,
    /// Base acceleration (x, y in the base frame, and yaw) under its limit.
    BaseAcceleration,
    /// The arm stays in the IK class it started in.
    IkClass,
    /// The arm's tip is where the plan says.
    Tracking,
    /// The base footprint stays clear of the wall (2D).
    BaseClearance,
    /// A 3D clearance (self, arm–base, arm–specimen, base–specimen, nozzle–layer, floor)
    /// below its threshold, at a sample or between two samples.
    Collision,
}

impl fmt::Display for CheckKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CheckKind::JointPosition => "joint position limit",
            CheckKind::JointVelocity => "joint velocity limit",
            CheckKind::JointAcceleration => "joint acceleration limit",
            CheckKind::BaseAcceleration => "base acceleration limit",
            CheckKind::BaseVelocity => "base velocity limit",
            CheckKind::IkClass => "IK class change",
            CheckKind::Tracking => "IK tracking error",
            CheckKind::BaseClearance => "base footprint clearance",
            CheckKind::Collision => "collision clearance",
        })
    }
}

/// Where something happened.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Location {
    /// Time, s.
    pub t: f64,
    /// Sample index.
    pub sample: usize,
    /// Layer, 0-based.
    pub layer: u32,
    /// Distance along the contour, m.
    pub along: f64,
    /// Nozzle target, world x, m.
    pub x: f64,
    /// Nozzle target, world y, m.
    pub y: f64,
    /// The joint or axis involved, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<String>,
    /// What the print was doing, when it has several contours: "contour 1 of layer 2" or
    /// "travel from contour 0 of layer 2 to contour 1 of layer 2".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub during: Option<String>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(j) = &self.joint {
            write!(f, "{j}, ")?;
        }
        if let Some(d) = &self.during {
            write!(f, "{d}, ")?;
        }
        write!(
            f,
            "layer {}, t = {:.3} s, {:.3} m along the contour, nozzle at ({:.3}, {:.3}) m",
            self.layer, self.t, self.along, self.x, self.y
        )
    }
}

/// A failed check: what broke, with its values, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// What broke.
    pub breach: Breach,
    /// Where.
    pub at: Location,
}

impl Violation {
    /// Which check failed.
    pub fn kind(&self) -> CheckKind {
        match self.breach {
            Breach::JointPosition { .. } => CheckKind::JointPosition,
            Breach::JointVelocity { .. } => CheckKind::JointVelocity,
            Breach::JointAcceleration { .. } => CheckKind::JointAcceleration,
            Breach::BaseVelocity { .. } => CheckKind::BaseVelocity,
            Breach::BaseAcceleration { .. } => CheckKind::BaseAcceleration,
            Breach::IkClass { .. } => CheckKind::IkClass,
            Breach::Tracking { .. } | Breach::Tilt { .. } => CheckKind::Tracking,
            Breach::BaseClearance { .. } => CheckKind::BaseClearance,
            Breach::Collision(_) => CheckKind::Collision,
        }
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {} ({})", self.kind(), self.breach, self.at)
    }
}

/// What a failed check measured against what. The joint or base axis is the location's
/// [`Location::joint`].
#[derive(Clone, Debug, PartialEq)]
pub enum Breach {
    /// An arm joint outside its position limits, rad.
    JointPosition {
        /// The joint's position.
        value: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// An arm joint faster than its limit: speed and limit, rad/s.
    JointVelocity {
        /// The joint's speed.
        value: f64,
        /// Its limit.
        limit: f64,
    },
    /// An arm joint accelerating beyond its limit, rad/s².
    JointAcceleration {
        /// The joint's acceleration.
        value: f64,
        /// Its limit.
        limit: f64,
    },
    /// A base axis (x, y in the base frame, or yaw) faster than its limit.
    BaseVelocity {
        /// The axis: 0 x, 1 y, 2 yaw.
        axis: usize,
        /// Its speed, m/s or rad/s.
        value: f64,
        /// Its limit.
        limit: f64,
    },
    /// A base axis accelerating beyond its limit.
    BaseAcceleration {
        /// The axis: 0 x, 1 y, 2 yaw.
        axis: usize,
        /// Its acceleration, m/s² or rad/s².
        value: f64,
        /// Its limit.
        limit: f64,
    },
    /// The arm left the IK class it prints in.
    IkClass {
        /// The class it printed in.
        from: IkClass,
        /// The class it entered.
        to: IkClass,
    },
    /// The tip is too far from its target: out of reach.
    Tracking {
        /// Distance from the target, m.
        error: f64,
        /// The limit, m.
        limit: f64,
    },
    /// The nozzle axis is tilted from straight down: out of reach.
    Tilt {
        /// Tilt, rad.
        tilt: f64,
        /// The limit, rad.
        limit: f64,
    },
    /// The base footprint comes too close to the bead.
    BaseClearance {
        /// Gap between footprint and bead edge, m.
        gap: f64,
        /// The minimum, m.
        minimum: f64,
        /// The nearest wall point, world x, y, m.
        wall: [f64; 2],
        /// The base centre, world x, y, m.
        base: [f64; 2],
    },
    /// Two bodies closer than their class's clearance.
    Collision(Box<CollisionBreach>),
}

/// Two bodies closer than their class's clearance, at a sample or between two.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionBreach {
    /// The pair's class.
    pub class: ClearanceClass,
    /// The two bodies, as the checker names them ("specimen layer 3", "floor" for the second
    /// where it applies).
    pub bodies: [String; 2],
    /// Their distance, m (negative: penetration depth), or the lower bound that could not be
    /// certified.
    pub distance: f64,
    /// The class's minimum, m.
    pub minimum: f64,
    /// World point midway between the closest points, m.
    pub point: [f64; 3],
    /// The samples it lies between, when found between two.
    pub between: Option<(usize, usize)>,
    /// Whether the motion between the samples could not be certified clear (`distance` is
    /// then a lower bound, not a measurement).
    pub uncertified: bool,
}

const VELOCITY_UNITS: [&str; 3] = ["m/s along x", "m/s along y", "rad/s"];
const ACCELERATION_UNITS: [&str; 3] = ["m/s² along x", "m/s² along y", "rad/s²"];

impl fmt::Display for Breach {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axis = |f: &mut fmt::Formatter<'_>, value: f64, limit: f64, units: &str| {
            let [value, limit] = versus(value, limit, 3);
            write!(f, "{value} exceeds {limit} ({units} in the base frame)")
        };
        match self {
            Breach::JointPosition {
                value,
                lower,
                upper,
            } => {
                let d = apart(*value, &[*lower, *upper], 4);
                write!(f, "{value:.d$} rad is outside [{lower:.d$}, {upper:.d$}]")
            }
            Breach::JointVelocity { value, limit } => {
                let [value, limit] = versus(*value, *limit, 3);
                write!(f, "{value} rad/s exceeds {limit} rad/s")
            }
            Breach::JointAcceleration { value, limit } => {
                let [value, limit] = versus(*value, *limit, 3);
                write!(f, "{value} rad/s² exceeds {limit} rad/s²")
            }
            Breach::BaseVelocity {
                axis: i,
                value,
                limit,
            } => axis(f, *value, *limit, VELOCITY_UNITS[*i]),
            Breach::BaseAcceleration {
                axis: i,
                value,
                limit,
            } => axis(f, *value, *limit, ACCELERATION_UNITS[*i]),
            Breach::IkClass { from, to } => write!(f, "the arm left class {from} for {to}"),
            Breach::Tracking { error, limit } => {
                let [error, limit] = versus(error * 1e3, limit * 1e3, 3);
                write!(
                    f,
                    "the tip is {error} mm from its target (limit {limit} mm): out of reach"
                )
            }
            Breach::Tilt { tilt, limit } => {
                let [tilt, limit] = versus(*tilt, *limit, 4);
                write!(
                    f,
                    "the nozzle axis is tilted {tilt} rad (limit {limit} rad): out of reach"
                )
            }
            Breach::BaseClearance {
                gap,
                minimum,
                wall,
                base,
            } => {
                let [gap, minimum] = versus(gap * 1e3, minimum * 1e3, 1);
                write!(
                    f,
                    "the base footprint is {gap} mm from the bead (minimum {minimum} mm), \
                     nearest wall point ({:.3}, {:.3}) m, base at ({:.3}, {:.3}) m",
                    wall[0], wall[1], base[0], base[1]
                )
            }
            Breach::Collision(c) => c.fmt(f),
        }
    }
}

impl fmt::Display for CollisionBreach {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [a, b] = &self.bodies;
        let (class, min, distance) = (self.class, self.minimum * 1e3, self.distance * 1e3);
        if let (true, Some((from, to))) = (self.uncertified, self.between) {
            let d = apart(distance, &[min], 1);
            return write!(
                f,
                "{class}: {a} and {b} cannot be shown {min:.d$} mm apart between samples {from} \
                 and {to} (lower bound {distance:.e$} mm)",
                e = d.max(2)
            );
        }
        let d = apart(distance, &[min], 1);
        if self.distance < 0.0 {
            write!(f, "{class}: {a} and {b} overlap by {:.d$} mm", -distance)?;
        } else {
            write!(f, "{class}: {a} and {b} are {distance:.d$} mm apart")?;
        }
        let p = &self.point;
        write!(
            f,
            " (minimum {min:.d$} mm) at world ({:.3}, {:.3}, {:.3}) m",
            p[0], p[1], p[2]
        )?;
        if let Some((from, to)) = self.between {
            write!(f, ", between samples {from} and {to}")?;
        }
        Ok(())
    }
}

/// The extreme of one measure over the plan, and where it occurred.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Extreme {
    /// The value, in the measure's unit.
    pub value: f64,
    /// Where it occurred.
    pub at: Location,
}

/// Worst margins over the whole plan. Fractions are of the limit (1.0 = at the limit).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Margins {
    /// Smallest distance of any arm joint from a position limit, rad.
    pub joint_position_margin: Option<Extreme>,
    /// Largest arm joint speed as a fraction of its limit.
    pub joint_velocity_fraction: Option<Extreme>,
    /// Largest base speed component as a fraction of its limit.
    pub base_velocity_fraction: Option<Extreme>,
    /// Largest arm joint acceleration as a fraction of its limit.
    pub joint_acceleration_fraction: Option<Extreme>,
    /// Largest base acceleration component as a fraction of its limit.
    pub base_acceleration_fraction: Option<Extreme>,
    /// Largest base linear acceleration, m/s² (magnitude, base frame).
    pub peak_base_acceleration: Option<Extreme>,
    /// Largest base angular acceleration, rad/s².
    pub peak_base_angular_acceleration: Option<Extreme>,
    /// Largest arm joint jerk, rad/s³ (reported, not limited).
    pub peak_joint_jerk: Option<Extreme>,
    /// Largest tip position error, m.
    pub tracking_position_error: Option<Extreme>,
    /// Largest tilt of the nozzle axis, rad.
    pub tracking_axis_error: Option<Extreme>,
    /// Smallest gap between the base footprint and the bead's edge, m.
    pub base_clearance: Option<Extreme>,
    /// Smallest manipulability of the 5-DoF task.
    pub manipulability: Option<Extreme>,
    /// Smallest |sin q5|: distance from the wrist singularity.
    pub wrist_singularity: Option<Extreme>,
    /// Smallest distance of q3 from the stretched elbow, rad.
    pub elbow_singularity: Option<Extreme>,
    /// Smallest horizontal distance of the wrist centre from the J1 axis, m.
    pub shoulder_singularity: Option<Extreme>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A breach just past its limit reads as one: the value and the limit print apart (at
    /// the usual decimals each would print the same), and one well past it reads as before.
    #[test]
    fn a_breach_just_past_its_limit_prints_its_value_apart_from_the_limit() {
        let cases = [
            (
                Breach::BaseClearance {
                    gap: 0.06496,
                    minimum: 0.065,
                    wall: [1.0, 2.0],
                    base: [1.5, 2.5],
                },
                "the base footprint is 64.96 mm from the bead (minimum 65.00 mm), nearest wall \
                 point (1.000, 2.000) m, base at (1.500, 2.500) m",
            ),
            (
                Breach::JointPosition {
                    value: -1.745_32,
                    lower: -1.7453,
                    upper: 2.3562,
                },
                "-1.74532 rad is outside [-1.74530, 2.35620]",
            ),
            (
                Breach::JointPosition {
                    value: -1.7463,
                    lower: -1.7453,
                    upper: 2.3562,
                },
                "-1.7463 rad is outside [-1.7453, 2.3562]",
            ),
            (
                Breach::JointVelocity {
                    value: 3.0004,
                    limit: 3.0,
                },
                "3.0004 rad/s exceeds 3.0000 rad/s",
            ),
            (
                Breach::BaseAcceleration {
                    axis: 2,
                    value: 1.0001,
                    limit: 1.0,
                },
                "1.0001 exceeds 1.0000 (rad/s² in the base frame)",
            ),
            (
                Breach::Tracking {
                    error: 0.001_000_4,
                    limit: 0.001,
                },
                "the tip is 1.0004 mm from its target (limit 1.0000 mm): out of reach",
            ),
            (
                Breach::Collision(Box::new(CollisionBreach {
                    class: ClearanceClass::SelfCollision,
                    bodies: ["a".into(), "b".into()],
                    distance: 0.00496,
                    minimum: 0.005,
                    point: [0.0; 3],
                    between: None,
                    uncertified: false,
                })),
                "self: a and b are 4.96 mm apart (minimum 5.00 mm) at world (0.000, 0.000, \
                 0.000) m",
            ),
        ];
        for (breach, text) in cases {
            assert_eq!(breach.to_string(), text);
        }
    }
}
