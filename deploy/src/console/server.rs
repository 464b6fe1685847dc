//! The console's web server: the page at `/` (embedded), its WebSocket at `/ws`. One browser
//! tab is the operator (the first to connect, until it closes); the others watch, and their
//! inputs are refused with a message. The state goes to every tab 50 times a second; each
//! input is applied through [`super::Commands`] (the session's keys) and answered on error.

use super::input::{parse, Input};
use super::view::{snapshot, Shared};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tungstenite::Message;

const PAGE: &str = include_str!("page.html");

/// What the server shares with its connections.
pub struct Hub {
    pub seen: Shared,
    pub commands: Mutex<super::Commands>,
    pub stiffness: f64,
    pub object: Option<([f64; 3], [f64; 3])>,
    pub anchor: [f64; 3],
    /// The id of the operator's connection (0: none).
    operator: AtomicU64,
    next_id: AtomicU64,
    pub stop: AtomicBool,
    pub refused: AtomicU64,
}

impl Hub {
    pub fn new(
        seen: Shared,
        commands: super::Commands,
        stiffness: f64,
        object: Option<([f64; 3], [f64; 3])>,
        anchor: [f64; 3],
    ) -> Self {
        Hub {
            seen,
            commands: Mutex::new(commands),
            stiffness,
            object,
            anchor,
            operator: AtomicU64::new(0),
            next_id: AtomicU64::new(1),
            stop: AtomicBool::new(false),
            refused: AtomicU64::new(0),
        }
    }
}

/// Bind `addr` and serve until `hub.stop`.
pub fn serve(addr: &str, hub: Arc<Hub>) -> anyhow::Result<SocketAddr> {
    let listener = TcpListener::bind(addr).map_err(|e| anyhow::anyhow!("console {addr}: cannot bind: {e}"))?;
    let local = listener.local_addr()?;
    std::thread::Builder::new().name("console-accept".into()).spawn(move || {
        for stream in listener.incoming().flatten() {
            if hub.stop.load(Ordering::Relaxed) {
                break;
            }
            let hub = hub.clone();
            let _ = std::thread::Builder::new().name("console-conn".into()).spawn(move || {
                if let Err(e) = connection(stream, &hub) {
                    tracing::info!("console connection: {e}");
                }
            });
        }
    })?;
    Ok(local)
}

fn connection(mut stream: TcpStream, hub: &Hub) -> anyhow::Result<()> {
    let mut head = [0u8; 512];
    let n = stream.peek(&mut head)?;
    let line = String::from_utf8_lossy(&head[..n]);
    if line.starts_with("GET /ws") {
        return websocket(stream, hub);
    }
    // a plain request: read its head, answer the page or 404
    let mut buf = vec![0u8; 8192];
    let _ = stream.read(&mut buf)?;
    let (status, kind, body) = if line.starts_with("GET / ") || line.starts_with("GET /index.html ") {
        ("200 OK", "text/html; charset=utf-8", PAGE.as_bytes())
    } else {
        ("404 Not Found", "text/plain", &b"not found"[..])
    };
    write!(stream, "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n", body.len())?;
    stream.write_all(body)?;
    Ok(())
}

fn websocket(stream: TcpStream, hub: &Hub) -> anyhow::Result<()> {
    stream.set_nodelay(true)?;
    let mut ws = tungstenite::accept(stream.try_clone()?).map_err(|e| anyhow::anyhow!("handshake: {e}"))?;
    let id = hub.next_id.fetch_add(1, Ordering::Relaxed);
    let _ = hub.operator.compare_exchange(0, id, Ordering::SeqCst, Ordering::SeqCst);
    stream.set_read_timeout(Some(Duration::from_millis(5)))?;
    let period = Duration::from_millis(20);
    let mut next = Instant::now();
    let result = (|| -> anyhow::Result<()> {
        loop {
            if hub.stop.load(Ordering::Relaxed) {
                let _ = ws.close(None);
                return Ok(());
            }
            if Instant::now() >= next {
                next += period;
                let operator = hub.operator.load(Ordering::SeqCst) == id;
                let mut state = {
                    let s = hub.seen.lock().map_err(|_| anyhow::anyhow!("poisoned"))?;
                    snapshot(&s, operator, hub.stiffness, hub.object)
                };
                state["anchor"] = serde_json::json!(hub.anchor);
                ws.send(Message::text(state.to_string()))?;
            }
            match ws.read() {
                Ok(Message::Text(text)) => {
                    let reply = apply(hub, id, &text);
                    if let Some(r) = reply {
                        ws.send(Message::text(r.to_string()))?;
                    }
                }
                Ok(Message::Close(_)) => return Ok(()),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                Err(e) => return Err(e.into()),
            }
        }
    })();
    // the operator's tab closed: the next tab to connect operates
    let _ = hub.operator.compare_exchange(id, 0, Ordering::SeqCst, Ordering::SeqCst);
    result
}

/// Apply one page message; the reply to send back, if any.
fn apply(hub: &Hub, id: u64, text: &str) -> Option<serde_json::Value> {
    let err = |m: String| {
        hub.refused.fetch_add(1, Ordering::Relaxed);
        Some(serde_json::json!({"op": "error", "message": m}))
    };
    let input = match parse(text) {
        Ok(i) => i,
        Err(e) => return err(e),
    };
    if let Input::Ping { id: ping } = input {
        let t = hub.seen.lock().map(|s| s.t).unwrap_or(0.0);
        return Some(serde_json::json!({"op": "pong", "id": ping, "t": t}));
    }
    if hub.operator.load(Ordering::SeqCst) != id {
        return err("another tab is the operator: this one watches".into());
    }
    let Ok(mut c) = hub.commands.lock() else { return err("the console's commands are unavailable".into()) };
    let applied = match input {
        Input::Target { p, clamped } => c.target(&hub.seen, p, clamped),
        Input::Reset => c.target(&hub.seen, [0.0; 3], false),
        Input::Clutch { on } => c.clutch(&hub.seen, on),
        Input::Channel { latency_ms, jitter_ms, loss } => c.channel(&hub.seen, latency_ms, jitter_ms, loss),
        Input::Passivity { scheme } => c.passivity(scheme),
        Input::Record { on } => match hub.seen.lock().map(|mut s| s.record(on)) {
            Ok(true) => Ok(()),
            Ok(false) => Err(anyhow::anyhow!("a recording is {} already", if on { "running" } else { "stopped" })),
            Err(_) => Err(anyhow::anyhow!("the console's state is unavailable")),
        },
        Input::Ping { .. } => Ok(()),
    };
    match applied {
        Ok(()) => None,
        Err(e) => err(format!("{e:#}")),
    }
}
