//! `teleop run`: load the configuration, build the scenario, run it, write DIR.

use crate::config::TeleopConfig;
use crate::harness::{self, RunStats};
use crate::metrics::{self, Checks, Metrics, Stability};
use crate::plot::{self, Series};
use crate::scenario::{self, Scenario};
use crate::trace::Trace;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use station::ChannelStats;
use std::path::{Path, PathBuf};

/// Everything `teleop run` was asked for.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub scenario: Scenario,
    pub in_process: bool,
    pub duration_s: Option<f64>,
    pub rate_hz: Option<f64>,
    pub latency_ms: Option<f64>,
    pub jitter_ms: Option<f64>,
    pub loss: Option<f64>,
    pub seed: Option<u64>,
    pub config: Option<PathBuf>,
    pub sets: Vec<String>,
    pub out: Option<PathBuf>,
    pub progress: bool,
}

impl RunRequest {
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            in_process: true,
            duration_s: None,
            rate_hz: None,
            latency_ms: None,
            jitter_ms: None,
            loss: None,
            seed: None,
            config: None,
            sets: Vec::new(),
            out: None,
            progress: false,
        }
    }

    /// The effective configuration: file, `--set`, then the dedicated flags.
    pub fn config(&self) -> Result<TeleopConfig> {
        let mut cfg = TeleopConfig::load(self.config.as_deref(), &self.sets)?;
        if let Some(r) = self.rate_hz {
            cfg.rate_hz = r;
            cfg.arm.interface_hz = r;
            if cfg.arm.physics_hz < r {
                cfg.arm.physics_hz = r;
            }
        }
        for ch in [&mut cfg.channel.to_slave, &mut cfg.channel.to_master] {
            if let Some(v) = self.latency_ms {
                ch.latency_ms = v;
            }
            if let Some(v) = self.jitter_ms {
                ch.jitter_ms = v;
            }
            if let Some(v) = self.loss {
                ch.loss = v;
            }
        }
        if let Some(s) = self.seed {
            cfg.channel.to_slave.seed = s;
            cfg.channel.to_master.seed = s.wrapping_add(1);
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub wall_s: f64,
    pub controller_step_us_p50: f64,
    pub controller_step_us_p99: f64,
    /// Virtual seconds simulated per wall-clock second.
    pub realtime_factor: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct LoopBReport {
    /// Which wrench estimate drove loop b: "torque" (exact) or "pose" (eq. 17 as printed).
    pub wrench: &'static str,
    pub clip: f64,
    pub master_clip_cycles: u64,
    pub slave_clip_cycles: Option<u64>,
    pub cycles: u64,
    /// Largest eigenvalue of 𝒦p·Ko seen, 1/s.
    pub master_max_rate_per_s: f64,
    pub slave_max_rate_per_s: Option<f64>,
}

/// One direction of the pose stream between the stations.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct NetDirection {
    /// Published by the sender.
    pub sent: u64,
    /// Decoded and accepted by the receiver (put on its injected channel).
    pub received: u64,
    /// Handed to the controller (the newest sample wins each cycle).
    pub delivered: u64,
    /// Older than the last delivered sequence number.
    pub dropped_stale: u64,
    /// Arrived together with a newer one before the controller's cycle.
    pub superseded: u64,
    /// Payloads the decoder refused.
    pub rejected: u64,
    /// Lost on purpose by the injected channel.
    pub lost_injected: u64,
}

impl NetDirection {
    pub fn in_memory(c: &ChannelStats) -> Self {
        Self {
            sent: c.sent,
            received: c.sent,
            delivered: c.received,
            dropped_stale: c.dropped_stale,
            superseded: c.superseded,
            rejected: 0,
            lost_injected: c.lost_injected,
        }
    }

    pub fn over_zenoh(sent: u64, receiver: &station::process::StationReport) -> Self {
        let c = &receiver.channel;
        Self {
            sent,
            received: receiver.poses_received,
            delivered: c.received,
            dropped_stale: c.dropped_stale,
            superseded: c.superseded,
            rejected: receiver.poses_rejected,
            lost_injected: c.lost_injected,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Network {
    pub master_to_slave: NetDirection,
    pub slave_to_master: NetDirection,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub scenario: &'static str,
    pub mode: &'static str,
    pub duration_s: f64,
    pub rate_hz: f64,
    pub latency_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
    pub stable: bool,
    pub metrics: Metrics,
    pub timing: Timing,
    pub stability: Stability,
    pub checks: Checks,
    pub loop_b: LoopBReport,
    pub network: Network,
    pub physics_faults: u64,
}

/// What a finished run left behind.
pub struct RunOutput {
    pub dir: PathBuf,
    pub summary: Summary,
    pub trace: Trace,
}

fn fresh_dir(scenario: Scenario) -> Result<PathBuf> {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    for k in 0..1000 {
        let name =
            if k == 0 { format!("{}-{secs}", scenario.name()) } else { format!("{}-{secs}-{k}", scenario.name()) };
        let p = Path::new("runs").join(name);
        if !p.exists() {
            return Ok(p);
        }
    }
    bail!("cannot find a fresh folder under runs/")
}

fn col_max(tr: &Trace, name: &str) -> Option<f64> {
    tr.has(name).then(|| tr.col(name).into_iter().fold(0.0, f64::max))
}

pub fn summarize(
    req: &RunRequest,
    cfg: &TeleopConfig,
    duration_s: f64,
    tr: &Trace,
    stats: &RunStats,
    mode: &'static str,
) -> Summary {
    let (metrics, checks) = metrics::compute(req.scenario, cfg, tr);
    let stability = metrics::stability(tr, cfg.rate_hz);
    let has_slave = tr.has("s_real_x");
    Summary {
        scenario: req.scenario.name(),
        mode,
        duration_s,
        rate_hz: cfg.rate_hz,
        latency_ms: cfg.channel.to_slave.latency_ms,
        jitter_ms: cfg.channel.to_slave.jitter_ms,
        loss: cfg.channel.to_slave.loss,
        seed: cfg.channel.to_slave.seed,
        stable: stability.stable() && stats.physics_faults == 0,
        metrics,
        timing: Timing {
            wall_s: stats.wall_s,
            controller_step_us_p50: metrics::percentile(&stats.step_us, 0.5),
            controller_step_us_p99: metrics::percentile(&stats.step_us, 0.99),
            realtime_factor: duration_s / stats.wall_s.max(1e-9),
        },
        stability,
        checks,
        loop_b: LoopBReport {
            wrench: match cfg.loops.b.wrench {
                station::config::WrenchMode::Torque => "torque",
                station::config::WrenchMode::Pose => "pose",
            },
            clip: cfg.loops.b.clip,
            master_clip_cycles: stats.master_clip_cycles,
            slave_clip_cycles: has_slave.then_some(stats.slave_clip_cycles),
            cycles: stats.cycles,
            master_max_rate_per_s: col_max(tr, "m_kb_max_rate").unwrap_or(0.0),
            slave_max_rate_per_s: col_max(tr, "s_kb_max_rate"),
        },
        network: stats.network.clone().unwrap_or(Network {
            master_to_slave: NetDirection::in_memory(&stats.to_slave),
            slave_to_master: NetDirection::in_memory(&stats.to_master),
        }),
        physics_faults: stats.physics_faults,
    }
}

/// Run a scenario and write its outputs. Returns where they went.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    let cfg = req.config()?;
    let duration_s = req.duration_s.unwrap_or(req.scenario.default_duration_s());
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 24.0 * 3600.0) {
        bail!("--duration {duration_s}: must be a positive number of seconds (at most a day)");
    }
    let rig = scenario::build(req.scenario, &cfg).map_err(anyhow::Error::msg).context("building the scenario")?;
    let dir = match &req.out {
        Some(d) => d.clone(),
        None => fresh_dir(req.scenario)?,
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating output folder {}", dir.display()))?;
    if !req.in_process {
        return run_processes(req, &cfg, rig, duration_s, dir);
    }
    tracing::info!(scenario = req.scenario.name(), duration_s, rate_hz = cfg.rate_hz, dir = %dir.display(), "running in virtual time");
    let show = req.progress;
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut last_decile = -1i64;
    let (trace, stats) = harness::run_in_process(rig, &cfg, duration_s, |t: f64| {
        if !show {
            return;
        }
        if tty {
            eprint!("\r[teleop] {} {:6.1}/{:.1} s virtual", req.scenario.name(), t, duration_s);
        } else {
            let decile = (10.0 * t / duration_s).floor() as i64;
            if decile > last_decile {
                last_decile = decile;
                eprintln!("[teleop] {} {:6.1}/{:.1} s virtual", req.scenario.name(), t, duration_s);
            }
        }
    });
    if show && tty {
        eprintln!();
    }
    let summary = summarize(req, &cfg, duration_s, &trace, &stats, "in-process");
    write_outputs(&dir, req.scenario, &cfg, &trace, &summary)?;
    Ok(RunOutput { dir, summary, trace })
}

pub fn write_outputs(
    dir: &Path,
    scenario: Scenario,
    cfg: &TeleopConfig,
    trace: &Trace,
    summary: &Summary,
) -> Result<()> {
    let json = serde_json::to_string_pretty(summary)?;
    std::fs::write(dir.join("summary.json"), json + "\n").context("writing summary.json")?;
    trace.write_csv(&dir.join("trace.csv")).context("writing trace.csv")?;
    std::fs::write(dir.join("config.toml"), cfg.to_toml()).context("writing config.toml")?;
    let title = format!(
        "{} ({}), {} Hz, latency {} ms: stable = {}",
        scenario.name(),
        summary.mode,
        cfg.rate_hz,
        cfg.channel.to_slave.latency_ms,
        summary.stable
    );
    let fixture = (scenario == Scenario::Fixture).then(|| {
        let c = &cfg.loops.c;
        c.line_xyz
    });
    plot::experiment(trace, &dir.join("positions_forces.png"), &title, fixture).map_err(anyhow::Error::msg)?;
    match scenario {
        Scenario::Admittance => plot_admittance(dir, cfg, trace, summary)?,
        Scenario::Stiffness => plot_stiffness(dir, cfg, trace, summary)?,
        _ => {}
    }
    Ok(())
}

fn plot_admittance(dir: &Path, cfg: &TeleopConfig, tr: &Trace, s: &Summary) -> Result<()> {
    let a = &cfg.scenario.admittance_axis;
    let dt = 1.0 / cfg.rate_hz;
    let sim = tr.col(&format!("m_sim_{a}"));
    let real_v = tr.col(&format!("m_real_v_{a}"));
    let f = tr.col(&format!("m_force_{a}"));
    let pts: Vec<(f64, f64)> =
        (0..sim.len().saturating_sub(1)).map(|k| (-f[k], (sim[k + 1] - sim[k]) / dt - real_v[k])).collect();
    let fmax = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    let kp = cfg.loops.b.admittance_lin;
    let pred = vec![(-fmax, -fmax * kp), (fmax, fmax * kp)];
    let title = format!(
        "eq. 16 along {a}: measured {:.5} vs predicted {:.5} m/(s N)",
        s.metrics.measured_admittance_m_per_s_per_n.unwrap_or(f64::NAN),
        kp
    );
    let gap = vec![
        plot::series(tr, &format!("m_sim_{a}"), "m.s.", plot::MS, 1.0),
        plot::series(tr, &format!("m_real_{a}"), "m.r.", plot::MR, 1.0),
    ];
    let panels = vec![
        (
            "relative velocity vs balanced force".to_string(),
            "force the joint controller balances [N]",
            "v(m.s.) - v(m.r.) [m/s]".to_string(),
            vec![
                Series { label: "measured".into(), color: plot::MR, width: 3, points: pts },
                Series { label: "predicted: Kp".into(), color: plot::VF, width: 2, points: pred },
            ],
        ),
        ("gap closing".to_string(), "time [s]", format!("{a} [m]"), gap),
    ];
    plot::panels(&dir.join("admittance.png"), &title, 2, &panels).map_err(anyhow::Error::msg)
}

fn plot_stiffness(dir: &Path, cfg: &TeleopConfig, tr: &Trace, s: &Summary) -> Result<()> {
    let a = &cfg.scenario.stiffness_axis;
    let pos = vec![
        plot::series(tr, &format!("m_real_{a}"), "m.r.", plot::MR, 1.0),
        plot::series(tr, &format!("m_sim_{a}"), "m.s.", plot::MS, 1.0),
        plot::series(tr, &format!("s_sim_{a}"), "s.s.", plot::SS, 1.0),
        plot::series(tr, &format!("s_real_{a}"), "s.r.", plot::SR, 1.0),
    ];
    let force = vec![
        plot::series(tr, &format!("m_force_{a}"), "master", plot::MR, -1.0),
        plot::series(tr, &format!("s_force_{a}"), "slave", plot::SR, 1.0),
    ];
    let title = format!(
        "eq. 20 along {a}: Ke measured {:.1} vs predicted {:.1} N/m",
        s.metrics.measured_stiffness_n_per_m.unwrap_or(f64::NAN),
        s.metrics.predicted_stiffness_n_per_m.unwrap_or(f64::NAN)
    );
    let panels = vec![
        ("series springs: positions".to_string(), "time [s]", format!("{a} [m]"), pos),
        ("balanced forces".to_string(), "time [s]", format!("f{a} [N]"), force),
    ];
    plot::panels(&dir.join("stiffness.png"), &title, 2, &panels).map_err(anyhow::Error::msg)
}

/// The real processes on loopback, in real time.
fn run_processes(
    req: &RunRequest,
    cfg: &TeleopConfig,
    rig: scenario::Rig,
    duration_s: f64,
    dir: PathBuf,
) -> Result<RunOutput> {
    // find (or build) the binaries first: the run's clock starts when the processes do
    for name in ["sim-arm", "master-station", "slave-station"] {
        crate::processes::binary(name)?;
    }
    let t0 = station::process::unix_now();
    let session = format!("run-{}-{}", std::process::id(), t0 as u64);
    let plan = crate::processes::plan(req.scenario, cfg, &rig, &session, duration_s, t0);
    tracing::info!(scenario = req.scenario.name(), duration_s, session = %session, dir = %dir.display(), "running the processes");
    let run = crate::processes::launch(&plan, &dir, duration_s, req.progress)?;
    let trace = crate::processes::merge(&run, cfg, req.scenario.has_slave());
    let (m, s) = (&run.master.1, &run.slave.1);
    let stats = RunStats {
        wall_s: run.wall_s,
        step_us: Vec::new(),
        master_clip_cycles: m.clip_cycles,
        slave_clip_cycles: s.clip_cycles,
        cycles: m.cycles,
        physics_faults: run.left_report.physics_faults + run.right_report.physics_faults,
        network: Some(Network {
            master_to_slave: NetDirection::over_zenoh(m.poses_sent, s),
            slave_to_master: NetDirection::over_zenoh(s.poses_sent, m),
        }),
        ..Default::default()
    };
    let mut summary = summarize(req, cfg, duration_s, &trace, &stats, "processes");
    summary.timing.controller_step_us_p50 = m.step_us_p50.max(s.step_us_p50);
    summary.timing.controller_step_us_p99 = m.step_us_p99.max(s.step_us_p99);
    summary.timing.realtime_factor = 1.0;
    write_outputs(&dir, req.scenario, cfg, &trace, &summary)?;
    Ok(RunOutput { dir, summary, trace })
}
