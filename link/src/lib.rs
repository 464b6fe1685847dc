//! The link service: a user-space TCP relay that stands for the network between two sites. It
//! adds delay, jitter, retransmission-like loss and a bandwidth limit, and can cut the link; it
//! relays TCP ([`relay`]) or UDP ([`udp`], for QUIC); it is seeded, and its settings change while it runs, from its control port or a schedule in the
//! run's time. (This kernel has no netem: the faults are made here, in user space.)

pub mod control;
pub mod lane;
pub mod relay;
pub mod udp;

use control::{Command, Entry};
use relay::Link;
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::sync::Arc;

/// Answer commands on the control port, one per line: `ok {settings}` or `error: ...`.
pub fn serve_control(listener: TcpListener, link: Arc<Link>) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        let link = link.clone();
        std::thread::spawn(move || {
            let Ok(mut out) = stream.try_clone() else { return };
            for line in BufReader::new(stream).lines() {
                let Ok(line) = line else { break };
                if line.trim().is_empty() {
                    continue;
                }
                let answer = match Command::parse(&line) {
                    Ok(cmd) => match link.command(&cmd, line.trim(), "control") {
                        Ok(s) => format!("ok {}", serde_json::to_string(&s).unwrap_or_default()),
                        Err(e) => format!("error: {e}"),
                    },
                    Err(e) => format!("error: {e}"),
                };
                if writeln!(out, "{answer}").is_err() {
                    break;
                }
            }
        });
    }
}

/// Run the schedule: each entry at its run time (needs the link's epoch).
pub fn run_schedule(mut entries: Vec<Entry>, link: Arc<Link>) {
    entries.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    for e in entries {
        loop {
            let wait = e.at_s - link.log_time();
            if wait <= 0.0 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_secs_f64(wait.min(0.01)));
        }
        if let Err(err) = link.command(&e.cmd, &e.text, "schedule") {
            tracing::error!("link schedule entry '{}': {err}", e.text);
        }
    }
}

/// Send one command to a running link's control port; its answer.
pub fn send(control: &str, command: &str) -> anyhow::Result<String> {
    use anyhow::Context;
    let mut s = std::net::TcpStream::connect(control)
        .with_context(|| format!("connecting to the link's control port {control}"))?;
    s.set_read_timeout(Some(std::time::Duration::from_secs(5)))?;
    writeln!(s, "{command}")?;
    let mut line = String::new();
    BufReader::new(s).read_line(&mut line).context("reading the link's answer")?;
    let line = line.trim().to_string();
    if let Some(e) = line.strip_prefix("error: ") {
        anyhow::bail!("{e}");
    }
    Ok(line)
}
