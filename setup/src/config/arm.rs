//! `arm.*`: both arms' simulation settings, and the keys of the configuration that are absent
//! unless set.

use itasc::profile::{Gravity, Profile};
use serde::{Deserialize, Serialize};
use sim_arm::{ArmConfig, Watchdog};

/// `arm.*`: the simulation of both arms. The joint controller comes from each arm's profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmSettings {
    /// Joint position gains `Kq` for both arms, N·m/rad (default: each profile's; the PR2's are
    /// Table I's, the PR2 controllers' p / 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kq: Option<Vec<f64>>,
    /// Joint velocity gains for both arms, N·m·s/rad (default: each profile's; the PR2's: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kd: Option<Vec<f64>>,
    /// Gravity for both arms (default: each profile's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Gravity>,
    pub physics_hz: f64,
    pub interface_hz: f64,
    pub urdf_damping: bool,
    pub stop_stiffness: f64,
    pub stop_damping: f64,
    pub setpoint_delay_ms: f64,
    pub setpoint_timeout_ms: f64,
    pub setpoint_max_age_ms: f64,
    pub setpoint_step_limit: bool,
    /// The master's arm's watchdog: `yield` (free in the operator's hand while its station is
    /// away) or `hold`.
    pub master_watchdog: Watchdog,
    /// The slave's arm's watchdog: `hold` (it must not move on its own) or `yield`.
    pub slave_watchdog: Watchdog,
    /// The watchdog's hold, damped: each joint's D gain at least `Kq` times this, s.
    pub hold_damping_s: f64,
}

/// The keys of `arm` that are absent unless set (`--set` may still set them).
pub const OPTIONAL_KEYS: [&str; 5] = ["arm.kq", "arm.kd", "arm.gravity", "master.driver.router", "slave.driver.router"];

impl Default for ArmSettings {
    fn default() -> Self {
        let a = ArmConfig::default();
        Self {
            kq: None,
            kd: None,
            gravity: None,
            physics_hz: a.physics_hz,
            interface_hz: a.interface_hz,
            urdf_damping: a.urdf_damping,
            stop_stiffness: a.stop_stiffness,
            stop_damping: a.stop_damping,
            setpoint_delay_ms: a.setpoint_delay_ms,
            setpoint_timeout_ms: a.setpoint_timeout_ms,
            setpoint_max_age_ms: a.setpoint_max_age_ms,
            setpoint_step_limit: a.setpoint_step_limit,
            master_watchdog: Watchdog::Yield,
            slave_watchdog: Watchdog::Hold,
            hold_damping_s: a.hold_damping_s,
        }
    }
}

impl ArmSettings {
    /// The simulation of the arm of `profile`, with its joint controller; `master`: the master's
    /// arm (its watchdog).
    pub fn of(&self, profile: &Profile, master: bool) -> ArmConfig {
        ArmConfig {
            kq: self.kq.clone().unwrap_or_else(|| profile.kq.clone()),
            kd: self.kd.clone().unwrap_or_else(|| profile.kd.clone()),
            gravity: self.gravity.unwrap_or(profile.gravity),
            physics_hz: self.physics_hz,
            interface_hz: self.interface_hz,
            urdf_damping: self.urdf_damping,
            stop_stiffness: self.stop_stiffness,
            stop_damping: self.stop_damping,
            setpoint_delay_ms: self.setpoint_delay_ms,
            setpoint_timeout_ms: self.setpoint_timeout_ms,
            setpoint_max_age_ms: self.setpoint_max_age_ms,
            setpoint_step_limit: self.setpoint_step_limit,
            watchdog: if master { self.master_watchdog } else { self.slave_watchdog },
            hold_damping_s: self.hold_damping_s,
        }
    }
}
