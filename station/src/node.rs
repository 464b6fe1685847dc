//! The station node: everything a station does per cycle, once, for every driver (virtual time,
//! the Zenoh process, and any later one). Sans-IO: the driver hands it the time, the newest
//! joint measurement and the peer poses that arrived; it returns the setpoint, its own pose, a
//! status when one is due and the trace row. The driver only moves bytes and keeps the clock.
//!
//! Per tick:
//! - peer poses go through the injected [`Channel`] (latency, jitter, loss; newest wins) into
//!   the [`PeerLink`] (presence, carry-to-now, engagement cap);
//! - a *fresh* measurement (arrived within `arm_timeout_s`, the arm's joint count, a new
//!   sequence number: every one, even two that arrive bunched, as the event-driven loop hands
//!   them over; an earlier rule of at most one per 0.9 period dropped a third of the 1 kHz
//!   measurements on a jittery host) runs one [`Station::step`]; the first one
//!   places the simulated robot at the arm's joints (`start_from_arm`); `dt` is the time between
//!   the measurements' own stamps, clamped to [0.25, 2] periods so a stall is no jump;
//! - the step's setpoint and pose are stamped here, and only here: pose `t_send` = now + dt,
//!   the time the simulated robot's new pose is valid for;
//! - while the arm is silent the station does not step and republishes its simulated tool's
//!   pose (zero twist) once per period;
//! - the supervision is one state machine ([`crate::mode`]): the clutch command, the link's
//!   presence before each step and loop a's pull after it are its events, and the node does
//!   what the mode says (follow, capped or not; hold; take the clutch offset);
//! - a status message once a second and on every change of the mode.

use crate::channel::Channel;
use crate::mapping::{Mapping, MasterOffset};
use crate::mediation::{Environment, Mediator};
use crate::mode::{self, Event, Mode, ModeConfig};
use crate::passivity::{StationPort, Tdpa};
use crate::record::{record, Measured};
use crate::station::Station;
use crate::supervise::PeerLink;
use crate::trace::RowBuilder;
use itasc::pose::Twist;
use nalgebra::DVector;
use protocol::{JointMeasurement, JointSetpoint, PoseMsg};

/// A measurement at most this many periods old (its time against the station's clock) is fresh:
/// one the station can resync its simulated robot to after an overload.
pub const RESYNC_FRESH_PERIODS: f64 = 3.0;

pub struct StationNode {
    pub station: Station,
    cfg: NodeSettings,
    dt: f64,
    kq: DVector<f64>,
    link: PeerLink,
    /// The peer's poses for loop a at a steady lag, while the delay's local model is on.
    playout: crate::playout::Playout,
    /// The supervision's mode, its constants, and whether it changed since the last status.
    mode: Mode,
    mode_cfg: ModeConfig,
    mode_changed: bool,
    /// The driver's newest word on the host (an `Event::Host` on each change).
    overloaded: bool,
    /// The simulated robot starts again from the arm at the next fresh measurement (after an
    /// overload).
    resync: bool,
    channel: Channel<PoseMsg>,
    /// The round trip to the peer: its clock's offset, what this station echoes.
    clock: crate::round_trip::RoundTrip,
    tdpa: Tdpa,
    port: StationPort,
    /// The master's local model of the slave under delay; the slave's environment model and
    /// tracking error, sent with its poses (`crate::mediation`).
    mediator: Mediator,
    environment: Option<Environment>,
    track_err: nalgebra::Vector3<f64>,
    model: [protocol::Constraint; 3],
    /// Registration and scaling between the two stations' frames.
    mapping: Mapping,
    /// The master's offset between the two stations' frames (the clutch's, or a rejoin's).
    offset: MasterOffset,
    /// Loop b's configured feed-forward (the station-port controller scales it).
    ff_b: Option<(usize, f64)>,
    /// Loop b acts on the observer's wrench, and so does the station port's physical work: as
    /// configured, or switched there while the delay's local model is on (`b_switched`).
    b_on_observer: bool,
    b_configured: Option<(usize, itasc::WrenchEstimate)>,
    b_switched: bool,
    pose_seq: u64,
    setpoint_seq: u64,
    status_seq: u64,
    last_meas: Option<(u64, f64)>,
    /// When the last setpoint was sent (this node's clock: the arm took it then).
    last_setpoint_t: f64,
    last_hold_t: f64,
    last_status_t: f64,
    columns: Vec<String>,
    report: StationReport,
    /// The measurement as vectors, the row being built, and the setpoint and row buffers a
    /// driver handed back (a tick reuses them: no allocation once warm).
    qr: DVector<f64>,
    qr_dot: DVector<f64>,
    tau: DVector<f64>,
    row: RowBuilder,
    spare_setpoint: Option<JointSetpoint>,
    spare_row: Option<Vec<f64>>,
}

impl StationNode {
    pub fn new(mut station: Station, cfg: NodeSettings) -> Self {
        let dof = cfg.kq.len();
        station.hold_damping_n_s_per_m = cfg.supervision.hold_damping_n_s_per_m;
        let b_configured = station.controller.loops.iter().position(|l| l.name == "b").and_then(|i| {
            match station.controller.loops[i].gain {
                itasc::Gain::Admittance { wrench, .. } => Some((i, wrench)),
                _ => None,
            }
        });
        let delay = cfg.teleop.delay;
        if (delay.mode != crate::mediation::Transparency::Direct || delay.guard) && delay.loop_b_observer {
            // loop b may switch to the observer's blend under delay: keep the blend warm
            station.blend_read = true;
        }
        Self {
            dt: 1.0 / cfg.rate_hz,
            kq: DVector::from_column_slice(&cfg.kq),
            link: PeerLink::new(cfg.supervision),
            playout: crate::playout::Playout::new(2.0, cfg.rate_hz),
            mode: Mode::START,
            mode_cfg: ModeConfig {
                role: station.role,
                ramp_s: cfg.supervision.ramp_s,
                ramp_max_speed: cfg.supervision.ramp_max_speed,
                ramp_max_turn: cfg.supervision.ramp_max_turn,
                align_tolerance: cfg.supervision.align_tolerance_rad,
                reindex_on_rejoin: cfg.supervision.rejoin_reindex,
            },
            mode_changed: false,
            overloaded: false,
            resync: false,
            channel: Channel::new(cfg.channel),
            clock: crate::round_trip::RoundTrip::new(1.0 / cfg.rate_hz),
            tdpa: Tdpa::new(cfg.teleop, cfg.coupling),
            mediator: {
                let mut m = Mediator::new(cfg.teleop.delay, cfg.coupling);
                m.set_passivity(cfg.teleop.passivity);
                m
            },
            environment: (station.role == protocol::Role::Slave)
                .then(|| Environment::new(cfg.teleop.delay, crate::mediation::station_fixture(&station))),
            track_err: nalgebra::Vector3::zeros(),
            model: Default::default(),
            port: StationPort::new(cfg.teleop.reservoir_j),
            mapping: Mapping::of(&cfg.teleop),
            offset: MasterOffset::default(),
            ff_b: station
                .controller
                .loops
                .iter()
                .position(|l| l.name == "b")
                .map(|i| (i, station.controller.loops[i].feed_forward)),
            b_configured,
            b_switched: false,
            b_on_observer: station
                .controller
                .loops
                .iter()
                .any(|l| matches!(l.gain, itasc::Gain::Admittance { wrench: itasc::WrenchEstimate::Observer, .. })),
            station,
            cfg,
            pose_seq: 0,
            setpoint_seq: 0,
            status_seq: 0,
            last_meas: None,
            last_setpoint_t: 0.0,
            last_hold_t: f64::NEG_INFINITY,
            last_status_t: f64::NEG_INFINITY,
            columns: Vec::new(),
            report: StationReport::default(),
            qr: DVector::zeros(dof),
            qr_dot: DVector::zeros(dof),
            tau: DVector::zeros(dof),
            row: RowBuilder::new(true),
            spare_setpoint: None,
            spare_row: None,
        }
    }

    /// The trace columns (known after the first row): `t`, then this station's prefixed columns.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    fn prefix(&self) -> &'static str {
        match self.station.role {
            protocol::Role::Master => "m",
            protocol::Role::Slave => "s",
        }
    }

    /// One tick at time `now` (the run's clock).
    pub fn tick(&mut self, now: f64, inp: Inputs) -> Tick {
        let mut tick = Tick::default();
        self.tick_into(now, inp, &mut tick);
        tick
    }

    /// [`StationNode::tick`] into `tick`, whose setpoint and row buffers are taken back and
    /// reused: a driver that keeps one `Tick` allocates nothing per tick once warm.
    pub fn tick_into(&mut self, now: f64, inp: Inputs, tick: &mut Tick) {
        if let Some(sp) = tick.setpoint.take() {
            self.spare_setpoint = Some(sp);
        }
        if let Some(r) = tick.row.take() {
            self.spare_row = Some(r);
        }
        tick.pose = None;
        tick.status = None;
        tick.telemetry = None;
        tick.peer_stamp = None;
        if let Some(c) = inp.clutch {
            self.event(Event::Clutch { pressed: c.clutched });
        }
        if let Some(c) = inp.channel {
            self.channel.set(c.latency_ms, c.jitter_ms, c.loss);
        }
        if let Some(p) = inp.passivity {
            // a choice the configuration would refuse is refused live too (counted; the status
            // keeps saying the mode that runs)
            if self.cfg.teleop.allows(p.mode).is_ok() {
                self.tdpa.set_mode(p.mode);
                self.mediator.set_passivity(p.mode);
            } else {
                self.report.passivity_refused += 1;
            }
            self.mode_changed = true; // a status says so at once
        }
        self.host(inp.overloaded);
        for (msg, at) in inp.peer_poses {
            self.report.poses_received += 1;
            // registration and motion scaling: the peer's pose in this station's frame
            self.channel.send(*at, self.mapping.to_own(self.station.role, msg));
        }
        self.arrived(now);
        let dof = self.kq.len();
        let fresh = inp.measurement.filter(|(m, at)| {
            now - at <= self.cfg.supervision.arm_timeout_s && m.qr.len() == dof && m.tau.len() == dof
        });
        let new = fresh.filter(|(m, _)| self.last_meas.is_none_or(|(s, _)| m.seq != s));
        if let Some((m, _)) = new {
            self.step(now, m, tick);
        } else if fresh.is_none() && now - self.last_hold_t >= 0.9 * self.dt {
            self.last_hold_t = now;
            self.report.held_cycles += 1;
            self.pose_seq += 1;
            let o2 = self.station.o2();
            let mut pose = self.outgoing(now, &o2, &Twist::zero());
            // no fresh measurement: this station cannot move its arm, so its peer must not pull
            // toward it (a slave's arm frozen for 1 s: 4.6 N at the master, against 1.45 N)
            pose.holding = true;
            tick.pose = Some(pose);
        }
        if tick.pose.is_some() {
            self.report.poses_sent += 1;
        }
        let due = now - self.last_status_t >= 1.0;
        if due || self.mode_changed {
            if due {
                self.last_status_t = now;
            }
            let changed = std::mem::take(&mut self.mode_changed);
            self.report.statuses_sent += 1;
            tick.status = Some(self.status(now, fresh.is_some(), inp.poses_rejected, changed));
        }
    }

    /// Feed the state machine one event; a change is sent with the next status.
    fn event(&mut self, e: Event) -> mode::Actions {
        let (m, actions) = mode::next(self.mode, e, &self.mode_cfg);
        if m != self.mode {
            self.mode_changed = true;
            self.report.mode_changes += 1;
            self.mode = m;
        }
        self.report.peer_losses += u64::from(actions.lost);
        actions
    }

    /// The supervision's mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    fn step(&mut self, now: f64, m: &JointMeasurement, tick: &mut Tick) {
        self.qr.copy_from_slice(&m.qr);
        self.qr_dot.copy_from_slice(&m.qr_dot);
        self.tau.copy_from_slice(&m.tau);
        if (self.last_meas.is_none() && self.cfg.start_from_arm) || self.resync {
            // start where the arm is: a station (re)started while its arm was moved away from
            // its configured start must not yank it back; the same after an overload, until a
            // fresh measurement has been taken (the first after a freeze may be an old one from
            // the transport's backlog: resynced to it alone, a master's joint controller pulled
            // the operator back to where the arm had been, 26 N after a 3 s freeze), and all
            // through the overload: a simulated robot stepped at a starved host's irregular
            // times oscillated (a slave's shoulder lift 1.05-1.59 rad at 16 pairs on 2 cores)
            self.station.robot.q.copy_from(&self.qr);
            let fresh = now - m.t <= RESYNC_FRESH_PERIODS * self.dt;
            self.resync &= !(fresh && !self.overloaded);
        }
        let dt_meas = self.last_meas.map_or(0.0, |(_, tm)| m.t - tm);
        let dt = if self.last_meas.is_some() { dt_meas.clamp(0.25 * self.dt, 2.0 * self.dt) } else { self.dt };
        // where in the period since the last sample the setpoint sent for it reached the arm
        let phi = self.last_meas.map_or(0.0, |(_, tm)| (self.last_setpoint_t - tm) / dt_meas.max(1e-9));
        self.station.observe(&self.qr, &self.qr_dot, &self.tau, dt_meas, phi);
        self.last_meas = Some((m.seq, m.t));
        self.switch_loop_b();
        let target = self.peer_target(now);
        // the stamp as its sender wrote it (the shared epoch where the hosts share a clock):
        // pose age is plumbing, measured from the stamps, not from this station's estimate
        let to_sender = self.clock.offset_s.unwrap_or(0.0) - 1e-3 * self.channel.config().peer_clock_ms;
        tick.peer_stamp = target.as_ref().map(|t| t.msg.t_send + to_sender);
        let x = self.station.registration.inverse().compose(&self.station.o2()).p;
        let target_p = target.as_ref().map(|t| nalgebra::Vector3::from(t.msg.p));
        self.track_err = target_p.map_or(nalgebra::Vector3::zeros(), |p| x - p);
        let target = self.tdpa.filter(target, x, dt);
        self.station.step(dt, &self.qr, &self.qr_dot, target.as_ref());
        let pull = self.station.last().pull;
        // what the alignment has left, only while it runs (not on every step)
        let misalign = matches!(self.mode, Mode::Aligning { .. }).then(|| self.offset.misalign());
        self.event(Event::Pulled { t: now, pull, misalign });
        let f_ctrl = self.station_port(dt);
        self.update_environment(&f_ctrl, target_p.as_ref(), dt);
        let step = self.station.last();
        self.setpoint_seq += 1;
        let mut sp = self.spare_setpoint.take().unwrap_or_else(|| JointSetpoint {
            seq: 0,
            t_send: 0.0,
            t_meas: 0.0,
            q: Vec::with_capacity(step.setpoint.len()),
        });
        sp.seq = self.setpoint_seq;
        sp.t_send = now;
        self.last_setpoint_t = now;
        sp.t_meas = m.t;
        sp.q.clear();
        sp.q.extend_from_slice(step.setpoint.as_slice());
        if self.overloaded {
            // a loop that cannot keep time commands nothing: the arm's watchdog holds it damped
            // (a slave) or yields it to the operator (a master) until the host keeps up again
            self.report.setpoints_withheld += 1;
            self.spare_setpoint = Some(sp);
        } else {
            tick.setpoint = Some(sp);
        }
        self.pose_seq += 1;
        tick.pose = Some(self.outgoing(now + dt, &step.o2_next, &step.twist));
        let naming = self.columns.is_empty();
        let prefix = self.prefix();
        let row = &mut self.row;
        row.reset(naming, self.spare_row.take());
        row.put("", "t", now);
        let measured = Measured { t: m.t, qr: &self.qr, qr_dot: &self.qr_dot, tau: &self.tau, force: f_ctrl };
        let step = self.station.last();
        record(row, prefix, &self.station, step, &measured, self.mode);
        crate::record::record_passivity(row, prefix, &self.tdpa, &self.port);
        crate::record::record_mediation(row, prefix, &self.mediator, self.environment.as_ref());
        crate::record::record_round_trip(row, prefix, &self.clock);
        crate::record::record_clutch(row, prefix, self.mode.own_clutch(), &self.offset);
        // the watchdog's input: how long since the peer's newest pose arrived
        row.put(prefix, "peer_age", self.link.age(now).min(1e3));
        // the age of the peer pose loop a followed this step, from its publication (-1: none)
        row.put(prefix, "pose_age_ms", tick.peer_stamp.map_or(-1.0, |s| 1e3 * (now - s + self.dt)));
        crate::record::record_force_limit(row, prefix, &step.out);
        if naming {
            self.columns = std::mem::take(&mut row.names);
        }
        tick.row = Some(row.take_values());
        tick.telemetry = Some(self.telemetry(m, now, tick.peer_stamp));
    }

    /// Whether the clutch is pressed at this station.
    pub fn clutched(&self) -> bool {
        self.mode.own_clutch()
    }

    /// The run so far, as the node saw it (the driver adds its own counters).
    pub fn report(&self) -> StationReport {
        StationReport {
            cycles: self.station.cycles,
            clip_cycles: self.station.clip_cycles,
            channel: self.channel.stats,
            ..self.report.clone()
        }
    }
}

mod delay;
mod host;
mod io;
mod passivity;
mod peer;
mod telemetry;
pub use io::{Inputs, NodeSettings, StationReport, Tick};

#[cfg(test)]
mod tests;
