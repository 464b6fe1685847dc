//! Both arms' simulation settings (`arm.*`), and each arm's effective joint controller: its robot
//! profile's `Kq`, D gains and gravity, unless `arm.kq` / `arm.kd` / `arm.gravity` override them
//! for both arms.

use crate::config::TeleopConfig;
use itasc::profile::{Gravity, Profile};
use itasc::Invalid;
use serde::{Deserialize, Serialize};
use sim_arm::{ArmConfig, Watchdog};
use station::config::StationArm;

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

/// One arm of a run, resolved: its profile and its simulation.
#[derive(Debug, Clone)]
pub struct Arm {
    pub profile: Profile,
    pub sim: ArmConfig,
}

impl Arm {
    /// `which` is `master` or `slave`, for the keys of an error.
    pub fn of(cfg: &TeleopConfig, which: &str, station: &StationArm) -> Result<Self, Invalid> {
        let profile = station.profile().map_err(|e| e.within(which))?;
        let sim = cfg.arm.of(&profile, which == "master");
        sim.validate(profile.model.dof(), &profile.name).map_err(|e| match e {
            sim_arm::ArmError::Invalid(i) => i,
            other => Invalid::new(format!("arm ({which}: {})", profile.name), other.to_string()),
        })?;
        sim_arm::files::check_interface(&profile, sim.interface_hz)?;
        Ok(Self { profile, sim })
    }
}

impl TeleopConfig {
    /// The master's and the slave's arm.
    pub fn arms(&self) -> Result<(Arm, Arm), Invalid> {
        Ok((Arm::of(self, "master", &self.master)?, Arm::of(self, "slave", &self.slave)?))
    }

    /// The motion scale that matches the master's workspace to the slave's: the ratio of the
    /// arms' reaches (`--set teleop.scale=reach`).
    pub fn reach_scale(&self) -> Result<f64, Invalid> {
        let (m, s) = self.profiles()?;
        Ok(Profile::workspace_scale(&m, &s))
    }

    fn profiles(&self) -> Result<(Profile, Profile), Invalid> {
        Ok((
            self.master.profile().map_err(|e| e.within("master"))?,
            self.slave.profile().map_err(|e| e.within("slave"))?,
        ))
    }

    /// What `teleop.scale=reach` computed, in words.
    pub fn reach_note(&self) -> Result<String, Invalid> {
        let (m, s) = self.profiles()?;
        Ok(format!(
            "teleop.scale=reach: the slave ({}) reaches {:.3} m, the master ({}) {:.3} m: s = {:.4}",
            s.name,
            s.reach(),
            m.name,
            m.reach(),
            Profile::workspace_scale(&m, &s)
        ))
    }

    /// Motion scaling up (s > 1) is for a master that reaches less than its slave, as far as
    /// the reaches' ratio: beyond it the master's workspace maps past the slave's reach (the
    /// PR2 pair at s = 1.5 measured: not stable in contact, docs/features.md). Scaling down is
    /// not limited here.
    pub fn check_scale(&self) -> Result<(), Invalid> {
        let s = self.teleop.scale;
        if s <= 1.0 {
            return Ok(());
        }
        let (m, sl) = self.profiles()?;
        let (rm, rs) = (m.reach(), sl.reach());
        if s * rm > rs * (1.0 + 1e-9) {
            return Err(Invalid::new(
                "teleop.scale",
                format!(
                    "{s} maps the master's reach ({}, {rm:.3} m) onto {:.3} m, past the slave's ({}, {rs:.3} m): scaling up is allowed to the reaches' ratio, {:.4} for this pair (teleop.scale=reach)",
                    m.name,
                    s * rm,
                    sl.name,
                    rs / rm
                ),
            ));
        }
        Ok(())
    }
}
