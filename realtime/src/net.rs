//! The zenoh adapter: one set of transport flags for every binary, a session opened from them,
//! publishers of protocol messages (express, real-time priority, drop under congestion), and
//! subscribers that keep only the newest decoded sample and count what they reject.

use crate::time::RunClock;
use protocol::{decode, encode, Message};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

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

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Mode {
    #[default]
    Peer,
    Client,
}

/// Transport flags shared by every binary.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct TransportArgs {
    /// Endpoints to connect to, e.g. `tcp/192.168.1.10:7447` (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on (default in peer mode: `tcp/127.0.0.1:0`, loopback only).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// `peer` (no router needed) or `client` (through a zenohd router given with --connect).
    #[arg(long, value_enum, default_value = "peer")]
    pub mode: Mode,
    /// Turn UDP multicast and gossip scouting off: only the explicit --connect endpoints are
    /// used (needed on Docker networks; the processes then form the mesh you give them).
    #[arg(long)]
    pub no_multicast_scouting: bool,
    /// A zenoh JSON5 config file; the flags above are applied on top of it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

fn json_list(v: &[String]) -> String {
    let items: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
    format!("[{}]", items.join(","))
}

impl TransportArgs {
    pub fn config(&self) -> Result<zenoh::Config, NetError> {
        let err = |what: &str, e: zenoh::Error| NetError::Config { what: what.into(), message: e.to_string() };
        let mut cfg = match &self.zenoh_config {
            Some(p) => zenoh::Config::from_file(p).map_err(|e| err(&p.display().to_string(), e))?,
            None => zenoh::Config::default(),
        };
        let mode = match self.mode {
            Mode::Peer => "\"peer\"",
            Mode::Client => "\"client\"",
        };
        cfg.insert_json5("mode", mode).map_err(|e| err("mode", e))?;
        if !self.connect.is_empty() {
            cfg.insert_json5("connect/endpoints", &json_list(&self.connect)).map_err(|e| err("--connect", e))?;
        }
        let listen = if self.listen.is_empty() && self.zenoh_config.is_none() && self.mode == Mode::Peer {
            vec!["tcp/127.0.0.1:0".to_string()]
        } else {
            self.listen.clone()
        };
        if !listen.is_empty() {
            cfg.insert_json5("listen/endpoints", &json_list(&listen)).map_err(|e| err("--listen", e))?;
        }
        if self.no_multicast_scouting {
            cfg.insert_json5("scouting/multicast/enabled", "false").map_err(|e| err("--no-multicast-scouting", e))?;
            cfg.insert_json5("scouting/gossip/enabled", "false").map_err(|e| err("--no-multicast-scouting", e))?;
        }
        Ok(cfg)
    }

    pub fn open(&self) -> Result<zenoh::Session, NetError> {
        zenoh::open(self.config()?).wait().map_err(|e| NetError::Open(e.to_string()))
    }
}

/// A publisher of one protocol message type on one key.
pub struct Outbox<M> {
    key: String,
    publisher: zenoh::pubsub::Publisher<'static>,
    pub sent: u64,
    _m: std::marker::PhantomData<M>,
}

impl<M: Message> Outbox<M> {
    pub fn declare(session: &zenoh::Session, key: String) -> Result<Self, NetError> {
        let publisher = session
            .declare_publisher(key.clone())
            .express(true)
            .priority(Priority::RealTime)
            .congestion_control(CongestionControl::Drop)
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
    let slot: Latest<M> = Arc::new(Mutex::new(None));
    let s = slot.clone();
    let inbox = Inbox::declare(session, key, clock, move |m: M, t| {
        if let Ok(mut g) = s.lock() {
            *g = Some((m, t));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_listens_on_loopback_only() {
        let a = TransportArgs::default();
        let cfg = a.config().unwrap();
        let listen = cfg.get_json("listen/endpoints").unwrap();
        assert!(listen.contains("127.0.0.1"), "{listen}");
    }

    #[test]
    fn bad_endpoint_and_file_are_named() {
        let a = TransportArgs { zenoh_config: Some("/nonexistent/z.json5".into()), ..Default::default() };
        let e = a.config().unwrap_err().to_string();
        assert!(e.contains("/nonexistent/z.json5"), "{e}");
        let a = TransportArgs { connect: vec!["not an endpoint".into()], ..Default::default() };
        let e = a.config().map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("--connect"), "{e}");
    }
}
