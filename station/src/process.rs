//! A station as a process: its configuration file, and the real-time loop that runs the same
//! [`Station`] step as the virtual-time harness, with zenoh in place of the in-memory bus.
//!
//! Per cycle: newest arm measurement and newest peer pose in (the peer pose through the injected
//! [`Channel`]), [`PeerLink`] supervision, one station step, setpoint and own pose out, one trace
//! row. While the arm is silent the station holds (no step); while the peer is silent loop a drops.

use crate::channel::{Channel, ChannelConfig, ChannelStats};
use crate::config::{Loops, Solver, StationArm};
use crate::net::{self, NetError, Outbox};
use crate::record::{record, Measured};
use crate::station::Station;
use crate::supervise::{PeerLink, Supervision};
use crate::trace::{RowBuilder, Trace};
use nalgebra::{DVector, Vector3};
use protocol::{keys, JointMeasurement, JointSetpoint, PoseMsg, Role, StationStatus};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Everything a station process needs, as one TOML file (`teleop plan` writes them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationProcessConfig {
    /// Session name: the key-expression namespace shared with the peer and the arm.
    pub session: String,
    pub rate_hz: f64,
    pub arm: StationArm,
    /// The arm's joint position gains (loop b needs them for `Ko`).
    pub kq: Vec<f64>,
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
    /// Start the simulated robot at the arm's first measured joints instead of `arm.q0`.
    #[serde(default = "yes")]
    pub start_from_arm: bool,
    /// Stop after this many seconds (0: run until stopped).
    #[serde(default)]
    pub duration_s: f64,
    /// Unix time (s) that trace time counts from, shared by all processes of a run.
    #[serde(default)]
    pub t0_unix: f64,
}

/// Read a process's TOML file and check it; every error names the file.
pub fn load_toml<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    check: impl FnOnce(&T) -> Result<(), String>,
) -> Result<T, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| at(e.to_string()))?;
    let cfg: T = toml::from_str(&text).map_err(|e| at(e.to_string()))?;
    check(&cfg).map_err(at)?;
    Ok(cfg)
}

impl StationProcessConfig {
    pub fn load(path: &std::path::Path) -> Result<Self, String> {
        load_toml(path, Self::validate)
    }

    pub fn validate(&self) -> Result<(), String> {
        keys::check_session(&self.session)?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 10_000.0) {
            return Err(format!("rate_hz must be in (0, 10000], got {}", self.rate_hz));
        }
        if self.kq.len() != self.arm.q0.len() || self.kq.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
            return Err(format!(
                "kq must have one positive entry per joint ({}), got {:?}",
                self.arm.q0.len(),
                self.kq
            ));
        }
        self.loops.validate()?;
        self.supervision.validate()?;
        self.channel.validate().map_err(|e| format!("channel.{e}"))?;
        Ok(())
    }
}

fn yes() -> bool {
    true
}

pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// What a station process did.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StationReport {
    pub cycles: u64,
    pub clip_cycles: u64,
    /// Cycles held because the arm was silent, and peer losses seen.
    pub held_cycles: u64,
    pub peer_losses: u64,
    pub poses_sent: u64,
    pub poses_received: u64,
    pub poses_rejected: u64,
    pub channel: ChannelStats,
    pub measurements_rejected: u64,
    /// Wall time of the station step, µs.
    pub step_us_p50: f64,
    pub step_us_p99: f64,
}

/// The `p` quantile (0..=1) of `xs` (sorted in place); 0 for none.
pub fn percentile(xs: &mut [f64], p: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(|a, b| a.total_cmp(b));
    xs[((xs.len() - 1) as f64 * p).round() as usize]
}

/// Run a station until `shutdown` is set or its duration ends. Returns its trace and report.
pub fn run(
    cfg: &StationProcessConfig,
    mut station: Station,
    session: &zenoh::Session,
    shutdown: Arc<AtomicBool>,
) -> Result<(Trace, StationReport), NetError> {
    let role = station.role;
    let arm_name = match cfg.arm.side {
        itasc::pr2::Side::Left => "left",
        itasc::pr2::Side::Right => "right",
    };
    let epoch = Instant::now();
    let t0 = if cfg.t0_unix > 0.0 { cfg.t0_unix } else { unix_now() };
    let clock_offset = unix_now() - t0; // trace time = local time + offset
    let _token = net::alive(session, keys::alive(&cfg.session, &format!("{}-station", role.name())))?;
    let (arm_inbox, arm_slot) =
        net::latest::<JointMeasurement>(session, keys::measurement(&cfg.session, arm_name), epoch)?;
    let channel = Arc::new(Mutex::new(Channel::<PoseMsg>::new(cfg.channel)));
    let ch = channel.clone();
    let peer_inbox =
        net::Inbox::declare::<PoseMsg, _>(session, keys::pose(&cfg.session, role.peer()), epoch, move |m, t| {
            if let Ok(mut c) = ch.lock() {
                c.send(t, m);
            }
        })?;
    let mut setpoint_out = Outbox::<JointSetpoint>::declare(session, keys::setpoint(&cfg.session, arm_name))?;
    let mut pose_out = Outbox::<PoseMsg>::declare(session, keys::pose(&cfg.session, role))?;
    let mut status_out = Outbox::<StationStatus>::declare(session, keys::status(&cfg.session, role))?;

    let dt = 1.0 / cfg.rate_hz;
    let kq = DVector::from_column_slice(&cfg.kq);
    let mut link = PeerLink::new(cfg.supervision).with_clock_offset(clock_offset);
    let mut trace: Option<Trace> = None;
    let mut report = StationReport::default();
    let mut last_status = f64::NEG_INFINITY;
    let mut seq = 0u64;
    let prefix = match role {
        Role::Master => "m",
        Role::Slave => "s",
    };
    // Start once the arm is heard and the peer listens (or after 5 s): poses published to no
    // one while the system comes up are not worth counting as sent.
    let ready = Instant::now();
    while !shutdown.load(Ordering::Relaxed) && ready.elapsed() < Duration::from_secs(5) {
        let arm_heard = arm_slot.lock().map(|g| g.is_some()).unwrap_or(false);
        if arm_heard && pose_out.matched() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    tracing::info!(role = role.name(), session = %cfg.session, rate_hz = cfg.rate_hz, "station running");
    let mut step_us: Vec<f64> = Vec::new();
    // The loop is driven by the arm: one step per new joint measurement (as the paper's
    // controller was driven by the PR2's 100 Hz joint interface), never faster than `rate_hz`,
    // with `dt` the time between the measurements' own stamps.
    let mut last_meas: Option<(u64, f64)> = None;
    let mut last_step_t = f64::NEG_INFINITY;
    let mut last_hold_t = f64::NEG_INFINITY;
    let poll = Duration::from_secs_f64((dt / 4.0).min(0.0005));
    while !shutdown.load(Ordering::Relaxed) {
        let t = epoch.elapsed().as_secs_f64();
        if cfg.duration_s > 0.0 && t + clock_offset >= cfg.duration_s {
            break;
        }
        if let Ok(mut c) = channel.lock() {
            if let Some(m) = c.recv(t) {
                link.observe(m, t);
            }
        }
        let meas = arm_slot.lock().ok().and_then(|g| g.clone());
        let fresh =
            meas.as_ref().filter(|(m, tr)| t - tr <= cfg.supervision.arm_timeout_s && m.qr.len() == cfg.kq.len());
        let new = fresh.filter(|(m, _)| last_meas.is_none_or(|(s, _)| m.seq != s) && t - last_step_t >= 0.9 * dt);
        if let Some((m, _)) = new {
            if last_meas.is_none() && cfg.start_from_arm {
                // start where the arm is: a station (re)started while the arm was moved away from
                // its configured start pose must not yank it back
                station.robot.q = DVector::from_column_slice(&m.qr);
            }
            // a late cycle integrates at most two periods: no jump of the setpoint after a stall
            let dt_step = last_meas.map_or(dt, |(_, tm)| (m.t - tm).clamp(0.25 * dt, 2.0 * dt));
            last_meas = Some((m.seq, m.t));
            last_step_t = t;
            let target = link.target(t);
            let qr = DVector::from_column_slice(&m.qr);
            let qr_dot = DVector::from_column_slice(&m.qr_dot);
            let tau = DVector::from_column_slice(&m.tau);
            let t_step = Instant::now();
            let step = station.step(t, dt_step, &qr, &qr_dot, target.as_ref());
            step_us.push(t_step.elapsed().as_secs_f64() * 1e6);
            seq += 1;
            let t_unix = t + clock_offset;
            if let Err(e) =
                setpoint_out.put(&JointSetpoint { seq, t_send: t_unix, q: step.setpoint.as_slice().to_vec() })
            {
                tracing::warn!("{e}");
            }
            let mut pose = step.pose;
            pose.t_send = t_unix + dt_step; // the simulated robot's pose at the next step
            if let Err(e) = pose_out.put(&pose) {
                tracing::warn!("{e}");
            }
            let mut row = RowBuilder::new(trace.is_none());
            row.put("", "t", t_unix);
            let nan = Vector3::from_element(f64::NAN);
            let measured = Measured { t: m.t, qr: &qr, qr_dot: &qr_dot, tau: &tau, hand: nan, contact: nan };
            record(&mut row, prefix, &station, &step, &measured, &kq);
            let tr = trace.get_or_insert_with(|| Trace::new(std::mem::take(&mut row.names)));
            tr.push(row.values);
        } else if fresh.is_none() && t - last_hold_t >= dt {
            // hold: no step without the arm; keep telling the peer where the simulated tool is
            last_hold_t = t;
            report.held_cycles += 1;
            let pose = station.hold_pose(t + clock_offset);
            let _ = pose_out.put(&pose);
        }
        if t - last_status >= 1.0 {
            last_status = t;
            let c = channel.lock().map(|c| c.stats).unwrap_or_default();
            let st = StationStatus {
                station: role,
                seq,
                t: t + clock_offset,
                peer_engaged: link.present(t),
                engage_ramp: link.ramp_progress(t),
                arm_present: fresh.is_some(),
                cycles: station.cycles,
                clip_cycles: station.clip_cycles,
                received: c.received,
                dropped_stale: c.dropped_stale,
                rejected: peer_inbox.rejected(),
                lost_injected: c.lost_injected,
            };
            let _ = status_out.put(&st);
        }
        std::thread::sleep(poll);
    }
    report.cycles = station.cycles;
    report.clip_cycles = station.clip_cycles;
    report.peer_losses = link.losses;
    report.poses_sent = pose_out.sent;
    report.poses_received = peer_inbox.received();
    report.poses_rejected = peer_inbox.rejected();
    report.channel = channel.lock().map(|c| c.stats).unwrap_or_default();
    report.measurements_rejected = arm_inbox.rejected();
    report.step_us_p50 = percentile(&mut step_us, 0.5);
    report.step_us_p99 = percentile(&mut step_us, 0.99);
    tracing::info!(role = role.name(), cycles = report.cycles, "station stopped");
    Ok((trace.unwrap_or_default(), report))
}
