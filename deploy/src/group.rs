//! A process group: find (or build) the process binaries, spawn each with its file, watch for
//! early exits, stop them all (SIGINT, then SIGKILL after a grace period), collect their
//! traces and reports. Used by the launcher and by the integration tests.

use anyhow::{bail, Context, Result};
use setup::config::RealtimeSettings;
use station::trace::Trace;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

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
            // the whole workspace's binaries: a subset (-p ...) resolves zenoh's dependencies with
            // other features and would build them all a second time
            eprintln!("[teleop] cargo build --workspace --bins");
            let mut cmd = Command::new(cargo);
            cmd.args(["build", "-q", "--workspace", "--bins"]);
            // without what cargo set for this process (under `cargo test`, CARGO_MANIFEST_DIR is
            // the tests' crate): ring's build script tracks CARGO_MANIFEST_DIR, and a change
            // rebuilds ring, rustls and zenoh, here and again in the next plain `cargo build`
            for (k, _) in std::env::vars_os() {
                let k = k.to_string_lossy();
                let injected = [
                    "CARGO_PKG_",
                    "CARGO_MANIFEST_",
                    "CARGO_CRATE_",
                    "CARGO_BIN_",
                    "CARGO_PRIMARY_PACKAGE",
                    "CARGO_TARGET_TMPDIR",
                    "OUT_DIR",
                ];
                if injected.iter().any(|p| k.starts_with(p)) {
                    cmd.env_remove(k.as_ref());
                }
            }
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

pub struct Proc {
    pub name: String,
    pub child: Child,
}

/// Children in one work folder (`<name>.toml`, `.log`, `.csv`, `.json`); stopped when dropped.
pub struct ProcessGroup {
    pub dir: PathBuf,
    pub procs: Vec<Proc>,
    /// Arguments given to every process started (e.g. `--rt-priority 20`).
    pub common_args: Vec<String>,
    /// How the processes schedule themselves (flags from [`RealtimeSettings::process_args`];
    /// [`RealtimeSettings::off`] unless set).
    pub realtime: RealtimeSettings,
    /// Whether the processes write their traces (a soak does not: an hour at 1 kHz is GBs).
    pub traces: bool,
}

impl ProcessGroup {
    pub fn new(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            procs: Vec::new(),
            common_args: Vec::new(),
            realtime: RealtimeSettings::off(),
            traces: true,
        })
    }

    /// Start `bin` as `name` with `cfg_text` as its file, listening on `listen` and connecting
    /// to `connect` (loopback TCP, scouting off), dying with this process.
    pub fn spawn(&mut self, name: &str, bin: &str, cfg_text: &str, listen: u16, connect: &[u16]) -> Result<()> {
        let mut args =
            vec!["--no-multicast-scouting".to_string(), "--listen".into(), format!("tcp/127.0.0.1:{listen}")];
        for p in connect {
            args.extend(["--connect".to_string(), format!("tcp/127.0.0.1:{p}")]);
        }
        self.spawn_with(name, bin, cfg_text, &args, None)
    }

    /// Start `bin` as `name` with its file and extra arguments; `wrap` runs it under another
    /// command (e.g. `ip netns exec NS`).
    pub fn spawn_with(
        &mut self,
        name: &str,
        bin: &str,
        cfg_text: &str,
        args: &[String],
        wrap: Option<&[&str]>,
    ) -> Result<()> {
        let cfg = self.dir.join(format!("{name}.toml"));
        std::fs::write(&cfg, cfg_text).with_context(|| format!("writing {}", cfg.display()))?;
        let log = std::fs::File::create(self.dir.join(format!("{name}.log")))?;
        let exe = binary(bin)?;
        let mut cmd = match wrap {
            Some([first, rest @ ..]) => {
                let mut c = Command::new(first);
                c.args(rest).arg(&exe);
                c
            }
            _ => Command::new(&exe),
        };
        cmd.arg("--config").arg(&cfg).arg("--die-with-parent");
        if self.traces {
            cmd.arg("--trace").arg(self.dir.join(format!("{name}.csv")));
        }
        cmd.arg("--report").arg(self.dir.join(format!("{name}.json")));
        cmd.args(args);
        cmd.args(self.realtime.process_args(bin == "sim-arm"));
        cmd.args(&self.common_args);
        cmd.stdin(Stdio::null()).stdout(log.try_clone()?).stderr(log);
        let child = cmd.spawn().with_context(|| format!("starting {}", exe.display()))?;
        self.procs.push(Proc { name: name.into(), child });
        Ok(())
    }

    /// Start `bin` as `name` with `args` only (no file, trace or report: a router), its log in
    /// the folder, dying with this process.
    pub fn spawn_plain(&mut self, name: &str, bin: &str, args: &[String]) -> Result<()> {
        let log = std::fs::File::create(self.dir.join(format!("{name}.log")))?;
        let exe = binary(bin)?;
        let mut cmd = Command::new(&exe);
        cmd.args(args).arg("--die-with-parent");
        cmd.stdin(Stdio::null()).stdout(log.try_clone()?).stderr(log);
        let child = cmd.spawn().with_context(|| format!("starting {}", exe.display()))?;
        self.procs.push(Proc { name: name.into(), child });
        Ok(())
    }

    /// Start `program` (not one of the workspace's binaries: `python3`) as `name` with `args`,
    /// its log in the folder, dying with this process.
    pub fn spawn_program(&mut self, name: &str, program: &Path, args: &[String]) -> Result<()> {
        let log = std::fs::File::create(self.dir.join(format!("{name}.log")))?;
        let mut cmd = Command::new(program);
        cmd.args(args).arg("--die-with-parent");
        cmd.stdin(Stdio::null()).stdout(log.try_clone()?).stderr(log);
        let child = cmd.spawn().with_context(|| format!("starting {} ({})", program.display(), name))?;
        self.procs.push(Proc { name: name.into(), child });
        Ok(())
    }

    /// The first process that has exited, with its status.
    pub fn exited(&mut self) -> Option<(String, ExitStatus)> {
        self.exited_except(None)
    }

    /// The first process other than `skip` that has exited (one stopped on purpose does not
    /// hide another that died after it).
    pub fn exited_except(&mut self, skip: Option<&str>) -> Option<(String, ExitStatus)> {
        self.procs
            .iter_mut()
            .filter(|p| Some(p.name.as_str()) != skip)
            .find_map(|p| p.child.try_wait().ok().flatten().map(|s| (p.name.clone(), s)))
    }

    /// Whether every process has exited.
    pub fn all_exited(&mut self) -> bool {
        self.procs.iter_mut().all(|p| p.child.try_wait().ok().flatten().is_some())
    }

    /// Stop one process: SIGINT, then SIGKILL after `grace`. `None` if there is no such process.
    pub fn stop(&mut self, name: &str, grace: Duration) -> Option<ExitStatus> {
        let i = self.procs.iter().position(|p| p.name == name)?;
        let mut p = self.procs.remove(i);
        if let Ok(Some(s)) = p.child.try_wait() {
            return Some(s);
        }
        // SAFETY: signalling our own child, not yet reaped.
        unsafe { libc::kill(p.child.id() as libc::pid_t, libc::SIGINT) };
        let deadline = Instant::now() + grace;
        loop {
            if let Ok(Some(s)) = p.child.try_wait() {
                return Some(s);
            }
            if Instant::now() > deadline {
                tracing::warn!("{name} did not stop within {grace:?}: killed");
                let _ = p.child.kill();
                return p.child.wait().ok();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Kill one process at once (a crash, for the fault tests).
    pub fn kill(&mut self, name: &str) {
        if let Some(i) = self.procs.iter().position(|p| p.name == name) {
            let mut p = self.procs.remove(i);
            let _ = p.child.kill();
            let _ = p.child.wait();
        }
    }

    /// Stop every process (all signalled first, so that they stop together).
    pub fn stop_all(&mut self, grace: Duration) {
        for p in &self.procs {
            // SAFETY: as in `stop`.
            unsafe { libc::kill(p.child.id() as libc::pid_t, libc::SIGINT) };
        }
        let names: Vec<String> = self.procs.iter().map(|p| p.name.clone()).collect();
        for n in names {
            self.stop(&n, grace);
        }
    }

    pub fn trace(&self, name: &str) -> Result<Trace> {
        read_csv(&self.dir.join(format!("{name}.csv")))
    }

    pub fn report<T: serde::de::DeserializeOwned>(&self, name: &str) -> Result<T> {
        read_report(&self.dir, name)
    }
}

/// `<dir>/<name>.json`, a process's report.
pub fn read_report<T: serde::de::DeserializeOwned>(dir: &Path, name: &str) -> Result<T> {
    let path = dir.join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

impl Drop for ProcessGroup {
    fn drop(&mut self) {
        self.stop_all(Duration::from_secs(5));
    }
}

pub use report::outputs::read_csv;
