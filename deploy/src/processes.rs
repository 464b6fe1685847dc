//! `teleop run` without `--in-process`: the real processes on loopback, in real time (two
//! `sim-arm`, `master-station`, `slave-station`; a full mesh of explicit TCP endpoints on
//! 127.0.0.1, scouting off), on one epoch the plan carries; then their traces merged into the
//! same outputs as a virtual-time run. Ctrl-C stops them all and keeps what ran.

use crate::group::{binary, free_port, read_csv, read_report as report, ProcessGroup};
use crate::watch::{group_poll, Ended, Watch};
use analysis::merge::{merge, time_base};
use anyhow::{bail, Result};
use setup::config::TeleopConfig;
use setup::plan::{binary_of, plan};
use setup::progress::Progress;
use setup::request::RunRequest;
use setup::rig::{Rig, Scenario};
use setup::RunStats;
use sim_arm::ArmReport;
use station::trace::Trace;
use station::StationReport;
use std::path::Path;
use std::time::Duration;

/// Where `teleop run --live` serves the live view when no address is given: loopback only (the
/// view has no authentication).
pub const LIVE_DEFAULT: &str = "127.0.0.1:8765";

/// From launching the processes to the run's t = 0: time for them to start and connect.
pub const START_MARGIN_S: f64 = 2.0;
/// The same with a MuJoCo arm among them (Python imports MuJoCo and compiles its model first).
pub const MUJOCO_START_MARGIN_S: f64 = 6.0;

/// The four processes started on one plan, their session and ports, and the run's clock.
pub(crate) struct Launched {
    pub group: ProcessGroup,
    pub session: String,
    pub ports: Vec<u16>,
    pub clock: teleop_zenoh::RunClock,
}

/// Start the processes of `sc` in `dir` (the session named `{kind}-{pid}-{epoch}`), with
/// `cfg.realtime`'s scheduling, a `[timing]` line every `window_s`, traces if `traces`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn launch(
    sc: Scenario,
    cfg: &TeleopConfig,
    rig: &Rig,
    kind: &str,
    duration_s: f64,
    dir: &Path,
    window_s: f64,
    traces: bool,
) -> Result<Launched> {
    // find (or build) the binaries first: the run's clock starts when the processes do
    for name in ["sim-arm", "master-station", "slave-station"] {
        binary(name)?;
    }
    use setup::config::ArmHardware;
    let hw = cfg.hardware;
    // a MuJoCo arm is a Python process that imports MuJoCo and builds its model first
    let margin =
        if [hw.master, hw.slave].contains(&ArmHardware::Mujoco) { MUJOCO_START_MARGIN_S } else { START_MARGIN_S };
    let epoch = teleop_zenoh::unix_now() + margin;
    let session = format!("{kind}-{}-{}", std::process::id(), epoch as u64);
    let p = plan(sc, cfg, rig, &session, duration_s, epoch)?;
    let files = p.files(sc)?;
    let mut group = ProcessGroup::new(dir)?;
    group.traces = traces;
    group.realtime = cfg.realtime;
    group.common_args.extend(["--timing-window".into(), window_s.to_string()]);
    let mut ports: Vec<u16> = Vec::new();
    for (name, text) in &files {
        let (hardware, arm, station) = match name.as_str() {
            "sim-arm-left" => (hw.master, &p.left, &p.master),
            "sim-arm-right" => (hw.slave, &p.right, &p.slave),
            _ => (ArmHardware::SimArm, &p.left, &p.master),
        };
        let port = free_port()?;
        match hardware {
            ArmHardware::SimArm => group.spawn(name, binary_of(name), text, port, &ports)?,
            ArmHardware::Mujoco => {
                let m = crate::mujoco::process_name(name);
                let plan = crate::mujoco::plan(arm, &station.arm.driver, &group.dir, &m, true)?;
                crate::mujoco::spawn(&mut group, &m, &plan, port, &ports)?;
            }
            // a real robot: nothing to start, and nobody listens on its port
            ArmHardware::Robot => continue,
        }
        ports.push(port);
    }
    Ok(Launched { group, session, ports, clock: teleop_zenoh::RunClock { epoch_unix: epoch } })
}

pub fn run(req: &RunRequest, cfg: &TeleopConfig, rig: &Rig, duration_s: f64, dir: &Path) -> Result<(Trace, RunStats)> {
    run_with(req, cfg, rig, duration_s, dir, &mut |_, _| Ok(()))
}

/// [`run`], with `act(now, group)` called on every poll of the watch (a fault schedule: signals
/// to the processes, load beside them); an error from it ends the run with it.
pub fn run_with(
    req: &RunRequest,
    cfg: &TeleopConfig,
    rig: &Rig,
    duration_s: f64,
    dir: &Path,
    act: &mut dyn FnMut(f64, &mut ProcessGroup) -> Result<()>,
) -> Result<(Trace, RunStats)> {
    let sc = req.scenario;
    let stop = crate::watch::interrupt();
    let Launched { mut group, session, ports, clock } =
        launch(sc, cfg, rig, "run", duration_s, &dir.join("processes"), 10.0, true)?;
    tracing::info!(scenario = sc.name(), duration_s, session = %session, "running the processes");
    if req.ros2_port.is_some() || req.live.is_some() || req.ros2_router.is_some() {
        let object = if sc.has_slave() {
            let o = setup::rig::slave_object(sc, cfg, &cfg.slave.profile()?.model)?;
            let [p, n] = [o.point, o.normal];
            Some(format!("{},{},{},{},{},{},{}", p[0], p[1], p[2], n[0], n[1], n[2], o.stiffness))
        } else {
            None
        };
        let bridge = Bridge {
            port: req.ros2_port.unwrap_or(0),
            live: req.live.clone(),
            router: req.ros2_router.clone(),
            object,
            arms: [(cfg.master.side, cfg.master.robot.clone()), (cfg.slave.side, cfg.slave.robot.clone())],
        };
        ros2_bridge(&mut group, &session, &ports, &bridge, clock.epoch_unix)?;
    }
    let console = match &req.console {
        Some(bind) => {
            let c = crate::console::start(bind, sc, cfg, &session, &ports, clock)?;
            let open =
                if c.addr.ip().is_loopback() { "" } else { " (beyond loopback: the page has no authentication)" };
            eprintln!("[teleop] console: open http://{}/{open}", c.addr);
            Some(c)
        }
        None => None,
    };
    let mut progress = Progress::new("processes", duration_s, "real time", req.progress);
    let dies = cfg.scenario.master_dies_s;
    let mut clutch = Clutch::open(&cfg.scenario.clutch, &session, &ports)?;
    let every = Duration::from_millis(if clutch.is_some() { 5 } else { 10 });
    let watch = Watch { clock, duration_s, grace_s: 5.0, every, progress: &mut progress };
    let ended = watch.run(&stop, |now| {
        act(now, &mut group)?;
        if let Some(c) = clutch.as_mut() {
            c.tick(now);
        }
        if dies > 0.0 && now >= dies && group.procs.iter().any(|p| p.name == "master-station") {
            // scenario.master_dies_s: stopped (SIGINT, so that it leaves its trace up to then);
            // to the slave that is the same as a crash: its poses stop
            group.stop("master-station", Duration::from_secs(5));
        }
        // a slave host whose clock runs ahead (`channel.slave_clock_ms`) ends that much sooner
        let ends = duration_s - (1e-3 * cfg.channel.slave_clock_ms).max(0.0);
        Ok(group_poll(&mut group, now, ends, (dies > 0.0).then_some("master-station")))
    })?;
    let recordings = match console {
        Some(c) => {
            tracing::info!(refused = c.refused(), "console stopped");
            c.recordings(clock.now().min(duration_s))
        }
        None => vec![],
    };
    group.stop_all(Duration::from_secs(5));
    let interrupted = match ended {
        Ended::Failed(why) => bail!(why),
        e => e == Ended::Interrupted,
    };
    let wall_s = clock.now().min(duration_s).max(0.0);
    let (trace, stats) =
        collect_shifted(&group.dir, sc, wall_s, interrupted, dies > 0.0, 1e-3 * cfg.channel.slave_clock_ms)?;
    report::window::write_all(req, cfg, &trace, &stats, &recordings, dir);
    Ok((trace, stats))
}

/// The ROS 2 bridge beside the processes: their session on rmw_zenoh's keys, listening on
/// loopback `port` (0: a free one) for ROS 2 tools, connected to every process and to `router`
/// (an `rmw_zenohd`) if given; with `live`, also the live view there, `object` its scene.
struct Bridge {
    port: u16,
    live: Option<String>,
    router: Option<String>,
    object: Option<String>,
    /// Each station's arm: its side (its keys) and its robot profile.
    arms: [(itasc::pr2::Side, String); 2],
}

fn ros2_bridge(group: &mut ProcessGroup, session: &str, ports: &[u16], b: &Bridge, epoch: f64) -> Result<()> {
    let port = if b.port == 0 { free_port()? } else { b.port };
    let mut args: Vec<String> = ["--session", session, "--epoch-unix", &epoch.to_string(), "--no-multicast-scouting"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(["--listen".into(), format!("tcp/127.0.0.1:{port}")]);
    for p in ports {
        args.extend(["--connect".into(), format!("tcp/127.0.0.1:{p}")]);
    }
    args.extend(["--report".into(), group.dir.join("teleop-ros2.json").display().to_string()]);
    if let Some(r) = &b.router {
        args.extend(["--connect".into(), r.clone()]);
        eprintln!("[teleop] ROS 2 bridge connecting to the rmw_zenoh router at {r}");
    }
    if let Some(addr) = &b.live {
        args.extend(["--live".into(), addr.clone()]);
        eprintln!("[teleop] live view (Foxglove WebSocket): ws://{addr} (Foxglove: Open connection)");
    }
    if let Some(o) = &b.object {
        args.extend(["--object".into(), o.clone()]);
    }
    for ((side, robot), who) in b.arms.iter().zip(["master", "slave"]) {
        args.extend([format!("--{who}-arm"), side.name().into(), format!("--{who}-robot"), robot.clone()]);
    }
    group.spawn_plain("teleop-ros2", "teleop-ros2", &args)?;
    eprintln!("[teleop] ROS 2 (rmw_zenoh, Jazzy, domain 0): connect to tcp/127.0.0.1:{port}");
    Ok(())
}

/// The scripted clutch as processes: a client session of the launcher's (loopback, the
/// processes' ports) that publishes each command on the clutch key when it comes due.
struct Clutch {
    script: setup::clutch::ClutchScript,
    sender: teleop_zenoh::clutch::ClutchSender,
}

impl Clutch {
    fn open(windows: &[[f64; 2]], session: &str, ports: &[u16]) -> Result<Option<Self>> {
        if windows.is_empty() {
            return Ok(None);
        }
        let t = teleop_zenoh::TransportArgs {
            connect: ports.iter().map(|p| format!("tcp/127.0.0.1:{p}")).collect(),
            no_multicast_scouting: true,
            ..Default::default()
        };
        let sender = teleop_zenoh::clutch::ClutchSender::open(&t, session)?;
        Ok(Some(Self { script: setup::clutch::ClutchScript::new(windows), sender }))
    }

    fn tick(&mut self, now: f64) {
        if let Some(cmd) = self.script.due(now) {
            match self.sender.send(cmd.clutched) {
                Ok(_) => tracing::info!(t = now, clutched = cmd.clutched, "clutch sent"),
                Err(e) => tracing::warn!("clutch: {e}"),
            }
        }
    }
}

/// The processes' traces (merged) and reports in `dir`, as one run; `master_dies` says the
/// master was stopped on purpose (its cut-short report is not an interruption).
pub fn collect(
    dir: &Path,
    sc: Scenario,
    wall_s: f64,
    interrupted: bool,
    master_dies: bool,
) -> Result<(Trace, RunStats)> {
    collect_shifted(dir, sc, wall_s, interrupted, master_dies, 0.0)
}

/// The same, the slave site's traces first put on the master host's clock: that host's clock
/// read `slave_clock_s` ahead (`channel.slave_clock_ms`, the experiment's input), so each of
/// its rows is stamped that much late. The stations never use it; only this after-the-fact
/// join of the two hosts' records does.
pub fn collect_shifted(
    dir: &Path,
    sc: Scenario,
    wall_s: f64,
    interrupted: bool,
    master_dies: bool,
    slave_clock_s: f64,
) -> Result<(Trace, RunStats)> {
    let trace_of = |name: &str| read_csv(&dir.join(format!("{name}.csv")));
    let slave_trace_of = |name: &str| -> Result<Trace> {
        let mut tr = trace_of(name)?;
        // the row's time and the station's measurement time are that host's clock readings
        let cols: Vec<usize> = ["t", "s_meas_t"].into_iter().filter_map(|c| tr.index(c)).collect();
        for i in cols {
            tr.rows.iter_mut().for_each(|r| r[i] -= slave_clock_s);
        }
        Ok(tr)
    };
    let (m, mr): (Trace, StationReport) = (trace_of("master-station")?, report(dir, "master-station")?);
    let (left, right) =
        (crate::mujoco::record_name(dir, "sim-arm-left"), crate::mujoco::record_name(dir, "sim-arm-right"));
    let (l, lr): (Trace, ArmReport) = (trace_of(&left)?, report(dir, &left)?);
    let mut arms = vec![lr];
    let (trace, slave) = if sc.has_slave() {
        let (s, sr): (Trace, StationReport) = (slave_trace_of("slave-station")?, report(dir, "slave-station")?);
        let (r, rr): (Trace, ArmReport) = (slave_trace_of(&right)?, report(dir, &right)?);
        arms.push(rr);
        (merge(&time_base(&m, Some(&s)), &[(&m, ""), (&l, "m"), (&s, ""), (&r, "s")]), Some(sr))
    } else {
        (merge(&time_base(&m, None), &[(&m, ""), (&l, "m")]), None)
    };
    let step = |f: fn(&StationReport) -> f64| slave.iter().chain([&mr]).map(f).fold(0.0, f64::max);
    let stats = RunStats {
        wall_s,
        step_us_p50: step(|r| r.step_us_p50),
        step_us_p99: step(|r| r.step_us_p99),
        interrupted: interrupted || (mr.interrupted && !master_dies),
        master: mr,
        slave,
        arms,
    };
    Ok((trace, stats))
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_live_views_default_is_loopback() {
        let a: std::net::SocketAddr = super::LIVE_DEFAULT.parse().unwrap();
        assert!(a.ip().is_loopback(), "{a}");
    }
}
