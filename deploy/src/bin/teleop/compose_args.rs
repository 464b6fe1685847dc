//! `teleop compose`'s flags and the request they make.

use super::ConfigArgs;
use anyhow::Result;
use deploy::compose::ComposeFault;
use setup::{RunRequest, Scenario};
use std::path::PathBuf;

// (its help text is the `Compose` subcommand's, in teleop.rs)
#[derive(clap::Args)]
pub struct ComposeArgs {
    pub scenario: Scenario,
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// One-way delay in the link service between the sites, ms (the application channel is
    /// `--set channel.to_slave.latency_ms=...`).
    #[arg(long, value_name = "L", default_value_t = 0.0)]
    pub link_delay_ms: f64,
    /// The link's jitter, ms: each datagram's delay uniform on [L - J, L + J] (it may reorder),
    /// as the injected channel's.
    #[arg(long, value_name = "J", default_value_t = 0.0)]
    pub link_jitter_ms: f64,
    /// Probability that a datagram on the link is dropped (the sites' QUIC runs over UDP; the
    /// poses ride its datagrams, so a loss costs that pose alone, as on the injected channel).
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    pub link_loss: f64,
    /// Bandwidth limit of the link each way, kbit/s (0: none).
    #[arg(long, value_name = "KBPS", default_value_t = 0.0)]
    pub link_rate_kbps: f64,
    /// The link's random seed.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub link_seed: u64,
    /// Cut the link at S (run time) ...
    #[arg(long, value_name = "S", requires = "partition_for")]
    pub partition_at: Option<f64>,
    /// ... for S seconds.
    #[arg(long, value_name = "S", requires = "partition_at")]
    pub partition_for: Option<f64>,
    /// Freeze the link at S (run time): nothing leaves, nothing is dropped ...
    #[arg(long, value_name = "S", requires = "freeze_for")]
    pub freeze_at: Option<f64>,
    /// ... for S seconds; then what waited leaves at once, in order.
    #[arg(long, value_name = "S", requires = "freeze_at")]
    pub freeze_for: Option<f64>,
    /// Kill SERVICE (SIGKILL) at S and start it again --down-for later (repeatable).
    #[arg(long, value_name = "SERVICE@S")]
    pub kill: Vec<String>,
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub down_for: f64,
    /// Restart a router (--router) at S.
    #[arg(long, value_name = "S")]
    pub restart_router_at: Option<f64>,
    #[arg(long, default_value = "router-remote")]
    pub router: String,
    #[command(flatten)]
    pub cfg: ConfigArgs,
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the whole summary.json at the end (default: a short summary).
    #[arg(long)]
    pub json: bool,
}

impl ComposeArgs {
    /// The faults the flags ask for.
    fn faults(&self) -> Result<Vec<ComposeFault>> {
        let mut v = Vec::new();
        if let (Some(at), Some(len)) = (self.partition_at, self.partition_for) {
            v.push(ComposeFault::Partition { at, len });
        }
        if let (Some(at), Some(len)) = (self.freeze_at, self.freeze_for) {
            v.push(ComposeFault::Freeze { at, len });
        }
        for k in &self.kill {
            let (service, at) = deploy::compose::parse_at(k)?;
            v.push(ComposeFault::Kill { service, at, down_for: self.down_for });
        }
        if let Some(at) = self.restart_router_at {
            v.push(ComposeFault::RestartRouter { router: self.router.clone(), at });
        }
        Ok(v)
    }

    pub fn request(self) -> Result<deploy::compose::ComposeRequest> {
        let faults = self.faults()?;
        let mut run = RunRequest::new(self.scenario);
        run.driver = setup::Driver::Compose;
        run.duration_s = self.duration;
        run.config = self.cfg.config;
        run.sets = self.cfg.sets;
        run.progress = true;
        Ok(deploy::compose::ComposeRequest {
            run,
            link: link::lane::LinkSettings {
                delay_ms: self.link_delay_ms,
                jitter_ms: self.link_jitter_ms,
                loss: self.link_loss,
                rate_kbps: self.link_rate_kbps,
                cut: false,
                frozen: false,
            },
            link_seed: self.link_seed,
            faults,
            console: None,
        })
    }
}
