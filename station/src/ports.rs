//! The station node's ports, whatever carries them: the peer's poses in, this station's pose out,
//! its status out, the clutch in. A transport implements [`Ports`]; the Zenoh adapter
//! (`teleop-zenoh`) is one, the in-memory [`Bus`] that the virtual-time harness and the tests use
//! is another, and a ROS 2 bridge or an operator console plugs in beside them without touching
//! the node. The joint interface is the other seam (`protocol::JointInterface`).
//!
//! A driver's tick is always the same three moves: [`Inbox::fill`] from the ports, the node's
//! `tick_into` on [`Inbox::inputs`], then [`deliver`] what it produced.

use crate::node::{Inputs, Tick};
use protocol::{ChannelCmd, ClutchCmd, JointMeasurement, PassivityCmd, PoseMsg, Role, StationStatus, StationTelemetry};

/// A station's network ports.
pub trait Ports {
    type Error: std::fmt::Display;
    /// Append the peer poses that arrived since the last call, each with its arrival time on
    /// the run's clock.
    fn recv_poses(&mut self, into: &mut Vec<(PoseMsg, f64)>);
    /// Peer payloads the transport's decoder refused so far.
    fn poses_rejected(&self) -> u64;
    /// The newest clutch command that arrived since the last call.
    fn recv_clutch(&mut self) -> Option<ClutchCmd>;
    /// The newest setting of the injected channel since the last call (a console's; a
    /// transport without one has none).
    fn recv_channel(&mut self) -> Option<ChannelCmd> {
        None
    }
    /// The newest choice of the passivity scheme since the last call (a console's).
    fn recv_passivity(&mut self) -> Option<PassivityCmd> {
        None
    }
    /// Send this station's pose (`now`: the sender's clock at the send).
    fn send_pose(&mut self, now: f64, pose: &PoseMsg) -> Result<(), Self::Error>;
    fn send_status(&mut self, now: f64, status: &StationStatus) -> Result<(), Self::Error>;
    /// Send the step's force estimate to observers (a transport without any drops it).
    fn send_telemetry(&mut self, _now: f64, _telemetry: &StationTelemetry) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// What a driver gathered from its ports for one tick (buffers reused: no allocation once warm).
#[derive(Debug, Default)]
pub struct Inbox {
    pub poses: Vec<(PoseMsg, f64)>,
    pub clutch: Option<ClutchCmd>,
    pub channel: Option<ChannelCmd>,
    pub passivity: Option<PassivityCmd>,
    pub rejected: u64,
}

impl Inbox {
    /// Take what arrived since the last tick.
    pub fn fill<P: Ports>(&mut self, ports: &mut P) {
        self.poses.clear();
        ports.recv_poses(&mut self.poses);
        self.clutch = ports.recv_clutch();
        self.channel = ports.recv_channel();
        self.passivity = ports.recv_passivity();
        self.rejected = ports.poses_rejected();
    }

    /// The node's inputs: this inbox and the newest measurement with its arrival time.
    pub fn inputs<'a>(&'a self, measurement: Option<(&'a JointMeasurement, f64)>) -> Inputs<'a> {
        Inputs {
            measurement,
            peer_poses: &self.poses,
            poses_rejected: self.rejected,
            clutch: self.clutch,
            channel: self.channel,
            passivity: self.passivity,
            overloaded: false,
        }
    }
}

/// Send what a tick produced: the pose, then the status and the telemetry (the setpoint goes to the joint
/// interface, the row to the trace: the driver's).
pub fn deliver<P: Ports>(ports: &mut P, now: f64, tick: &Tick) -> Result<(), P::Error> {
    if let Some(p) = &tick.pose {
        ports.send_pose(now, p)?;
    }
    if let Some(s) = &tick.status {
        ports.send_status(now, s)?;
    }
    if let Some(t) = &tick.telemetry {
        ports.send_telemetry(now, t)?;
    }
    Ok(())
}

/// The two stations' ports in memory: each pose sent by one station arrives at the other at its
/// send time (the node's injected channel delays it), a clutch command is handed to both, and
/// the statuses are counted. Deterministic, allocation-free once warm; for
/// virtual time and tests.
#[derive(Debug, Default)]
pub struct Bus {
    to_master: Vec<(PoseMsg, f64)>,
    to_slave: Vec<(PoseMsg, f64)>,
    /// The link between the stations is cut: poses sent now are lost (a partition).
    pub cut: bool,
    clutch: [Option<ClutchCmd>; 2],
    /// A console's channel setting and passivity scheme, for both stations (the in-process console).
    channel: [Option<ChannelCmd>; 2],
    passivity: [Option<PassivityCmd>; 2],
    /// Statuses each station sent (index: `Role as usize`).
    pub statuses: [u64; 2],
}

impl Bus {
    /// The ports of the station with `role`.
    pub fn ports(&mut self, role: Role) -> BusPorts<'_> {
        BusPorts { bus: self, role }
    }

    /// An operator's clutch command, for both stations.
    pub fn clutch(&mut self, cmd: ClutchCmd) {
        self.clutch = [Some(cmd); 2];
    }

    /// A console's setting of the injected channel, for both stations.
    pub fn channel(&mut self, cmd: ChannelCmd) {
        self.channel = [Some(cmd); 2];
    }

    /// A console's choice of the passivity scheme, for both stations.
    pub fn passivity(&mut self, cmd: PassivityCmd) {
        self.passivity = [Some(cmd); 2];
    }
}

/// One station's view of a [`Bus`].
pub struct BusPorts<'a> {
    bus: &'a mut Bus,
    role: Role,
}

impl Ports for BusPorts<'_> {
    type Error = std::convert::Infallible;

    fn recv_poses(&mut self, into: &mut Vec<(PoseMsg, f64)>) {
        let q = match self.role {
            Role::Master => &mut self.bus.to_master,
            Role::Slave => &mut self.bus.to_slave,
        };
        into.append(q);
    }

    fn poses_rejected(&self) -> u64 {
        0
    }

    fn recv_clutch(&mut self) -> Option<ClutchCmd> {
        self.bus.clutch[self.role as usize].take()
    }

    fn recv_channel(&mut self) -> Option<ChannelCmd> {
        self.bus.channel[self.role as usize].take()
    }

    fn recv_passivity(&mut self) -> Option<PassivityCmd> {
        self.bus.passivity[self.role as usize].take()
    }

    fn send_pose(&mut self, now: f64, pose: &PoseMsg) -> Result<(), Self::Error> {
        if self.bus.cut {
            return Ok(());
        }
        match self.role {
            Role::Master => self.bus.to_slave.push((*pose, now)),
            Role::Slave => self.bus.to_master.push((*pose, now)),
        }
        Ok(())
    }

    fn send_status(&mut self, _now: f64, _status: &StationStatus) -> Result<(), Self::Error> {
        self.bus.statuses[self.role as usize] += 1;
        Ok(())
    }
}
