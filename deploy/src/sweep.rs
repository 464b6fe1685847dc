//! `teleop sweep`: one scenario over a grid of one-way latencies (× seeds × any `--vary` keys),
//! each point a whole run with its own folder and summary.json; `sweep.csv`, `sweep.md` and
//! `sweep.png` gather them. In-process points run in parallel, one per core; processes and
//! compose points one after the other (they are real time and share the machine).

use crate::compose::ComposeRequest;
use crate::request::RunRequest;
use crate::summary::Summary;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    InProcess,
    Processes,
    /// The delay in the link service between the two docker-compose sites.
    Compose,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::InProcess => "in-process",
            Mode::Processes => "processes",
            Mode::Compose => "compose",
        }
    }
}

/// One `--vary KEY=V1,V2,...`.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub key: String,
    pub values: Vec<String>,
}

impl std::str::FromStr for Vary {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        let Some((key, vals)) = s.split_once('=') else {
            bail!("--vary {s}: expected KEY=V1,V2,... (e.g. loops.b.weight=1,0.5,0.1)")
        };
        let values: Vec<String> = vals.split(',').map(|v| v.trim().to_string()).filter(|v| !v.is_empty()).collect();
        if key.trim().is_empty() || values.is_empty() {
            bail!("--vary {s}: expected KEY=V1,V2,... with at least one value");
        }
        Ok(Self { key: key.trim().into(), values })
    }
}

#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// What every point shares: scenario, duration, rate, configuration file and `--set`s (its
    /// channel, seed, output and mode are the sweep's per point).
    pub base: RunRequest,
    pub mode: Mode,
    pub latencies_ms: Vec<f64>,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seeds: u64,
    pub vary: Vec<Vary>,
    pub out: PathBuf,
    /// In-process points run at once (default: the cores).
    pub jobs: usize,
}

/// One point of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub latency_ms: f64,
    pub seed: u64,
    /// The `--vary` settings of this point, `KEY=VALUE`.
    pub vary: Vec<(String, String)>,
}

/// One row of sweep.csv.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub latency_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
    pub vary: Vec<(String, String)>,
    pub stable: bool,
    pub ports_returned_max_j: f64,
    pub channel_generated_j: f64,
    pub oscillation_max_m: f64,
    pub teleop_error_rms_m: f64,
    pub slave_real_error_rms_m: f64,
    pub master_force_peak_n: f64,
    pub slave_force_peak_n: f64,
    pub force_fidelity_rel_error: f64,
    pub dir: String,
}

impl Row {
    fn from_summary(p: &Point, req: &SweepRequest, s: &Summary, dir: &Path) -> Self {
        let m = &s.metrics;
        let nan = f64::NAN;
        Row {
            latency_ms: p.latency_ms,
            jitter_ms: req.jitter_ms,
            loss: req.loss,
            seed: p.seed,
            vary: p.vary.clone(),
            stable: s.stable,
            ports_returned_max_j: s.stability.energy.ports_returned_max_j,
            channel_generated_j: s.stability.energy.channel_generated_j,
            oscillation_max_m: s.stability.oscillation_max_m,
            teleop_error_rms_m: m.teleop_error_rms_m.unwrap_or(nan),
            slave_real_error_rms_m: m.slave_real_error_rms_m.unwrap_or(nan),
            master_force_peak_n: m.master_force_peak_n,
            slave_force_peak_n: m.slave_force_peak_n.unwrap_or(nan),
            force_fidelity_rel_error: m.force_fidelity_rel_error.unwrap_or(nan),
            dir: dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        }
    }
}

/// The grid: every latency × every `--vary` combination × seeds 1..=N.
pub fn points(req: &SweepRequest) -> Vec<Point> {
    let mut combos: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for v in &req.vary {
        combos = combos
            .iter()
            .flat_map(|c| v.values.iter().map(move |x| [c.clone(), vec![(v.key.clone(), x.clone())]].concat()))
            .collect();
    }
    let mut out = Vec::new();
    for combo in &combos {
        for &latency_ms in &req.latencies_ms {
            for seed in 1..=req.seeds {
                out.push(Point { latency_ms, seed, vary: combo.clone() });
            }
        }
    }
    out
}

fn point_dir(req: &SweepRequest, k: usize, p: &Point) -> PathBuf {
    let mut name = format!("{k:03}-lat{}-seed{}", p.latency_ms, p.seed);
    for (key, v) in &p.vary {
        let short = key.rsplit('.').next().unwrap_or(key);
        name.push_str(&format!("-{short}{v}"));
    }
    req.out.join(name.replace(['/', ' ', '"'], "_"))
}

fn run_request(req: &SweepRequest, p: &Point, dir: &Path) -> RunRequest {
    let mut r = req.base.clone();
    r.in_process = req.mode == Mode::InProcess;
    r.sets.extend(p.vary.iter().map(|(k, v)| format!("{k}={v}")));
    r.seed = Some(p.seed);
    if req.mode != Mode::Compose {
        r.latency_ms = Some(p.latency_ms);
        r.jitter_ms = Some(req.jitter_ms);
        r.loss = Some(req.loss);
    }
    r.out = Some(dir.to_path_buf());
    r.progress = false;
    r
}

fn run_point(req: &SweepRequest, p: &Point, dir: &Path) -> Result<Summary> {
    let run = run_request(req, p, dir);
    match req.mode {
        Mode::Compose => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let c = ComposeRequest {
                run,
                link: link::lane::LinkSettings {
                    delay_ms: p.latency_ms,
                    jitter_ms: req.jitter_ms,
                    loss: req.loss,
                    rate_kbps: 0.0,
                    cut: false,
                },
                link_seed: p.seed,
                partition: None,
                kills: Vec::new(),
                down_for_s: 2.0,
                restart_router: None,
            };
            crate::compose::run(&c, dir)
        }
        _ => Ok(crate::run::run(&run)?.summary),
    }
}

/// Run the sweep; returns its rows in grid order.
pub fn run(req: &SweepRequest) -> Result<Vec<Row>> {
    if req.latencies_ms.is_empty() || req.latencies_ms.iter().any(|l| !(l.is_finite() && *l >= 0.0)) {
        bail!("--latencies-ms {:?}: give one or more latencies >= 0 ms", req.latencies_ms);
    }
    if req.seeds == 0 {
        bail!("--seeds 0: give at least one seed");
    }
    let pts = points(req);
    // every point's configuration is checked before any runs (a typo fails now, not at point 40)
    for p in &pts {
        run_request(req, p, &req.out).config().with_context(|| format!("sweep point {p:?}"))?;
    }
    std::fs::create_dir_all(&req.out).with_context(|| format!("creating {}", req.out.display()))?;
    let n = pts.len();
    let jobs = if req.mode == Mode::InProcess { req.jobs.max(1).min(n) } else { 1 };
    eprintln!(
        "[sweep] {} {}: {n} points, {jobs} at a time, into {}",
        req.base.scenario.name(),
        req.mode.name(),
        req.out.display()
    );
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<Result<Row>>>> = Mutex::new((0..n).map(|_| None).collect());
    let t0 = std::time::Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(p) = pts.get(k) else { break };
                let dir = point_dir(req, k, p);
                let r = run_point(req, p, &dir).map(|s| Row::from_summary(p, req, &s, &dir));
                let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                let what = match &r {
                    Ok(r) => format!(
                        "{}, teleop error {:.2} mm, returned {:.3} J",
                        if r.stable { "stable" } else { "UNSTABLE" },
                        r.teleop_error_rms_m * 1e3,
                        r.ports_returned_max_j
                    ),
                    Err(e) => format!("failed: {e:#}"),
                };
                let vary: Vec<String> = p.vary.iter().map(|(k, v)| format!("{k}={v}")).collect();
                eprintln!(
                    "[sweep] {d}/{n} ({:.0} s) latency {} ms seed {} {}: {what}",
                    t0.elapsed().as_secs_f64(),
                    p.latency_ms,
                    p.seed,
                    vary.join(" ")
                );
                rows.lock().expect("no worker panics")[k] = Some(r);
            });
        }
    });
    let (mut out, mut failed) = (Vec::with_capacity(n), Vec::new());
    for (k, r) in rows.into_inner().expect("no worker panics").into_iter().enumerate() {
        match r {
            Some(Ok(row)) => out.push(row),
            Some(Err(e)) => failed.push(format!("point {k} ({:?}): {e:#}", pts[k])),
            None => failed.push(format!("point {k} did not run")),
        }
    }
    // what ran is written even when a point failed
    crate::sweep_out::write(req, &out)?;
    if !failed.is_empty() {
        bail!(
            "{} of {n} sweep points failed (the others are in {}):\n{}",
            failed.len(),
            req.out.display(),
            failed.join("\n")
        );
    }
    Ok(out)
}
