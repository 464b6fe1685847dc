//! The live view: the Foxglove WebSocket protocol (`foxglove.websocket.v1`) on a TCP address,
//! loopback unless told otherwise. On connecting, a client gets `serverInfo` and the
//! `advertise` of every channel (JSON messages with their JSON Schemas, the recording's where
//! the content is the same); it `subscribe`s by channel id and then gets each message as a
//! binary frame: opcode 1, its subscription id (u32 LE), the message's time (u64 LE, ns since
//! the Unix epoch), the JSON. A latched channel (`/robot_description`, `/scene`) sends its last
//! message on subscribing. A bad client message gets a `status` error naming it; a slow client
//! loses messages (counted), never the run.

use serde_json::{json, Value};
use std::collections::HashMap;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::{Message, WebSocket};

pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Messages queued per client before the newest are dropped.
const QUEUE: usize = 4096;

#[derive(Debug, Clone)]
pub struct Channel {
    pub id: u32,
    pub topic: String,
    pub schema_name: String,
    pub schema: String,
    pub latched: bool,
}

type Frame = (u32, u64, Arc<Vec<u8>>);

#[derive(Default)]
struct Shared {
    channels: Vec<Channel>,
    clients: Vec<SyncSender<Frame>>,
    latched: HashMap<u32, (u64, Arc<Vec<u8>>)>,
}

/// The server: publish with [`Live::publish`] from the bridge's loop.
pub struct Live {
    shared: Arc<Mutex<Shared>>,
    pub addr: SocketAddr,
    pub dropped: Arc<AtomicU64>,
    pub clients_seen: Arc<AtomicU64>,
}

impl Live {
    /// Bind `addr` and serve `channels` from a thread per client.
    pub fn serve(addr: &str, channels: Vec<Channel>) -> anyhow::Result<Self> {
        let listener = TcpListener::bind(addr).map_err(|e| anyhow::anyhow!("--live {addr}: cannot bind: {e}"))?;
        let addr = listener.local_addr()?;
        let shared = Arc::new(Mutex::new(Shared { channels, ..Default::default() }));
        let (dropped, clients_seen) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
        let (sh, seen) = (shared.clone(), clients_seen.clone());
        std::thread::Builder::new().name("live-accept".into()).spawn(move || {
            for stream in listener.incoming().flatten() {
                seen.fetch_add(1, Ordering::Relaxed);
                let sh = sh.clone();
                let _ = std::thread::Builder::new().name("live-client".into()).spawn(move || {
                    if let Err(e) = client(stream, &sh) {
                        tracing::info!("live view client: {e}");
                    }
                });
            }
        })?;
        Ok(Live { shared, addr, dropped, clients_seen })
    }

    /// Send `json` on channel `id`, stamped `t_ns`, to every client subscribed to it.
    pub fn publish(&self, id: u32, t_ns: u64, json: &Value) {
        let bytes = Arc::new(serde_json::to_vec(json).unwrap_or_default());
        let Ok(mut sh) = self.shared.lock() else { return };
        if sh.channels.iter().any(|c| c.id == id && c.latched) {
            sh.latched.insert(id, (t_ns, bytes.clone()));
        }
        sh.clients.retain(|tx| match tx.try_send((id, t_ns, bytes.clone())) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        });
    }
}

fn handshake(stream: TcpStream) -> anyhow::Result<WebSocket<TcpStream>> {
    let callback = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let offered = req.headers().get("sec-websocket-protocol").and_then(|v| v.to_str().ok()).unwrap_or("");
        if offered.split(',').any(|p| p.trim() == SUBPROTOCOL) {
            resp.headers_mut().insert("sec-websocket-protocol", SUBPROTOCOL.parse().expect("a header value"));
        }
        Ok(resp)
    };
    tungstenite::accept_hdr(stream, callback).map_err(|e| anyhow::anyhow!("handshake: {e}"))
}

fn client(stream: TcpStream, shared: &Arc<Mutex<Shared>>) -> anyhow::Result<()> {
    stream.set_nodelay(true)?;
    let peer = stream.peer_addr()?;
    let mut ws = handshake(stream.try_clone()?)?;
    let (tx, rx): (SyncSender<Frame>, Receiver<Frame>) = sync_channel(QUEUE);
    let channels = {
        let mut sh = shared.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
        sh.clients.push(tx);
        sh.channels.clone()
    };
    let info = json!({"op": "serverInfo", "name": "teleop live view", "capabilities": [],
        "supportedEncodings": [], "metadata": {}, "sessionId": format!("{}", std::process::id())});
    ws.send(Message::text(info.to_string()))?;
    let adv: Vec<Value> = channels
        .iter()
        .map(|c| {
            json!({"id": c.id, "topic": c.topic, "encoding": "json", "schemaName": c.schema_name,
                "schema": c.schema, "schemaEncoding": "jsonschema"})
        })
        .collect();
    ws.send(Message::text(json!({"op": "advertise", "channels": adv}).to_string()))?;
    tracing::info!(%peer, "live view client connected");
    // subscription id -> channel id
    let mut subs: HashMap<u32, u32> = HashMap::new();
    stream.set_read_timeout(Some(Duration::from_millis(10)))?;
    loop {
        while let Ok((ch, t, bytes)) = rx.try_recv() {
            for (&sub, _) in subs.iter().filter(|(_, &c)| c == ch) {
                ws.send(Message::binary(frame(sub, t, &bytes)))?;
            }
        }
        match ws.read() {
            Ok(Message::Text(text)) => {
                for (sub, ch) in handle(&text, &channels, &mut subs, &mut ws)? {
                    let latched = shared.lock().ok().and_then(|sh| sh.latched.get(&ch).cloned());
                    if let Some((t, bytes)) = latched {
                        ws.send(Message::binary(frame(sub, t, &bytes)))?;
                    }
                }
            }
            Ok(Message::Close(_)) => return Ok(()),
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) => return Err(e.into()),
        }
    }
}

/// The binary message-data frame.
pub fn frame(sub: u32, t_ns: u64, json: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(13 + json.len());
    b.push(0x01);
    b.extend(sub.to_le_bytes());
    b.extend(t_ns.to_le_bytes());
    b.extend_from_slice(json);
    b
}

/// Apply one client message; the new subscriptions `(id, channel)`. A message that is not
/// one gets a `status` error back naming what was wrong.
fn handle(
    text: &str,
    channels: &[Channel],
    subs: &mut HashMap<u32, u32>,
    ws: &mut WebSocket<TcpStream>,
) -> anyhow::Result<Vec<(u32, u32)>> {
    let mut added = Vec::new();
    let problem = match serde_json::from_str::<Value>(text) {
        Err(e) => Some(format!("not JSON: {e}")),
        Ok(v) => match v["op"].as_str() {
            Some("subscribe") => {
                let mut bad = None;
                for s in v["subscriptions"].as_array().into_iter().flatten() {
                    let (id, ch) = (s["id"].as_u64(), s["channelId"].as_u64());
                    match (id, ch) {
                        (Some(id), Some(ch)) if channels.iter().any(|c| u64::from(c.id) == ch) => {
                            subs.insert(id as u32, ch as u32);
                            added.push((id as u32, ch as u32));
                        }
                        _ => bad = Some(format!("subscribe {s}: no such channel (the ids are in advertise)")),
                    }
                }
                bad
            }
            Some("unsubscribe") => {
                for id in v["subscriptionIds"].as_array().into_iter().flatten().filter_map(Value::as_u64) {
                    subs.remove(&(id as u32));
                }
                None
            }
            Some(op) => Some(format!("op '{op}' is not served (subscribe, unsubscribe)")),
            None => Some("a message without 'op'".into()),
        },
    };
    if let Some(message) = problem {
        ws.send(Message::text(json!({"op": "status", "level": 2, "message": message}).to_string()))?;
    }
    Ok(added)
}
