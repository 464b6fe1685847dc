//! The project's own PR2 arm descriptions (`itasc/models/`), embedded so that a fresh machine
//! needs nothing else. Written from the PR2 arm facts; see the comment at the top of each file.

use crate::model::{ArmModel, ModelError};
use serde::{Deserialize, Serialize};

pub const RIGHT_ARM_URDF: &str = include_str!("../models/pr2_right_arm.urdf");
pub const LEFT_ARM_URDF: &str = include_str!("../models/pr2_left_arm.urdf");
pub const BASE_LINK: &str = "torso_lift_link";

/// Which PR2 arm. In the paper's experiment the left arm is the master, the right the slave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// `left` or `right`, as in the key expressions and file names.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "l",
            Side::Right => "r",
        }
    }

    pub fn tip_link(self) -> String {
        format!("{}_gripper_tool_frame", self.prefix())
    }

    /// The shipped robot profile of this arm (`itasc::profile`), an arm's default.
    pub fn profile(self) -> &'static str {
        match self {
            Side::Left => "pr2-left",
            Side::Right => "pr2-right",
        }
    }

    pub fn urdf(self) -> &'static str {
        match self {
            Side::Left => LEFT_ARM_URDF,
            Side::Right => RIGHT_ARM_URDF,
        }
    }
}

impl std::str::FromStr for Side {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "left" => Ok(Side::Left),
            "right" => Ok(Side::Right),
            other => Err(format!("arm side '{other}': expected 'left' or 'right'")),
        }
    }
}

/// The shipped model of one PR2 arm, `torso_lift_link` → `*_gripper_tool_frame`.
pub fn arm(side: Side) -> ArmModel {
    try_arm(side).expect("the embedded PR2 arm URDF is valid (tested)")
}

pub fn try_arm(side: Side) -> Result<ArmModel, ModelError> {
    let name = format!("embedded pr2_{side:?}_arm.urdf").to_lowercase();
    ArmModel::from_urdf_str(&name, side.urdf(), BASE_LINK, &side.tip_link())
}

/// Mirror a right-arm joint vector to the left arm (and back): the roll and pan joints change
/// sign, the flex joints do not. The mirrored configuration reaches the pose mirrored in the
/// torso's x-z plane.
pub fn mirror(q: &[f64]) -> Vec<f64> {
    const SIGN: [f64; 7] = [-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
    q.iter().zip(SIGN).map(|(v, s)| v * s + 0.0).collect() // + 0.0: no -0.0
}
