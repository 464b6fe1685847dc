//! `sim-arm`: a simulated PR2 arm standing in for the hardware, over Zenoh.

use clap::Parser;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "sim-arm", about = "A simulated PR2 arm (dynamics, joint controller, hand or object) over Zenoh")]
struct Cli {
    /// The arm's configuration (TOML; `teleop plan` writes one).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Which arm; must match the file's `side` (a guard against starting the wrong file).
    #[arg(long)]
    arm: Option<itasc::pr2::Side>,
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
    #[arg(long, value_name = "FILE")]
    report: Option<PathBuf>,
    #[command(flatten)]
    transport: station::net::TransportArgs,
}

fn main() -> anyhow::Result<()> {
    station::cli::init_logging();
    let cli = Cli::parse();
    let cfg = sim_arm::process::ArmProcessConfig::load(&cli.config).map_err(anyhow::Error::msg)?;
    if let Some(side) = cli.arm {
        anyhow::ensure!(side == cfg.side, "--arm {side:?} but {} is for the {:?} arm", cli.config.display(), cfg.side);
    }
    let arm = cfg.build().map_err(anyhow::Error::msg)?;
    let shutdown = station::cli::shutdown_flag(true)?;
    let session = cli.transport.open()?;
    let (trace, report) = sim_arm::process::run(&cfg, arm, &session, shutdown)?;
    station::cli::write_outputs(&trace, &report, &cli.trace, &cli.report)
}
