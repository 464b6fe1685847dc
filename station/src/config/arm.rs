//! The arm a station drives, its start joints and its registration, and frames given as
//! position and roll-pitch-yaw.

use itasc::pose::Pose;
use itasc::pr2::Side;
use itasc::profile::Profile;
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

/// The arm a station drives (`robot`: a shipped profile's name or a profile file), its start
/// configuration, and its registration: the pose of the common teleoperation frame in this arm's
/// base. Poses exchanged between the stations are expressed in the teleoperation frame
/// (equations.md §7). `side` names the arm's keys and processes (`sim-arm-left`); in the paper's
/// layout the left arm is the master.
///
/// `q0` and `registration` default to the profile's rest pose and teleoperation frame, so
/// `robot = "panda"` alone is a whole arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ArmFile", into = "ArmFile")]
pub struct StationArm {
    pub side: Side,
    pub robot: String,
    pub q0: Vec<f64>,
    pub registration: Frame,
    /// What carries the joint interface (`sim-arm`, the default, or `ros2_control`).
    pub driver: super::ArmDriver,
}

/// A station's arm as written: the profile's values where `q0` or `registration` is left out.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmFile {
    side: Side,
    #[serde(default)]
    robot: Option<String>,
    #[serde(default)]
    q0: Option<Vec<f64>>,
    #[serde(default)]
    registration: Option<Frame>,
    #[serde(default)]
    driver: super::ArmDriver,
}

impl TryFrom<ArmFile> for StationArm {
    type Error = String;
    fn try_from(f: ArmFile) -> Result<Self, String> {
        let robot = f.robot.unwrap_or_else(|| f.side.profile().into());
        let (q0, registration) = match (f.q0, f.registration) {
            (Some(q0), Some(r)) => (q0, r),
            (q0, r) => {
                let p = Profile::load(&robot).map_err(|e| format!("robot: {e}"))?;
                (q0.unwrap_or(p.rest), r.unwrap_or(Frame { xyz: p.teleop_frame.0, rpy: p.teleop_frame.1 }))
            }
        };
        Ok(Self { side: f.side, robot, q0, registration, driver: f.driver })
    }
}

impl From<StationArm> for ArmFile {
    fn from(a: StationArm) -> Self {
        Self {
            side: a.side,
            robot: Some(a.robot),
            q0: Some(a.q0),
            registration: Some(a.registration),
            driver: a.driver,
        }
    }
}

/// Nominal right-arm configuration: tool at (0.62, -0.188, -0.10) m in `torso_lift_link`,
/// gripper pointing along x (identity orientation), arm in the vertical plane of its shoulder.
pub const RIGHT_Q0: [f64; 7] = [0.0, 1.157263, 0.0, -2.135548, std::f64::consts::PI, -0.978285, std::f64::consts::PI];

impl StationArm {
    /// The arm of a profile, at its rest pose and teleoperation frame.
    pub fn of(side: Side, p: &Profile, robot: &str) -> Self {
        let registration = Frame { xyz: p.teleop_frame.0, rpy: p.teleop_frame.1 };
        Self { side, robot: robot.into(), q0: p.rest.clone(), registration, driver: Default::default() }
    }

    /// The arm's profile (keys named without the table: `robot`).
    pub fn profile(&self) -> Result<Profile, Invalid> {
        Profile::load(&self.robot).map_err(|e| Invalid::new("robot", e.to_string()))
    }

    /// Keys are named without the table (`q0`, `registration.xyz`).
    pub fn validate(&self) -> Result<(), Invalid> {
        let p = self.profile()?;
        let n = p.model.dof();
        if self.q0.len() != n || self.q0.iter().any(|v| !v.is_finite()) {
            return Err(Invalid::new(
                "q0",
                format!("must have {n} finite entries (one per joint of {}), got {:?}", p.name, self.q0),
            ));
        }
        let r = &self.registration;
        if r.xyz.iter().chain(r.rpy.iter()).any(|v| !v.is_finite()) {
            return Err(Invalid::new(
                "registration",
                format!("xyz and rpy must be finite, got {:?} {:?}", r.xyz, r.rpy),
            ));
        }
        self.driver.validate()
    }

    /// The paper's layout: left arm master, right arm slave, the PR2 profiles, each registered
    /// at its own rest pose.
    pub fn paper(side: Side) -> Self {
        let robot = side.profile();
        let p = Profile::load(robot).expect("the shipped PR2 profiles load (tested)");
        Self::of(side, &p, robot)
    }
}
