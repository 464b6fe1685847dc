//! `teleop-router`: a site's zenoh router (a session opened in router mode routes for its clients
//! and to the other site's router), with the site's access control, and a log that says why a
//! message was refused.
//!
//! zenoh logs each access-control decision at trace level, allowed ones included (hundreds per
//! second here). The router keeps only the refusals of messages (not the evaluations zenoh makes
//! when it caches a key's permissions) and the links that match no subject, and
//! logs them at `warn` as `access control: ...`, the first of each kind at once and then at
//! counts 2, 4, 8, ... so that a rogue publisher at 100 Hz does not flood the log.

use crate::acl::{self, Site};
use crate::transport::{Mode, TransportArgs};
use anyhow::{bail, Context, Result};
use protocol::Role;
use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::Mutex;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::Layer;

const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SiteName {
    /// The master's site (master-station, sim-arm-left).
    Operator,
    /// The slave's site (slave-station, sim-arm-right).
    Remote,
}

#[derive(Debug, clap::Parser)]
#[command(name = "teleop-router", about = "A site's zenoh router, with the site's access control (deny by default)")]
pub struct RouterCli {
    /// The site whose access control this router enforces; without it the router has none
    /// (use that only on a closed test network).
    #[arg(long, value_enum)]
    pub site: Option<SiteName>,
    /// The master's arm (its keys' name) and the slave's.
    #[arg(long, default_value = "left")]
    pub master_arm: String,
    #[arg(long, default_value = "right")]
    pub slave_arm: String,
    /// Print the access-control section (JSON) this router would enforce, and exit.
    #[arg(long)]
    pub print_acl: bool,
    /// Get SIGTERM when the parent process dies (for launchers and tests).
    #[arg(long)]
    pub die_with_parent: bool,
    /// Run every thread of the router under SCHED_FIFO at this priority (set before the
    /// session opens: zenoh's threads inherit it; 0: the normal scheduler). Above the stations'
    /// loops, which would otherwise starve the poses' path. Needs root or CAP_SYS_NICE; without
    /// it the router says so and runs normally.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    pub rt_priority: u8,
    #[command(flatten)]
    pub transport: TransportArgs,
}

impl RouterCli {
    pub fn acl(&self) -> Option<serde_json::Value> {
        let (m, s) = (
            Site { role: Role::Master, arm: self.master_arm.clone() },
            Site { role: Role::Slave, arm: self.slave_arm.clone() },
        );
        self.site.map(|site| match site {
            SiteName::Operator => acl::policy(&m, &s.arm),
            SiteName::Remote => acl::policy(&s, &m.arm),
        })
    }

    pub fn config(&self) -> Result<zenoh::Config> {
        if self.transport.mode != Mode::Peer && self.transport.mode != Mode::Router {
            bail!("--mode: a router runs in router mode (leave --mode out)");
        }
        let mut t = self.transport.clone();
        t.mode = Mode::Router;
        let mut cfg = t.config()?;
        if let Some(acl) = self.acl() {
            if t.tls_cert.is_none() {
                bail!("--site: access control by identity needs mutual TLS (--tls-ca, --tls-cert, --tls-key)");
            }
            cfg.insert_json5("access_control", &acl.to_string())
                .map_err(|e| anyhow::anyhow!("access control of --site: {e}"))?;
        }
        Ok(cfg)
    }
}

/// Keeps zenoh's access-control refusals, logs them rate-limited, each with the identity of the
/// link it came on (zenoh names it when it first evaluates a link's permissions, then only its id).
#[derive(Default)]
struct Refusals {
    seen: Mutex<HashMap<String, u64>>,
    subjects: Mutex<HashMap<String, String>>,
}

struct Message(String);

impl tracing::field::Visit for Message {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl<S: tracing::Subscriber> Layer<S> for Refusals {
    fn on_event(&self, event: &tracing::Event<'_>, _: tracing_subscriber::layer::Context<'_, S>) {
        let mut m = Message(String::new());
        event.record(&mut m);
        // "<zid> on <subject> is (un)authorized to ...": remember who <zid> is
        if let Some((zid, rest)) = m.0.split_once(" on ") {
            if let Some((subject, _)) = rest.split_once(" is ") {
                if !zid.contains(' ') && subject.contains('+') {
                    let mut subjects = self.subjects.lock().unwrap_or_else(|p| p.into_inner());
                    subjects.entry(zid.to_string()).or_insert_with(|| subject.to_string());
                }
            }
        }
        // only decisions on messages: zenoh also evaluates every message kind for each key
        // when it first caches a key's permissions, and those are not refusals of anything
        let refused = (m.0.starts_with("Using cached result") && m.0.contains("is unauthorized"))
            || m.0.contains("did not match any configured ACL subject");
        if !refused {
            return;
        }
        let mut text = m.0.replace("Using cached result: ", "");
        if let Some((zid, rest)) = text.split_once(' ') {
            let subjects = self.subjects.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(subject) = subjects.get(zid) {
                text = format!("{zid} on {subject} {rest}");
            }
        }
        let n = {
            let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
            let n = seen.entry(text.clone()).or_insert(0);
            *n += 1;
            *n
        };
        if n.is_power_of_two() {
            tracing::warn!(target: "teleop_router", times = n, "access control: {text}");
        }
    }
}

fn init_logging() {
    use tracing_subscriber::{filter::Targets, fmt, EnvFilter};
    let default = "warn,teleop_router=info,zenoh::net::routing::hat=error";
    let env = EnvFilter::try_from_default_env().unwrap_or_else(|_| default.into());
    let refusals = Refusals::default().with_filter(Targets::new().with_target(ACL_TARGET, tracing::Level::TRACE));
    let _ = tracing_subscriber::registry()
        .with(fmt::layer().with_writer(std::io::stderr).with_filter(env))
        .with(refusals)
        .try_init();
}

/// The whole of `teleop-router`.
pub fn router_main() -> Result<()> {
    use clap::Parser;
    let cli = RouterCli::parse();
    if cli.print_acl {
        let acl = cli.acl().context("--print-acl needs --site")?;
        println!("{}", serde_json::to_string_pretty(&acl)?);
        return Ok(());
    }
    init_logging();
    let cfg = cli.config()?;
    // first: every thread started after (the signal handler's, zenoh's) inherits it
    let rt_priority = crate::timing::loop_priority(cli.rt_priority);
    let stop = crate::cli::shutdown_flag(cli.die_with_parent)?;
    let session =
        zenoh::Wait::wait(zenoh::open(cfg)).map_err(|e| anyhow::anyhow!("zenoh: cannot open the router: {e}"))?;
    tracing::info!(
        target: "teleop_router",
        zid = %session.zid(),
        site = ?cli.site,
        listen = ?cli.transport.listen,
        connect = ?cli.transport.connect,
        rt_priority,
        "router up"
    );
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let _ = zenoh::Wait::wait(session.close());
    Ok(())
}
