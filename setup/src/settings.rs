//! The launcher's own settings: the operator's hand, the pose channels, and the scenarios'
//! parameters (all overridable with `--set`).

use itasc::Invalid;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use sim_arm::HandGrasp;
use station::ChannelConfig;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandSettings {
    pub grasp: HandGrasp,
    /// Circles in the x-y plane: radius m, period s, and the time over which the radius grows.
    pub radius_m: f64,
    pub period_s: f64,
    pub ramp_s: f64,
    /// A person drives the hand (`teleop console`): the master arm's hand pulls toward a target
    /// the console moves, instead of the scenario's script.
    pub live: bool,
}

impl Default for HandSettings {
    fn default() -> Self {
        Self { grasp: HandGrasp::default(), radius_m: 0.05, period_s: 8.0, ramp_s: 3.0, live: false }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Channels {
    /// Poses travelling master → slave.
    pub to_slave: ChannelConfig,
    /// Poses travelling slave → master.
    pub to_master: ChannelConfig,
    /// The slave host's clock reads this far ahead of the master host's, ms (hosts without a
    /// common time source). In virtual time the stations' stamps arrive shifted by it (each
    /// node's `ChannelConfig::peer_clock_ms`); as processes the slave site's arm and station run
    /// on an epoch this much earlier (`setup::plan`), as that host would. The stations measure
    /// the delay from the round trip, which does not depend on it (`station::round_trip`).
    pub slave_clock_ms: f64,
}

impl Channels {
    /// Each station's incoming channel as its node runs it: the peer's clock offset added.
    pub fn for_master(&self) -> ChannelConfig {
        ChannelConfig { peer_clock_ms: self.slave_clock_ms, ..self.to_master }
    }
    pub fn for_slave(&self) -> ChannelConfig {
        ChannelConfig { peer_clock_ms: -self.slave_clock_ms, ..self.to_slave }
    }
}

/// Scenario parameters (all overridable with `--set scenario.KEY=VALUE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioSettings {
    /// When the circles' centre starts moving forward (+x) by `contact_shift_m`, over
    /// `contact_ramp_s`, so that the slave meets the object.
    pub teleop_contact_s: f64,
    pub fixture_contact_s: f64,
    pub contact_shift_m: f64,
    pub contact_ramp_s: f64,
    /// Admittance: initial offset of the simulated tool from the real one, and its axis.
    pub admittance_gap_m: f64,
    pub admittance_axis: String,
    /// The grasp that holds a real arm still (admittance scenario).
    pub hold_grasp: HandGrasp,
    /// Stiffness: the known force on the master (N) along `stiffness_axis`, and how far ahead
    /// of the slave's rest pose the object's face sits on that axis.
    pub stiffness_force_n: f64,
    pub stiffness_axis: String,
    pub stiffness_object_gap_m: f64,
    /// Force limit: the slave's threshold (loop f's `F_max`, N), the push on the master as a
    /// multiple of it, the push's ramp time (s), and whether loop f is on (off: the control run).
    pub force_limit_n: f64,
    pub force_limit_push: f64,
    pub force_limit_ramp_s: f64,
    pub force_limit_on: bool,
    /// Averaging window at the end of a stiffness run, s.
    pub settle_window_s: f64,
    /// In virtual time, how long after the master the slave steps within each period, s.
    pub slave_phase_s: f64,
    /// The master station dies at this time, s (0: never): in virtual time it stops ticking,
    /// as processes the launcher kills `master-station`. The slave is then alone.
    pub master_dies_s: f64,
    /// The operator's clutch: pressed over each `[t_on, t_off]` (s), sent on the clutch key.
    pub clutch: Vec<[f64; 2]>,
    /// `release`: the operator lets go of the master over each `[t_off, t_on]` (s), and grasps
    /// it again over a second after. The default: mid-circle in free motion, then in the middle
    /// of the slave's second contact with the object.
    pub release_windows: Vec<[f64; 2]>,
    /// Virtual time: the link between the stations is cut over each `[from, to]` (s), both ways
    /// (as processes and under compose, `teleop compose --partition-at`).
    pub partition: Vec<[f64; 2]>,
}

impl Default for ScenarioSettings {
    fn default() -> Self {
        Self {
            teleop_contact_s: 30.0,
            fixture_contact_s: 50.0,
            contact_shift_m: 0.05,
            contact_ramp_s: 4.0,
            admittance_gap_m: 0.03,
            admittance_axis: "y".into(),
            hold_grasp: HandGrasp { k_lin: 20000.0, d_lin: 150.0, k_rot: 100.0, d_rot: 1.0 },
            stiffness_force_n: 2.0,
            stiffness_axis: "y".into(),
            stiffness_object_gap_m: 0.01,
            force_limit_n: 3.0,
            force_limit_push: 2.0,
            force_limit_ramp_s: 5.0,
            force_limit_on: true,
            settle_window_s: 2.0,
            slave_phase_s: 0.005,
            master_dies_s: 0.0,
            clutch: Vec::new(),
            release_windows: vec![[15.0, 20.0], [47.5, 52.5]],
            partition: Vec::new(),
        }
    }
}

/// A translation axis by name; `key` names the setting in the error.
pub fn axis(key: &str, name: &str) -> Result<Vector3<f64>, Invalid> {
    match name {
        "x" => Ok(Vector3::x()),
        "y" => Ok(Vector3::y()),
        "z" => Ok(Vector3::z()),
        other => Err(Invalid::new(key, format!("axis '{other}': expected x, y or z"))),
    }
}

impl ScenarioSettings {
    pub fn validate(&self) -> Result<(), Invalid> {
        axis("scenario.admittance_axis", &self.admittance_axis)?;
        axis("scenario.stiffness_axis", &self.stiffness_axis)?;
        if !(self.admittance_gap_m > 0.0 && self.admittance_gap_m < 0.2) {
            return Err(Invalid::new(
                "scenario.admittance_gap_m",
                format!("must be in (0, 0.2) m, got {}", self.admittance_gap_m),
            ));
        }
        if !(0.0..1.0).contains(&self.slave_phase_s) {
            return Err(Invalid::new(
                "scenario.slave_phase_s",
                format!("must be in [0, 1) s, got {}", self.slave_phase_s),
            ));
        }
        itasc::invalid::non_negative("scenario.master_dies_s", self.master_dies_s)?;
        crate::clutch::validate(&self.clutch)?;
        crate::clutch::windows_under("scenario.release_windows", &self.release_windows)?;
        crate::clutch::windows_under("scenario.partition", &self.partition)?;
        itasc::invalid::positive("scenario.force_limit_n", self.force_limit_n)?;
        itasc::invalid::positive("scenario.force_limit_push", self.force_limit_push)?;
        itasc::invalid::non_negative("scenario.force_limit_ramp_s", self.force_limit_ramp_s)?;
        itasc::invalid::positive("scenario.settle_window_s", self.settle_window_s)
    }
}
