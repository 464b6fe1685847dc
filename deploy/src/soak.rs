//! `teleop soak`: the real processes (both arms, both stations, teleoperation) at 1 kHz for a
//! long time, without traces; every window each process prints its step time, period jitter,
//! overruns and resident memory (`[timing]` lines, [`teleop_zenoh::timing::Window`]). Read from
//! the processes' logs into soak.csv, soak.png and soak.json; fails when a process's memory grows
//! (from the second window to the last) by more than the allowed amount.

use crate::watch::{group_poll, Ended, Watch};
use analysis::soak::{assess, parse_line, ProcessSoak, WindowRow};
use anyhow::{bail, Context, Result};
use setup::config::TeleopConfig;
use setup::progress::Progress;
use setup::rig::Scenario;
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

fn read_logs(dir: &Path) -> Result<Vec<WindowRow>> {
    let mut rows = Vec::new();
    for name in ["sim-arm-left", "sim-arm-right", "master-station", "slave-station"] {
        let p = dir.join(format!("{name}.log"));
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        rows.extend(text.lines().filter_map(parse_line));
    }
    Ok(rows)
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
    let rig = setup::rig::build(sc, &cfg)?;
    std::fs::create_dir_all(&req.out).with_context(|| format!("creating {}", req.out.display()))?;
    let dir = req.out.join("processes");
    let stop = crate::watch::interrupt();
    let crate::processes::Launched { mut group, clock, .. } =
        crate::processes::launch(sc, &cfg, &rig, "soak", duration_s, &dir, req.window_s, false)?;
    let mut progress = Progress::new("soak", duration_s, "real time", true);
    let watch = Watch { clock, duration_s, grace_s: 5.0, every: Duration::from_millis(500), progress: &mut progress };
    let ended = watch.run(&stop, |now| Ok(group_poll(&mut group, now, duration_s, None)))?;
    group.stop_all(Duration::from_secs(5));
    if let Ended::Failed(f) = ended {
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
    report::soak_plot::plot(&rows, &req.out.join("soak.png"), &title)?;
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
