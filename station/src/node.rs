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

use crate::delay::DelayLayer;
use crate::mode::{Event, Mode};
use crate::record::{record, Measured};
use crate::station::Station;
use itasc::pose::Twist;
use protocol::JointMeasurement;

/// A measurement at most this many periods old (its time against the station's clock) is fresh:
/// one the station can resync its simulated robot to after an overload.
pub const RESYNC_FRESH_PERIODS: f64 = 3.0;

/// One station's node: the step and its configuration, and one field per concern around it,
/// each its own type with its own tests.
pub struct StationNode {
    /// The step (controller, simulated robot, observer, loop b).
    pub station: Station,
    cfg: NodeSettings,
    /// The arm: its newest measurement and what was last sent to it.
    arm: arm::Arm,
    /// The peer: the injected channel, the round trip, the link's presence.
    peer: peer::Peer,
    /// The delay layer: the measured delay, the local models, the playout.
    delay: DelayLayer,
    /// The supervision's mode and the host's state.
    supervisor: supervisor::Supervisor,
    /// The passivity layer on loop a's coupling and the station port.
    passivity: passivity::Passivity,
    /// Registration, scaling and the master's offset between the two stations' frames.
    frames: peer::Frames,
    /// When poses and statuses were last sent, and their sequence numbers.
    cadence: cadence::Cadence,
    /// The trace's columns and row.
    trace: telemetry::Trace,
    report: StationReport,
}

impl StationNode {
    pub fn new(mut station: Station, cfg: NodeSettings) -> Self {
        station.hold_damping_n_s_per_m = cfg.supervision.hold_damping_n_s_per_m;
        let delay = cfg.teleop.delay;
        if delay.may_switch_in() && delay.loop_b_observer {
            // loop b may switch to the observer's blend under delay: keep the blend warm
            station.blend_read = true;
        }
        let fixture = || crate::delay::station_fixture(&station);
        let delay = DelayLayer::new(station.role, delay, cfg.coupling, cfg.teleop.passivity, fixture, cfg.rate_hz);
        Self {
            arm: arm::Arm::new(&cfg.kq),
            peer: peer::Peer::new(&cfg),
            delay,
            supervisor: supervisor::Supervisor::new(station.role, &cfg.supervision),
            passivity: passivity::Passivity::new(&cfg),
            frames: peer::Frames::new(&cfg),
            cadence: cadence::Cadence::default(),
            trace: telemetry::Trace::default(),
            report: StationReport::default(),
            station,
            cfg,
        }
    }

    /// The period, s.
    fn dt(&self) -> f64 {
        1.0 / self.cfg.rate_hz
    }

    /// The trace columns (known after the first row): `t`, then this station's prefixed columns.
    pub fn columns(&self) -> &[String] {
        &self.trace.columns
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
            self.arm.spare(sp);
        }
        if let Some(r) = tick.row.take() {
            self.trace.spare(r);
        }
        tick.pose = None;
        tick.status = None;
        tick.telemetry = None;
        tick.peer_stamp = None;
        if let Some(c) = inp.clutch {
            self.event(Event::Clutch { pressed: c.clutched });
        }
        if let Some(c) = inp.channel {
            self.peer.channel.set(c.latency_ms, c.jitter_ms, c.loss);
        }
        if let Some(p) = inp.passivity {
            // a choice the configuration would refuse is refused live too (counted; the status
            // keeps saying the mode that runs)
            if self.cfg.teleop.allows(p.scheme).is_ok() {
                self.passivity.tdpa.set_scheme(p.scheme);
                self.delay.set_passivity(p.scheme);
            } else {
                self.report.passivity_refused += 1;
            }
            self.supervisor.changed = true; // a status says so at once
        }
        self.host(inp.overloaded);
        for (msg, at) in inp.peer_poses {
            self.report.poses_received += 1;
            // registration and motion scaling: the peer's pose in this station's frame
            self.peer.channel.send(*at, self.frames.mapping.to_own(self.station.role, msg));
        }
        self.arrived(now);
        let fresh = inp.measurement.filter(|(m, at)| self.arm.fresh(m, now - at, self.cfg.supervision.arm_timeout_s));
        let new = fresh.filter(|(m, _)| self.arm.is_new(m));
        if let Some((m, _)) = new {
            self.step(now, m, tick);
        } else if fresh.is_none() && self.cadence.hold_due(now, self.dt()) {
            self.report.held_cycles += 1;
            self.cadence.pose_seq += 1;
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
        let changed = std::mem::take(&mut self.supervisor.changed);
        if self.cadence.status_due(now) || changed {
            self.report.statuses_sent += 1;
            tick.status = Some(self.status(now, fresh.is_some(), inp.poses_rejected, changed));
        }
    }

    /// Feed the state machine one event; a change is sent with the next status.
    fn event(&mut self, e: Event) -> crate::mode::Actions {
        let (changed, actions) = self.supervisor.event(e);
        self.report.mode_changes += u64::from(changed);
        self.report.peer_losses += u64::from(actions.lost);
        actions
    }

    /// The supervision's mode.
    pub fn mode(&self) -> Mode {
        self.supervisor.mode
    }

    fn step(&mut self, now: f64, m: &JointMeasurement, tick: &mut Tick) {
        self.arm.take(m);
        if (self.arm.last_meas.is_none() && self.cfg.start_from_arm) || self.supervisor.resync {
            // start where the arm is: a station (re)started while its arm was moved away from
            // its configured start must not yank it back; the same after an overload, until a
            // fresh measurement has been taken (the first after a freeze may be an old one from
            // the transport's backlog: resynced to it alone, a master's joint controller pulled
            // the operator back to where the arm had been, 26 N after a 3 s freeze), and all
            // through the overload: a simulated robot stepped at a starved host's irregular
            // times oscillated (a slave's shoulder lift 1.05-1.59 rad at 16 pairs on 2 cores)
            self.station.robot.q.copy_from(&self.arm.qr);
            let fresh = now - m.t <= RESYNC_FRESH_PERIODS * self.dt();
            self.supervisor.resync &= !(fresh && !self.supervisor.overloaded);
        }
        let (dt_meas, dt, phi) = self.arm.periods(m, self.dt());
        let arm = &self.arm;
        self.station.observe(&arm.qr, &arm.qr_dot, &arm.tau, dt_meas, phi);
        self.arm.last_meas = Some((m.seq, m.t));
        // under delay loop b reads the observer's blend, as configured otherwise
        if let Some(b) = self.station.loop_b.as_mut() {
            b.read_observer(&mut self.station.controller, self.delay.loop_b_on_observer());
        }
        let target = self.peer_target(now);
        // the stamp as its sender wrote it (the shared epoch where the hosts share a clock):
        // pose age is plumbing, measured from the stamps, not from this station's estimate
        tick.peer_stamp = target.as_ref().map(|t| t.msg.t_send + self.peer.to_sender());
        let x = self.station.registration.inverse().compose(&self.station.o2()).p;
        let target_p = target.as_ref().map(|t| nalgebra::Vector3::from(t.msg.p));
        self.delay.tracked(&x, target_p.as_ref());
        let target = self.passivity.tdpa.filter(target, x, dt);
        self.station.step(dt, &self.arm.qr, &self.arm.qr_dot, target.as_ref());
        let pull = self.station.last().pull;
        // what the alignment has left, only while it runs (not on every step)
        let misalign = matches!(self.supervisor.mode, Mode::Aligning { .. }).then(|| self.frames.offset.misalign());
        self.event(Event::Pulled { t: now, pull, misalign });
        let f_ctrl = self.station_port(dt);
        self.environment(&f_ctrl, target_p.as_ref(), dt);
        let sp = self.arm.setpoint(now, m.t, self.station.last().setpoint.as_slice());
        if self.supervisor.overloaded {
            // a loop that cannot keep time commands nothing: the arm's watchdog holds it damped
            // (a slave) or yields it to the operator (a master) until the host keeps up again
            self.report.setpoints_withheld += 1;
            self.arm.spare(sp);
        } else {
            tick.setpoint = Some(sp);
        }
        let step = self.station.last();
        self.cadence.pose_seq += 1;
        tick.pose = Some(self.outgoing(now + dt, &step.o2_next, &step.twist));
        let naming = self.trace.columns.is_empty();
        let prefix = self.prefix();
        let period = self.dt();
        let row = self.trace.begin(naming);
        row.put("", "t", now);
        let arm = &self.arm;
        let measured = Measured { t: m.t, qr: &arm.qr, qr_dot: &arm.qr_dot, tau: &arm.tau, force: f_ctrl };
        let step = self.station.last();
        record(row, prefix, &self.station, step, &measured, self.supervisor.mode);
        crate::record::record_passivity(row, prefix, &self.passivity.tdpa, &self.passivity.port);
        self.delay.record(row, prefix);
        crate::record::record_round_trip(row, prefix, &self.peer.clock);
        crate::record::record_clutch(row, prefix, self.supervisor.mode.own_clutch(), &self.frames.offset);
        // the watchdog's input: how long since the peer's newest pose arrived
        row.put(prefix, "peer_age", self.peer.link.age(now).min(1e3));
        // the age of the peer pose loop a followed this step, from its publication (-1: none)
        row.put(prefix, "pose_age_ms", tick.peer_stamp.map_or(-1.0, |s| 1e3 * (now - s + period)));
        crate::record::record_force_limit(row, prefix, &step.out);
        tick.row = Some(self.trace.end(naming));
        tick.telemetry = Some(self.telemetry(m, now, tick.peer_stamp));
    }

    /// Whether the clutch is pressed at this station.
    pub fn clutched(&self) -> bool {
        self.supervisor.mode.own_clutch()
    }

    /// The run so far, as the node saw it (the driver adds its own counters).
    pub fn report(&self) -> StationReport {
        StationReport {
            cycles: self.station.cycles,
            clip_cycles: self.station.clip_cycles,
            channel: self.peer.channel.stats,
            ..self.report.clone()
        }
    }
}

mod arm;
mod cadence;
mod environment;
mod host;
mod io;
mod passivity;
mod peer;
mod supervisor;
mod telemetry;
pub use io::{Inputs, NodeSettings, StationReport, Tick};

#[cfg(test)]
mod tests;
