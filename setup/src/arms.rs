//! Each arm of a run, resolved: its robot profile and its simulation (`arm.*`,
//! [`crate::config::ArmSettings`]): the profile's `Kq`, D gains and gravity, unless `arm.kq` /
//! `arm.kd` / `arm.gravity` override them for both arms.

use crate::config::TeleopConfig;
use itasc::profile::Profile;
use itasc::Invalid;
use sim_arm::ArmConfig;
use station::config::StationArm;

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
