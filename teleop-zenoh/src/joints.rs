//! The joint interface over Zenoh: the arm's newest measurement in, setpoints out. The same
//! [`JointInterface`] the simulator implements in memory.

use crate::net::{self, Inbox, Latest, NetError, Outbox};
use crate::time::RunClock;
use protocol::{keys, JointInterface, JointMeasurement, JointSetpoint};

pub struct ZenohJoints {
    pub measurements: Inbox,
    /// Raised on every measurement that arrives: the station's loop wakes on it.
    pub arrivals: net::Signal,
    latest: Latest<JointMeasurement>,
    setpoints: Outbox<JointSetpoint>,
}

impl ZenohJoints {
    /// Subscribe to `arm`'s measurements and publish its setpoints, in session `session`.
    pub fn declare(z: &zenoh::Session, session: &str, arm: &str, clock: RunClock) -> Result<Self, NetError> {
        let arrivals = net::Signal::default();
        let (measurements, latest) =
            net::latest_waking(z, keys::measurement(session, arm), clock, Some(arrivals.clone()))?;
        let setpoints = Outbox::declare(z, keys::setpoint(session, arm))?;
        Ok(Self { measurements, arrivals, latest, setpoints })
    }

    /// Whether the arm has been heard.
    pub fn heard(&self) -> bool {
        self.latest.lock().map(|g| g.is_some()).unwrap_or(false)
    }
}

impl JointInterface for ZenohJoints {
    type Error = NetError;

    fn read(&mut self) -> Option<(JointMeasurement, f64)> {
        self.latest.lock().ok().and_then(|g| g.clone())
    }

    fn write(&mut self, setpoint: &JointSetpoint) -> Result<(), NetError> {
        self.setpoints.put(setpoint)
    }
}
