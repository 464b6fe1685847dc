//! Starting a fleet: on loopback (one `teleop-router`, every process its TCP client), or on the
//! compose stack (the generated file of [`super::stack`]).

use super::stack::{service, StackFiles};
use super::{pair_dir, FleetArgs, Running};
use crate::compose::{make_certs, uid_gid, Stack};
use crate::group::{binary, free_port, ProcessGroup};
use crate::watch::{group_poll, Poll};
use anyhow::{bail, Context, Result};
use setup::config::TeleopConfig;
use setup::plan::binary_of;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Each pair's `(process name, file text)`.
type Plans = [Vec<(String, String)>];

pub(crate) struct Loopback {
    router: ProcessGroup,
    pairs: Vec<ProcessGroup>,
}

/// Wait until something accepts on 127.0.0.1:`port`.
fn wait_listening(port: u16, within: Duration, log: &Path) -> Result<()> {
    let t = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        if t.elapsed() > within {
            bail!("the router did not listen on 127.0.0.1:{port} within {within:?}; see {}", log.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(())
}

/// Before the epoch is set: find (or build) the binaries.
pub(crate) fn prepare_loopback() -> Result<()> {
    for name in ["sim-arm", "master-station", "slave-station", "teleop-router"] {
        binary(name)?;
    }
    Ok(())
}

pub(crate) fn loopback(cfg: &TeleopConfig, procs: &Path, plans: &Plans) -> Result<Loopback> {
    let port = free_port()?;
    let mut router = ProcessGroup::new(procs)?;
    let listen = vec![
        "--listen".to_string(),
        format!("tcp/127.0.0.1:{port}"),
        "--no-multicast-scouting".into(),
        // above the stations' loops: a starved router is a starved link for every pair
        "--rt-priority".into(),
        cfg.realtime.router().to_string(),
    ];
    router.spawn_plain("teleop-router", "teleop-router", &listen)?;
    wait_listening(port, Duration::from_secs(10), &procs.join("teleop-router.log"))?;
    let client: Vec<String> =
        ["--mode", "client", "--connect", &format!("tcp/127.0.0.1:{port}"), "--no-multicast-scouting"]
            .map(String::from)
            .to_vec();
    let mut pairs = Vec::new();
    for (i, files) in plans.iter().enumerate() {
        let mut g = ProcessGroup::new(&pair_dir(procs, i))?;
        g.realtime = cfg.realtime;
        g.common_args.extend(["--timing-window".into(), "10".into()]);
        for (name, text) in files {
            g.spawn_with(name, binary_of(name), text, &client, None)?;
        }
        pairs.push(g);
    }
    Ok(Loopback { router, pairs })
}

impl Running for Loopback {
    fn pids(&mut self) -> Result<Vec<(String, u32)>> {
        let mut v: Vec<(String, u32)> = self.router.procs.iter().map(|p| (p.name.clone(), p.child.id())).collect();
        for (i, g) in self.pairs.iter().enumerate() {
            v.extend(g.procs.iter().map(|p| (service(i, &p.name), p.child.id())));
        }
        Ok(v)
    }

    fn poll(&mut self, now: f64, duration_s: f64) -> Poll {
        if let Some((name, status)) = self.router.exited() {
            return Poll::Failed(format!("{name} exited ({status}); see {}", self.router.dir.display()));
        }
        let mut done = true;
        for (i, g) in self.pairs.iter_mut().enumerate() {
            match group_poll(g, now, duration_s, None) {
                Poll::Failed(why) => return Poll::Failed(format!("pair {i}: {why}")),
                Poll::Go => done = false,
                Poll::Done => {}
            }
        }
        if done {
            Poll::Done
        } else {
            Poll::Go
        }
    }

    fn finish(&mut self, interrupted: bool) {
        let t = Instant::now();
        while !interrupted && !self.pairs.iter_mut().all(|g| g.all_exited()) && t.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(100));
        }
        for g in &mut self.pairs {
            g.stop_all(Duration::from_secs(5));
        }
        self.router.stop_all(Duration::from_secs(5));
    }

    fn link_bytes_per_s(&self) -> Option<f64> {
        None
    }
}

pub(crate) struct Compose {
    stack: Stack,
    procs: PathBuf,
    pairs: usize,
}

/// Before the epoch is set: the certificates and the images (minutes on a cold machine).
pub(crate) fn prepare_compose(dir: &Path) -> Result<()> {
    make_certs(&dir.join("certs"))?;
    crate::images::build_all()?;
    Ok(())
}

pub(crate) fn compose(
    args: &FleetArgs,
    cfg: &TeleopConfig,
    dir: &Path,
    procs: &Path,
    plans: &Plans,
    epoch: f64,
    window: [f64; 2],
) -> Result<Compose> {
    let certs = dir.join("certs");
    for (i, files) in plans.iter().enumerate() {
        let d = pair_dir(procs, i);
        std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
        for (name, text) in files {
            std::fs::write(d.join(format!("{name}.toml")), text)?;
        }
    }
    // the link logs its byte counters at each mark: the window's traffic
    std::fs::write(procs.join("link.schedule"), format!("{}:mark\n{}:mark\n", window[0], window[1]))?;
    let abs = |p: &Path| std::fs::canonicalize(p).with_context(|| format!("resolving {}", p.display()));
    let (run_dir, certs) = (abs(procs)?, abs(&certs)?);
    let pair = |i: usize| pair_dir(&run_dir, i);
    let files = StackFiles {
        pairs: plans.len(),
        run_dir: &run_dir,
        pair_dir: &pair,
        certs: &certs,
        uid_gid: uid_gid(),
        rust_log: &std::env::var("RUST_LOG").unwrap_or_else(|_| "warn".into()),
        link: link::lane::LinkSettings {
            delay_ms: args.link_delay_ms,
            jitter_ms: args.link_jitter_ms,
            ..Default::default()
        },
        link_seed: args.link_seed,
        epoch_unix: epoch,
        realtime: cfg.realtime,
    };
    files.link.validate().map_err(|e| anyhow::anyhow!("--link-...: {e}"))?;
    let file = dir.join("compose.yaml");
    std::fs::write(&file, files.yaml())?;
    let stack = Stack {
        project: format!("teleopfleet{}", std::process::id()),
        file,
        overrides: vec![],
        // 4N containers at once: docker-compose's default 60 s HTTP timeout is short for that
        env: vec![("COMPOSE_HTTP_TIMEOUT".into(), "300".into())],
        logs: procs.to_path_buf(),
        services: files.services(),
        up: true,
    };
    stack.run(&["up", "-d", "--no-build"])?;
    Ok(Compose { stack, procs: procs.to_path_buf(), pairs: plans.len() })
}

impl Running for Compose {
    fn pids(&mut self) -> Result<Vec<(String, u32)>> {
        let ids = self.stack.compose(&["ps", "-q"]).output().context("docker-compose ps")?;
        let ids: Vec<String> = String::from_utf8_lossy(&ids.stdout).split_whitespace().map(String::from).collect();
        if ids.is_empty() {
            bail!("docker-compose ps: no containers are running");
        }
        let out = std::process::Command::new("docker")
            .args(["inspect", "-f", "{{index .Config.Labels \"com.docker.compose.service\"}} {{.State.Pid}}"])
            .args(&ids)
            .output()
            .context("docker inspect")?;
        Ok(String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter_map(|l| {
                let (name, pid) = l.split_once(' ')?;
                Some((name.to_string(), pid.trim().parse().ok().filter(|&p| p > 0)?))
            })
            .collect())
    }

    fn poll(&mut self, _: f64, _: f64) -> Poll {
        Poll::Go
    }

    fn finish(&mut self, interrupted: bool) {
        let reports = |p: &Compose| {
            (0..p.pairs).all(|i| {
                super::stack::ROLES.iter().all(|(n, _)| pair_dir(&p.procs, i).join(format!("{n}.json")).exists())
            })
        };
        let t = Instant::now();
        while !interrupted && !reports(self) && t.elapsed() < Duration::from_secs(20) {
            std::thread::sleep(Duration::from_millis(200));
        }
        self.stack.down();
    }

    fn link_bytes_per_s(&self) -> Option<f64> {
        let text = std::fs::read_to_string(self.procs.join("link.json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&text).ok()?;
        let marks: Vec<(f64, f64)> = v["events"]
            .as_array()?
            .iter()
            .filter(|e| e["command"] == "mark")
            .filter_map(|e| {
                let b = e["bytes"].as_array()?;
                Some((e["t_s"].as_f64()?, b.iter().filter_map(|x| x.as_f64()).sum()))
            })
            .collect();
        match marks[..] {
            [(t1, b1), (t2, b2)] if t2 > t1 => Some((b2 - b1) / (t2 - t1)),
            _ => None,
        }
    }
}
