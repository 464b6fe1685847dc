//! `teleop`: run the paper's experiments, print the configuration, inspect an arm model.

use anyhow::Result;
use clap::{Parser, Subcommand};
use deploy::commands::{self, emit, out_dir};
use setup::{RunRequest, Scenario, TeleopConfig};
use std::path::PathBuf;

#[path = "teleop/compose_args.rs"]
mod compose_args;
#[path = "teleop/console_args.rs"]
mod console_args;
#[path = "teleop/run_args.rs"]
mod run_args;

#[derive(Parser)]
#[command(name = "teleop", about = "Bilateral teleoperation of two PR2 arms with iTaSC", version)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Args)]
struct ConfigArgs {
    /// TOML configuration file (keys as printed by `teleop config`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one key, e.g. `--set loops.a.kp=10` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ClutchState {
    On,
    Off,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario and write summary.json, trace.csv and plots to DIR.
    Run(run_args::RunArgs),
    /// Drive the master arm yourself from a web page: the scenario's processes with the hand
    /// live, the page on 127.0.0.1:8080 (README "Console").
    Console(console_args::ConsoleArgs),
    /// Write the processes' configuration files for a scenario (to start them by hand, e.g. on
    /// separate machines): sim-arm-left.toml, master-station.toml, and with a slave
    /// sim-arm-right.toml, slave-station.toml. They agree on the run's epoch when all are up.
    Plan {
        scenario: Scenario,
        /// Session name: the key-expression namespace of this teleoperation pair.
        #[arg(long, default_value = "lab")]
        session: String,
        /// Every process stops S seconds after the agreed epoch (default: run until Ctrl-C).
        #[arg(long, value_name = "S", default_value_t = 0.0)]
        duration: f64,
        /// The run's epoch, a Unix time (s); 0: the processes agree on one when they are all
        /// up. `channel.slave_clock_ms` needs one (the slave host's files get it shifted).
        #[arg(long, value_name = "T", default_value_t = 0.0)]
        epoch_unix: f64,
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Run a scenario on the two-site docker-compose stack (deploy/compose.yaml): each site's
    /// arm, station and router on its own network, the routers joined through the link service,
    /// mutual TLS and access control; faults on a schedule. Writes summary.json ("driver":
    /// "compose", the link's report, what each fault did), trace.csv, positions_forces.png,
    /// faults.png and the containers' files and logs under processes/.
    Compose(compose_args::ComposeArgs),
    /// Run a scenario over a grid of one-way latencies (× seeds × `--vary` values): one run
    /// per point, each with its folder and summary.json, then sweep.csv, sweep.md and sweep.png.
    Sweep {
        scenario: Scenario,
        /// One-way latencies, ms, both directions: of the application channel (`--driver
        /// in-process`, `processes`) or of the link service (`--driver compose`), as `sweep.csv`'s
        /// `latency_ms` says.
        #[arg(long, value_delimiter = ',', default_value = "0,5,10,20,50,100,200")]
        latencies_ms: Vec<f64>,
        /// Jitter and loss, of the same channel or link: each value a grid dimension. With
        /// `--jitter-frac`, each jitter is that fraction of the point's latency instead.
        #[arg(long, value_name = "J1,J2,...", value_delimiter = ',', default_value = "0")]
        jitter_ms: Vec<f64>,
        #[arg(long, value_name = "F1,F2,...", value_delimiter = ',')]
        jitter_frac: Vec<f64>,
        #[arg(long, value_name = "P1,P2,...", value_delimiter = ',', default_value = "0")]
        loss: Vec<f64>,
        /// Seeds 1..=N per point.
        #[arg(long, value_name = "N", default_value_t = 1)]
        seeds: u64,
        /// A further grid dimension, e.g. `--vary loops.b.weight=1,0.5,0.1` (repeatable).
        #[arg(long, value_name = "KEY=V1,V2,...")]
        vary: Vec<setup::grid::Vary>,
        #[arg(long, value_name = "S")]
        duration: Option<f64>,
        #[arg(long, value_name = "R")]
        rate_hz: Option<f64>,
        /// in-process: virtual time, points in parallel; processes: the four processes over
        /// Zenoh on loopback, one point after the other; compose: the docker-compose stack, the
        /// delay in the link service.
        #[arg(long, value_name = "DRIVER", default_value = "in-process")]
        driver: setup::Driver,
        /// In-process points at once (default: the machine's cores).
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        #[command(flatten)]
        cfg: ConfigArgs,
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// N independent pairs (sessions), each with its four processes, through one router on
    /// loopback or through the compose stack's two routers and link; one summary per pair, then
    /// fleet.json, fleet.md and fleet.png (pose age, teleop error, jitter, CPU per process, the
    /// link's bytes per pair, the routers' CPU).
    Fleet(deploy::fleet::FleetArgs),
    /// The fault matrix as processes on loopback: each process frozen (SIGSTOP) for 0.3, 1 and
    /// 3 s, busy threads beside the pair, a link stall; in motion and contact, 100 Hz and 1 kHz.
    /// Writes faults.md, faults.json and faults.png.
    Faults(deploy::faults::FaultsArgs),
    /// Press (`on`) or release (`off`) the clutch of a running session: one command on its
    /// clutch key (`teleop/<session>/cmd/clutch`), to both stations. While pressed the master
    /// moves freely and the slave holds; on release the master takes the offset anew.
    Clutch {
        #[arg(value_enum)]
        state: ClutchState,
        /// The session of the stations (as in `teleop plan --session`).
        #[arg(long, default_value = "lab")]
        session: String,
        /// Give up when no station subscribes within this long, s.
        #[arg(long, default_value_t = 5.0)]
        timeout: f64,
        #[command(flatten)]
        transport: teleop_zenoh::TransportArgs,
    },
    /// The real processes at 1 kHz for a long time without traces; every window each process's
    /// resident memory, step time and jitter (soak.csv, soak.png, soak.json). Fails on memory growth.
    Soak {
        #[arg(long, default_value_t = 60.0)]
        minutes: f64,
        #[arg(long, default_value_t = 60.0)]
        window_s: f64,
        #[arg(long, default_value_t = 1000.0)]
        rate_hz: f64,
        /// Allowed memory growth, second window to last: the larger of this percentage and --max-growth-kb.
        #[arg(long, default_value_t = 10.0)]
        max_growth_pct: f64,
        #[arg(long, default_value_t = 2048.0)]
        max_growth_kb: f64,
        #[arg(long, default_value = "runs/soak")]
        out: PathBuf,
    },
    /// Re-plot a recording (a run's run.mcap): positions_forces.png from its poses and forces.
    Replay {
        file: PathBuf,
        /// Where to write the plot (default: a `replay/` folder beside FILE).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Build the container images (itasc-teleop/<service>:latest, FROM scratch) from this
    /// workspace's binaries: sim-arm, master-station, slave-station, router, link.
    Images,
    /// Print the effective configuration as TOML.
    Config {
        #[command(flatten)]
        cfg: ConfigArgs,
    },
    /// Print the tool pose and the Jacobian of an arm model at joints q, as JSON.
    Model {
        /// A URDF file (default: the shipped PR2 arm, see --arm).
        #[arg(long, requires_all = ["base", "tip"], conflicts_with = "robot")]
        urdf: Option<PathBuf>,
        /// A robot profile: a shipped name (pr2-left, pr2-right, panda) or a TOML file
        /// (docs/robot-profiles.md); its chain with its tool frame.
        #[arg(long)]
        robot: Option<String>,
        #[arg(long)]
        base: Option<String>,
        #[arg(long)]
        tip: Option<String>,
        /// Which shipped PR2 arm, when no --urdf is given.
        #[arg(long, default_value = "right")]
        arm: itasc::pr2::Side,
        /// Joint values, comma separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, required = true)]
        q: Vec<f64>,
    },
}

fn main() -> Result<()> {
    teleop_zenoh::cli::init_logging();
    match Cli::parse().cmd {
        Cmd::Console(args) => {
            let out = deploy::run(&args.request())?;
            eprintln!("[teleop] wrote {} (stable: {})", out.dir.display(), out.summary.stable);
        }
        Cmd::Run(args) => {
            let json = args.json;
            let req = args.request();
            if let Some(note) = commands::reach_note(&req)? {
                eprintln!("[teleop] {note}");
            }
            let out = deploy::run(&req)?;
            commands::report(&out.summary, &out.dir, json)?;
            if out.summary.interrupted {
                std::process::exit(130);
            }
        }
        Cmd::Clutch { state, session, timeout, transport } => {
            let on = matches!(state, ClutchState::On);
            commands::clutch(on, &session, timeout, &transport)?;
            eprintln!("[teleop] clutch {} sent to session '{session}'", if on { "on" } else { "off" });
        }
        Cmd::Soak { minutes, window_s, rate_hz, max_growth_pct, max_growth_kb, out } => {
            let req = deploy::soak::SoakRequest { minutes, window_s, rate_hz, max_growth_pct, max_growth_kb, out };
            deploy::soak::run(&req)?;
        }
        Cmd::Replay { file, out } => println!("{}", commands::replay(&file, out)?.display()),
        Cmd::Plan { scenario, session, duration, epoch_unix, cfg, out } => {
            let cfg = TeleopConfig::load(cfg.config.as_deref(), &cfg.sets)?;
            eprintln!("[teleop] {}", commands::plan(scenario, &session, duration, epoch_unix, cfg, &out)?);
        }
        Cmd::Compose(args) => {
            let (json, out, stem) = (args.json, args.out.clone(), format!("compose-{}", args.scenario.name()));
            let req = args.request()?;
            let dir = out_dir(out, &stem)?;
            let summary = deploy::compose::run(&req, &dir)?.summary;
            commands::report(&summary, &dir, json)?;
            if summary.interrupted {
                std::process::exit(130);
            }
        }
        Cmd::Sweep {
            scenario,
            latencies_ms,
            jitter_ms,
            jitter_frac,
            loss,
            seeds,
            vary,
            duration,
            rate_hz,
            driver,
            jobs,
            cfg,
            out,
        } => {
            let mut base = RunRequest::new(scenario);
            base.duration_s = duration;
            base.rate_hz = rate_hz;
            base.config = cfg.config;
            base.sets = cfg.sets;
            let out = commands::folder(out, &format!("sweep-{}", scenario.name()))?;
            let jobs = jobs.unwrap_or_else(commands::cores);
            let req = setup::grid::SweepRequest {
                base,
                driver,
                latencies_ms,
                jitter_ms,
                jitter_frac,
                losses: loss,
                seeds,
                vary,
                out,
                jobs,
            };
            deploy::sweep::run(&req)?;
            eprintln!("[teleop] wrote {}", req.out.display());
        }
        Cmd::Fleet(args) => {
            let (f, dir) = deploy::fleet::run(&args)?;
            emit(&f.table())?;
            eprintln!("[teleop] wrote {}", dir.display());
        }
        Cmd::Faults(args) => {
            let dir = deploy::faults::run(&args)?;
            eprintln!("[teleop] wrote {}", dir.display());
        }
        Cmd::Images => {
            for name in deploy::images::build_all()? {
                println!("{name}");
            }
        }
        Cmd::Config { cfg } => {
            let c = TeleopConfig::load(cfg.config.as_deref(), &cfg.sets)?;
            if cfg.sets.iter().any(|s| s.replace(' ', "") == "teleop.scale=reach") {
                eprintln!("[teleop] {}", c.reach_note()?);
            }
            emit(&c.to_toml())?
        }
        Cmd::Model { urdf, robot, base, tip, arm, q } => {
            let from = match (urdf.as_deref(), robot) {
                (Some(p), _) => commands::ModelFrom::Urdf(
                    p,
                    base.as_deref().unwrap_or_default(),
                    tip.as_deref().unwrap_or_default(),
                ),
                (None, Some(r)) => commands::ModelFrom::Robot(r),
                (None, None) => commands::ModelFrom::Pr2(arm),
            };
            emit(&(serde_json::to_string_pretty(&commands::model(from, q)?)? + "\n"))?;
        }
    }
    Ok(())
}
