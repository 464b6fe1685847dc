//! A station process's configuration file (`teleop plan` writes one per station). Serde only:
//! reading the file is the driver's business.

use crate::channel::ChannelConfig;
use crate::config::TeleopSettings;
use crate::config::{Loops, Solver, StationArm};
use crate::node::NodeSettings;
use crate::supervise::Supervision;
use itasc::Invalid;
use protocol::RunTiming;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationProcessConfig {
    /// Session name: the key-expression namespace shared with the peer and the arm.
    pub session: String,
    pub rate_hz: f64,
    pub arm: StationArm,
    /// The arm's joint position gains (loop b needs them for `Ko`).
    pub kq: Vec<f64>,
    /// The arm's joint velocity gains, where its joint controller has a D term (empty: none;
    /// `loops.b.d_compensation` leads the setpoint by `Kq⁻¹ Kd q̇`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kd: Vec<f64>,
    pub loops: Loops,
    pub solver: Solver,
    pub supervision: Supervision,
    /// The channel injected on this station's incoming pose stream.
    pub channel: ChannelConfig,
    /// Master: pair with a slave (loop a). Slave: run the fixture (loop c).
    #[serde(default)]
    pub teleop: bool,
    #[serde(default)]
    pub fixture: bool,
    /// The peer has the fixture (the master's file): [`NodeSettings::peer_holds_orientation`]
    /// where it holds the orientation (`loops.c.hold_rotation`).
    #[serde(default)]
    pub peer_fixture: bool,
    /// Start the simulated robot at the arm's first measured joints instead of `arm.q0`.
    #[serde(default = "yes")]
    pub start_from_arm: bool,
    /// The run's epoch and duration, shared by every process.
    pub run: RunTiming,
    /// The pair's settings (`teleop.*` of the run's configuration: passivity layer, scaling).
    #[serde(default)]
    pub teleop_settings: TeleopSettings,
}

fn yes() -> bool {
    true
}

impl StationProcessConfig {
    pub fn validate(&self) -> Result<(), Invalid> {
        protocol::keys::check_session(&self.session).map_err(|e| Invalid::new("session", e.to_string()))?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 10_000.0) {
            return Err(Invalid::new("rate_hz", format!("must be in (0, 10000], got {}", self.rate_hz)));
        }
        self.arm.validate().map_err(|e| e.within("arm"))?;
        if self.kq.len() != self.arm.q0.len() || self.kq.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
            let n = self.arm.q0.len();
            return Err(Invalid::new("kq", format!("must have one positive entry per joint ({n}), got {:?}", self.kq)));
        }
        if !self.kd.is_empty()
            && (self.kd.len() != self.kq.len() || self.kd.iter().any(|k| !(k.is_finite() && *k >= 0.0)))
        {
            let n = self.kq.len();
            return Err(Invalid::new(
                "kd",
                format!("must be empty or have one finite entry >= 0 per joint ({n}), got {:?}", self.kd),
            ));
        }
        self.loops.validate()?;
        self.loops.observer.validate(self.rate_hz)?;
        self.supervision.validate()?;
        self.teleop_settings.validate()?;
        self.channel.validate().map_err(|e| e.within("channel"))?;
        self.run.check().map_err(|e| Invalid::new(format!("run.{}", e.key), e.problem))
    }

    pub fn node_settings(&self) -> NodeSettings {
        NodeSettings {
            rate_hz: self.rate_hz,
            kq: self.kq.clone(),
            supervision: self.supervision,
            channel: self.channel,
            start_from_arm: self.start_from_arm,
            teleop: self.teleop_settings,
            coupling: crate::passivity::Coupling::of(&self.loops),
            peer_holds_orientation: self.peer_fixture && self.loops.c.hold_rotation,
        }
    }
}
