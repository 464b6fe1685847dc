//! `teleop run`: load the configuration, build the scenario, run it in virtual time or as
//! processes, write DIR.

use crate::harness;
use crate::outputs::write_outputs;
use crate::progress::Progress;
use crate::request::RunRequest;
use crate::scenario;
use crate::summary::{summarize, Summary};
use crate::trace::Trace;
use anyhow::{bail, Context, Result};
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

/// The scripted clutch windows as the slave station lived them: from its first clutched row
/// (the command's arrival) to its first row released again.
fn clutch_windows(script: &[[f64; 2]], slave: &crate::trace::Trace) -> Vec<crate::faults::Fault> {
    let (t, c) = (slave.col("t"), slave.col("s_clutched"));
    script
        .iter()
        .map(|[on, off]| {
            let start = (0..t.len()).find(|k| t[*k] >= *on && c[*k] > 0.5).map_or(*on, |k| t[k]);
            let end = (0..t.len()).find(|k| t[*k] >= off.max(start) && c[*k] < 0.5).map_or(*off, |k| t[k]);
            crate::faults::Fault::new("clutch", start, end)
        })
        .collect()
}

/// Run a scenario and write its outputs. Returns where they went.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    let cfg = req.config()?;
    let duration_s = req.duration_s.unwrap_or(req.scenario.default_duration_s());
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 24.0 * 3600.0) {
        bail!("--duration {duration_s}: must be a positive number of seconds (at most a day)");
    }
    let rig = scenario::build(req.scenario, &cfg).context("building the scenario")?;
    let dir = match &req.out {
        Some(d) => d.clone(),
        None => fresh_dir(req.scenario.name())?,
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("creating output folder {}", dir.display()))?;
    let (trace, stats, mode) = if req.in_process {
        tracing::info!(scenario = req.scenario.name(), duration_s, dir = %dir.display(), "running in virtual time");
        let mut progress = Progress::new(req.scenario.name(), duration_s, "virtual", req.progress);
        let (tr, st) = harness::run_in_process(rig, &cfg.scenario, cfg.rate_hz, duration_s, &mut progress);
        (tr, st, "in-process")
    } else {
        let (tr, st) = crate::processes::run(req, &cfg, &rig, duration_s, &dir)?;
        (tr, st, "processes")
    };
    let mut summary = summarize(req.scenario, &cfg, duration_s, &trace, &stats, mode);
    if mode == "processes" {
        summary.timing.realtime_factor = 1.0;
    }
    if !cfg.scenario.clutch.is_empty() && req.scenario.has_slave() {
        // the slave station's own rows (as processes the merged trace samples it on the master's)
        let own = match mode {
            "processes" => Some(crate::group::read_csv(&dir.join("processes/slave-station.csv"))?),
            _ => None,
        };
        let slave = own.as_ref().unwrap_or(&trace);
        let windows = clutch_windows(&cfg.scenario.clutch, slave);
        summary.clutch = Some(crate::faults::figures(&windows, &trace, slave, &cfg, duration_s));
        crate::faults::plot(&trace, slave, &windows, &cfg.supervision, &dir.join("clutch.png"))?;
    }
    write_outputs(&dir, req.scenario, &cfg, &trace, &summary)?;
    crate::recording::write(&dir.join("run.mcap"), &trace, &summary)?;
    if summary.interrupted {
        eprintln!("[teleop] interrupted: wrote what ran to {}", dir.display());
    }
    Ok(RunOutput { dir, summary, trace })
}
