//! An arm's joint controller and simulation settings, and their checks.

use serde::{Deserialize, Serialize};

/// Gravity on the links: off (the PR2's spring counterbalance) or compensated by the joint
/// controller's exact `g(qr)` feed-forward (the profile's `gravity`).
pub use itasc::profile::Gravity;

/// Joint controller and simulation settings of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    /// Joint position gains `Kq`, N·m/rad (Table I: the PR2 controllers' p / 10).
    pub kq: Vec<f64>,
    /// Joint velocity gains, N·m·s/rad. Zero: the D term is off, as in the paper.
    pub kd: Vec<f64>,
    /// Internal physics rate, Hz.
    pub physics_hz: f64,
    /// Joint-interface rate (measurements out), Hz. Must divide `physics_hz`.
    pub interface_hz: f64,
    pub gravity: Gravity,
    /// Apply the URDF's joint damping.
    pub urdf_damping: bool,
    /// Stiffness (N·m/rad) and damping of the joint stops at the URDF position limits.
    pub stop_stiffness: f64,
    pub stop_damping: f64,
    /// Delay from a setpoint command to the joint controller applying it, ms (0: the next
    /// physics step). Models a joint interface's transport latency.
    pub setpoint_delay_ms: f64,
    /// Setpoint watchdog, ms: with no new setpoint for this long the joint controller holds
    /// the arm where it is, not where the last setpoint (a moving station's, ahead of the arm)
    /// told it to go. 0: off.
    pub setpoint_timeout_ms: f64,
    /// A setpoint computed from a measurement older than this is refused (ms: the arm's clock
    /// less the setpoint's `t_meas`); the arm keeps the setpoint in force, and the watchdog holds
    /// it if no fresh one follows. 0: off. A command is never applied however stale
    /// (`ArmNode::apply`).
    pub setpoint_max_age_ms: f64,
    /// Each setpoint's step from the one in force is limited, per joint, to what the joint's
    /// velocity limit (the profile's) allows over the time between the measurements the two
    /// setpoints answer, one to two interface periods (`ArmNode::apply`).
    pub setpoint_step_limit: bool,
    /// What the watchdog does when the setpoints stop: `hold` the arm where it is (a slave: it
    /// must not move on its own), or `yield` (the setpoint follows the joints, so the position
    /// term exerts nothing: a master stays free in the operator's hand instead of becoming a
    /// wall while its station is away).
    pub watchdog: Watchdog,
    /// The watchdog's hold is damped: while it holds, each joint's D gain is at least `Kq` times
    /// this, s (the time constant of the damping through the setpoint `q_hold − τ q̇`), so that
    /// the arm stops where it is instead of ringing about it on its springs. 0: undamped.
    pub hold_damping_s: f64,
}

/// The setpoint watchdog's action ([`ArmConfig::watchdog`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Watchdog {
    #[default]
    Hold,
    Yield,
}

/// The default bound on a setpoint's age (`arm.setpoint_max_age_ms`).
pub const SETPOINT_MAX_AGE_MS: f64 = 30.0;

impl Default for ArmConfig {
    fn default() -> Self {
        Self {
            kq: vec![240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0],
            kd: vec![0.0; 7],
            physics_hz: 1000.0,
            interface_hz: 100.0,
            gravity: Gravity::Off,
            urdf_damping: true,
            stop_stiffness: 200.0,
            stop_damping: 2.0,
            setpoint_delay_ms: 0.0,
            setpoint_timeout_ms: 30.0,
            setpoint_max_age_ms: SETPOINT_MAX_AGE_MS,
            setpoint_step_limit: true,
            watchdog: Watchdog::Hold,
            hold_damping_s: 0.2,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ArmError {
    #[error("arm config: {field} has {got} entries, the arm '{model}' has {expected} joints")]
    WrongLength { field: &'static str, got: usize, expected: usize, model: String },
    #[error("arm config: {0}")]
    Invalid(#[from] itasc::Invalid),
    #[error("arm model: {0}")]
    Model(String),
}

impl ArmConfig {
    pub fn validate(&self, dof: usize, model: &str) -> Result<(), ArmError> {
        for (field, v) in [("kq", &self.kq), ("kd", &self.kd)] {
            if v.len() != dof {
                return Err(ArmError::WrongLength { field, got: v.len(), expected: dof, model: model.into() });
            }
            if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return Err(itasc::Invalid::new(
                    format!("arm.{field}"),
                    format!("entries must be finite and >= 0, got {v:?}"),
                )
                .into());
            }
        }
        if self.kq.iter().any(|k| *k <= 0.0) {
            return Err(itasc::Invalid::new(
                "arm.kq",
                format!("entries must be > 0 (the arm is position controlled), got {:?}", self.kq),
            )
            .into());
        }
        if !(self.interface_hz > 0.0 && self.physics_hz >= self.interface_hz && self.physics_hz.is_finite()) {
            return Err(itasc::Invalid::new(
                "arm.interface_hz",
                format!(
                    "need 0 < interface_hz <= physics_hz, got interface_hz={} physics_hz={}",
                    self.interface_hz, self.physics_hz
                ),
            )
            .into());
        }
        let ratio = self.physics_hz / self.interface_hz;
        if (ratio - ratio.round()).abs() > 1e-9 {
            return Err(itasc::Invalid::new(
                "arm.physics_hz",
                format!("({}) must be an integer multiple of interface_hz ({})", self.physics_hz, self.interface_hz),
            )
            .into());
        }
        itasc::invalid::non_negative("arm.setpoint_timeout_ms", self.setpoint_timeout_ms)?;
        itasc::invalid::non_negative("arm.setpoint_max_age_ms", self.setpoint_max_age_ms)?;
        itasc::invalid::non_negative("arm.hold_damping_s", self.hold_damping_s)?;
        if !(self.setpoint_delay_ms.is_finite() && (0.0..=1000.0).contains(&self.setpoint_delay_ms)) {
            return Err(itasc::Invalid::new(
                "arm.setpoint_delay_ms",
                format!("must be in [0, 1000], got {}", self.setpoint_delay_ms),
            )
            .into());
        }
        if !(self.stop_stiffness >= 0.0 && self.stop_damping >= 0.0) {
            return Err(
                itasc::Invalid::new("arm.stop_stiffness", "stop_stiffness and stop_damping must be >= 0").into()
            );
        }
        Ok(())
    }
}
