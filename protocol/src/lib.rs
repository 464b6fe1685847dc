//! Messages exchanged by the stations and the arms. The only thing that crosses between the two
//! stations is [`PoseMsg`]: a station's *simulated* tool pose `o2` (with its twist), expressed in
//! the common teleoperation frame.
//!
//! - [`codec`]: the one `encode` / `decode` pair (postcard, versioned, checked).
//! - [`keys`]: key expressions, namespaced by a session name.

pub mod codec;
pub mod keys;
pub mod rng;
pub mod telemetry;

pub use codec::{decode, encode, DecodeError, Delivery, Message, MAX_MESSAGE_BYTES, PROTOCOL_VERSION};
pub use telemetry::{ArmTruth, ChannelCmd, HandTarget, PassivityCmd, PassivityScheme, StationTelemetry};

use serde::{Deserialize, Serialize};

/// Which station sent a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Master,
    Slave,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Master => "master",
            Role::Slave => "slave",
        }
    }

    pub fn peer(self) -> Role {
        match self {
            Role::Master => Role::Slave,
            Role::Slave => Role::Master,
        }
    }
}

/// A station's simulated end-effector pose and twist, in the teleoperation frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseMsg {
    pub station: Role,
    /// Increases by one per message from one station run.
    pub seq: u64,
    /// Sender's clock, seconds.
    pub t_send: f64,
    /// Position, m.
    pub p: [f64; 3],
    /// Orientation as a unit quaternion `[w, x, y, z]`.
    pub quat: [f64; 4],
    /// Linear velocity of the tool point (m/s) and angular velocity (rad/s).
    pub v: [f64; 3],
    pub w: [f64; 3],
    /// The energy this station has put into the network so far (J, cumulative; the passivity
    /// observer's input at the peer, `station::passivity`). 0 from a station that does not
    /// observe it.
    pub energy: f64,
    /// The sender is clutched (its operator disengaged it): the receiver does not follow it.
    pub clutched: bool,
    /// The receiver must not follow the sender: its host cannot keep up (`Overloaded`), or it is
    /// a master not engaged yet (`Alone`, `Aligning`). The receiver treats it as absent, no pull
    /// toward it, and re-engages through the ramp when it stops.
    pub holding: bool,
    /// The sender's simulated tool less the target its loop a pulled toward at this step (m,
    /// teleoperation frame; zeros without a target): what a Smith-style predictor at the peer
    /// corrects its local model with (`station::delay`).
    pub track_err: [f64; 3],
    /// The sender's model of what holds its simulated tool (the slave's contact and fixture,
    /// `station::delay`): what the master renders locally under delay.
    pub model: [Constraint; 3],
    /// The round trip's half from this side: the newest peer pose this station had received
    /// when it sent this one (`None` before the first). The receiver measures the round trip
    /// from it without trusting this station's clock ([`Echo`]).
    pub echo: Option<Echo>,
}

/// The newest peer pose a station had received when it sent a pose: the peer's own stamp
/// (`t`, the peer's clock) and how long it had held it (`held`: the sending pose's `t_send`
/// less that pose's arrival, both on the sender's clock). The peer then has NTP's four stamps
/// (`station::round_trip`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Echo {
    pub t: f64,
    pub held: f64,
}

/// One plane of a station's environment model, `n · x = d` in the teleoperation frame (`n` a
/// unit vector, out of the object for a contact).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Constraint {
    pub kind: ConstraintKind,
    pub n: [f64; 3],
    pub d: f64,
    /// The stiffness to render it with along `n`, N/m (0: the receiver's own coupling stiffness).
    pub k: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ConstraintKind {
    /// No plane in this slot.
    #[default]
    None,
    /// A contact: the tool stays on the side `n · x ≥ d`.
    Unilateral,
    /// A fixture: the tool stays on `n · x = d`.
    Bilateral,
}

impl PoseMsg {
    /// A pose at rest at the origin of the teleoperation frame, identity orientation, no
    /// energy, not clutched; the `with_*` methods set the rest (tests, benches, tools).
    pub fn at_rest(station: Role, seq: u64, t_send: f64) -> Self {
        PoseMsg {
            station,
            seq,
            t_send,
            p: [0.0; 3],
            quat: [1.0, 0.0, 0.0, 0.0],
            v: [0.0; 3],
            w: [0.0; 3],
            energy: 0.0,
            clutched: false,
            holding: false,
            track_err: [0.0; 3],
            model: [Constraint::default(); 3],
            echo: None,
        }
    }
    pub fn with_p(mut self, p: [f64; 3]) -> Self {
        self.p = p;
        self
    }
    pub fn with_quat(mut self, quat: [f64; 4]) -> Self {
        self.quat = quat;
        self
    }
    pub fn with_v(mut self, v: [f64; 3]) -> Self {
        self.v = v;
        self
    }
    pub fn with_w(mut self, w: [f64; 3]) -> Self {
        self.w = w;
        self
    }
    pub fn with_energy(mut self, energy: f64) -> Self {
        self.energy = energy;
        self
    }
    pub fn with_clutched(mut self, clutched: bool) -> Self {
        self.clutched = clutched;
        self
    }
    /// An echo of the pose's own stamp, held for no time: a test peer with no station behind it
    /// that is on the receiver's clock (a station follows a peer only once an echo has told it
    /// the peer's clock, `station::round_trip`).
    pub fn echoed(mut self) -> Self {
        self.echo = Some(Echo { t: self.t_send, held: 0.0 });
        self
    }
}

/// A clutch command, on its own key (`keys::clutch`), to both stations of a session; any client
/// may send one (`teleop clutch on|off`). While clutched the master moves freely (loop b only)
/// and the slave holds; on release the master takes the offset between the two stations anew.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClutchCmd {
    /// Increases with every command from one client (for the record; the newest arrival wins).
    pub seq: u64,
    pub clutched: bool,
}

/// Joint position setpoint for an arm's position controller (the simulated robot's `q`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointSetpoint {
    pub seq: u64,
    pub t_send: f64,
    /// The stamp `t` of the measurement this setpoint answers (the arm measures the latency
    /// from it to the setpoint's arrival: `meas_to_setpoint_us`).
    pub t_meas: f64,
    pub q: Vec<f64>,
}

/// One joint-interface sample of an arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointMeasurement {
    pub seq: u64,
    pub t: f64,
    pub qr: Vec<f64>,
    pub qr_dot: Vec<f64>,
    /// The joint controller's torques, N·m.
    pub tau: Vec<f64>,
}

/// A station's supervision mode (`station::mode`: the state machine's modes, without their data).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StationMode {
    /// No peer: loop a out; the master backdrivable alone, the slave holding still.
    Alone,
    /// Loop a on with the engagement's tool-speed cap.
    Engaging,
    /// Loop a on, uncapped.
    Engaged,
    /// The clutch is pressed here or (at the slave) at the master.
    Clutched,
    /// The host cannot keep up (too many overrun periods): loop a out, the slave holding still.
    Overloaded,
    /// The master turns toward the slave's orientation before it engages (the slave holds).
    Aligning,
}

/// What a station is doing, published at 1 Hz and on every change of its mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StationStatus {
    pub station: Role,
    pub seq: u64,
    pub t: f64,
    /// The supervision mode, and whether this status was sent for a change of it (else: the 1 Hz one).
    pub mode: StationMode,
    pub changed: bool,
    /// The station holds still (its simulated robot frozen at its arm's joints: the slave while
    /// alone or clutched).
    pub holding: bool,
    /// Loop a engaged (peer present), and the re-engagement ramp's progress in [0, 1].
    pub peer_engaged: bool,
    pub engage_ramp: f64,
    /// The arm's measurements are fresh.
    pub arm_present: bool,
    /// The clutch is pressed (this station's own command state).
    pub clutched: bool,
    /// The passivity scheme the station runs (its configuration's, or a console's since).
    pub passivity: PassivityScheme,
    pub cycles: u64,
    pub clip_cycles: u64,
    /// Pose messages from the peer: received, dropped as stale, rejected by the decoder,
    /// lost on purpose by the injected channel.
    pub received: u64,
    pub dropped_stale: u64,
    pub rejected: u64,
    pub lost_injected: u64,
    /// The station's loop timing so far (wall clock; zeros in virtual time).
    pub timing: LoopTiming,
}

/// A real-time loop's timing, over its run so far (wall clock, µs). Period jitter is
/// `|t_k - t_(k-1) - T|` between consecutive cycles (for a station, consecutive steps).
/// An overrun: for an arm, a period whose deadline passed before its cycle ran (the cycle is
/// skipped, not bunched); for a station, a measurement it never stepped on (a sequence gap).
/// `meas_to_setpoint`: at an arm, from a measurement's stamp to the arrival of the setpoint that
/// answers it. `pose_age`: at a station, from the peer's publication of a pose (its stamp less
/// one period: a pose is stamped for the time it is valid at) to the step that used it.
/// A figure with no samples is 0.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LoopTiming {
    pub cycles: u64,
    pub period_jitter_us_p50: f64,
    pub period_jitter_us_p99: f64,
    pub period_jitter_us_max: f64,
    pub overruns: u64,
    pub meas_to_setpoint_us_p50: f64,
    pub meas_to_setpoint_us_p99: f64,
    pub pose_age_us_p50: f64,
    pub pose_age_us_p99: f64,
    /// The oldest peer pose the station used (µs).
    pub pose_age_us_max: f64,
    /// Trace rows the process's trace writer had no room for (dropped and counted, never waited
    /// for by the loop).
    pub trace_rows_dropped: u64,
    /// Cycles the station spent `Overloaded` (its driver found the host not keeping up).
    pub overloaded_cycles: u64,
}

/// When a run starts and how long it lasts: the same in every process's configuration file.
/// All stamps on the wire (`t_send`, `t`) are seconds since `epoch_unix`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RunTiming {
    /// Unix time (s) of the run's t = 0. 0: the processes agree on one at start-up, once every
    /// process named in `processes` is up (see the `clock` and `epoch` keys).
    pub epoch_unix: f64,
    /// Every process stops at t = `duration_s` (0: run until stopped).
    pub duration_s: f64,
    /// The processes of the run, by liveliness name (`sim-arm-left`, `master-station`, ...).
    pub processes: Vec<String>,
}

/// A [`RunTiming`] key that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("run.{key}: {problem}")]
pub struct BadTiming {
    pub key: &'static str,
    pub problem: String,
}

impl RunTiming {
    pub fn check(&self) -> Result<(), BadTiming> {
        let bad = |key, problem: String| Err(BadTiming { key, problem });
        if !(self.epoch_unix.is_finite() && self.epoch_unix >= 0.0) {
            return bad("epoch_unix", format!("must be >= 0 (0: agree at start-up), got {}", self.epoch_unix));
        }
        if !(self.duration_s.is_finite() && self.duration_s >= 0.0) {
            return bad("duration_s", format!("must be >= 0 (0: until stopped), got {}", self.duration_s));
        }
        if self.epoch_unix == 0.0 && self.processes.is_empty() {
            return bad("processes", "name the processes that agree on the epoch, or set run.epoch_unix".into());
        }
        Ok(())
    }
}

/// Anything carrying a sequence number (for the newest-wins channel).
pub trait Sequenced {
    fn seq(&self) -> u64;
}

impl Sequenced for PoseMsg {
    fn seq(&self) -> u64 {
        self.seq
    }
}

impl Sequenced for JointMeasurement {
    fn seq(&self) -> u64 {
        self.seq
    }
}

impl Sequenced for JointSetpoint {
    fn seq(&self) -> u64 {
        self.seq
    }
}

/// A robot's joint interface as a station's driver sees it: the newest sample in, setpoints
/// out. The arm simulator implements it in memory (`sim_arm::ArmNode`), the Zenoh link
/// implements it over the network (`realtime`), and a real robot's driver could, without
/// touching the station.
pub trait JointInterface {
    type Error: std::fmt::Display;
    /// The newest measurement and when it arrived (the run's clock), if any.
    fn read(&mut self) -> Option<(JointMeasurement, f64)>;
    fn write(&mut self, setpoint: &JointSetpoint) -> Result<(), Self::Error>;
}
