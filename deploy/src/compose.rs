//! `teleop compose`: the two-site stack of `deploy/compose.yaml` on docker networks, with the
//! link service between the sites' routers, and faults on a schedule: a partition of the link,
//! a service killed (SIGKILL) and started again, a router restarted. It makes the lab's
//! certificates, builds the images, brings the stack up on one epoch, runs, collects the traces
//! and reports from the run's folder (mounted into every container), and tears it all down,
//! also on Ctrl-C or an error.

use crate::images;
use crate::processes::collect;
use crate::watch::{Ended, Poll, Watch};
use analysis::faults::{self, Fault};
use analysis::summary::summarize;
use anyhow::{bail, Context, Result};
use link::lane::LinkSettings;
use setup::plan::plan;
use setup::progress::Progress;
use setup::request::RunRequest;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// The compose file, carried in the binary and written into each run's folder.
pub const COMPOSE_YAML: &str = include_str!("../compose.yaml");
pub const SERVICES: [&str; 7] =
    ["router-operator", "link", "router-remote", "sim-arm-left", "master-station", "sim-arm-right", "slave-station"];
const PROCESSES: [&str; 4] = ["sim-arm-left", "master-station", "sim-arm-right", "slave-station"];

/// From `docker-compose up` to the run's t = 0: containers start, TLS links come up.
pub const START_MARGIN_S: f64 = 8.0;

#[derive(Debug, Clone)]
pub struct ComposeRequest {
    pub run: RunRequest,
    pub link: LinkSettings,
    pub link_seed: u64,
    /// The faults, each with its times.
    pub faults: Vec<ComposeFault>,
    /// Serve the operator console on this address, a client of router-operator (`teleop
    /// console --compose`): see [`CONSOLE_YAML`].
    pub console: Option<String>,
}

/// The console's way into the operator site: the sites' networks are internal and docker
/// publishes no port from an internal network, so a fourth network, `console`, holds
/// router-operator only, and its QUIC port is published on the host's loopback, on a port
/// docker picks (`docker-compose port` says which). The console joins as a zenoh client with
/// the `operator-console` certificate, under the operator site's access control.
pub const CONSOLE_YAML: &str = "# teleop console --compose: router-operator reachable from the host's loopback only
services:
  router-operator:
    networks: [operator, wan, console]
    ports: [\"127.0.0.1::7447/udp\"]
networks:
  console: {}
";

mod fault;
pub use fault::{parse_at, Action, ComposeFault};

impl ComposeRequest {
    fn check(&self, duration_s: f64) -> Result<()> {
        self.link.validate()?;
        self.faults.iter().try_for_each(|f| f.check(duration_s))
    }
}

/// A stack that is up; `down` (or drop) stops it, keeps the logs of `services`, removes it.
pub(crate) struct Stack {
    pub project: String,
    pub file: PathBuf,
    /// Override files, applied over `file` in order.
    pub overrides: Vec<PathBuf>,
    pub env: Vec<(String, String)>,
    pub logs: PathBuf,
    pub services: Vec<String>,
    pub up: bool,
}

impl Stack {
    pub fn compose(&self, args: &[&str]) -> Command {
        let mut c = Command::new("docker-compose");
        c.arg("-p").arg(&self.project).arg("-f").arg(&self.file);
        for o in &self.overrides {
            c.arg("-f").arg(o);
        }
        c.args(args);
        c.envs(self.env.iter().map(|(k, v)| (k.as_str(), v.as_str())));
        c
    }

    pub fn run(&self, args: &[&str]) -> Result<()> {
        let out =
            self.compose(args).stdin(Stdio::null()).output().context("running docker-compose (is it installed?)")?;
        if !out.status.success() {
            bail!("docker-compose {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
        }
        Ok(())
    }

    pub fn down(&mut self) {
        if !self.up {
            return;
        }
        self.up = false;
        let _ = self.run(&["stop", "-t", "5"]);
        for svc in &self.services {
            if let Ok(out) = self.compose(&["logs", "--no-color", svc]).output() {
                let _ = std::fs::write(self.logs.join(format!("{svc}.log")), out.stdout);
            }
        }
        if let Err(e) = self.run(&["down", "-v", "--remove-orphans", "-t", "2"]) {
            eprintln!("[teleop] {e:#}");
        }
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        self.down();
    }
}

/// The certificate script, built in: `teleop compose` works from any folder, not only the source tree.
pub const MAKE_CERTS_SH: &str = include_str!("../certs/make-certs.sh");

pub(crate) fn make_certs(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let script = dir.join("make-certs.sh");
    std::fs::write(&script, MAKE_CERTS_SH).with_context(|| format!("writing {}", script.display()))?;
    let out = Command::new("bash")
        .arg(&script)
        .arg(dir)
        // router-remote reaches router-operator through the link service: verified by that name
        .arg("router-operator=DNS:link")
        .output()
        .with_context(|| format!("running {}", script.display()))?;
    if !out.status.success() {
        bail!("{}: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(())
}

/// Warn when what was started at `margin_s` before t = 0 was up only at run time `now`.
pub(crate) fn warn_late(now: f64, margin_s: f64) {
    if now > 0.0 {
        tracing::warn!("up {now:.1} s after t = 0 (margin {margin_s} s): the run's first seconds are lost");
    } else if now > -1.0 {
        tracing::warn!("up only {:.1} s before t = 0 (margin {margin_s} s)", -now);
    }
}

pub(crate) fn uid_gid() -> (u32, u32) {
    // SAFETY: getuid/getgid cannot fail.
    unsafe { (libc::getuid(), libc::getgid()) }
}

/// Run one compose experiment into `dir`: its summary and merged trace.
pub fn run(req: &ComposeRequest, dir: &Path) -> Result<crate::run::RunOutput> {
    let sc = req.run.scenario;
    if !sc.has_slave() {
        bail!("teleop compose runs both sites: {} has no slave (use teleop, fixture or stiffness)", sc.name());
    }
    let cfg = req.run.config()?;
    let duration_s = req.run.duration_s.unwrap_or(sc.default_duration_s());
    req.check(duration_s)?;
    let rig = setup::rig::build(sc, &cfg).context("building the scenario")?;
    let procs = dir.join("processes");
    std::fs::create_dir_all(&procs).with_context(|| format!("creating {}", procs.display()))?;
    make_certs(&dir.join("certs"))?;
    images::build_all()?;
    let file = dir.join("compose.yaml");
    std::fs::write(&file, COMPOSE_YAML)?;
    let mut overrides = Vec::new();
    if req.console.is_some() {
        overrides.push(dir.join("compose.console.yaml"));
        std::fs::write(&overrides[0], CONSOLE_YAML)?;
    }
    let mut schedule = String::from("# the link's schedule, run time\n");
    for line in req.faults.iter().flat_map(|f| f.link_schedule()) {
        schedule += &format!("{line}\n");
    }
    std::fs::write(procs.join("link.schedule"), schedule)?;
    let epoch = teleop_zenoh::unix_now() + START_MARGIN_S;
    let session = format!("compose-{}", epoch as u64);
    plan(sc, &cfg, &rig, &session, duration_s, epoch)?.write(sc, &procs)?;
    let (uid, gid) = uid_gid();
    let abs = |p: &Path| std::fs::canonicalize(p).with_context(|| format!("resolving {}", p.display()));
    let l = &req.link;
    let env = vec![
        ("TELEOP_RUN".to_string(), abs(&procs)?.display().to_string()),
        ("TELEOP_CERTS".into(), abs(&dir.join("certs"))?.display().to_string()),
        ("TELEOP_EPOCH".into(), format!("{epoch:.3}")),
        ("TELEOP_UID".into(), uid.to_string()),
        ("TELEOP_GID".into(), gid.to_string()),
        ("TELEOP_RUST_LOG".into(), std::env::var("RUST_LOG").unwrap_or_else(|_| "warn".into())),
        ("LINK_DELAY_MS".into(), l.delay_ms.to_string()),
        ("LINK_JITTER_MS".into(), l.jitter_ms.to_string()),
        ("LINK_LOSS".into(), l.loss.to_string()),
        ("LINK_RATE_KBPS".into(), l.rate_kbps.to_string()),
        ("LINK_SEED".into(), req.link_seed.to_string()),
        // the loops' real-time priorities, as `teleop run` gives its processes (realtime.*)
        ("TELEOP_RT_PRIORITY".into(), cfg.realtime.loop_priority(false).to_string()),
        ("TELEOP_ARM_RT_PRIORITY".into(), cfg.realtime.loop_priority(true).to_string()),
        ("TELEOP_ROUTER_RT_PRIORITY".into(), cfg.realtime.router().to_string()),
    ];
    let mut stack = Stack {
        project: format!("teleop{}", std::process::id()),
        file,
        overrides,
        env,
        logs: procs.clone(),
        services: SERVICES.iter().map(|s| s.to_string()).collect(),
        up: true,
    };
    let stop = crate::watch::interrupt();
    stack.run(&["up", "-d", "--no-build"])?;
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    warn_late(clock.now(), START_MARGIN_S);
    let console = match &req.console {
        Some(bind) => Some(console_on(&stack, bind, sc, &cfg, &session, &dir.join("certs"), clock)?),
        None => None,
    };
    // each fault's window, as it is found: the link's from its schedule, the launcher's when
    // its actions ran
    let mut faults: Vec<(&ComposeFault, Fault)> = req
        .faults
        .iter()
        .filter_map(|f| f.scheduled_window().map(|(a, b)| (f, Fault::new(&f.label(), a, b))))
        .collect();
    let mut pending: Vec<(f64, Action, &ComposeFault)> =
        req.faults.iter().flat_map(|f| f.actions().into_iter().map(move |(at, a)| (at, a, f))).collect();
    pending.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut progress = Progress::new(&format!("compose {}", sc.name()), duration_s, "real time", req.run.progress);
    let mut killed_at = std::collections::HashMap::new();
    let watch = Watch { clock, duration_s, grace_s: 2.0, every: Duration::from_millis(50), progress: &mut progress };
    let ended = watch.run(&stop, |now| {
        while pending.first().is_some_and(|p| now >= p.0) {
            let (_, action, fault) = pending.remove(0);
            let t0 = clock.now();
            match &action {
                Action::Kill(svc) => {
                    stack.run(&["kill", "-s", "SIGKILL", svc])?;
                    killed_at.insert(svc.clone(), t0);
                }
                Action::Start(svc) => {
                    // the fault ends when the start is issued: the new process may run before
                    // `docker-compose start` returns
                    let from = killed_at.get(svc).copied().unwrap_or(t0);
                    faults.push((fault, Fault::new(&fault.label(), from, t0)));
                    stack.run(&["start", svc])?;
                }
                Action::Restart(svc) => {
                    stack.run(&["restart", "-t", "0", svc])?;
                    // until the restarted router's site is back: the slave station holds its arm
                    // again (its first row after the gap)
                    faults.push((fault, Fault::new(&fault.label(), t0, clock.now())));
                }
            }
            tracing::info!(?action, t_s = t0, "fault");
        }
        Ok(Poll::Go)
    })?;
    let interrupted = ended == Ended::Interrupted;
    let recordings = console.map(|c| c.recordings(clock.now().min(duration_s))).unwrap_or_default();
    // the processes stop by themselves at the duration; wait for their reports
    let waited = std::time::Instant::now();
    while !PROCESSES.iter().all(|p| procs.join(format!("{p}.json")).exists())
        && waited.elapsed() < Duration::from_secs(15)
        && !interrupted
    {
        std::thread::sleep(Duration::from_millis(200));
    }
    stack.down();
    let wall_s = clock.now().min(duration_s).max(0.0);
    let (trace, stats) = collect(&procs, sc, wall_s, interrupted, false)
        .with_context(|| format!("collecting the run from {} (the containers' logs are there)", procs.display()))?;
    let mut summary = summarize(sc, &cfg, duration_s, &trace, &stats, setup::Driver::Compose);
    summary.timing.realtime_factor = 1.0;
    // the delay is on the link here, not in the channel: the aligned figures shift by both
    let lag_s = analysis::delay::configured_lag_s(&cfg, req.link.delay_ms);
    summary.delay = analysis::delay::figures(
        &trace,
        &cfg,
        lag_s,
        if sc == setup::rig::Scenario::Release { &cfg.scenario.release_windows } else { &[] },
    );
    summary.contact = analysis::transparency::from_trace(&trace, sc, &cfg, lag_s);
    let link: serde_json::Value = std::fs::read_to_string(procs.join("link.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    summary.link = Some(link);
    let slave = crate::group::read_csv(&procs.join("slave-station.csv"))?;
    for (kind, f) in faults.iter_mut() {
        let (from_the_arm, until_heard) = kind.measured_at_the_arm();
        // from when it acted, not when docker-compose was asked; a router's restart lasts until
        // the slave station hears its arm again
        if from_the_arm {
            if let Some(t) = faults::arm_left_alone(&trace, f.start_s, cfg.arm.setpoint_timeout_ms / 1000.0) {
                f.start_s = t.min(f.end_s);
            }
        }
        if let (Some((_, b)), true) = (faults::gap(&slave, f.start_s), until_heard) {
            f.end_s = f.end_s.max(b);
        }
    }
    let faults: Vec<Fault> = faults.into_iter().map(|(_, f)| f).collect();
    summary.faults = Some(faults::figures(&faults, &trace, &slave, &cfg, duration_s));
    report::outputs::write_outputs(dir, sc, &cfg, &trace, &summary)?;
    report::fault_plot::plot(&trace, &slave, &faults, &cfg.supervision, &dir.join("faults.png"))?;
    report::window::write_all(&req.run, &cfg, &trace, &stats, &recordings, dir);
    Ok(crate::run::RunOutput { dir: dir.to_path_buf(), summary, trace })
}

/// The console as a client of router-operator through its published port (see
/// [`CONSOLE_YAML`]), with the operator-console identity.
fn console_on(
    stack: &Stack,
    bind: &str,
    sc: setup::rig::Scenario,
    cfg: &setup::TeleopConfig,
    session: &str,
    certs: &Path,
    clock: teleop_zenoh::RunClock,
) -> Result<crate::console::Console> {
    let out = stack
        .compose(&["port", "--protocol", "udp", "router-operator", "7447"])
        .stdin(Stdio::null())
        .output()
        .context("docker-compose port")?;
    let published = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let port: u16 = published
        .rsplit_once(':')
        .and_then(|(_, p)| p.parse().ok())
        .with_context(|| format!("router-operator's published QUIC port: docker-compose port said '{published}'"))?;
    let transport = teleop_zenoh::TransportArgs {
        connect: vec![format!("quic/127.0.0.1:{port}")],
        mode: teleop_zenoh::transport::Mode::Client,
        no_multicast_scouting: true,
        tls_ca: Some(certs.join("ca.pem")),
        tls_cert: Some(certs.join("operator-console.pem")),
        tls_key: Some(certs.join("operator-console.key")),
        ..Default::default()
    };
    let c = crate::console::start_on(bind, sc, cfg, session, &transport, clock)?;
    eprintln!("[teleop] console (compose, through router-operator at 127.0.0.1:{port}): open http://{}/", c.addr);
    Ok(c)
}
