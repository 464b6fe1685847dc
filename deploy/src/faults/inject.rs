//! What a fault of the matrix is (a schedule of steps) and how it is carried out on a running
//! group: freezing a process, busy threads, the injected channel's stall.

use crate::group::ProcessGroup;
use analysis::faults::Fault;
use anyhow::{Context, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What a step of a schedule does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Act {
    /// `SIGSTOP`, then `SIGCONT` after the step's length.
    Freeze(&'static str),
    /// One busy thread per core; `rt`: at the stations' SCHED_FIFO priority.
    Starve { rt: bool },
    /// The injected channel stalls (set in the run's configuration).
    Stall,
}

#[derive(Debug, Clone, Copy)]
pub(super) struct Step {
    pub at_s: f64,
    pub secs: f64,
    pub act: Act,
}

impl Step {
    pub(super) fn kind(&self) -> String {
        match self.act {
            Act::Freeze(p) => format!("freeze {p} {} s", self.secs),
            Act::Starve { rt: false } => format!("busy threads {} s", self.secs),
            Act::Starve { rt: true } => format!("busy threads at RT priority {} s", self.secs),
            Act::Stall => format!("link stall {} s", self.secs),
        }
    }
}

pub(super) struct Schedule {
    pub name: String,
    pub duration_s: f64,
    pub steps: Vec<Step>,
}

/// When each run's fault begins: the pair engaged at about 2 s and past its ramp (2-4 s), then
/// [`fault_matrix::BEFORE_S`] to see the master's force before the fault.
pub const FAULT_AT_S: f64 = 10.0;

/// How long each run goes on after its fault: the rejoin, its ramp and its offset's washout.
pub const AFTER_S: f64 = 10.0;

/// The matrix's runs, one fault each (so that no fault's figures hold another's aftermath): each
/// process frozen for 0.3, 1 and 3 s; busy threads at normal and at real-time priority; the stall.
pub(super) fn schedules() -> Vec<Schedule> {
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
pub(super) struct Executor {
    steps: Vec<Step>,
    started: Vec<Option<f64>>,
    ended: Vec<Option<f64>>,
    frozen: Vec<(usize, libc::pid_t)>,
    busy: Vec<std::thread::JoinHandle<()>>,
    rt_priority: u8,
    pub notes: Vec<String>,
}

impl Executor {
    pub(super) fn new(steps: Vec<Step>, rt_priority: u8) -> Self {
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

    pub(super) fn tick(&mut self, now: f64, g: &mut ProcessGroup) -> Result<()> {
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
    pub(super) fn starve(&mut self, secs: f64, rt: bool) {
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
    pub(super) fn faults(&self) -> Vec<Fault> {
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
