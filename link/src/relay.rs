//! The TCP relay: every connection accepted on the listen address is joined to a new connection
//! to the upstream address, and each direction's bytes go through that direction's [`Lane`]
//! (one per direction, shared by all connections: one link, one bandwidth). Plain threads: a
//! reader per direction stamps and schedules each chunk, a writer sends it when it is due and the
//! link is not cut. A full queue (4096 chunks) stops the reader, so TCP's flow control reaches
//! the sender instead of the relay's memory growing.

use crate::control::Command;
use crate::lane::{Lane, LaneStats, LinkSettings};
use serde::Serialize;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// The two directions: from the side that connects to the relay towards upstream, and back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dir {
    ToUpstream = 0,
    FromUpstream = 1,
}

#[derive(Debug, Clone, Serialize)]
pub struct Event {
    /// Run time (s from the epoch) when the relay has one, else s since the relay started.
    pub t_s: f64,
    pub source: String,
    pub command: String,
    /// The bytes each way (to the upstream, from it) when the event was logged.
    pub bytes: [u64; 2],
}

#[derive(Debug, Clone, Serialize)]
pub struct LinkReport {
    pub settings: LinkSettings,
    pub to_upstream: LaneStats,
    pub from_upstream: LaneStats,
    pub connections: u64,
    pub events: Vec<Event>,
}

pub(crate) struct State {
    pub(crate) settings: LinkSettings,
    pub(crate) lanes: [Lane; 2],
    pub(crate) connections: u64,
    events: Vec<Event>,
}

/// The relay's shared state: settings, lanes, the event log; `healed` wakes held writers.
pub struct Link {
    state: Mutex<State>,
    healed: Condvar,
    t0: Instant,
    /// The run's epoch (Unix s), so that events are logged in run time.
    pub epoch_unix: Option<f64>,
}

impl Link {
    pub fn new(settings: LinkSettings, seed: u64, epoch_unix: Option<f64>) -> Arc<Self> {
        let lanes = [Lane::new(seed), Lane::new(seed.wrapping_add(0x5eed))];
        Arc::new(Self {
            state: Mutex::new(State { settings, lanes, connections: 0, events: Vec::new() }),
            healed: Condvar::new(),
            t0: Instant::now(),
            epoch_unix,
        })
    }

    pub(crate) fn now(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    /// The time events are logged in.
    pub fn log_time(&self) -> f64 {
        match self.epoch_unix {
            Some(e) => unix_now() - e,
            None => self.now(),
        }
    }

    pub(crate) fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn settings(&self) -> LinkSettings {
        self.lock().settings
    }

    /// Apply a command (from the control port or the schedule) and log it.
    pub fn command(&self, cmd: &Command, text: &str, source: &str) -> Result<LinkSettings, crate::lane::BadSetting> {
        let mut st = self.lock();
        st.settings.apply(cmd)?;
        if *cmd != Command::Show {
            let t_s = self.log_time();
            tracing::info!(t_s = format!("{t_s:.3}"), source, command = text, "link");
            let bytes = [st.lanes[0].stats.bytes, st.lanes[1].stats.bytes];
            st.events.push(Event { t_s, source: source.into(), command: text.into(), bytes });
        }
        let s = st.settings;
        drop(st);
        self.healed.notify_all();
        Ok(s)
    }

    pub fn report(&self) -> LinkReport {
        let st = self.lock();
        LinkReport {
            settings: st.settings,
            to_upstream: st.lanes[0].stats,
            from_upstream: st.lanes[1].stats,
            connections: st.connections,
            events: st.events.clone(),
        }
    }

    /// Block until the link is neither cut nor frozen.
    fn wait_open(&self) {
        let mut st = self.lock();
        while st.settings.cut || st.settings.frozen {
            st = self.healed.wait_timeout(st, Duration::from_millis(50)).unwrap_or_else(|p| p.into_inner()).0;
        }
    }

    /// Block until `leave` (link time) and the link is not cut.
    fn wait_due(&self, leave: f64) {
        loop {
            self.wait_open();
            let left = leave - self.now();
            if left <= 0.0 {
                return;
            }
            std::thread::sleep(Duration::from_secs_f64(left.min(0.005)));
        }
    }
}

pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// Accept connections forever, each joined to a new connection to `upstream`.
pub fn serve(listener: TcpListener, upstream: String, link: Arc<Link>) {
    for stream in listener.incoming() {
        let Ok(client) = stream else { continue };
        let (link, upstream) = (link.clone(), upstream.clone());
        std::thread::spawn(move || {
            // no connection is made across a cut link
            link.wait_open();
            let peer = client.peer_addr().map(|a| a.to_string()).unwrap_or_default();
            match TcpStream::connect(&upstream) {
                Ok(up) => {
                    link.lock().connections += 1;
                    tracing::info!(from = %peer, to = %upstream, "link: connection");
                    join(client, up, &link);
                    tracing::info!(from = %peer, "link: connection closed");
                }
                Err(e) => tracing::warn!(from = %peer, to = %upstream, "link: cannot connect upstream: {e}"),
            }
        });
    }
}

fn join(client: TcpStream, up: TcpStream, link: &Arc<Link>) {
    let _ = (client.set_nodelay(true), up.set_nodelay(true));
    let pumps = [(Dir::ToUpstream, &client, &up), (Dir::FromUpstream, &up, &client)].map(|(dir, from, to)| {
        let (from, to, link) = (from.try_clone(), to.try_clone(), link.clone());
        std::thread::spawn(move || {
            if let (Ok(from), Ok(to)) = (from, to) {
                pump(dir, from, to, &link);
            }
        })
    });
    for p in pumps {
        let _ = p.join();
    }
}

fn pump(dir: Dir, mut from: TcpStream, mut to: TcpStream, link: &Arc<Link>) {
    let (tx, rx) = sync_channel::<(f64, f64, Vec<u8>)>(4096);
    let writer = {
        let (link, from) = (link.clone(), from.try_clone());
        std::thread::spawn(move || {
            for (arrived, leave, data) in rx {
                link.wait_due(leave);
                if to.write_all(&data).is_err() {
                    break;
                }
                link.lock().lanes[dir as usize].left(arrived, link.now());
            }
            // the other end is gone or this direction has ended: close both ways
            let _ = to.shutdown(Shutdown::Write);
            if let Ok(f) = from {
                let _ = f.shutdown(Shutdown::Read);
            }
        })
    };
    let mut buf = vec![0u8; 16 * 1024];
    while let Ok(n) = from.read(&mut buf) {
        if n == 0 {
            break;
        }
        let arrived = link.now();
        let leave = {
            let mut st = link.lock();
            let s = st.settings;
            st.lanes[dir as usize].schedule(&s, arrived, n)
        };
        if tx.send((arrived, leave, buf[..n].to_vec())).is_err() {
            break;
        }
    }
    drop(tx);
    let _ = writer.join();
}
