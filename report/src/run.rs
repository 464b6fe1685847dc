//! A run's folder from its trace and reports, whichever driver ran it; and a run in virtual
//! time end to end (no processes, no network: what the tests and the benches call).

use crate::outputs::write_outputs;
use analysis::summary::{summarize, Summary};
use anyhow::{bail, Context, Result};
use setup::harness;
use setup::progress::Progress;
use setup::rig::Rig;
use setup::{RunRequest, RunStats, TeleopConfig};
use station::trace::Trace;
use std::path::{Path, PathBuf};

/// What a finished run left behind.
pub struct RunOutput {
    pub dir: PathBuf,
    pub summary: Summary,
    pub trace: Trace,
}

/// A new folder `runs/<stem>-<unix s>[-k]`.
pub fn fresh_dir(stem: &str) -> Result<PathBuf> {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    for k in 0..1000 {
        let name = if k == 0 { format!("{stem}-{secs}") } else { format!("{stem}-{secs}-{k}") };
        let p = Path::new("runs").join(name);
        if !p.exists() {
            return Ok(p);
        }
    }
    bail!("cannot find a fresh folder under runs/")
}

/// The effective configuration, the duration, the rig and the (created) folder of a run.
pub fn prepare(req: &RunRequest) -> Result<(TeleopConfig, f64, Rig, PathBuf)> {
    let cfg = req.config()?;
    let duration_s = req.duration_s.unwrap_or(req.scenario.default_duration_s());
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 24.0 * 3600.0) {
        bail!("--duration {duration_s}: must be a positive number of seconds (at most a day)");
    }
    let rig = setup::rig::build(req.scenario, &cfg).context("building the scenario")?;
    let dir = match &req.out {
        Some(d) => d.clone(),
        None => fresh_dir(req.scenario.name())?,
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating output folder {}", dir.display()))?;
    Ok((cfg, duration_s, rig, dir))
}

/// Run `req` in virtual time and write its folder.
pub fn in_process(req: &RunRequest) -> Result<RunOutput> {
    let (cfg, duration_s, rig, dir) = prepare(req)?;
    let mut progress = Progress::new(req.scenario.name(), duration_s, "virtual", req.progress);
    let (trace, stats) = harness::run_in_process(rig, &cfg.scenario, cfg.rate_hz, duration_s, &mut progress);
    let partitions: Vec<analysis::faults::Fault> = if req.scenario.has_slave() {
        let kind = "partition (virtual time)";
        cfg.scenario.partition.iter().map(|[a, b]| analysis::faults::Fault::new(kind, *a, *b)).collect()
    } else {
        Vec::new()
    };
    let out = finish(req, &cfg, duration_s, dir, trace, &stats, None)?;
    if partitions.is_empty() {
        return Ok(out);
    }
    let mut out = out;
    out.summary.faults = Some(analysis::faults::figures(&partitions, &out.trace, &out.trace, &cfg, duration_s));
    crate::fault_plot::plot(&out.trace, &out.trace, &partitions, &cfg.supervision, &out.dir.join("faults.png"))?;
    std::fs::write(out.dir.join("summary.json"), serde_json::to_string_pretty(&out.summary)? + "\n")?;
    Ok(out)
}

/// Summarise a run that ran and write its folder: summary.json, trace.csv, config.toml, the
/// plots, run.mcap, and the clutch's figures (`slave`: the slave station's own rows, if they
/// are not the trace's).
#[allow(clippy::too_many_arguments)]
pub fn finish(
    req: &RunRequest,
    cfg: &TeleopConfig,
    duration_s: f64,
    dir: PathBuf,
    trace: Trace,
    stats: &RunStats,
    slave: Option<&Trace>,
) -> Result<RunOutput> {
    let mut summary = summarize(req.scenario, cfg, duration_s, &trace, stats, req.driver);
    if req.driver.processes() {
        summary.timing.realtime_factor = 1.0;
    }
    if !cfg.scenario.clutch.is_empty() && req.scenario.has_slave() {
        let slave = slave.unwrap_or(&trace);
        let windows = analysis::faults::clutch_windows(&cfg.scenario.clutch, slave);
        summary.clutch = Some(analysis::faults::figures(&windows, &trace, slave, cfg, duration_s));
        crate::fault_plot::plot(&trace, slave, &windows, &cfg.supervision, &dir.join("clutch.png"))?;
    }
    write_outputs(&dir, req.scenario, cfg, &trace, &summary)?;
    let scene = crate::scene::RecordingScene::of(req.scenario, cfg)?;
    crate::recording::write(&dir.join("run.mcap"), &trace, &summary, Some(&scene))?;
    if summary.interrupted {
        eprintln!("[teleop] interrupted: wrote what ran to {}", dir.display());
    }
    Ok(RunOutput { dir, summary, trace })
}
