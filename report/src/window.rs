//! A recording made from the console's page: the run's rows in a window `[from, to)` of the
//! run's clock, written as the usual run folder (summary.json, trace.csv, config.toml, the
//! plots, run.mcap) under the run's `recordings/NN-tFROM-TOs/`, with `t` from the window's
//! start. The figures are the window's own, from its rows; the processes' whole-run counters
//! (loop timing, the network's, loop b's cycle counts, the physics faults) are not a window's,
//! so `recording.json` beside them says which they are and where the run's own are.

use crate::outputs::write_outputs;
use analysis::summary::summarize;
use anyhow::{ensure, Context, Result};
use serde::Serialize;
use setup::{RunRequest, RunStats, TeleopConfig};
use station::trace::Trace;
use std::path::{Path, PathBuf};

/// What `recording.json` says about a window.
#[derive(Debug, Clone, Serialize)]
pub struct WindowNote {
    pub from_s: f64,
    pub to_s: f64,
    pub rows: usize,
    /// Figures in summary.json that are the whole run's, not the window's.
    pub whole_run: [&'static str; 4],
    pub run_folder: String,
}

/// The rows of `trace` with `from <= t < to`, `t` shifted to start at 0.
pub fn slice(trace: &Trace, from: f64, to: f64) -> Trace {
    let mut out = Trace::new(trace.names.clone());
    let Some(it) = trace.index("t") else { return out };
    for r in trace.rows.iter().filter(|r| r[it] >= from && r[it] < to) {
        let mut r = r.clone();
        r[it] -= from;
        out.push(r);
    }
    out
}

/// Write the window `k` (from 1) of the run in `run_dir` and return its folder.
pub fn write(
    req: &RunRequest,
    cfg: &TeleopConfig,
    trace: &Trace,
    stats: &RunStats,
    (k, from, to): (usize, f64, f64),
    run_dir: &Path,
) -> Result<PathBuf> {
    ensure!(from.is_finite() && to > from, "recording {k}: the window {from}..{to} s is empty");
    let rows = slice(trace, from, to);
    ensure!(rows.len() >= 2, "recording {k}: {from:.2}..{to:.2} s holds {} rows of the run", rows.len());
    let dir = run_dir.join("recordings").join(format!("{k:02}-t{from:.2}-{to:.2}s"));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let summary = summarize(req.scenario, cfg, to - from, &rows, stats, req.driver);
    write_outputs(&dir, req.scenario, cfg, &rows, &summary)?;
    let scene = crate::scene::RecordingScene::of(req.scenario, cfg)?;
    crate::recording::write(&dir.join("run.mcap"), &rows, &summary, Some(&scene))?;
    let note = WindowNote {
        from_s: from,
        to_s: to,
        rows: rows.len(),
        whole_run: ["timing", "network", "loop_b cycle counts", "physics_faults"],
        run_folder: run_dir.display().to_string(),
    };
    std::fs::write(dir.join("recording.json"), serde_json::to_string_pretty(&note)? + "\n")?;
    Ok(dir)
}

/// Write every window (`[from, to]`, run clock) of the run in `run_dir`, and say where each
/// went; a window that cannot be written is said, and the others are still written.
pub fn write_all(
    req: &RunRequest,
    cfg: &TeleopConfig,
    trace: &Trace,
    stats: &RunStats,
    windows: &[[f64; 2]],
    run_dir: &Path,
) {
    for (k, [from, to]) in windows.iter().copied().enumerate() {
        match write(req, cfg, trace, stats, (k + 1, from, to), run_dir) {
            Ok(d) => eprintln!("[teleop] recording {} ({from:.2}-{to:.2} s): {}", k + 1, d.display()),
            Err(e) => eprintln!("[teleop] recording {}: not written: {e:#}", k + 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slice_holds_the_windows_rows_from_its_start() {
        let mut tr = Trace::new(vec!["t".into(), "x".into()]);
        for k in 0..100 {
            tr.push(vec![k as f64 * 0.01, k as f64]);
        }
        let s = slice(&tr, 0.25, 0.5);
        assert_eq!(s.len(), 25);
        assert_eq!(s.rows[0], vec![0.0, 25.0]);
        assert!((s.rows[24][0] - 0.24).abs() < 1e-12 && s.rows[24][1] == 49.0);
        assert!(slice(&tr, 2.0, 3.0).is_empty());
    }
}
