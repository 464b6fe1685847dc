//! `teleop run` without `--in-process`: the real system on loopback. Two `sim-arm`, one
//! `master-station` and one `slave-station` process, a full mesh of explicit TCP endpoints on
//! 127.0.0.1 with scouting off, real time; then their traces are merged into the same outputs
//! as a virtual-time run.

use crate::config::TeleopConfig;
use crate::scenario::{Rig, Scenario};
use anyhow::{bail, Context, Result};
use sim_arm::process::{ArmProcessConfig, ArmReport, HandSpec, MotionSpec};
use station::process::{StationProcessConfig, StationReport};
use station::trace::Trace;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The four processes' configuration files for one run.
pub struct Plan {
    pub master: StationProcessConfig,
    pub slave: StationProcessConfig,
    pub left: ArmProcessConfig,
    pub right: ArmProcessConfig,
}

/// Derive every process's configuration from the scenario's rig (the same set-up as in-process).
pub fn plan(scenario: Scenario, cfg: &TeleopConfig, rig: &Rig, session: &str, duration_s: f64, t0_unix: f64) -> Plan {
    let station = |arm: &station::config::StationArm, q_sim: &[f64], channel, teleop, fixture| StationProcessConfig {
        session: session.into(),
        rate_hz: cfg.rate_hz,
        arm: station::config::StationArm { q0: q_sim.to_vec(), ..arm.clone() },
        kq: cfg.arm.kq.clone(),
        loops: cfg.loops.clone(),
        solver: cfg.solver.clone(),
        supervision: cfg.supervision,
        channel,
        teleop,
        fixture,
        start_from_arm: scenario != Scenario::Admittance,
        duration_s,
        t0_unix,
    };
    let m_q = rig.master.robot.q.as_slice().to_vec();
    let master = station(&cfg.master, &m_q, cfg.channel.to_master, scenario.has_slave(), false);
    let slave = station(&cfg.slave, &cfg.slave.q0, cfg.channel.to_slave, true, scenario == Scenario::Fixture);
    let hand =
        rig.m_arm.world.hand.as_ref().map(|h| HandSpec { grasp: h.grasp, motion: MotionSpec::from_motion(&h.motion) });
    let arm = |side, q0: &[f64], hand, object| ArmProcessConfig {
        session: session.into(),
        side,
        q0: q0.to_vec(),
        arm: cfg.arm.clone(),
        hand,
        object,
        // the arms outlive the stations by a second, so that the stations end first
        duration_s: if duration_s > 0.0 { duration_s + 1.0 } else { 0.0 },
        t0_unix,
    };
    let object = rig.slave.as_ref().and_then(|(_, a)| a.world.object);
    let left = arm(cfg.master.side, &cfg.master.q0, hand, None);
    let right = arm(cfg.slave.side, &cfg.slave.q0, None, object);
    Plan { master, slave, left, right }
}

/// A free TCP port on 127.0.0.1 (bound then released: good enough on a test machine).
pub fn free_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

/// Where the process binaries are: beside this executable. Launched through cargo (`cargo run`,
/// `cargo test`), they are first brought up to date with the same cargo and profile, once per
/// launcher process: a stale sibling binary must not be run against a newer launcher.
pub fn binary(name: &str) -> Result<PathBuf> {
    static BUILT: std::sync::OnceLock<std::result::Result<(), String>> = std::sync::OnceLock::new();
    let exe = std::env::current_exe().context("locating the teleop executable")?;
    let dir = exe.parent().context("teleop executable has no folder")?.to_path_buf();
    let dir = if dir.ends_with("deps") { dir.parent().map(Path::to_path_buf).unwrap_or(dir) } else { dir };
    if let Ok(cargo) = std::env::var("CARGO") {
        let built = BUILT.get_or_init(|| {
            eprintln!("[teleop] cargo build -p master-station -p slave-station -p sim-arm");
            let mut cmd = Command::new(cargo);
            cmd.args(["build", "-q", "-p", "master-station", "-p", "slave-station", "-p", "sim-arm"]);
            if dir.ends_with("release") {
                cmd.arg("--release");
            }
            match cmd.status() {
                Ok(s) if s.success() => Ok(()),
                Ok(s) => Err(format!("cargo build of the process binaries failed ({s})")),
                Err(e) => Err(format!("running cargo build: {e}")),
            }
        });
        if let Err(e) = built {
            bail!("{e}");
        }
    }
    let path = dir.join(name);
    if path.exists() {
        return Ok(path);
    }
    bail!("{} not found: build the workspace's binaries first (cargo build --workspace --bins)", path.display())
}

struct Proc {
    name: &'static str,
    child: Child,
}

/// Stop every child: SIGINT, then wait up to `grace`, then SIGKILL. Returns names that had to be killed.
fn stop_all(procs: &mut [Proc], grace: Duration) -> Vec<&'static str> {
    for p in procs.iter() {
        // SAFETY: sending a signal to a child we started and have not reaped.
        unsafe {
            libc::kill(p.child.id() as libc::pid_t, libc::SIGINT);
        }
    }
    let deadline = Instant::now() + grace;
    let mut killed = Vec::new();
    for p in procs.iter_mut() {
        loop {
            match p.child.try_wait() {
                Ok(Some(_)) => break,
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
                _ => {
                    let _ = p.child.kill();
                    let _ = p.child.wait();
                    killed.push(p.name);
                    break;
                }
            }
        }
    }
    killed
}

/// What the processes left behind.
pub struct ProcessRun {
    pub master: (Trace, StationReport),
    pub slave: (Trace, StationReport),
    pub left: Trace,
    pub right: Trace,
    pub left_report: ArmReport,
    pub right_report: ArmReport,
    pub wall_s: f64,
}

pub fn read_csv(path: &Path) -> Result<Trace> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap_or_default().split(',').map(|s| s.to_string()).collect();
    let mut tr = Trace::new(names);
    for (i, l) in lines.enumerate() {
        let row: Result<Vec<f64>, _> = l.split(',').map(|v| v.parse::<f64>()).collect();
        let row = row.with_context(|| format!("{} line {}: not numbers", path.display(), i + 2))?;
        if row.len() == tr.names.len() {
            tr.push(row);
        }
    }
    Ok(tr)
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Start the four processes, let them run `duration_s`, stop them, collect their outputs.
pub fn launch(plan: &Plan, dir: &Path, duration_s: f64, progress: bool) -> Result<ProcessRun> {
    let work = dir.join("processes");
    std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
    let names = ["sim-arm-left", "sim-arm-right", "master-station", "slave-station"];
    let files = [
        (names[0], toml::to_string(&plan.left)?),
        (names[1], toml::to_string(&plan.right)?),
        (names[2], toml::to_string(&plan.master)?),
        (names[3], toml::to_string(&plan.slave)?),
    ];
    let bins = ["sim-arm", "sim-arm", "master-station", "slave-station"].map(binary);
    let bins: Vec<PathBuf> = bins.into_iter().collect::<Result<_>>()?;
    let ports: Vec<u16> = (0..4).map(|_| free_port()).collect::<Result<_>>()?;
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let _ = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed));
    let mut procs: Vec<Proc> = Vec::new();
    let started = Instant::now();
    for (i, (name, text)) in files.iter().enumerate() {
        let cfg_path = work.join(format!("{name}.toml"));
        std::fs::write(&cfg_path, text)?;
        let log = std::fs::File::create(work.join(format!("{name}.log")))?;
        let mut cmd = Command::new(&bins[i]);
        cmd.arg("--config").arg(&cfg_path);
        cmd.arg("--trace").arg(work.join(format!("{name}.csv")));
        cmd.arg("--report").arg(work.join(format!("{name}.json")));
        cmd.arg("--no-multicast-scouting");
        cmd.arg("--listen").arg(format!("tcp/127.0.0.1:{}", ports[i]));
        for (j, p) in ports.iter().enumerate() {
            if j < i {
                cmd.arg("--connect").arg(format!("tcp/127.0.0.1:{p}"));
            }
        }
        cmd.stdin(Stdio::null()).stdout(log.try_clone()?).stderr(log);
        match cmd.spawn() {
            Ok(child) => procs.push(Proc { name, child }),
            Err(e) => {
                stop_all(&mut procs, Duration::from_secs(2));
                bail!("starting {}: {e}", bins[i].display());
            }
        }
    }
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut last = -1i64;
    let mut failed: Option<String> = None;
    while started.elapsed().as_secs_f64() < duration_s + 0.5 && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        for p in procs.iter_mut() {
            if let Ok(Some(status)) = p.child.try_wait() {
                if started.elapsed().as_secs_f64() < duration_s - 0.5 {
                    failed = Some(format!(
                        "{} exited early ({status}); see {}",
                        p.name,
                        work.join(format!("{}.log", p.name)).display()
                    ));
                }
            }
        }
        if failed.is_some() {
            break;
        }
        let el = started.elapsed().as_secs_f64();
        if progress && (el as i64) > last {
            last = el as i64;
            if tty {
                eprint!("\r[teleop] processes {el:5.1}/{duration_s:.1} s real time");
            } else if last % 5 == 0 {
                eprintln!("[teleop] processes {el:5.1}/{duration_s:.1} s real time");
            }
        }
    }
    if progress && tty {
        eprintln!();
    }
    let killed = stop_all(&mut procs, Duration::from_secs(5));
    if !killed.is_empty() {
        tracing::warn!("had to kill {killed:?}");
    }
    if let Some(f) = failed {
        bail!(f);
    }
    if stop.load(Ordering::Relaxed) {
        bail!("interrupted: every process was stopped");
    }
    let wall_s = started.elapsed().as_secs_f64();
    Ok(ProcessRun {
        master: (read_csv(&work.join("master-station.csv"))?, read_json(&work.join("master-station.json"))?),
        slave: (read_csv(&work.join("slave-station.csv"))?, read_json(&work.join("slave-station.json"))?),
        left: read_csv(&work.join("sim-arm-left.csv"))?,
        right: read_csv(&work.join("sim-arm-right.csv"))?,
        left_report: read_json(&work.join("sim-arm-left.json"))?,
        right_report: read_json(&work.join("sim-arm-right.json"))?,
        wall_s,
    })
}

/// Index of the last row of `tr` at or before time `t` (rows sorted by `t`).
fn at_or_before(t_col: &[f64], t: f64, from: &mut usize) -> Option<usize> {
    while *from + 1 < t_col.len() && t_col[*from + 1] <= t {
        *from += 1;
    }
    (t_col.first().is_some_and(|t0| *t0 <= t)).then_some(*from)
}

/// One trace on the master's time base: the slave's columns and both arms' world forces
/// (rotated into the teleoperation frame) taken from their latest row at each master time.
/// Rows before every process has reported are dropped.
pub fn merge(run: &ProcessRun, cfg: &TeleopConfig, with_slave: bool) -> Trace {
    let m = &run.master.0;
    let s = &run.slave.0;
    let mt = m.col("t");
    let st = if with_slave && !s.is_empty() { s.col("t") } else { Vec::new() };
    let (lt, rt) = (run.left.col("t"), run.right.col("t"));
    let mut names: Vec<String> = m.names.clone();
    let s_cols: Vec<usize> = if st.is_empty() { Vec::new() } else { (1..s.names.len()).collect() };
    names.extend(s_cols.iter().map(|i| s.names[*i].clone()));
    let mut out = Trace::new(names);
    let (mut si, mut li, mut ri) = (0, 0, 0);
    let rot_m = cfg.master.registration.pose().r.inverse();
    let rot_s = cfg.slave.registration.pose().r.inverse();
    // where the arm traces' world forces (columns 1..7: hand xyz, contact xyz) go in each row
    let cols = |tr: &Trace, prefix: &str, offset: usize| -> Vec<Option<usize>> {
        ["hand", "contact"]
            .iter()
            .flat_map(|n| ["x", "y", "z"].map(|a| tr.index(&format!("{prefix}_{n}_{a}")).map(|i| i - offset)))
            .collect()
    };
    let (m_cols, s_cols_world) = (cols(m, "m", 0), cols(s, "s", 1));
    let fill = |row: &mut [f64], arm: &Trace, k: usize, at: &[Option<usize>], r: &nalgebra::Rotation3<f64>| {
        for (j, base) in [1usize, 4].iter().enumerate() {
            let v = r * nalgebra::Vector3::new(arm.rows[k][*base], arm.rows[k][base + 1], arm.rows[k][base + 2]);
            for a in 0..3 {
                if let Some(i) = at[3 * j + a] {
                    row[i] = v[a];
                }
            }
        }
    };
    for (k, row) in m.rows.iter().enumerate() {
        let t = mt[k];
        let mut r = row.clone();
        if let Some(lk) = at_or_before(&lt, t, &mut li) {
            fill(&mut r, &run.left, lk, &m_cols, &rot_m);
        }
        if !st.is_empty() {
            let Some(sk) = at_or_before(&st, t, &mut si) else { continue };
            let mut srow: Vec<f64> = s_cols.iter().map(|i| s.rows[sk][*i]).collect();
            if let Some(rk) = at_or_before(&rt, t, &mut ri) {
                fill(&mut srow, &run.right, rk, &s_cols_world, &rot_s);
            }
            r.extend(srow);
        }
        out.push(r);
    }
    out
}
