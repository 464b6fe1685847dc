//! A `sim-arm` process's configuration file (`teleop plan` writes one per arm). Serde only:
//! reading the file is the driver's business.

use crate::arm::{ArmConfig, ArmError, ArmSim};
use crate::world::{Hand, HandGrasp, HandMotion, Object, World};
use itasc::pr2::Side;
use itasc::Invalid;
use nalgebra::{DVector, Vector3};
use protocol::{keys, RunTiming};
use serde::{Deserialize, Serialize};

/// What the operator's hand does, in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum MotionSpec {
    Circles {
        radius: f64,
        period_s: f64,
        ramp_s: f64,
        shift: [f64; 3],
        shift_at_s: f64,
        shift_ramp_s: f64,
    },
    Hold {
        offset: [f64; 3],
    },
    Force {
        force: [f64; 3],
        ramp_s: f64,
    },
    /// A person's hand, its target set by an operator console as the run goes.
    Live {
        offset: [f64; 3],
    },
}

impl MotionSpec {
    pub fn from_motion(m: &HandMotion) -> Self {
        match m {
            HandMotion::Circles { radius, period_s, ramp_s, shift, shift_at_s, shift_ramp_s } => MotionSpec::Circles {
                radius: *radius,
                period_s: *period_s,
                ramp_s: *ramp_s,
                shift: (*shift).into(),
                shift_at_s: *shift_at_s,
                shift_ramp_s: *shift_ramp_s,
            },
            HandMotion::Hold { offset } => MotionSpec::Hold { offset: (*offset).into() },
            HandMotion::Force { force, ramp_s } => MotionSpec::Force { force: (*force).into(), ramp_s: *ramp_s },
            HandMotion::Live { offset } => MotionSpec::Live { offset: (*offset).into() },
        }
    }

    pub fn to_motion(&self) -> HandMotion {
        match self {
            MotionSpec::Circles { radius, period_s, ramp_s, shift, shift_at_s, shift_ramp_s } => HandMotion::Circles {
                radius: *radius,
                period_s: *period_s,
                ramp_s: *ramp_s,
                shift: Vector3::from(*shift),
                shift_at_s: *shift_at_s,
                shift_ramp_s: *shift_ramp_s,
            },
            MotionSpec::Hold { offset } => HandMotion::Hold { offset: Vector3::from(*offset) },
            MotionSpec::Force { force, ramp_s } => HandMotion::Force { force: Vector3::from(*force), ramp_s: *ramp_s },
            MotionSpec::Live { offset } => HandMotion::Live { offset: Vector3::from(*offset) },
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    pub grasp: HandGrasp,
    pub motion: MotionSpec,
    /// Windows `[t_off, t_on]` in which the operator lets go (`Hand::releases`).
    #[serde(default)]
    pub releases: Vec<[f64; 2]>,
}

/// Everything a `sim-arm` process needs, as one TOML file (`teleop plan` writes them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmProcessConfig {
    pub session: String,
    pub side: Side,
    /// The arm's robot profile: a shipped name or a profile file (default: the PR2 arm of `side`).
    #[serde(default)]
    pub robot: Option<String>,
    pub q0: Vec<f64>,
    /// The joint controller's setpoint at start, when it is not `q0` (the `admittance` set-up:
    /// a spring pre-loaded toward where the station's simulated robot starts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint0: Option<Vec<f64>>,
    /// The arm's joint controller and simulation (the planner takes `kq`, `kd` and `gravity`
    /// from the profile).
    pub arm: ArmConfig,
    /// The operator's hand on this arm (grasping it at its start pose), if any.
    #[serde(default)]
    pub hand: Option<HandSpec>,
    /// The object this arm can touch, if any (arm base frame).
    #[serde(default)]
    pub object: Option<Object>,
    /// The run's epoch and duration, shared by every process.
    pub run: RunTiming,
}

impl ArmProcessConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        keys::check_session(&self.session).map_err(|e| Invalid::new("session", e.to_string()))?;
        if let Some(o) = &self.object {
            o.validate()?;
        }
        self.run.check().map_err(|e| Invalid::new(format!("run.{}", e.key), e.problem))
    }

    /// The simulated arm at its start configuration, in its world.
    pub fn build(&self) -> Result<ArmSim, ArmError> {
        let robot = self.robot.clone().unwrap_or_else(|| self.side.profile().into());
        let profile = itasc::profile::Profile::load(&robot).map_err(|e| ArmError::Model(e.to_string()))?;
        check_interface(&profile, self.arm.interface_hz)?;
        let model = profile.model;
        let q0 = DVector::from_column_slice(&self.q0);
        let anchor = if q0.len() == model.dof() { model.fk(&q0) } else { itasc::Pose::identity() };
        let hand = self.hand.as_ref().map(|h| Hand::new(h.grasp, h.motion.to_motion(), anchor, h.releases.clone()));
        let dof = model.dof();
        let name = model.name.clone();
        let mut sim = ArmSim::new(model, self.arm.clone(), q0, World { hand, object: self.object })?;
        if let Some(s) = &self.setpoint0 {
            if !sim.preload(&DVector::from_column_slice(s)) {
                return Err(ArmError::WrongLength { field: "setpoint0", got: s.len(), expected: dof, model: name });
            }
        }
        Ok(sim)
    }
}

/// The rate a run asks of an arm's joint interface must be one the arm takes (the profile's
/// `interface_hz`). Named as `arm.interface_hz`.
pub fn check_interface(profile: &itasc::profile::Profile, interface_hz: f64) -> Result<(), Invalid> {
    if interface_hz > profile.interface_hz {
        return Err(Invalid::new(
            "arm.interface_hz",
            format!(
                "{interface_hz} Hz is faster than the {} arm's joint interface takes ({} Hz, its profile's interface_hz)",
                profile.name, profile.interface_hz
            ),
        ));
    }
    Ok(())
}
