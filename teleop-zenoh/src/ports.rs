//! The station's ports over Zenoh (`station::ports::Ports`): the peer's poses and the clutch
//! in from their subscribers, this station's pose, status and telemetry out on their publishers, every key
//! from `protocol::keys`.

use crate::net::{Latest, NetError, Outbox, Queue};
use crate::time::RunClock;
use protocol::{keys, ChannelCmd, ClutchCmd, PassivityCmd, PoseMsg, Role, StationStatus, StationTelemetry};
use station::ports::Ports;

pub struct ZenohPorts {
    peer: Queue<PoseMsg>,
    // the clutch: any client's command on the session's key (the newest wins)
    _clutch_sub: crate::net::Inbox,
    clutch: Latest<ClutchCmd>,
    // the injected channel's setting from a console (the newest wins)
    _channel_sub: crate::net::Inbox,
    channel: Latest<ChannelCmd>,
    // the passivity scheme from a console (the newest wins)
    _passivity_sub: crate::net::Inbox,
    passivity: Latest<PassivityCmd>,
    pose_out: Outbox<PoseMsg>,
    status_out: Outbox<StationStatus>,
    telemetry_out: Outbox<StationTelemetry>,
}

impl ZenohPorts {
    /// Declare the station `role`'s ports in `session`'s key space.
    pub fn declare(z: &zenoh::Session, session: &str, role: Role, clock: RunClock) -> Result<Self, NetError> {
        let peer = Queue::<PoseMsg>::declare(z, keys::pose(session, role.peer()), clock)?;
        let (_clutch_sub, clutch) = crate::net::latest::<ClutchCmd>(z, keys::clutch(session), clock)?;
        let (_channel_sub, channel) = crate::net::latest::<ChannelCmd>(z, keys::channel(session), clock)?;
        let (_passivity_sub, passivity) = crate::net::latest::<PassivityCmd>(z, keys::passivity(session), clock)?;
        let pose_out = Outbox::<PoseMsg>::declare(z, keys::pose(session, role))?;
        let status_out = Outbox::<StationStatus>::declare(z, keys::status(session, role))?;
        let telemetry_out = Outbox::<StationTelemetry>::declare_for_observers(z, keys::telemetry(session, role))?;
        Ok(Self {
            peer,
            _clutch_sub,
            clutch,
            _channel_sub,
            channel,
            _passivity_sub,
            passivity,
            pose_out,
            status_out,
            telemetry_out,
        })
    }
}

impl Ports for ZenohPorts {
    type Error = NetError;

    fn recv_poses(&mut self, into: &mut Vec<(PoseMsg, f64)>) {
        self.peer.drain(into);
    }

    fn poses_rejected(&self) -> u64 {
        self.peer.inbox.rejected()
    }

    fn recv_clutch(&mut self) -> Option<ClutchCmd> {
        self.clutch.lock().ok().and_then(|mut g| g.take()).map(|(c, _)| c)
    }

    fn recv_channel(&mut self) -> Option<ChannelCmd> {
        self.channel.lock().ok().and_then(|mut g| g.take()).map(|(c, _)| c)
    }

    fn recv_passivity(&mut self) -> Option<PassivityCmd> {
        self.passivity.lock().ok().and_then(|mut g| g.take()).map(|(c, _)| c)
    }

    fn send_pose(&mut self, _now: f64, pose: &PoseMsg) -> Result<(), NetError> {
        self.pose_out.put(pose)
    }

    fn send_status(&mut self, _now: f64, status: &StationStatus) -> Result<(), NetError> {
        self.status_out.put(status)
    }

    fn send_telemetry(&mut self, _now: f64, telemetry: &StationTelemetry) -> Result<(), NetError> {
        self.telemetry_out.put(telemetry)
    }
}
