//! `teleop soak`: the real processes (both arms, both stations, teleoperation) at 1 kHz for a
//! long time, without traces; every window each process prints its step time, period jitter,
//! overruns and resident memory (`[timing]` lines, [`realtime::timing::Window`]). Read from
//! the processes' logs into soak.csv, soak.png and soak.json; fails when a process's memory grows
//! (from the second window to the last) by more than the allowed amount.

use crate::config::TeleopConfig;
use crate::plot::{panels, Series};
use crate::progress::Progress;
use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use plotters::style::RGBColor;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct SoakRequest {
    pub minutes: f64,
    pub window_s: f64,
    pub rate_hz: f64,
    /// Allowed growth of a process's resident memory, second window to last: the larger of
    /// this percentage and `max_growth_kb`.
    pub max_growth_pct: f64,
    pub max_growth_kb: f64,
    pub out: PathBuf,
}

/// One `[timing]` line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowRow {
    pub process: String,
    pub t: f64,
    pub cycles: f64,
    pub step_us_p50: f64,
    pub step_us_p99: f64,
    pub jitter_us_p50: f64,
    pub jitter_us_p99: f64,
    pub jitter_us_max: f64,
    pub overruns: f64,
    pub rss_kb: f64,
}

/// Parse a `[timing] NAME k=v ...` line (`None` for any other line).
pub fn parse_line(line: &str) -> Option<WindowRow> {
    let rest = line.trim().strip_prefix("[timing] ")?;
    let mut it = rest.split_whitespace();
    let process = it.next()?.to_string();
    let kv: std::collections::HashMap<&str, f64> =
        it.filter_map(|p| p.split_once('=')).filter_map(|(k, v)| Some((k, v.parse().ok()?))).collect();
    let g = |k: &str| kv.get(k).copied();
    Some(WindowRow {
        process,
        t: g("t")?,
        cycles: g("cycles")?,
        step_us_p50: g("step_us_p50")?,
        step_us_p99: g("step_us_p99")?,
        jitter_us_p50: g("jitter_us_p50")?,
        jitter_us_p99: g("jitter_us_p99")?,
        jitter_us_max: g("jitter_us_max")?,
        overruns: g("overruns")?,
        rss_kb: g("rss_kb")?,
    })
}

#[derive(Debug, Clone, Serialize)]
pub struct ProcessSoak {
    pub process: String,
    pub windows: usize,
    pub rss_kb_second: f64,
    pub rss_kb_last: f64,
    pub rss_growth_kb: f64,
    pub step_us_p50_first: f64,
    pub step_us_p50_last: f64,
    pub jitter_us_p99_first: f64,
    pub jitter_us_p99_last: f64,
    pub grew: bool,
}

/// Per process: memory from the second window (after warm-up) to the last, timing first to last.
pub fn assess(rows: &[WindowRow], max_pct: f64, max_kb: f64) -> Vec<ProcessSoak> {
    let mut names: Vec<&str> = rows.iter().map(|r| r.process.as_str()).collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|n| {
            let w: Vec<&WindowRow> = rows.iter().filter(|r| r.process == n).collect();
            let (first, last) = (w[0], w[w.len() - 1]);
            let second = w.get(1).copied().unwrap_or(first);
            let growth = last.rss_kb - second.rss_kb;
            let allowed = (second.rss_kb * max_pct / 100.0).max(max_kb);
            ProcessSoak {
                process: n.to_string(),
                windows: w.len(),
                rss_kb_second: second.rss_kb,
                rss_kb_last: last.rss_kb,
                rss_growth_kb: growth,
                step_us_p50_first: first.step_us_p50,
                step_us_p50_last: last.step_us_p50,
                jitter_us_p99_first: first.jitter_us_p99,
                jitter_us_p99_last: last.jitter_us_p99,
                grew: growth > allowed,
            }
        })
        .collect()
}

fn read_logs(dir: &Path) -> Result<Vec<WindowRow>> {
    let mut rows = Vec::new();
    for name in ["sim-arm-left", "sim-arm-right", "master-station", "slave-station"] {
        let p = dir.join(format!("{name}.log"));
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        rows.extend(text.lines().filter_map(parse_line));
    }
    Ok(rows)
}

const COLORS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(255, 127, 14), RGBColor(44, 160, 44), RGBColor(214, 39, 40)];

fn plot(rows: &[WindowRow], path: &Path, title: &str) -> Result<()> {
    let names = ["sim-arm-left", "sim-arm-right", "master", "slave"];
    let series = |f: fn(&WindowRow) -> f64| -> Vec<Series> {
        names
            .iter()
            .zip(COLORS)
            .map(|(n, c)| Series {
                label: n.to_string(),
                color: c,
                width: 2,
                points: rows.iter().filter(|r| r.process == *n).map(|r| (r.t / 60.0, f(r))).collect(),
            })
            .collect()
    };
    let all = vec![
        ("resident memory".to_string(), "time [min]", "RSS [MB]".to_string(), series(|r| r.rss_kb / 1024.0)),
        ("step time p50".to_string(), "time [min]", "µs".to_string(), series(|r| r.step_us_p50)),
        ("period jitter p99".to_string(), "time [min]", "µs".to_string(), series(|r| r.jitter_us_p99)),
        ("overruns per window".to_string(), "time [min]", "count".to_string(), series(|r| r.overruns)),
    ];
    panels(path, title, 2, &all)?;
    Ok(())
}

/// Run the soak; `Err` when a process's memory grew (after writing everything).
pub fn run(req: &SoakRequest) -> Result<Vec<ProcessSoak>> {
    anyhow::ensure!(req.minutes.is_finite() && req.minutes > 0.0, "--minutes {}: must be > 0", req.minutes);
    anyhow::ensure!(req.window_s.is_finite() && req.window_s > 0.0, "--window-s {}: must be > 0", req.window_s);
    let duration_s = req.minutes * 60.0;
    anyhow::ensure!(
        duration_s >= 3.0 * req.window_s,
        "--minutes: the soak needs at least 3 windows of {} s",
        req.window_s
    );
    let sc = Scenario::Teleop;
    let mut cfg = TeleopConfig { rate_hz: req.rate_hz, ..Default::default() };
    cfg.arm.interface_hz = req.rate_hz;
    cfg.validate()?;
    let rig = crate::scenario::build(sc, &cfg)?;
    std::fs::create_dir_all(&req.out).with_context(|| format!("creating {}", req.out.display()))?;
    let dir = req.out.join("processes");
    let stop = crate::processes::interrupt_flag();
    let crate::processes::Launched { mut group, clock, .. } =
        crate::processes::launch(sc, &cfg, &rig, "soak", duration_s, &dir, req.window_s, false)?;
    let mut progress = Progress::new("soak", duration_s, "real time", true);
    let mut failed = None;
    while clock.now() < duration_s + 5.0 && !stop.load(std::sync::atomic::Ordering::Relaxed) && !group.all_exited() {
        std::thread::sleep(Duration::from_millis(500));
        if let Some((name, status)) = group.exited() {
            if clock.now() < duration_s - 0.5 {
                failed =
                    Some(format!("{name} exited early ({status}); see {}", dir.join(format!("{name}.log")).display()));
                break;
            }
        }
        progress.update(clock.now().clamp(0.0, duration_s));
    }
    progress.finish();
    group.stop_all(Duration::from_secs(5));
    if let Some(f) = failed {
        bail!(f);
    }
    let rows = read_logs(&dir)?;
    let mut csv = String::from(
        "process,t,cycles,step_us_p50,step_us_p99,jitter_us_p50,jitter_us_p99,jitter_us_max,overruns,rss_kb\n",
    );
    for r in &rows {
        csv += &format!(
            "{},{:.1},{},{},{},{},{},{},{},{}\n",
            r.process,
            r.t,
            r.cycles,
            r.step_us_p50,
            r.step_us_p99,
            r.jitter_us_p50,
            r.jitter_us_p99,
            r.jitter_us_max,
            r.overruns,
            r.rss_kb
        );
    }
    std::fs::write(req.out.join("soak.csv"), csv)?;
    let verdict = assess(&rows, req.max_growth_pct, req.max_growth_kb);
    anyhow::ensure!(
        verdict.len() == 4,
        "expected [timing] lines from 4 processes, got {} (see {})",
        verdict.len(),
        dir.display()
    );
    let title = format!("soak: teleop at {} Hz for {} min, {} s windows", req.rate_hz, req.minutes, req.window_s);
    plot(&rows, &req.out.join("soak.png"), &title)?;
    std::fs::write(req.out.join("soak.json"), serde_json::to_string_pretty(&verdict)? + "\n")?;
    for v in &verdict {
        println!(
            "{:<15} {:>3} windows  RSS {:>8.0} -> {:>8.0} kB ({:+.0})  step p50 {:>6.1} -> {:>6.1} us  jitter p99 {:>7.1} -> {:>7.1} us{}",
            v.process, v.windows, v.rss_kb_second, v.rss_kb_last, v.rss_growth_kb, v.step_us_p50_first, v.step_us_p50_last,
            v.jitter_us_p99_first, v.jitter_us_p99_last, if v.grew { "  GREW" } else { "" }
        );
    }
    if let Some(g) = verdict.iter().find(|v| v.grew) {
        bail!(
            "{}: resident memory grew by {:.0} kB over the soak (see {})",
            g.process,
            g.rss_growth_kb,
            req.out.join("soak.png").display()
        );
    }
    Ok(verdict)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_timing_lines_and_flags_growth() {
        let l = "[timing] master t=61.0 window_s=60.0 cycles=60000 step_us_p50=20.5 step_us_p99=60.0 jitter_us_p50=70.5 jitter_us_p99=900.0 jitter_us_max=2000.0 overruns=3 rss_kb=12000";
        let r = parse_line(l).unwrap();
        assert_eq!((r.process.as_str(), r.cycles, r.rss_kb), ("master", 60000.0, 12000.0));
        assert!(parse_line("[timing] master t=x").is_none() && parse_line("other").is_none());
        let mk = |t: f64, rss: f64| WindowRow { t, rss_kb: rss, ..r.clone() };
        let flat = assess(&[mk(60.0, 20000.0), mk(120.0, 12000.0), mk(180.0, 12100.0)], 10.0, 2048.0);
        assert!(!flat[0].grew, "the first window (warm-up) is not the reference; 100 kB is within bounds");
        let grew = assess(&[mk(60.0, 12000.0), mk(120.0, 12000.0), mk(180.0, 16000.0)], 10.0, 2048.0);
        assert!(grew[0].grew && grew[0].rss_growth_kb == 4000.0);
    }
}
