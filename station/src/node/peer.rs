//! The node's side of loop a's link: the peer's pose as loop a's target this cycle (the mode's
//! event, the playout under delay, the master's offset and its washout, the local model), and
//! this station's own pose message.

use super::StationNode;
use crate::mode::Event;
use crate::station::base_to_msg;
use crate::supervise::PeerTarget;
use itasc::pose::{Pose, Twist};
use protocol::PoseMsg;

impl StationNode {
    /// Loop a's target this cycle, as the mode says after the link's event: none while
    /// clutched (the master moves freely, the slave holds) or alone. The master's first target
    /// after a release sets the offset anew (the slave held still meanwhile, so its pose is
    /// exact), so neither arm jumps; `Engaging` bounds the speed as after any absence.
    pub(super) fn peer_target(&mut self, now: f64) -> Option<PeerTarget> {
        let present = self.link.present(now);
        let peer_clutched = self.link.peer_clutched();
        let actions = self.event(Event::Link { t: now, present, peer_clutched });
        if !self.mode.follows() {
            // a trajectory from before the pair engaged again is in another offset's frame
            self.playout.clear();
            return None;
        }
        let mut msg = self.link.carried(now)?;
        if self.mediator.on && self.cfg.teleop.delay.playout {
            // under delay: the peer's trajectory at a steady lag, not its newest pose
            if let Some(m) = self.playout.at(now - self.link.playout_lag(), self.cfg.supervision.extrapolate_s) {
                msg = m;
            }
        }
        let role = self.station.role;
        if let Some(why) = actions.take_offset {
            let own = base_to_msg(role, 0, now, &self.station.o2(), &Twist::zero(), &self.station.registration);
            self.offset.take(why, &own, &msg);
            if why == crate::mode::Reindex::Align && self.cfg.peer_holds_orientation {
                // a fixture holds the slave's orientation: turning the offset back to the
                // registration's pulled the master round against the hand (2.87 J at 0 ms,
                // registration 90° about z)
                self.offset.keep_orientation();
            }
        }
        let tw = self.station.last().twist;
        let contact = crate::mapping::Contact { planes: &msg.model, slave_p: nalgebra::Vector3::from(msg.p) };
        self.offset.wash(self.cfg.supervision.reindex_washout, tw.v.norm(), tw.w.norm(), self.dt, &contact);
        self.offset.align(self.cfg.supervision.align_max_turn, self.dt);
        self.offset.now.remove(&mut msg);
        if role == protocol::Role::Master {
            let last = self.station.last();
            let own = base_to_msg(role, 0, now, &self.station.o2(), &last.twist, &self.station.registration);
            msg = self.mediator.target(msg, &own, self.dt);
        }
        let speed_cap = self.mode.speed_cap(now, &self.mode_cfg);
        let turn_cap = self.mode.turn_cap(now, &self.mode_cfg);
        Some(PeerTarget { msg, speed_cap, turn_cap })
    }

    /// The newest peer pose off the injected channel, if any: its stamp put on this clock by
    /// the round trip (`crate::round_trip`), then the delay's measurement, the link and the
    /// playout; before the first echo (the peer's clock unknown) and past
    /// `supervision.pose_max_age_s` it is counted and not followed.
    pub(super) fn arrived(&mut self, now: f64) {
        let Some((mut m, at)) = self.channel.recv_at(now) else { return };
        // the injected channel's clock offset (the peer's clock ahead of this one's): the
        // peer's stamp moves; so does the echo of this station's stamp, which the peer saw
        // moved the other way and sent back as it saw it (on two hosts it is sent back as is)
        let shift = 1e-3 * self.channel.config().peer_clock_ms;
        m.t_send += shift;
        if let Some(e) = m.echo.as_mut() {
            e.t += shift;
        }
        self.clock.received(&m, at);
        if self.clock.synced() {
            // the peer's stamp on this clock; it runs a period ahead of the send (the time
            // the pose is valid for)
            m.t_send = self.clock.to_own(m.t_send);
            let age = now - m.t_send + self.dt;
            if age > self.cfg.supervision.pose_max_age_s {
                // seconds late (a queue somewhere): absent, the station holds
                self.report.poses_too_old += 1;
            } else {
                self.mediator.arrived(age, self.dt);
                self.link.observe(m, now);
                self.playout.push(m);
            }
        } else {
            // its clock is not known yet (no echo back): the peer is not there for loop a
            self.report.poses_before_sync += 1;
        }
    }

    /// This station's pose message (its own frame, the master's with the clutch offset).
    pub(super) fn outgoing(&self, t: f64, o2: &Pose, twist: &Twist) -> PoseMsg {
        let mut pose = base_to_msg(self.station.role, self.pose_seq, t, o2, twist, &self.station.registration);
        pose.energy = self.tdpa.sent;
        pose.clutched = self.mode.own_clutch();
        // the peer must not follow: this station holds (overloaded), or is a master that has not
        // engaged yet (the offset it takes at the engagement is not in its poses before it: a
        // slave that followed them would turn toward the unaligned orientation for a round trip)
        pose.holding = match self.mode {
            crate::mode::Mode::Overloaded => true,
            crate::mode::Mode::Alone { .. } => self.station.role == protocol::Role::Master,
            _ => false,
        };
        pose.track_err = self.track_err.into();
        pose.model = self.model;
        pose.echo = self.clock.echo(t);
        self.offset.now.apply(&mut pose);
        pose
    }
}
