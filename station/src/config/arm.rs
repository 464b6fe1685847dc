//! The arm a station drives, its start joints and its registration, and frames given as
//! position and roll-pitch-yaw.

use itasc::pose::Pose;
use itasc::pr2::Side;
use itasc::Invalid;
use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// A frame given as position and URDF-style roll-pitch-yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Frame {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
}

impl Default for Frame {
    fn default() -> Self {
        Self { xyz: [0.0; 3], rpy: [0.0; 3] }
    }
}

pub fn pose_from(xyz: &[f64; 3], rpy: &[f64; 3]) -> Pose {
    Pose::new(Vector3::from(*xyz), Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]))
}

impl Frame {
    pub fn pose(&self) -> Pose {
        pose_from(&self.xyz, &self.rpy)
    }
}

/// The arm a station drives, its start configuration, and its registration: the pose of the
/// common teleoperation frame in this arm's base (`torso_lift_link`). Poses exchanged between
/// the stations are expressed in the teleoperation frame (equations.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationArm {
    pub side: Side,
    pub q0: Vec<f64>,
    pub registration: Frame,
}

/// Nominal right-arm configuration: tool at (0.62, -0.188, -0.10) m in `torso_lift_link`,
/// gripper pointing along x (identity orientation), arm in the vertical plane of its shoulder.
pub const RIGHT_Q0: [f64; 7] = [0.0, 1.157263, 0.0, -2.135548, std::f64::consts::PI, -0.978285, std::f64::consts::PI];

impl StationArm {
    /// Keys are named without the table (`q0`, `registration.xyz`).
    pub fn validate(&self) -> Result<(), Invalid> {
        if self.q0.len() != 7 || self.q0.iter().any(|v| !v.is_finite()) {
            return Err(Invalid::new(
                "q0",
                format!("must have 7 finite entries (one per PR2 arm joint), got {:?}", self.q0),
            ));
        }
        let r = &self.registration;
        if r.xyz.iter().chain(r.rpy.iter()).any(|v| !v.is_finite()) {
            return Err(Invalid::new(
                "registration",
                format!("xyz and rpy must be finite, got {:?} {:?}", r.xyz, r.rpy),
            ));
        }
        Ok(())
    }

    /// The paper's layout: left arm master, right arm slave, each registered at its own rest pose.
    pub fn paper(side: Side) -> Self {
        let q0 = match side {
            Side::Right => RIGHT_Q0.to_vec(),
            Side::Left => itasc::pr2::mirror(&RIGHT_Q0),
        };
        let y = match side {
            Side::Right => -0.188,
            Side::Left => 0.188,
        };
        Self { side, q0, registration: Frame { xyz: [0.62, y, -0.10], rpy: [0.0; 3] } }
    }
}
