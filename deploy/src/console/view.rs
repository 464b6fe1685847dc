//! What the console shows, gathered from the session's keys (the transport seam: the same
//! messages the stations and arms exchange, and the observers' telemetry), in the master's
//! teleoperation frame: both tools real and simulated (FK of the measured and the setpoint
//! joints, through each station's registration), the forces (the hand's and the contact's from
//! the simulators, the master's estimate), the modes, the pose ages, the injected channel.

use itasc::model::ArmModel;
use itasc::Pose;
use nalgebra::{DVector, Vector3};
use protocol::{keys, ArmTruth, JointMeasurement, JointSetpoint, StationStatus, StationTelemetry};
use serde_json::{json, Value};
use std::sync::{Arc, Mutex};
use teleop_zenoh::net::Inbox;

/// One arm's frame facts: its model and its station's registration (teleop frame in its base).
pub struct ArmView {
    pub model: ArmModel,
    pub registration: Pose,
}

impl ArmView {
    fn tele(&self, q: &[f64]) -> Option<[f64; 3]> {
        (q.len() == self.model.dof()).then(|| {
            let p = self.model.fk(&DVector::from_column_slice(q)).p;
            self.registration.inverse().compose(&Pose::from_translation(p)).p.into()
        })
    }

    fn rotate(&self, f: &[f64; 6]) -> [f64; 3] {
        (self.registration.r.inverse() * Vector3::new(f[0], f[1], f[2])).into()
    }
}

/// The newest of everything, and the operator's inputs.
#[derive(Debug, Default, Clone)]
pub struct Seen {
    pub t: f64,
    pub real: [Option<[f64; 3]>; 2],
    pub sim: [Option<[f64; 3]>; 2],
    pub estimate: [Option<[f64; 3]>; 2],
    pub pose_age_ms: [Option<f64>; 2],
    /// The hand's force on the master, the object's on the slave (simulators' truth).
    pub world_force: [Option<[f64; 3]>; 2],
    pub status: [Option<Value>; 2],
    pub target: [f64; 3],
    pub clamped: bool,
    pub clutched: bool,
    pub channel: [f64; 3],
    /// Recording from the page: the open window's start, and the closed windows (run clock, s).
    pub recording: Option<f64>,
    pub recordings: Vec<[f64; 2]>,
}

/// What each message says, for arm `i` (0 master, 1 slave): one path for the Zenoh
/// subscriptions and the in-process driver.
impl Seen {
    pub fn measurement(&mut self, i: usize, v: &ArmView, m: &JointMeasurement) {
        self.real[i] = v.tele(&m.qr);
        self.t = self.t.max(m.t);
    }

    pub fn setpoint(&mut self, i: usize, v: &ArmView, sp: &JointSetpoint) {
        self.sim[i] = v.tele(&sp.q);
    }

    pub fn telemetry(&mut self, i: usize, v: &ArmView, t: &StationTelemetry) {
        self.estimate[i] = Some(v.rotate(&t.wrench));
        self.pose_age_ms[i] = (t.pose_age_s >= 0.0).then_some(t.pose_age_s * 1e3);
    }

    pub fn truth(&mut self, i: usize, v: &ArmView, a: &ArmTruth) {
        let f: Vec<f64> = a.hand.iter().zip(&a.contact).map(|(h, c)| h + c).collect();
        self.world_force[i] = Some(v.rotate(&[f[0], f[1], f[2], 0.0, 0.0, 0.0]));
    }

    pub fn status(&mut self, i: usize, st: &StationStatus) {
        self.status[i] = serde_json::to_value(st).ok();
    }
}

impl Seen {
    /// Start (`on`) or stop a recording at the newest measurement's time; whether it changed.
    pub fn record(&mut self, on: bool) -> bool {
        match (on, self.recording) {
            (true, None) => self.recording = Some(self.t),
            (false, Some(from)) => {
                self.recordings.push([from, self.t]);
                self.recording = None;
            }
            _ => return false,
        }
        true
    }

    /// Every window, an open one closed at `end`.
    pub fn windows(&self, end: f64) -> Vec<[f64; 2]> {
        self.recordings.iter().copied().chain(self.recording.map(|from| [from, end])).collect()
    }
}

pub type Shared = Arc<Mutex<Seen>>;

/// The subscriptions that keep `seen` current (dropped: unsubscribed).
pub fn subscribe(
    z: &zenoh::Session,
    session: &str,
    arms: [(String, Arc<ArmView>); 2],
    clock: teleop_zenoh::RunClock,
    seen: &Shared,
) -> anyhow::Result<Vec<Inbox>> {
    let mut subs = Vec::new();
    for (i, (arm, view)) in arms.into_iter().enumerate() {
        let role = if i == 0 { protocol::Role::Master } else { protocol::Role::Slave };
        let (s, v) = (seen.clone(), view.clone());
        subs.push(Inbox::declare(z, keys::measurement(session, &arm), clock, move |m: JointMeasurement, _| {
            if let Ok(mut g) = s.lock() {
                g.measurement(i, &v, &m);
            }
        })?);
        let (s, v) = (seen.clone(), view.clone());
        subs.push(Inbox::declare(z, keys::setpoint(session, &arm), clock, move |sp: JointSetpoint, _| {
            if let Ok(mut g) = s.lock() {
                g.setpoint(i, &v, &sp);
            }
        })?);
        let (s, v) = (seen.clone(), view.clone());
        subs.push(Inbox::declare(z, keys::telemetry(session, role), clock, move |t: StationTelemetry, _| {
            if let Ok(mut g) = s.lock() {
                g.telemetry(i, &v, &t);
            }
        })?);
        let (s, v) = (seen.clone(), view.clone());
        subs.push(Inbox::declare(z, keys::truth(session, &arm), clock, move |a: ArmTruth, _| {
            if let Ok(mut g) = s.lock() {
                g.truth(i, &v, &a);
            }
        })?);
        let s = seen.clone();
        subs.push(Inbox::declare(z, keys::status(session, role), clock, move |st: StationStatus, _| {
            if let Ok(mut g) = s.lock() {
                g.status(i, &st);
            }
        })?);
    }
    Ok(subs)
}

/// The page's state message.
pub fn snapshot(s: &Seen, operator: bool, stiffness: f64, object: Option<([f64; 3], [f64; 3])>) -> Value {
    let mode = |i: usize| s.status[i].as_ref().map(|v| v["mode"].clone()).unwrap_or(Value::Null);
    let holding = |i: usize| s.status[i].as_ref().map(|v| v["holding"].clone()).unwrap_or(Value::Null);
    // what each station's status says it runs, not what was asked
    let passivity = |i: usize| s.status[i].as_ref().map(|v| v["passivity"].clone()).unwrap_or(Value::Null);
    json!({
        "op": "state", "t": s.t,
        "m_real": s.real[0], "m_sim": s.sim[0], "s_sim": s.sim[1], "s_real": s.real[1],
        "target": s.target, "clamped": s.clamped, "clutched": s.clutched,
        "f_hand": s.world_force[0], "f_master_estimate": s.estimate[0], "f_contact": s.world_force[1],
        "modes": {"master": mode(0), "slave": mode(1)},
        "holding": {"master": holding(0), "slave": holding(1)},
        "passivity": {"master": passivity(0), "slave": passivity(1)},
        "pose_age_ms": {"master": s.pose_age_ms[0], "slave": s.pose_age_ms[1]},
        "channel": {"latency_ms": s.channel[0], "jitter_ms": s.channel[1], "loss": s.channel[2]},
        "lost_injected": s.status[0].as_ref().map(|v| v["lost_injected"].clone()),
        "stiffness_n_per_m": stiffness, "operator": operator,
        "object": object.map(|(p, n)| json!({"point": p, "normal": n})),
        "reach_m": super::input::REACH_M,
        "recording": {"since": s.recording, "windows": s.recordings},
    })
}
