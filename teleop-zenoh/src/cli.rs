//! What every process binary shares: flags, reading its file, logging, signals, the run's
//! clock, writing its outputs.

use crate::clock::{self, Agreed};
use crate::net::TransportArgs;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Outputs and process-control flags shared by every process binary.
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// The process's configuration (TOML; `teleop plan` writes one).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Write the trace here (CSV, one row per cycle), as it runs: a killed process leaves it up
    /// to about a second before; one restarted into the same run appends to it.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Write the report (JSON: counters, timing, whether the run was cut short) here on exit.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Get SIGTERM when the parent process dies (Linux). The `teleop` launcher passes it so that
    /// a killed launcher leaves no orphans; leave it off when starting a process by hand
    /// (`nohup ... &` from a shell that then exits would otherwise end it).
    #[arg(long)]
    pub die_with_parent: bool,
    /// Run the loop thread under SCHED_FIFO at this priority (1..=99; 0: the normal scheduler).
    /// Needs root or CAP_SYS_NICE; without it the process says so and runs normally.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    pub rt_priority: u8,
    /// Put every thread of the process under SCHED_FIFO at this priority, zenoh's receive and
    /// transmit threads too (set before the session opens: the threads it starts inherit it);
    /// the loop thread then goes to `--rt-priority`. 0: only the loop thread is real-time.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    pub rt_threads_priority: u8,
    /// Hold the CPUs' idle-exit latency at this many µs while the loop runs (Linux PM QoS,
    /// `/dev/cpu_dma_latency`; 0: the idle loop polls, no CPU halts). Absent: the CPUs idle as
    /// they like. Needs root; without it the process says so and runs on.
    #[arg(long, value_name = "US")]
    pub cpu_latency_us: Option<u32>,
    /// Print the loop's timing and resident memory to stderr every S seconds (`[timing] ...`
    /// lines; 0: never).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub timing_window: f64,
    #[command(flatten)]
    pub transport: TransportArgs,
}

/// Logging to stderr, `RUST_LOG` or `warn`. zenoh's peer-routing warning "Gossip is disabled"
/// is silenced: with `--no-multicast-scouting` gossip is off on purpose (explicit endpoints).
pub fn init_logging() {
    let default = "warn,zenoh::net::routing::hat::peer=error";
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| default.into()))
        .with_writer(std::io::stderr)
        .try_init();
}

/// Read a process's TOML file; every error names the file (and the key, from `check`).
pub fn load_toml<T, E>(path: &Path, check: impl FnOnce(&T) -> Result<(), E>) -> Result<T>
where
    T: serde::de::DeserializeOwned,
    E: std::error::Error + Send + Sync + 'static,
{
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let cfg: T = toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    check(&cfg).with_context(|| format!("{}", path.display()))?;
    Ok(cfg)
}

/// A flag set on SIGINT / SIGTERM; with `die_with_parent`, SIGTERM also comes when the parent dies.
pub fn shutdown_flag(die_with_parent: bool) -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || f.store(true, Ordering::Relaxed)).context("installing the signal handler")?;
    if die_with_parent {
        #[cfg(target_os = "linux")]
        // SAFETY: prctl with PR_SET_PDEATHSIG only sets a signal number for this process.
        unsafe {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
        }
    }
    Ok(flag)
}

/// Open the session and agree on the run's clock; `None` when stopped while waiting.
pub fn start(
    args: &ProcessArgs,
    session: &str,
    me: &str,
    timing: &protocol::RunTiming,
) -> Result<(zenoh::Session, Arc<AtomicBool>, Option<Agreed>)> {
    anyhow::ensure!(
        args.timing_window.is_finite() && args.timing_window >= 0.0,
        "--timing-window {}: must be a number of seconds >= 0 (0: never)",
        args.timing_window
    );
    // before any thread starts (the signal handler's, zenoh's): they inherit the policy
    let _ = crate::timing::loop_priority(args.rt_threads_priority);
    let shutdown = shutdown_flag(args.die_with_parent)?;
    let z = args.transport.open()?;
    let agreed = clock::agree(&z, session, me, timing, &shutdown)?;
    Ok((z, shutdown, agreed))
}

/// The trace file `--trace` names, streamed as the process runs (see [`crate::tracefile`]).
pub fn trace_file(args: &ProcessArgs, session: &str, clock: &crate::RunClock) -> Option<crate::tracefile::TraceFile> {
    args.trace.as_deref().map(|p| crate::tracefile::TraceFile::new(p, session, clock.epoch_unix))
}

/// Write the report (the trace is the [`crate::tracefile::TraceFile`]'s).
pub fn write_report(report: &impl serde::Serialize, args: &ProcessArgs) -> Result<()> {
    if let Some(p) = &args.report {
        std::fs::write(p, serde_json::to_string_pretty(report)? + "\n")
            .with_context(|| format!("writing report {}", p.display()))?;
    }
    Ok(())
}

/// `master-station` and `slave-station`: flags.
#[derive(Debug, clap::Parser)]
pub struct StationCli {
    #[command(flatten)]
    pub process: ProcessArgs,
}

/// The whole of a station binary: parse, load, build, open, agree on the clock, run, write.
pub fn station_main(
    name: &'static str,
    build: impl FnOnce(&station::StationProcessConfig) -> Result<station::Station>,
) -> Result<()> {
    use clap::{CommandFactory, FromArgMatches};
    init_logging();
    let about = format!("The {name}: its iTaSC controller and simulated robot, over Zenoh");
    let matches = StationCli::command().name(name).bin_name(name).about(about).get_matches();
    let cli = StationCli::from_arg_matches(&matches)?;
    let args = &cli.process;
    let cfg: station::StationProcessConfig = load_toml(&args.config, station::StationProcessConfig::validate)?;
    let node = station::StationNode::new(build(&cfg)?, cfg.node_settings());
    let (z, shutdown, agreed) = start(args, &cfg.session, name, &cfg.run)?;
    let _alive = crate::net::alive(&z, protocol::keys::alive(&cfg.session, name))?;
    let Some(agreed) = agreed else { return Ok(()) };
    let file = trace_file(args, &cfg.session, &agreed.clock);
    let rt_priority = crate::timing::loop_priority(args.rt_priority);
    let _awake = args.cpu_latency_us.and_then(crate::idle::CpuLatency::hold);
    let mut report = crate::station_loop::run(&cfg, node, &z, agreed.clock, &shutdown, file, args.timing_window)?;
    report.rt_priority = rt_priority;
    write_report(&report, args)
}
