//! `teleop sweep`: runs a grid's points ([`setup::grid`]), each a whole run with its own folder
//! and summary.json; `sweep.csv`, `sweep.md` and `sweep.png` gather them
//! ([`report::sweep_table`]). In-process points run in parallel, one per core; processes and
//! compose points one after the other (they are real time and share the machine).

use crate::compose::ComposeRequest;
use analysis::summary::Summary;
use analysis::sweep::Row;
use anyhow::{bail, Context, Result};
use setup::grid::{point_dir, points, run_request, Point, SweepRequest};
use setup::Driver;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

fn run_point(req: &SweepRequest, p: &Point, dir: &Path) -> Result<Summary> {
    let run = run_request(req, p, dir);
    match req.driver {
        Driver::Compose => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let c = ComposeRequest {
                run,
                link: link::lane::LinkSettings {
                    delay_ms: p.latency_ms,
                    jitter_ms: p.jitter_ms,
                    loss: p.loss,
                    rate_kbps: 0.0,
                    cut: false,
                    frozen: false,
                },
                link_seed: p.seed,
                faults: Vec::new(),
                console: None,
            };
            Ok(crate::compose::run(&c, dir)?.summary)
        }
        _ => Ok(crate::run::run(&run)?.summary),
    }
}

/// Run the sweep; returns its rows in grid order.
pub fn run(req: &SweepRequest) -> Result<Vec<Row>> {
    if req.latencies_ms.is_empty() || req.latencies_ms.iter().any(|l| !(l.is_finite() && *l >= 0.0)) {
        bail!("--latencies-ms {:?}: give one or more latencies >= 0 ms", req.latencies_ms);
    }
    let frac_ok = req.jitter_frac.iter().all(|f| f.is_finite() && *f >= 0.0);
    if !frac_ok || req.jitter_ms.iter().any(|j| !(j.is_finite() && *j >= 0.0)) {
        bail!("--jitter-ms {:?} / --jitter-frac {:?}: give jitters >= 0", req.jitter_ms, req.jitter_frac);
    }
    if req.losses.iter().any(|l| !(0.0..=1.0).contains(l)) {
        bail!("--loss {:?}: give losses in [0, 1]", req.losses);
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
    let jobs = if req.driver == Driver::InProcess { req.jobs.max(1).min(n) } else { 1 };
    eprintln!(
        "[sweep] {} {}: {n} points, {jobs} at a time, into {}",
        req.base.scenario.name(),
        req.driver.name(),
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
                let r = run_point(req, p, &dir).map(|s| Row::of(p, &s, &dir));
                let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                let what = match &r {
                    Ok(r) => format!(
                        "{}, teleop error {:.2} mm, returned {:.3} J",
                        if r.stable { "stable" } else { "UNSTABLE" },
                        r.metrics.teleop_error_rms_m.unwrap_or(f64::NAN) * 1e3,
                        r.ports_returned_max_j
                    ),
                    Err(e) => format!("failed: {e:#}"),
                };
                let vary: Vec<String> = p.vary.iter().map(|(k, v)| format!("{k}={v}")).collect();
                eprintln!(
                    "[sweep] {d}/{n} ({:.0} s) latency {} ms jitter {} ms loss {} seed {} {}: {what}",
                    t0.elapsed().as_secs_f64(),
                    p.latency_ms,
                    p.jitter_ms,
                    p.loss,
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
    report::sweep_table::write(req, &out)?;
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
