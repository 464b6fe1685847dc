//! What a node is built with and what a driver exchanges with it per tick, and its run report.

use crate::channel::{ChannelConfig, ChannelStats};
use crate::config::TeleopSettings;
use crate::passivity::Coupling;
use crate::supervise::Supervision;
use protocol::{ClutchCmd, JointMeasurement, JointSetpoint, PoseMsg, StationStatus};
use serde::{Deserialize, Serialize};

/// The node's own settings (the rest of a station is its [`Station`]).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSettings {
    pub rate_hz: f64,
    /// The arm's joint position gains (for the controller force column).
    pub kq: Vec<f64>,
    pub supervision: Supervision,
    /// The channel injected on the incoming pose stream.
    pub channel: ChannelConfig,
    /// Start the simulated robot at the arm's first measured joints.
    pub start_from_arm: bool,
    /// The passivity layer on loop a's coupling, and that coupling as a spring.
    pub teleop: TeleopSettings,
    pub coupling: Coupling,
    /// The peer (a slave with a virtual fixture that holds its orientation) cannot turn: an
    /// engagement's alignment keeps the orientation offset it takes, as a clutch does, instead
    /// of turning it back to the registration's against the fixture.
    pub peer_holds_orientation: bool,
}

/// What the driver hands the node in one tick.
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// The newest joint measurement the driver has, with its arrival time (the same one may
    /// come again: the node steps once per sequence number).
    pub measurement: Option<(&'a JointMeasurement, f64)>,
    /// Peer poses that arrived since the last tick, with their arrival times.
    pub peer_poses: &'a [(PoseMsg, f64)],
    /// Peer payloads the driver's decoder refused so far (for the status).
    pub poses_rejected: u64,
    /// The newest clutch command that arrived since the last tick.
    pub clutch: Option<ClutchCmd>,
    /// The newest setting of the injected channel since the last tick (a console's).
    pub channel: Option<protocol::ChannelCmd>,
    /// The newest choice of the passivity scheme since the last tick (a console's).
    pub passivity: Option<protocol::PassivityCmd>,
    /// The driver finds the host not keeping up ([`crate::overload::OverloadMeter`]; always
    /// false in virtual time).
    pub overloaded: bool,
}

/// What one tick produced; the driver sends each part that is there.
#[derive(Debug, Clone, Default)]
pub struct Tick {
    pub setpoint: Option<JointSetpoint>,
    pub pose: Option<PoseMsg>,
    pub status: Option<StationStatus>,
    /// The step's force estimate, for observers (sent on the ports; no loop reads it).
    pub telemetry: Option<protocol::StationTelemetry>,
    /// One trace row (columns: [`StationNode::columns`]) when the station stepped.
    pub row: Option<Vec<f64>>,
    /// The stamp (`t_send`) of the peer pose loop a followed in this step, if it did, as its
    /// sender wrote it (the pose-age figures are measured from it).
    pub peer_stamp: Option<f64>,
}

/// What a station did over a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StationReport {
    pub cycles: u64,
    pub clip_cycles: u64,
    /// Ticks without a fresh measurement that republished the pose, and peer losses seen.
    pub held_cycles: u64,
    /// Steps while `Overloaded` whose setpoint was not sent: the arm's watchdog holds (a slave)
    /// or yields (a master) instead of acting on a loop that cannot keep time.
    #[serde(default)]
    pub setpoints_withheld: u64,
    pub peer_losses: u64,
    pub poses_sent: u64,
    /// Peer poses handed to the node (decoded and accepted by the driver).
    pub poses_received: u64,
    /// Peer poses that arrived before the peer's clock was known (no echo back yet): not
    /// followed (`crate::round_trip`).
    #[serde(default)]
    pub poses_before_sync: u64,
    /// Peer poses older than `supervision.pose_max_age_s` when they arrived: treated as absent.
    #[serde(default)]
    pub poses_too_old: u64,
    /// Filled in by the driver: payloads its decoders refused.
    pub poses_rejected: u64,
    pub measurements_rejected: u64,
    /// Filled in by a ros2_control driver: its topics, what it took and what it withheld.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm_driver: Option<crate::config::DriverReport>,
    pub channel: ChannelStats,
    /// Filled in by the driver: wall time of a tick that stepped, µs.
    pub step_us_p50: f64,
    pub step_us_p99: f64,
    /// Filled in by a real-time driver: the loop's wall-clock timing (zeros in virtual time).
    #[serde(default)]
    pub timing: protocol::LoopTiming,
    /// Set when the run was cut short (Ctrl-C before the duration).
    #[serde(default)]
    pub interrupted: bool,
    /// Status messages sent: at 1 Hz, and on each change of the mode (`mode_changes`).
    #[serde(default)]
    pub statuses_sent: u64,
    #[serde(default)]
    pub mode_changes: u64,
    /// Passivity commands refused (`TeleopSettings::allows`): the mode kept.
    #[serde(default)]
    pub passivity_refused: u64,
    /// Filled in by a real-time driver: the `SCHED_FIFO` priority its loop thread was granted
    /// (0: the normal scheduler).
    #[serde(default)]
    pub rt_priority: u8,
}

impl super::StationNode {
    /// The status message: the mode, the link and the channel's counters at `now`.
    pub(super) fn status(&mut self, now: f64, arm_present: bool, rejected: u64, changed: bool) -> StationStatus {
        self.cadence.status_seq += 1;
        let c = self.peer.channel.stats;
        let mode = self.supervisor.mode;
        StationStatus {
            station: self.station.role,
            seq: self.cadence.status_seq,
            t: now,
            mode: mode.wire(),
            changed,
            holding: self.station.holding(),
            peer_engaged: self.peer.link.present(now),
            engage_ramp: mode.ramp_progress(now, self.supervisor.cfg.ramp_s),
            arm_present,
            clutched: mode.own_clutch(),
            passivity: self.passivity.tdpa.scheme(),
            cycles: self.station.cycles,
            clip_cycles: self.station.clip_cycles,
            received: c.received,
            dropped_stale: c.dropped_stale,
            rejected,
            lost_injected: c.lost_injected,
            timing: protocol::LoopTiming::default(),
        }
    }
}
