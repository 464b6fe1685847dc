//! `sim-arm`: a simulated PR2 arm standing in for the hardware, over Zenoh.

use anyhow::ensure;
use clap::Parser;
use teleop_zenoh::cli;

#[derive(Parser)]
#[command(name = "sim-arm", about = "A simulated PR2 arm (dynamics, joint controller, hand or object) over Zenoh")]
struct Cli {
    /// Which arm; must match the file's `side` (a guard against starting the wrong file).
    #[arg(long)]
    arm: Option<itasc::pr2::Side>,
    #[command(flatten)]
    process: cli::ProcessArgs,
}

fn main() -> anyhow::Result<()> {
    cli::init_logging();
    let c = Cli::parse();
    let args = &c.process;
    let cfg: sim_arm::ArmProcessConfig = cli::load_toml(&args.config, sim_arm::ArmProcessConfig::validate)?;
    if let Some(side) = c.arm {
        ensure!(
            side == cfg.side,
            "--arm {} but {} is for the {} arm",
            side.name(),
            args.config.display(),
            cfg.side.name()
        );
    }
    let node = sim_arm::ArmNode::new(cfg.build()?);
    let me = format!("sim-arm-{}", cfg.side.name());
    let (z, shutdown, agreed) = cli::start(args, &cfg.session, &me, &cfg.run)?;
    let _alive = teleop_zenoh::net::alive(&z, protocol::keys::alive(&cfg.session, &me))?;
    let Some(agreed) = agreed else { return Ok(()) };
    let file = cli::trace_file(args, &cfg.session, &agreed.clock);
    let rt_priority = teleop_zenoh::timing::loop_priority(args.rt_priority);
    let _awake = args.cpu_latency_us.and_then(teleop_zenoh::idle::CpuLatency::hold);
    let mut report = teleop_zenoh::arm_loop::run(&cfg, node, &z, agreed.clock, &shutdown, file, args.timing_window)?;
    report.rt_priority = rt_priority;
    cli::write_report(&report, args)
}
