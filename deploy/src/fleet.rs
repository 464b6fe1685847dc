//! `teleop fleet`: N independent teleoperation pairs (sessions `fleet-<epoch>-pNN`), each with
//! its four processes, on one routed network: through one router on loopback, or through the two
//! sites' routers and the link of the compose stack ([`stack`]); [`launch`] starts either. Every pair
//! runs the same scenario on the same epoch. The launcher samples each process's CPU (and the
//! routers', the link's, the host's) over one window from /proc, and the link's bytes over the
//! same window (its `mark` command); then one summary per pair, fleet.json, fleet.md and
//! fleet.png. Ctrl-C or a process that dies stops them all and removes the stack.

mod cpu;
mod launch;
pub mod stack;

use crate::processes::collect;
use crate::watch::{Ended, Poll, Watch};
use analysis::fleet::{FleetSummary, PairFigures, ProcessCpu, Shared};
use anyhow::{bail, Context, Result};
use setup::progress::Progress;
use setup::request::RunRequest;
use setup::rig::Scenario;
use setup::Driver;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// At most this many pairs (4 processes each; a 2-core host saturates long before).
pub const MAX_PAIRS: usize = 64;

#[derive(Debug, Clone, clap::Args)]
pub struct FleetArgs {
    /// teleop, fixture, stiffness or release (a scenario with a slave).
    pub scenario: Scenario,
    /// How many pairs.
    #[arg(long, default_value_t = 2)]
    pub pairs: usize,
    /// `processes`: one zenoh router on 127.0.0.1, every process its client over TCP;
    /// `compose`: the two-site docker-compose stack, each site's router, the link between them.
    #[arg(long, value_name = "DRIVER", default_value = "processes")]
    pub driver: Driver,
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    #[arg(long, value_name = "R")]
    pub rate_hz: Option<f64>,
    /// The compose link's one-way delay and jitter, ms.
    #[arg(long, value_name = "L", default_value_t = 0.0)]
    pub link_delay_ms: f64,
    #[arg(long, value_name = "J", default_value_t = 0.0)]
    pub link_jitter_ms: f64,
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub link_seed: u64,
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl FleetArgs {
    fn check(&self, sc: Scenario) -> Result<()> {
        if !sc.has_slave() {
            bail!("teleop fleet runs pairs: {} has no slave (teleop, fixture, stiffness or release)", sc.name());
        }
        if self.pairs == 0 || self.pairs > MAX_PAIRS {
            bail!("--pairs {}: must be 1..={MAX_PAIRS}", self.pairs);
        }
        if !self.driver.processes() {
            bail!("--driver {}: a fleet runs processes (processes or compose)", self.driver);
        }
        if self.driver == Driver::Processes && (self.link_delay_ms != 0.0 || self.link_jitter_ms != 0.0) {
            bail!(
                "--link-delay-ms/--link-jitter-ms: only --driver compose has a link (on loopback use --set channel...)"
            );
        }
        Ok(())
    }
}

/// What the launch left running: the pids to sample (by name), and how to poll and end it.
pub(crate) trait Running {
    /// `(name, host pid)` of every process, router and link (`pNN-<process>` for a pair's).
    fn pids(&mut self) -> Result<Vec<(String, u32)>>;
    /// A poll at run time `now`.
    fn poll(&mut self, now: f64, duration_s: f64) -> Poll;
    /// Wait for the processes to stop by themselves (their reports), then stop everything.
    fn finish(&mut self, interrupted: bool);
    /// The link's bytes per second over the window, if there is a link.
    fn link_bytes_per_s(&self) -> Option<f64>;
}

/// The pair's folder under the run's processes/.
pub fn pair_dir(procs: &Path, pair: usize) -> PathBuf {
    procs.join(format!("pair-{pair:02}"))
}

/// Run a fleet into `args.out` (or a fresh folder); its summary.
pub fn run(args: &FleetArgs) -> Result<(FleetSummary, PathBuf)> {
    let sc = args.scenario;
    args.check(sc)?;
    let mut req = RunRequest::new(sc);
    req.driver = args.driver;
    req.duration_s = args.duration;
    req.rate_hz = args.rate_hz;
    req.config = args.config.clone();
    req.sets = args.sets.clone();
    let cfg = req.config()?;
    let duration_s = args.duration.unwrap_or(sc.default_duration_s());
    if !(duration_s.is_finite() && duration_s >= 10.0) {
        bail!("--duration {duration_s}: a fleet samples its CPU from 5 s to the end less 2 s: at least 10 s");
    }
    let rig = setup::rig::build(sc, &cfg).context("building the scenario")?;
    let dir = crate::commands::out_dir(args.out.clone(), &format!("fleet-{}-{}", args.driver.name(), args.pairs))?;
    let procs = dir.join("processes");
    std::fs::create_dir_all(&procs).with_context(|| format!("creating {}", procs.display()))?;
    let n = args.pairs;
    // before the epoch: a build (or the images) can take minutes
    match args.driver {
        Driver::Compose => launch::prepare_compose(&dir)?,
        _ => launch::prepare_loopback()?,
    }
    // starting 4N processes (or containers) on a small host takes time: t = 0 comes after
    let margin_s = match args.driver {
        Driver::Compose => 10.0 + 1.5 * n as f64,
        _ => 2.0 + 0.4 * n as f64,
    };
    let epoch = teleop_zenoh::unix_now() + margin_s;
    let window = [5.0, duration_s - 2.0];
    let sessions: Vec<String> = (0..n).map(|i| format!("fleet-{}-p{i:02}", epoch as u64)).collect();
    let plans = sessions
        .iter()
        .map(|s| setup::plan::plan(sc, &cfg, &rig, s, duration_s, epoch)?.files(sc))
        .collect::<Result<Vec<_>>>()?;
    let stop = crate::watch::interrupt();
    let mut running: Box<dyn Running> = match args.driver {
        Driver::Compose => Box::new(launch::compose(args, &cfg, &dir, &procs, &plans, epoch, window)?),
        _ => Box::new(launch::loopback(&cfg, &procs, &plans)?),
    };
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    crate::compose::warn_late(clock.now(), margin_s);
    let label = format!("fleet {} × {} {}", n, sc.name(), args.driver.name());
    let mut progress = Progress::new(&label, duration_s, "real time", true);
    let (mut first, mut last) = (None, None);
    // before t = 0: asking docker for them costs a CPU burst (docker-compose is Python) that
    // made every station of a 2-pair run overrun and hold at t = 5 s, when it was asked then
    let pids = running.pids()?;
    let watch = Watch { clock, duration_s, grace_s: 8.0, every: Duration::from_millis(100), progress: &mut progress };
    let ended = watch.run(&stop, |now| {
        if first.is_none() && now >= window[0] {
            first = Some((now, cpu::Sample::take(&pids)));
        }
        if last.is_none() && now >= window[1] {
            last = Some((now, cpu::Sample::take(&pids)));
        }
        Ok(running.poll(now, duration_s))
    })?;
    let interrupted = ended == Ended::Interrupted;
    running.finish(interrupted);
    if let Ended::Failed(why) = ended {
        bail!(why);
    }
    let (Some((t1, a)), Some((t2, b))) = (first, last) else {
        bail!("the fleet ended before its CPU window ({:?} s) was sampled", window);
    };
    let cpu = a.until(&b);
    let wall_s = clock.now().min(duration_s).max(0.0);
    let mut pairs = Vec::new();
    for (i, session) in sessions.iter().enumerate() {
        let pd = pair_dir(&procs, i);
        let (trace, stats) = collect(&pd, sc, wall_s, interrupted, false)
            .with_context(|| format!("collecting pair {i} from {}", pd.display()))?;
        let mut s = analysis::summarize(sc, &cfg, duration_s, &trace, &stats, args.driver);
        s.timing.realtime_factor = 1.0;
        s.delay =
            analysis::delay::figures(&trace, &cfg, analysis::delay::configured_lag_s(&cfg, args.link_delay_ms), &[]);
        std::fs::write(pd.join("summary.json"), serde_json::to_string_pretty(&s)? + "\n")?;
        let own: Vec<ProcessCpu> = stack::ROLES
            .iter()
            .filter_map(|(p, _)| cpu.get(&stack::service(i, p)).cloned())
            .map(|mut c| {
                c.name = c.name.split_once('-').map_or(c.name.clone(), |(_, p)| p.to_string());
                c
            })
            .collect();
        // how long the slave held while its host could not keep up, and whether its arm stayed
        let held = analysis::faults::held(&crate::group::read_csv(&pd.join("slave-station.csv"))?, &trace);
        pairs.push(PairFigures::of(i, session, &s, held, own));
    }
    let infra = |cpu: &HashMap<String, ProcessCpu>| {
        let mut v: Vec<ProcessCpu> = cpu.values().filter(|c| !stack::is_pair_service(&c.name)).cloned().collect();
        v.sort_by(|x, y| x.name.cmp(&y.name));
        v
    };
    let shared = Shared {
        window_s: [t1, t2],
        host_cores: crate::commands::cores(),
        host_busy_cores: a.host_busy_cores(&b),
        infrastructure: infra(&cpu),
        link_bytes_per_s: running.link_bytes_per_s(),
    };
    let rate = cfg.rate_hz;
    let f = FleetSummary::of(args.driver, sc.name(), rate, duration_s, args.link_delay_ms, pairs, shared);
    std::fs::write(dir.join("fleet.json"), serde_json::to_string_pretty(&f)? + "\n")?;
    std::fs::write(dir.join("fleet.md"), f.table())?;
    report::fleet_plot::plot(&f, &dir.join("fleet.png"))?;
    if interrupted {
        eprintln!("[teleop] interrupted: the fleet's figures cover what ran");
    }
    Ok((f, dir))
}
