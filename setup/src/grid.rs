//! A sweep's grid: one scenario over one-way latencies × seeds × any `--vary` keys, each point a
//! whole run ([`run_request`]). Pure: what runs where, not the running (the launcher's).

use crate::request::RunRequest;
use crate::Driver;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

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
    /// channel, seed, output and driver are the sweep's per point).
    pub base: RunRequest,
    /// Its points' driver: with `compose` the latency is the link service's, not the channel's.
    pub driver: Driver,
    pub latencies_ms: Vec<f64>,
    /// Jitter per point: each of `jitter_ms` (ms), or with `jitter_frac` given, each fraction of
    /// the point's latency instead.
    pub jitter_ms: Vec<f64>,
    pub jitter_frac: Vec<f64>,
    /// Loss per point, each of these.
    pub losses: Vec<f64>,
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
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
    /// The `--vary` settings of this point, `KEY=VALUE`.
    pub vary: Vec<(String, String)>,
}

/// The grid: every latency × jitter × loss × every `--vary` combination × seeds 1..=N.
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
            let jitters: Vec<f64> = if req.jitter_frac.is_empty() {
                req.jitter_ms.clone()
            } else {
                req.jitter_frac.iter().map(|f| f * latency_ms).collect()
            };
            let mut jitters = if jitters.is_empty() { vec![0.0] } else { jitters };
            // a fraction of 0 ms is 0 ms for every fraction: one point
            jitters.dedup_by(|a, b| a == b);
            let losses = if req.losses.is_empty() { vec![0.0] } else { req.losses.clone() };
            for &jitter_ms in &jitters {
                for &loss in &losses {
                    for seed in 1..=req.seeds {
                        out.push(Point { latency_ms, jitter_ms, loss, seed, vary: combo.clone() });
                    }
                }
            }
        }
    }
    out
}

pub fn point_dir(req: &SweepRequest, k: usize, p: &Point) -> PathBuf {
    let mut name = format!("{k:03}-lat{}-jit{}-loss{}-seed{}", p.latency_ms, p.jitter_ms, p.loss, p.seed);
    for (key, v) in &p.vary {
        let short = key.rsplit('.').next().unwrap_or(key);
        name.push_str(&format!("-{short}{v}"));
    }
    req.out.join(name.replace(['/', ' ', '"'], "_"))
}

pub fn run_request(req: &SweepRequest, p: &Point, dir: &Path) -> RunRequest {
    let mut r = req.base.clone();
    r.driver = req.driver;
    r.sets.extend(p.vary.iter().map(|(k, v)| format!("{k}={v}")));
    r.seed = Some(p.seed);
    if req.driver != Driver::Compose {
        r.latency_ms = Some(p.latency_ms);
        r.jitter_ms = Some(p.jitter_ms);
        r.loss = Some(p.loss);
    }
    r.out = Some(dir.to_path_buf());
    r.progress = false;
    r
}
