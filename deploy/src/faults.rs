//! `teleop faults`: the fault matrix as processes on loopback, one fault per run of the pair's
//! four processes: `SIGSTOP`/`SIGCONT` of a process for 0.3, 1 and 3 s; busy threads for 5 s (at
//! normal, then at the stations' real-time priority); a link stall of 0.5 s (docs/faults.md). In
//! motion and in contact, at 100 Hz and 1 kHz; then faults.md, faults.json and faults.png.

use analysis::fault_matrix::{self, Bounds, Class, Row, RunRow};
use analysis::faults::STOP_ALLOWANCE_S;
use anyhow::{Context, Result};
use inject::{schedules, Act, Executor, Schedule};
pub use inject::{AFTER_S, FAULT_AT_S};
use report::fault_matrix_plot::Curve;
use setup::request::RunRequest;
use setup::rig::Scenario;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Set {
    /// Motion at 100 Hz: every fault once (15 runs, about 6 minutes).
    Quick,
    /// Motion and contact, 100 Hz and 1 kHz (60 runs, about 25 minutes).
    All,
}

#[derive(Debug, Clone, clap::Args)]
pub struct FaultsArgs {
    #[arg(long, value_enum, default_value = "all")]
    pub set: Set,
    /// Only the runs whose name contains one of these, comma separated
    /// (freeze-slave-station-0.3s, ... -1s, -3s, freeze-master-station-*, freeze-sim-arm-right-*,
    /// freeze-sim-arm-left-*, busy, busy-rt, stall).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Only these situations (motion, contact), comma separated.
    #[arg(long, value_delimiter = ',')]
    pub situations: Vec<String>,
    /// Only these rates (100, 1000), comma separated.
    #[arg(long, value_delimiter = ',')]
    pub rates: Vec<f64>,
    /// Extra `--set key=value` for every run.
    #[arg(long = "set-key", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Where the pair is at the fault: its circle in free space, or drawn 5 cm into an object
/// (`teleop`, contact from 2 s; `stiffness`'s hand is a force source, no operator: docs/faults.md).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Situation {
    Motion,
    Contact,
}

impl Situation {
    fn name(self) -> &'static str {
        match self {
            Situation::Motion => "motion",
            Situation::Contact => "contact",
        }
    }

    fn sets(self) -> Vec<String> {
        match self {
            Situation::Motion => vec![],
            Situation::Contact => vec!["scenario.teleop_contact_s=2".into()],
        }
    }
}

/// A run of the matrix: its request, folder, schedule.
fn one(
    situation: Situation,
    rate_hz: f64,
    s: &Schedule,
    sets: &[String],
    dir: &Path,
) -> Result<(Vec<Row>, RunRow, Vec<Curve>)> {
    let mut req = RunRequest::new(Scenario::Teleop);
    req.driver = setup::Driver::Processes;
    req.duration_s = Some(s.duration_s);
    req.rate_hz = Some(rate_hz);
    req.sets = sets.to_vec();
    req.progress = true;
    req.out = Some(dir.to_path_buf());
    for st in s.steps.iter().filter(|st| st.act == Act::Stall) {
        for ch in ["to_slave", "to_master"] {
            req.sets.push(format!("channel.{ch}.stall_from_s={}", st.at_s));
            req.sets.push(format!("channel.{ch}.stall_s={}", st.secs));
        }
    }
    let (cfg, duration_s, rig, dir) = report::run::prepare(&req)?;
    let mut ex = Executor::new(s.steps.clone(), cfg.realtime.loop_priority(false));
    let (trace, stats) = crate::processes::run_with(&req, &cfg, &rig, duration_s, &dir, &mut |now, g| ex.tick(now, g))?;
    let faults = ex.faults();
    let notes = std::mem::take(&mut ex.notes);
    drop(ex);
    let out = report::run::finish(&req, &cfg, duration_s, dir.clone(), trace, &stats, None)?;
    let slave = crate::group::read_csv(&dir.join("processes/slave-station.csv"))?;
    let arm = crate::group::read_csv(&dir.join("processes/sim-arm-right.csv"))?;
    let traces = fault_matrix::Traces { merged: &out.trace, slave: &slave, arm: &arm };
    let situation = situation.name();
    let figs = analysis::faults::figures(&faults, &out.trace, &slave, &cfg, duration_s);
    let stop_after = cfg.supervision.peer_timeout_s + STOP_ALLOWANCE_S;
    let rows: Vec<Row> = figs
        .iter()
        .zip(&s.steps)
        .map(|(f, st)| {
            let class = if matches!(st.act, Act::Starve { .. }) { Class::Load } else { Class::Cut };
            let rows = (0.1 * rate_hz).round().max(1.0) as usize;
            let closing = f
                .rejoin_s
                .and_then(|r| fault_matrix::closing_speed(&out.trace, &cfg, r, r + cfg.supervision.ramp_s, rows));
            fault_matrix::row(situation, rate_hz, &s.name, class, f, closing, &traces, stop_after, AFTER_S)
        })
        .collect();
    let bound_mm = Bounds::at(rate_hz).frozen_m * 1e3;
    // a panel per frozen process, and one for the load and the stall; each curve over its fault
    // (the slave follows again after it)
    let group = match s.steps.first().map(|st| st.act) {
        Some(Act::Freeze(p)) => format!("{p} frozen"),
        _ => "busy threads, stall".into(),
    };
    let curves = faults
        .iter()
        .map(|f| Curve {
            panel: format!("{situation}, {rate_hz} Hz, {group}"),
            label: f.kind.clone(),
            points: fault_matrix::distance(&arm, f.start_s, f.start_s - 0.5, f.end_s + 0.2)
                .into_iter()
                .map(|(t, d)| (t - f.start_s, d * 1e3))
                .collect(),
            bound_mm,
        })
        .collect();
    let sm = &out.summary;
    let slave_guard = sm.arms.iter().find(|a| a.arm == "slave");
    let timing = [&sm.timing.master, &sm.timing.slave, &sm.timing.sim_left, &sm.timing.sim_right];
    let sum = |f: fn(&analysis::summary::LoopFigures) -> u64| timing.iter().flat_map(|t| t.as_ref()).map(f).sum();
    let mut failed: Vec<String> = notes;
    if sm.interrupted {
        failed.push("interrupted".into());
    }
    let run = RunRow {
        situation: situation.into(),
        rate_hz,
        run: s.name.clone(),
        stable: sm.stable,
        energy_returned_j: sm.stability.energy.ports_returned_max_j,
        slave_arm_stale: slave_guard.map_or(0, |a| a.setpoints_stale),
        slave_arm_limited: slave_guard.map_or(0, |a| a.setpoints_limited),
        slave_arm_holds: slave_guard.map_or(0, |a| a.watchdog_holds),
        overloaded_cycles: sum(|t| t.overloaded_cycles),
        trace_rows_dropped: sum(|t| t.trace_rows_dropped),
        failed,
    };
    Ok((rows, run, curves))
}

/// Run the matrix into `out` (default `runs/faults-<unix s>`); returns the folder.
pub fn run(args: &FaultsArgs) -> Result<PathBuf> {
    let out = match &args.out {
        Some(d) => d.clone(),
        None => report::run::fresh_dir("faults")?,
    };
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let all = [
        (Situation::Motion, 100.0),
        (Situation::Contact, 100.0),
        (Situation::Motion, 1000.0),
        (Situation::Contact, 1000.0),
    ];
    for s in &args.situations {
        anyhow::ensure!(["motion", "contact"].contains(&s.as_str()), "--situations {s}: motion or contact");
    }
    let variants: Vec<(Situation, f64)> = match args.set {
        Set::Quick => vec![(Situation::Motion, 100.0)],
        Set::All => all.to_vec(),
    }
    .into_iter()
    .filter(|(s, r)| {
        (args.situations.is_empty() || args.situations.iter().any(|n| n == s.name()))
            && (args.rates.is_empty() || args.rates.contains(r))
    })
    .collect();
    anyhow::ensure!(!variants.is_empty(), "--situations and --rates leave no part of the matrix");
    let names: Vec<String> = schedules().into_iter().map(|s| s.name).collect();
    if let Some(o) = args.only.iter().find(|o| !names.iter().any(|n| n.contains(o.as_str()))) {
        anyhow::bail!("--only {o}: no run of the matrix has that in its name (the runs: {})", names.join(", "));
    }
    let runs: Vec<Schedule> = schedules()
        .into_iter()
        .filter(|s| args.only.is_empty() || args.only.iter().any(|o| s.name.contains(o.as_str())))
        .collect();
    let (mut rows, mut run_rows, mut curves) = (Vec::new(), Vec::new(), Vec::new());
    let total = variants.len() * runs.len();
    for (k, (sc, rate)) in variants.iter().flat_map(|v| runs.iter().map(move |s| (v, s))).enumerate() {
        let (situation, rate_hz) = (sc.0, sc.1);
        let dir = out.join(format!("{}-{}hz-{}", situation.name(), rate_hz, rate.name));
        eprintln!(
            "[faults] {}/{total}: {} at {rate_hz} Hz, {} ({} s)",
            k + 1,
            situation.name(),
            rate.name,
            rate.duration_s
        );
        let mut sets = situation.sets();
        sets.extend(args.sets.iter().cloned());
        let (r, rr, c) = one(situation, rate_hz, rate, &sets, &dir)?;
        for row in &r {
            let moved = row.slave_moved_m.map_or("no hold".to_string(), |m| format!("{:.2} mm", m * 1e3));
            eprintln!(
                "[faults]   {}: slave moved {moved}, held {:.2} s, master force {:.2} N, then {:.2} N{}",
                row.fault,
                row.slave_held_s,
                row.master_force_before_n.unwrap_or(f64::NAN),
                row.master_force_after_n.unwrap_or(f64::NAN),
                if row.misses.is_empty() { String::new() } else { format!(" — missed: {}", row.misses.join("; ")) }
            );
        }
        rows.extend(r);
        run_rows.push(rr);
        curves.extend(c);
        if crate::watch::interrupted() {
            eprintln!("[faults] interrupted: writing what ran");
            break;
        }
    }
    let table = fault_matrix::table(&rows, &run_rows);
    std::fs::write(out.join("faults.md"), &table)?;
    let json = serde_json::json!({ "faults": rows, "runs": run_rows });
    std::fs::write(out.join("faults.json"), serde_json::to_string_pretty(&json)? + "\n")?;
    report::fault_matrix_plot::plot(&curves, &out.join("faults.png"))
        .map_err(|e| anyhow::anyhow!("faults.png: {}", e.0))?;
    print!("{table}");
    Ok(out)
}

mod inject;
