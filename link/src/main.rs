//! `teleop-link`: the link service between two sites (`run`), and its remote control (`ctl`).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use link::control::{Command, Entry};
use link::lane::LinkSettings;
use link::relay::Link;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "teleop-link",
    about = "A user-space TCP relay between two sites: delay, jitter, loss, bandwidth, partitions"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Relay every connection on --listen to --upstream through the link's faults.
    Run(RunArgs),
    /// Send one command to a running link: cut, heal, show, set key=value ...
    Ctl {
        /// The link's control address.
        #[arg(long, default_value = "127.0.0.1:7070")]
        control: String,
        /// The command's words, e.g. `set delay_ms=50 jitter_ms=5`.
        #[arg(required = true, num_args = 1..)]
        command: Vec<String>,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// Address to accept connections on.
    #[arg(long, default_value = "127.0.0.1:7447")]
    listen: String,
    /// Address (host:port) each accepted connection is relayed to.
    #[arg(long)]
    upstream: String,
    /// Relay UDP datagrams (zenoh's QUIC) instead of TCP connections.
    #[arg(long)]
    udp: bool,
    /// Control port (line commands); keep it on loopback.
    #[arg(long, default_value = "127.0.0.1:7070")]
    control: String,
    #[arg(long, default_value_t = 0.0)]
    delay_ms: f64,
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Probability that a chunk pays one retransmission timeout (200 ms), holding those behind it.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Bandwidth limit each way, kbit/s (0: none).
    #[arg(long, default_value_t = 0.0)]
    rate_kbps: f64,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The run's epoch (Unix s): the schedule and the event log are in run time from it.
    #[arg(long)]
    epoch_unix: Option<f64>,
    /// A timed command, SECONDS:COMMAND in run time (needs --epoch-unix), e.g. `20:cut` (repeatable).
    #[arg(long = "at", value_name = "S:COMMAND")]
    at: Vec<Entry>,
    /// More timed commands from a file, one `S:COMMAND` per line (`#` comments, blank lines).
    #[arg(long, value_name = "FILE")]
    schedule: Option<PathBuf>,
    /// Write the link's report (JSON: settings, per-direction counters, events) here on exit.
    #[arg(long)]
    report: Option<PathBuf>,
}

fn main() -> Result<()> {
    let default = "info";
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| default.into()))
        .with_writer(std::io::stderr)
        .try_init();
    match Cli::parse().cmd {
        Cmd::Ctl { control, command } => {
            let text = command.join(" ");
            Command::parse(&text)?;
            println!("{}", link::send(&control, &text)?);
            Ok(())
        }
        Cmd::Run(a) => run(a),
    }
}

fn run(a: RunArgs) -> Result<()> {
    let settings = LinkSettings {
        delay_ms: a.delay_ms,
        jitter_ms: a.jitter_ms,
        loss: a.loss,
        rate_kbps: a.rate_kbps,
        ..Default::default()
    };
    settings.validate()?;
    let mut at = a.at;
    if let Some(p) = &a.schedule {
        let text = std::fs::read_to_string(p).with_context(|| format!("--schedule {}", p.display()))?;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            at.push(line.parse().with_context(|| format!("{} line {}", p.display(), i + 1))?);
        }
    }
    if !at.is_empty() && a.epoch_unix.is_none() {
        anyhow::bail!("--at needs --epoch-unix: the schedule is in the run's time");
    }
    // bind both before anything starts, so that a bad address leaves nothing half-started
    enum Listener {
        Tcp(TcpListener),
        Udp(std::net::UdpSocket),
    }
    let listener = if a.udp {
        Listener::Udp(std::net::UdpSocket::bind(&a.listen).with_context(|| format!("--listen {} (udp)", a.listen))?)
    } else {
        Listener::Tcp(TcpListener::bind(&a.listen).with_context(|| format!("--listen {}", a.listen))?)
    };
    let control = TcpListener::bind(&a.control).with_context(|| format!("--control {}", a.control))?;
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::Relaxed)).context("installing the signal handler")?;
    let link = Link::new(settings, a.seed, a.epoch_unix);
    tracing::info!(listen = %a.listen, upstream = %a.upstream, control = %a.control, ?settings, "link: running");
    let (l1, l2, l3) = (link.clone(), link.clone(), link.clone());
    let upstream = a.upstream.clone();
    std::thread::spawn(move || match listener {
        Listener::Tcp(l) => link::relay::serve(l, upstream, l1),
        Listener::Udp(s) => link::udp::serve(s, upstream, l1),
    });
    std::thread::spawn(move || link::serve_control(control, l2));
    std::thread::spawn(move || link::run_schedule(at, l3));
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    if let Some(p) = &a.report {
        std::fs::write(p, serde_json::to_string_pretty(&link.report())? + "\n")
            .with_context(|| format!("writing the report {}", p.display()))?;
    }
    Ok(())
}
