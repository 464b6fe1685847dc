//! What every process binary shares: flags, logging, signal handling, and leaving no orphan.

use crate::net::TransportArgs;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Flags of `master-station` and `slave-station`.
#[derive(Debug, clap::Parser)]
pub struct StationCli {
    /// The station's configuration (TOML; `teleop plan` writes one).
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    /// Write the trace (CSV) here on exit.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Write the report (JSON) here on exit.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    #[command(flatten)]
    pub transport: TransportArgs,
}

pub fn init_logging() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .try_init();
}

/// A flag set on SIGINT / SIGTERM. With `die_with_parent`, the process also gets SIGTERM when
/// the process that started it dies, so a killed launcher leaves no orphans (Linux).
pub fn shutdown_flag(die_with_parent: bool) -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    ctrlc::set_handler(move || f.store(true, Ordering::Relaxed))?;
    if die_with_parent {
        #[cfg(target_os = "linux")]
        // SAFETY: prctl with PR_SET_PDEATHSIG only sets a signal number for this process.
        unsafe {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
        }
    }
    Ok(flag)
}

pub fn write_outputs(
    trace: &crate::trace::Trace,
    report: &impl serde::Serialize,
    cli_trace: &Option<PathBuf>,
    cli_report: &Option<PathBuf>,
) -> anyhow::Result<()> {
    if let Some(p) = cli_trace {
        trace.write_csv(p).map_err(|e| anyhow::anyhow!("writing trace {}: {e}", p.display()))?;
    }
    if let Some(p) = cli_report {
        std::fs::write(p, serde_json::to_string_pretty(report)? + "\n")
            .map_err(|e| anyhow::anyhow!("writing report {}: {e}", p.display()))?;
    }
    Ok(())
}

/// The whole of a station binary: parse, open, run, write.
pub fn station_main(
    build: impl FnOnce(&crate::process::StationProcessConfig) -> anyhow::Result<crate::Station>,
) -> anyhow::Result<()> {
    use clap::Parser;
    init_logging();
    let cli = StationCli::parse();
    let cfg = crate::process::StationProcessConfig::load(&cli.config).map_err(anyhow::Error::msg)?;
    let station = build(&cfg)?;
    let shutdown = shutdown_flag(true)?;
    let session = cli.transport.open()?;
    let (trace, report) = crate::process::run(&cfg, station, &session, shutdown)?;
    write_outputs(&trace, &report, &cli.trace, &cli.report)?;
    Ok(())
}
