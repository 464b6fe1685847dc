//! Sending the clutch command (`teleop clutch on|off`, the launcher's scripted clutch): one
//! reliable, blocking publisher on the session's clutch key. Both stations subscribe to it.

use crate::net::NetError;
use protocol::{encode, keys, ClutchCmd};
use std::time::{Duration, Instant};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// How long a sender that owns its session keeps it open once it has sent: a reliable put is
/// queued, not delivered, when `put` returns, and closing the session drops what is queued (a
/// console's release was lost that way at the end of a test).
pub const LINGER: Duration = Duration::from_millis(200);

pub struct ClutchSender {
    _z: Option<zenoh::Session>,
    sent: bool,
    key: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    seq: u64,
}

impl ClutchSender {
    /// Open a session with `transport` and declare the publisher of `session`'s clutch key.
    pub fn open(transport: &crate::TransportArgs, session: &str) -> Result<Self, NetError> {
        protocol::keys::check_session(session)
            .map_err(|e| NetError::Config { what: "--session".into(), message: e.to_string() })?;
        let z = transport.open()?;
        let mut s = Self::open_on(&z, session)?;
        s._z = Some(z);
        Ok(s)
    }

    /// The clutch publisher on an open session (a bridge, a console).
    pub fn open_on(z: &zenoh::Session, session: &str) -> Result<Self, NetError> {
        let key = keys::clutch(session);
        let publisher = z
            .declare_publisher(key.clone())
            .priority(Priority::InteractiveHigh)
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| NetError::Declare { what: "publisher", key: key.clone(), message: e.to_string() })?;
        Ok(Self { _z: None, sent: false, key, publisher, seq: 0 })
    }

    /// Wait until at least one station subscribes, up to `timeout`; whether one does.
    pub fn wait_matched(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if self.publisher.matching_status().wait().map(|s| s.matching()).unwrap_or(false) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }

    pub fn send(&mut self, clutched: bool) -> Result<ClutchCmd, NetError> {
        self.seq += 1;
        let cmd = ClutchCmd { seq: self.seq, clutched };
        self.publisher
            .put(encode(&cmd))
            .wait()
            .map_err(|e| NetError::Put { key: self.key.clone(), message: e.to_string() })?;
        self.sent = true;
        Ok(cmd)
    }
}

impl Drop for ClutchSender {
    /// A sender with its own session lingers [`LINGER`] once it has sent, so that its last
    /// command leaves before the session closes. On a shared session (`open_on`) the session's
    /// owner decides.
    fn drop(&mut self) {
        if self._z.is_some() && self.sent {
            std::thread::sleep(LINGER);
        }
    }
}
