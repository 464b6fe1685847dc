//! The node's side of loop a's link: the peer (the injected channel, the round trip, the link's
//! presence), the frames between the two stations, the peer's pose as loop a's target this
//! cycle (the mode's event, the master's offset and its washout, the delay layer), and this
//! station's own pose message.

use super::{NodeSettings, StationNode};
use crate::channel::Channel;
use crate::mapping::{Mapping, MasterOffset};
use crate::mode::Event;
use crate::round_trip::RoundTrip;
use crate::station::base_to_msg;
use crate::supervise::{PeerLink, PeerTarget};
use itasc::pose::{Pose, Twist};
use protocol::PoseMsg;

/// The peer as this station hears it.
#[derive(Debug, Clone)]
pub(super) struct Peer {
    /// Presence, carry-to-now, the playout's lag.
    pub link: PeerLink,
    /// The injected latency/jitter/loss on the incoming poses (newest wins).
    pub channel: Channel<PoseMsg>,
    /// The round trip: the peer clock's offset, and what this station echoes.
    pub clock: RoundTrip,
}

impl Peer {
    pub fn new(cfg: &NodeSettings) -> Self {
        Self {
            link: PeerLink::new(cfg.supervision),
            channel: Channel::new(cfg.channel),
            clock: RoundTrip::new(1.0 / cfg.rate_hz),
        }
    }

    /// What takes a peer stamp on this clock back to the sender's clock as it wrote it.
    pub fn to_sender(&self) -> f64 {
        self.clock.offset_s.unwrap_or(0.0) - 1e-3 * self.channel.config().peer_clock_ms
    }
}

/// Registration and scaling between the two stations' frames, and the master's offset (the
/// clutch's, or a rejoin's).
#[derive(Debug, Clone)]
pub(super) struct Frames {
    pub mapping: Mapping,
    pub offset: MasterOffset,
}

impl Frames {
    pub fn new(cfg: &NodeSettings) -> Self {
        Self { mapping: Mapping::of(&cfg.teleop), offset: MasterOffset::default() }
    }
}

impl StationNode {
    /// Loop a's target this cycle, as the mode says after the link's event: none while
    /// clutched (the master moves freely, the slave holds) or alone. The master's first target
    /// after a release sets the offset anew (the slave held still meanwhile, so its pose is
    /// exact), so neither arm jumps; `Engaging` bounds the speed as after any absence.
    pub(super) fn peer_target(&mut self, now: f64) -> Option<PeerTarget> {
        let present = self.peer.link.present(now);
        let peer_clutched = self.peer.link.peer_clutched();
        let actions = self.event(Event::Link { t: now, present, peer_clutched });
        let mode = self.supervisor.mode;
        if !mode.follows() {
            self.delay.not_following();
            return None;
        }
        let carried = self.peer.link.carried(now)?;
        let lag = (self.peer.link.playout_lag(), self.cfg.supervision.extrapolate_s);
        let (station, frames, cfg, dt) = (&self.station, &mut self.frames, &self.cfg, 1.0 / self.cfg.rate_hz);
        let role = station.role;
        // the peer's pose in this station's frame: the master's offset taken, washed, aligned
        let frame = |mut msg: PoseMsg| {
            if let Some(why) = actions.take_offset {
                let own = base_to_msg(role, 0, now, &station.o2(), &Twist::zero(), &station.registration);
                frames.offset.take(why, &own, &msg);
                if why == crate::mode::Reindex::Align && cfg.peer_holds_orientation {
                    // a fixture holds the slave's orientation: turning the offset back to the
                    // registration's pulled the master round against the hand (2.87 J at 0 ms,
                    // registration 90° about z)
                    frames.offset.keep_orientation();
                }
            }
            let tw = station.last().twist;
            let contact = crate::mapping::Contact { planes: &msg.model, slave_p: nalgebra::Vector3::from(msg.p) };
            frames.offset.wash(cfg.supervision.reindex_washout, tw.v.norm(), tw.w.norm(), dt, &contact);
            frames.offset.align(cfg.supervision.align_max_turn, dt);
            frames.offset.now.remove(&mut msg);
            msg
        };
        let own = || {
            let last = station.last();
            base_to_msg(role, 0, now, &station.o2(), &last.twist, &station.registration)
        };
        let msg = self.delay.target(now, carried, lag, frame, own, dt);
        let speed_cap = mode.speed_cap(now, &self.supervisor.cfg);
        let turn_cap = mode.turn_cap(now, &self.supervisor.cfg);
        Some(PeerTarget { msg, speed_cap, turn_cap })
    }

    /// The newest peer pose off the injected channel, if any: its stamp put on this clock by
    /// the round trip (`crate::round_trip`), then the delay's measurement, the link and the
    /// playout; before the first echo (the peer's clock unknown) and past
    /// `supervision.pose_max_age_s` it is counted and not followed.
    pub(super) fn arrived(&mut self, now: f64) {
        let Some((mut m, at)) = self.peer.channel.recv_at(now) else { return };
        // the injected channel's clock offset (the peer's clock ahead of this one's): the
        // peer's stamp moves; so does the echo of this station's stamp, which the peer saw
        // moved the other way and sent back as it saw it (on two hosts it is sent back as is)
        let shift = 1e-3 * self.peer.channel.config().peer_clock_ms;
        m.t_send += shift;
        if let Some(e) = m.echo.as_mut() {
            e.t += shift;
        }
        self.peer.clock.received(&m, at);
        if self.peer.clock.synced() {
            // the peer's stamp on this clock; it runs a period ahead of the send (the time
            // the pose is valid for)
            m.t_send = self.peer.clock.to_own(m.t_send);
            let age = now - m.t_send + self.dt();
            if age > self.cfg.supervision.pose_max_age_s {
                // seconds late (a queue somewhere): absent, the station holds
                self.report.poses_too_old += 1;
            } else {
                self.peer.link.observe(m, now);
                self.delay.arrived(m, age, self.dt());
            }
        } else {
            // its clock is not known yet (no echo back): the peer is not there for loop a
            self.report.poses_before_sync += 1;
        }
    }

    /// This station's pose message (its own frame, the master's with the clutch offset).
    pub(super) fn outgoing(&self, t: f64, o2: &Pose, twist: &Twist) -> PoseMsg {
        let mut pose = base_to_msg(self.station.role, self.cadence.pose_seq, t, o2, twist, &self.station.registration);
        pose.energy = self.passivity.tdpa.sent;
        pose.clutched = self.supervisor.mode.own_clutch();
        // the peer must not follow: this station holds (overloaded), or is a master that has not
        // engaged yet (the offset it takes at the engagement is not in its poses before it: a
        // slave that followed them would turn toward the unaligned orientation for a round trip)
        pose.holding = match self.supervisor.mode {
            crate::mode::Mode::Overloaded => true,
            crate::mode::Mode::Alone { .. } => self.station.role == protocol::Role::Master,
            _ => false,
        };
        self.delay.stamp(&mut pose);
        pose.echo = self.peer.clock.echo(t);
        self.frames.offset.now.apply(&mut pose);
        pose
    }
}
