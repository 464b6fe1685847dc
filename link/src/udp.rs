//! The UDP relay (for QUIC between the routers): each client address gets its own socket to
//! upstream; every datagram, either way, goes through its direction's lane and a delay line
//! (a heap of due times, one thread per direction). Loss drops it; a cut drops what arrives, and
//! what is due, during it; a freeze holds what is due and lets it all go, in order, at the thaw.

use crate::lane::LinkSettings;
use crate::relay::{Dir, Link};
use std::collections::{BinaryHeap, HashMap};
use std::net::{SocketAddr, UdpSocket};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::Duration;

struct Due {
    arrived: f64,
    leave: f64,
    seq: u64,
    to: Target,
    data: Vec<u8>,
}

enum Target {
    Upstream(Arc<UdpSocket>),
    Client(Arc<UdpSocket>, SocketAddr),
}

impl PartialEq for Due {
    fn eq(&self, o: &Self) -> bool {
        (self.leave, self.seq) == (o.leave, o.seq)
    }
}
impl Eq for Due {}
impl PartialOrd for Due {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Due {
    // earliest first out of a max-heap
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.leave.total_cmp(&self.leave).then(o.seq.cmp(&self.seq))
    }
}

fn delay_line(rx: Receiver<Due>, link: Arc<Link>, dir: Dir) {
    let mut heap: BinaryHeap<Due> = BinaryHeap::new();
    let mut held = 0usize;
    loop {
        let frozen = link.lock().settings.frozen;
        let wait = match heap.peek() {
            // frozen: look again soon, whatever is due
            Some(_) if frozen => 0.005,
            Some(d) => (d.leave - link.now()).max(0.0),
            None => 0.05,
        };
        match rx.recv_timeout(Duration::from_secs_f64(wait.min(0.05))) {
            Ok(d) => heap.push(d),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return,
        }
        if frozen {
            // counted once each: what is due now and waits for the thaw
            let due = heap.iter().filter(|d| d.leave <= link.now()).count();
            if due > held {
                link.lock().lanes[dir as usize].stats.frozen_held += (due - held) as u64;
                held = due;
            }
            continue;
        }
        held = 0;
        while heap.peek().is_some_and(|d| d.leave <= link.now()) {
            let d = heap.pop().expect("peeked");
            let cut = link.lock().settings.cut;
            if cut {
                link.lock().lanes[dir as usize].stats.cut_dropped += 1;
                continue;
            }
            let _ = match &d.to {
                Target::Upstream(s) => s.send(&d.data),
                Target::Client(s, a) => s.send_to(&d.data, a),
            };
            let now = link.now();
            link.lock().lanes[dir as usize].left(d.arrived, now);
        }
    }
}

/// `(arrived, leave)` of a datagram of `n` bytes arriving now, or `None` when it is dropped.
fn schedule(link: &Link, dir: Dir, n: usize) -> Option<(f64, f64)> {
    let now = link.now();
    let mut st = link.lock();
    let s: LinkSettings = st.settings;
    if s.cut {
        st.lanes[dir as usize].stats.cut_dropped += 1;
        return None;
    }
    st.lanes[dir as usize].datagram(&s, now, n).map(|leave| (now, leave))
}

/// Relay datagrams on `sock` to `upstream` and back, forever.
pub fn serve(sock: UdpSocket, upstream: String, link: Arc<Link>) {
    let sock = Arc::new(sock);
    let (to_up, rx_up) = channel::<Due>();
    let (to_client, rx_client) = channel::<Due>();
    for (rx, dir) in [(rx_up, Dir::ToUpstream), (rx_client, Dir::FromUpstream)] {
        let link = link.clone();
        std::thread::spawn(move || delay_line(rx, link, dir));
    }
    let mut sessions: HashMap<SocketAddr, Arc<UdpSocket>> = HashMap::new();
    let mut buf = vec![0u8; 65_536];
    let mut seq = 0u64;
    loop {
        let Ok((n, from)) = sock.recv_from(&mut buf) else { continue };
        let up = match sessions.get(&from) {
            Some(u) => u.clone(),
            None => match open_session(&sock, from, &upstream, &link, to_client.clone()) {
                Some(u) => {
                    sessions.insert(from, u.clone());
                    u
                }
                None => continue,
            },
        };
        seq += 1;
        if let Some((arrived, leave)) = schedule(&link, Dir::ToUpstream, n) {
            let _ = to_up.send(Due { arrived, leave, seq, to: Target::Upstream(up), data: buf[..n].to_vec() });
        }
    }
}

fn open_session(
    sock: &Arc<UdpSocket>,
    client: SocketAddr,
    upstream: &str,
    link: &Arc<Link>,
    to_client: Sender<Due>,
) -> Option<Arc<UdpSocket>> {
    let up = UdpSocket::bind("0.0.0.0:0").ok()?;
    if let Err(e) = up.connect(upstream) {
        tracing::warn!(to = upstream, "link (udp): cannot reach upstream: {e}");
        return None;
    }
    let up = Arc::new(up);
    link.lock().connections += 1;
    tracing::info!(from = %client, to = upstream, "link (udp): new session");
    let (reader, sock, link) = (up.clone(), sock.clone(), link.clone());
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 65_536];
        let mut seq = 1u64 << 63;
        while let Ok(n) = reader.recv(&mut buf) {
            seq += 1;
            if let Some((arrived, leave)) = schedule(&link, Dir::FromUpstream, n) {
                let due =
                    Due { arrived, leave, seq, to: Target::Client(sock.clone(), client), data: buf[..n].to_vec() };
                if to_client.send(due).is_err() {
                    return;
                }
            }
        }
    });
    Some(up)
}
