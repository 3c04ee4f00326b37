//! The eight inverse-kinematics classes (branches) of an OPW arm.
//!
//! A class is fixed for a whole print: moving from one to another means passing through a
//! singularity. The definitions are geometric, so that they read the same whatever the joint
//! zero positions:
//! - **shoulder**: `Front` when the wrist centre lies on the +x side of the J1 frame (the side
//!   the arm leans to when `q2 > 0`), `Back` when it is behind the J1 axis;
//! - **elbow**: `Up` when the elbow (J3) is above the line from the shoulder (J2) to the wrist
//!   centre, seen in the arm plane with the shoulder's side pointing right;
//! - **wrist**: `NoFlip` when `q5 > 0`, `Flip` when `q5 < 0` (`q5` wrapped into (−π, π]).

use serde::{Deserialize, Serialize};
use std::fmt;

/// Which side of the J1 axis the wrist centre is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shoulder {
    /// Wrist centre on the +x side of the J1 frame.
    Front,
    /// Wrist centre behind the J1 axis.
    Back,
}

/// Whether the elbow is above or below the shoulder–wrist line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Elbow {
    /// Elbow above the shoulder–wrist line.
    Up,
    /// Elbow below the shoulder–wrist line.
    Down,
}

/// The sign of `q5`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Wrist {
    /// `q5 > 0`.
    NoFlip,
    /// `q5 < 0`.
    Flip,
}

/// One of the eight IK branches. `index()` orders them as [`crate::kinematics::Arm::inverse`]
/// returns them: bit 2 = shoulder back, bit 1 = elbow down, bit 0 = wrist flip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkClass {
    /// Shoulder side.
    pub shoulder: Shoulder,
    /// Elbow up or down.
    pub elbow: Elbow,
    /// Wrist flip or not.
    pub wrist: Wrist,
}

impl IkClass {
    /// All eight classes, in `index()` order.
    pub const ALL: [IkClass; 8] = [
        IkClass::from_index(0),
        IkClass::from_index(1),
        IkClass::from_index(2),
        IkClass::from_index(3),
        IkClass::from_index(4),
        IkClass::from_index(5),
        IkClass::from_index(6),
        IkClass::from_index(7),
    ];

    /// Index in `0..8`: `4·back + 2·down + flip`.
    pub const fn index(&self) -> usize {
        (matches!(self.shoulder, Shoulder::Back) as usize) * 4
            + (matches!(self.elbow, Elbow::Down) as usize) * 2
            + (matches!(self.wrist, Wrist::Flip) as usize)
    }

    /// The class with this index (only the low three bits are used).
    pub const fn from_index(i: usize) -> IkClass {
        IkClass {
            shoulder: if i & 4 == 0 {
                Shoulder::Front
            } else {
                Shoulder::Back
            },
            elbow: if i & 2 == 0 { Elbow::Up } else { Elbow::Down },
            wrist: if i & 1 == 0 {
                Wrist::NoFlip
            } else {
                Wrist::Flip
            },
        }
    }
}

impl fmt::Display for IkClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self.shoulder {
            Shoulder::Front => "front",
            Shoulder::Back => "back",
        };
        let e = match self.elbow {
            Elbow::Up => "up",
            Elbow::Down => "down",
        };
        let w = match self.wrist {
            Wrist::NoFlip => "no-flip",
            Wrist::Flip => "flip",
        };
        write!(f, "shoulder {s}, elbow {e}, wrist {w}")
    }
}
