//! `teleop faults`: the fault matrix as processes on loopback, one fault per run of the pair's
//! four processes: `SIGSTOP`/`SIGCONT` of a process for 0.3, 1 and 3 s; busy threads for 5 s (at
//! normal, then at the stations' real-time priority); a link stall of 0.5 s (docs/faults.md). In
//! motion and in contact, at 100 Hz and 1 kHz; then faults.md, faults.json and faults.png.

use crate::group::ProcessGroup;
use analysis::fault_matrix::{self, Bounds, Class, Row, RunRow};
use analysis::faults::{Fault, STOP_ALLOWANCE_S};
use anyhow::{Context, Result};
use report::fault_matrix_plot::Curve;
use setup::request::RunRequest;
use setup::rig::Scenario;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// What a step of a schedule does.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Act {
    /// `SIGSTOP`, then `SIGCONT` after the step's length.
    Freeze(&'static str),
    /// One busy thread per core; `rt`: at the stations' SCHED_FIFO priority.
    Starve { rt: bool },
    /// The injected channel stalls (set in the run's configuration).
    Stall,
}

#[derive(Debug, Clone, Copy)]
struct Step {
    at_s: f64,
    secs: f64,
    act: Act,
}

impl Step {
    fn kind(&self) -> String {
        match self.act {
            Act::Freeze(p) => format!("freeze {p} {} s", self.secs),
            Act::Starve { rt: false } => format!("busy threads {} s", self.secs),
            Act::Starve { rt: true } => format!("busy threads at RT priority {} s", self.secs),
            Act::Stall => format!("link stall {} s", self.secs),
        }
    }
}

struct Schedule {
    name: String,
    duration_s: f64,
    steps: Vec<Step>,
}

/// When each run's fault begins: the pair engaged at about 2 s and past its ramp (2-4 s), then
/// [`fault_matrix::BEFORE_S`] to see the master's force before the fault.
pub const FAULT_AT_S: f64 = 10.0;

/// How long each run goes on after its fault: the rejoin, its ramp and its offset's washout.
pub const AFTER_S: f64 = 10.0;

/// The matrix's runs, one fault each (so that no fault's figures hold another's aftermath): each
/// process frozen for 0.3, 1 and 3 s; busy threads at normal and at real-time priority; the stall.
fn schedules() -> Vec<Schedule> {
    let one = |name: String, secs: f64, act: Act| Schedule {
        name,
        duration_s: FAULT_AT_S + secs + AFTER_S,
        steps: vec![Step { at_s: FAULT_AT_S, secs, act }],
    };
    let mut v = Vec::new();
    for p in ["slave-station", "master-station", "sim-arm-right", "sim-arm-left"] {
        for secs in [0.3, 1.0, 3.0] {
            v.push(one(format!("freeze-{p}-{secs}s"), secs, Act::Freeze(p)));
        }
    }
    v.push(one("busy".into(), 5.0, Act::Starve { rt: false }));
    v.push(one("busy-rt".into(), 5.0, Act::Starve { rt: true }));
    v.push(one("stall".into(), 0.5, Act::Stall));
    v
}

/// Carries out a schedule on a running group; whatever it froze it continues when dropped.
struct Executor {
    steps: Vec<Step>,
    started: Vec<Option<f64>>,
    ended: Vec<Option<f64>>,
    frozen: Vec<(usize, libc::pid_t)>,
    busy: Vec<std::thread::JoinHandle<()>>,
    rt_priority: u8,
    notes: Vec<String>,
}

impl Executor {
    fn new(steps: Vec<Step>, rt_priority: u8) -> Self {
        let n = steps.len();
        Self {
            steps,
            started: vec![None; n],
            ended: vec![None; n],
            frozen: vec![],
            busy: vec![],
            rt_priority,
            notes: vec![],
        }
    }

    fn tick(&mut self, now: f64, g: &mut ProcessGroup) -> Result<()> {
        for i in 0..self.steps.len() {
            let s = self.steps[i];
            if self.started[i].is_none() && now >= s.at_s {
                self.started[i] = Some(now);
                match s.act {
                    Act::Freeze(name) => {
                        let p =
                            g.procs.iter().find(|p| p.name == name).with_context(|| format!("no process {name}"))?;
                        let pid = p.child.id() as libc::pid_t;
                        // SAFETY: a signal to our own child
                        if unsafe { libc::kill(pid, libc::SIGSTOP) } != 0 {
                            anyhow::bail!("SIGSTOP {name}: {}", std::io::Error::last_os_error());
                        }
                        self.frozen.push((i, pid));
                    }
                    Act::Starve { rt } => self.starve(s.secs, rt),
                    Act::Stall => {}
                }
                tracing::info!(t = now, fault = %s.kind(), "fault begins");
            }
            if self.started[i].is_some() && self.ended[i].is_none() && now >= s.at_s + s.secs {
                self.ended[i] = Some(now);
                if let Some(k) = self.frozen.iter().position(|(j, _)| *j == i) {
                    let (_, pid) = self.frozen.remove(k);
                    // SAFETY: as above
                    unsafe { libc::kill(pid, libc::SIGCONT) };
                }
            }
        }
        Ok(())
    }

    /// One busy thread per core for `secs`; at the stations' priority if `rt` (where the kernel
    /// throttles real-time threads, so that the machine stays responsive; else not started).
    fn starve(&mut self, secs: f64, rt: bool) {
        let throttled = std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
            .ok()
            .and_then(|s| s.trim().parse::<i64>().ok())
            .is_some_and(|v| v >= 0);
        if rt && !throttled {
            self.notes
                .push("busy threads at RT priority not started: the kernel does not throttle real-time threads".into());
            return;
        }
        let until = Instant::now() + Duration::from_secs_f64(secs);
        let refused = Arc::new(AtomicBool::new(false));
        let prio = self.rt_priority as i32;
        for _ in 0..std::thread::available_parallelism().map_or(2, |n| n.get()) {
            let refused = refused.clone();
            self.busy.push(std::thread::spawn(move || {
                if rt {
                    let p = libc::sched_param { sched_priority: prio };
                    // SAFETY: this thread's own scheduling
                    if prio == 0 || unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) } != 0 {
                        refused.store(true, Ordering::Relaxed);
                        return;
                    }
                }
                let mut x = 0u64;
                while Instant::now() < until {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            }));
        }
        if rt {
            std::thread::sleep(Duration::from_millis(20));
            if refused.load(Ordering::Relaxed) {
                self.notes.push(format!("busy threads at RT priority {prio}: refused by the host; they did not run"));
            }
        }
    }

    /// Each step's window as it was carried out.
    fn faults(&self) -> Vec<Fault> {
        (0..self.steps.len())
            .filter_map(|i| Some(Fault::new(&self.steps[i].kind(), self.started[i]?, self.ended[i]?)))
            .collect()
    }
}

impl Drop for Executor {
    fn drop(&mut self) {
        for (_, pid) in self.frozen.drain(..) {
            // SAFETY: our own child, frozen by us
            unsafe { libc::kill(pid, libc::SIGCONT) };
        }
        for h in self.busy.drain(..) {
            let _ = h.join();
        }
    }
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
    req.in_process = false;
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
    let out = report::run::finish(&req, &cfg, duration_s, dir.clone(), trace, &stats, "processes", None)?;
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
        if crate::processes::interrupt_flag().load(Ordering::Relaxed) {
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
