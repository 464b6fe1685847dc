//! The zenoh adapter's messaging (the transport flags and the session are in
//! [`crate::transport`]): publishers of protocol messages (express, real-time priority, drop
//! under congestion; best effort for the protocol's newest-wins streams, `Delivery::Newest`,
//! which then ride a link's unreliable datagrams where it has them: QUIC with `mixed_rel=1`), and
//! subscribers that keep only the newest decoded sample and count what they reject.

use crate::time::RunClock;
use protocol::{decode, encode, Message};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use zenoh::qos::{CongestionControl, Priority, Reliability};
use zenoh::Wait;

pub use crate::transport::{Mode, TransportArgs};

#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error("zenoh config {what}: {message}")]
    Config { what: String, message: String },
    #[error("zenoh: cannot open a session: {0}")]
    Open(String),
    #[error("zenoh: cannot declare {what} on '{key}': {message}")]
    Declare { what: &'static str, key: String, message: String },
    #[error("zenoh: put on '{key}' failed: {message}")]
    Put { key: String, message: String },
}

/// A publisher of one protocol message type on one key.
pub struct Outbox<M> {
    key: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    pub sent: u64,
    _m: std::marker::PhantomData<M>,
}

impl<M: Message> Outbox<M> {
    /// A control publisher: express, at real-time priority, dropping under congestion.
    pub fn declare(session: &zenoh::Session, key: String) -> Result<Self, NetError> {
        Self::declare_at(session, key, Priority::RealTime)
    }

    /// An observers' publisher (telemetry, ground truth): below every control message.
    pub fn declare_for_observers(session: &zenoh::Session, key: String) -> Result<Self, NetError> {
        Self::declare_at(session, key, Priority::DataLow)
    }

    fn declare_at(session: &zenoh::Session, key: String, priority: Priority) -> Result<Self, NetError> {
        let publisher = session
            .declare_publisher(key.clone())
            .express(true)
            .priority(priority)
            .congestion_control(CongestionControl::Drop)
            .reliability(reliability::<M>())
            .wait()
            .map_err(|e| NetError::Declare { what: "publisher", key: key.clone(), message: e.to_string() })?;
        Ok(Self { key, publisher, sent: 0, _m: Default::default() })
    }

    pub fn put(&mut self, msg: &M) -> Result<(), NetError> {
        self.publisher
            .put(encode(msg))
            .wait()
            .map_err(|e| NetError::Put { key: self.key.clone(), message: e.to_string() })?;
        self.sent += 1;
        Ok(())
    }

    /// Whether a subscriber on this key is known (tests wait on it before the first put).
    pub fn matched(&self) -> bool {
        self.publisher.matching_status().wait().map(|s| s.matching()).unwrap_or(false)
    }
}

/// The zenoh reliability a message type is published with (`protocol::Delivery`).
pub fn reliability<M: Message>() -> Reliability {
    match M::DELIVERY {
        protocol::Delivery::Newest => Reliability::BestEffort,
        protocol::Delivery::Every => Reliability::Reliable,
    }
}

/// Counters of one subscription.
#[derive(Debug, Default)]
pub struct InboxStats {
    pub received: AtomicU64,
    pub rejected: AtomicU64,
}

/// A subscriber that decodes in zenoh's callback and hands each good sample, with its arrival
/// time on the run's clock, to `sink`. Rejected payloads are counted and logged, never propagated.
pub struct Inbox {
    pub stats: Arc<InboxStats>,
    _sub: zenoh::pubsub::Subscriber<()>,
}

impl Inbox {
    pub fn declare<M, F>(session: &zenoh::Session, key: String, clock: RunClock, mut sink: F) -> Result<Self, NetError>
    where
        M: Message + Send + 'static,
        F: FnMut(M, f64) + Send + Sync + 'static,
    {
        let stats = Arc::new(InboxStats::default());
        let st = stats.clone();
        let k = key.clone();
        let sink = Mutex::new(move |m: M, t: f64| sink(m, t));
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let t = clock.now();
                match decode::<M>(&sample.payload().to_bytes()) {
                    Ok(m) => {
                        st.received.fetch_add(1, Ordering::Relaxed);
                        if let Ok(mut f) = sink.lock() {
                            f(m, t);
                        }
                    }
                    Err(e) => {
                        let n = st.rejected.fetch_add(1, Ordering::Relaxed) + 1;
                        if n <= 10 || n.is_power_of_two() {
                            tracing::warn!(key = %k, rejected = n, "rejected payload: {e}");
                        }
                    }
                }
            })
            .wait()
            .map_err(|e| NetError::Declare { what: "subscriber", key, message: e.to_string() })?;
        Ok(Self { stats, _sub: sub })
    }

    pub fn received(&self) -> u64 {
        self.stats.received.load(Ordering::Relaxed)
    }

    pub fn rejected(&self) -> u64 {
        self.stats.rejected.load(Ordering::Relaxed)
    }
}

/// The newest value and when it arrived (the run's clock).
pub type Latest<M> = Arc<Mutex<Option<(M, f64)>>>;

/// Subscribe and keep only the newest sample.
pub fn latest<M: Message + Send + 'static>(
    session: &zenoh::Session,
    key: String,
    clock: RunClock,
) -> Result<(Inbox, Latest<M>), NetError> {
    latest_waking(session, key, clock, None)
}

/// A wake-up for a loop that waits on arrivals: a counter of samples and its condition variable.
#[derive(Clone, Default)]
pub struct Signal(Arc<(Mutex<u64>, Condvar)>);

impl Signal {
    pub(crate) fn raise(&self) {
        if let Ok(mut n) = self.0 .0.lock() {
            *n += 1;
            self.0 .1.notify_all();
        }
    }

    /// The number of samples so far.
    pub fn count(&self) -> u64 {
        self.0 .0.lock().map(|n| *n).unwrap_or(0)
    }

    /// Wait until the count passes `seen` or `timeout` elapses; returns the count.
    pub fn wait_past(&self, seen: u64, timeout: Duration) -> u64 {
        let Ok(g) = self.0 .0.lock() else { return seen };
        match self.0 .1.wait_timeout_while(g, timeout, |n| *n <= seen) {
            Ok((n, _)) => *n,
            Err(_) => seen,
        }
    }
}

/// [`latest`], raising `signal` on every good sample (after the slot holds it).
pub fn latest_waking<M: Message + Send + 'static>(
    session: &zenoh::Session,
    key: String,
    clock: RunClock,
    signal: Option<Signal>,
) -> Result<(Inbox, Latest<M>), NetError> {
    let slot: Latest<M> = Arc::new(Mutex::new(None));
    let s = slot.clone();
    let inbox = Inbox::declare(session, key, clock, move |m: M, t| {
        if let Ok(mut g) = s.lock() {
            *g = Some((m, t));
        }
        if let Some(sig) = &signal {
            sig.raise();
        }
    })?;
    Ok((inbox, slot))
}

/// Every sample since the last [`Queue::drain`], in arrival order (bounded: the oldest go
/// first when a consumer stalls).
pub struct Queue<M> {
    pub inbox: Inbox,
    items: Arc<Mutex<std::collections::VecDeque<(M, f64)>>>,
}

const QUEUE_CAP: usize = 1024;

impl<M: Message + Send + 'static> Queue<M> {
    pub fn declare(session: &zenoh::Session, key: String, clock: RunClock) -> Result<Self, NetError> {
        let items = Arc::new(Mutex::new(std::collections::VecDeque::new()));
        let q = items.clone();
        let inbox = Inbox::declare(session, key, clock, move |m: M, t| {
            if let Ok(mut g) = q.lock() {
                if g.len() >= QUEUE_CAP {
                    g.pop_front();
                }
                g.push_back((m, t));
            }
        })?;
        Ok(Self { inbox, items })
    }

    pub fn drain(&self, into: &mut Vec<(M, f64)>) {
        into.clear();
        if let Ok(mut g) = self.items.lock() {
            into.extend(g.drain(..));
        }
    }
}

/// Declare this process's liveliness token (`teleop/<session>/alive/<name>`).
pub fn alive(session: &zenoh::Session, key: String) -> Result<zenoh::liveliness::LivelinessToken, NetError> {
    session.liveliness().declare_token(key.clone()).wait().map_err(|e| NetError::Declare {
        what: "liveliness token",
        key,
        message: e.to_string(),
    })
}
