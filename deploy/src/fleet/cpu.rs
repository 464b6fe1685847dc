//! CPU time from /proc: a process's and each of its threads' (utime + stime), and every
//! process's on the host, sampled twice; their differences over the wall time between the
//! samples. The host's busy time is the sum over all its processes, not /proc/stat's first line:
//! that one is sampled at the scheduler tick, and a load that wakes on a period and sleeps
//! again between two ticks (every process here, on the run's shared 10 ms grid) is mostly not
//! seen there (0.03 cores against 0.26 summed over the processes, measured).

use analysis::fleet::ProcessCpu;
use std::collections::HashMap;
use std::time::Instant;

fn clock_ticks() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 {
        t as f64
    } else {
        100.0
    }
}

/// utime + stime (ticks) of a /proc/.../stat line; the command may hold spaces and parentheses.
fn stat_ticks(text: &str) -> Option<u64> {
    let rest = &text[text.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // after the command: state is field 3, utime 14, stime 15 (1-based over the whole line)
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

/// The `rt_priority` field (40) of a /proc/.../stat line (0: not `SCHED_FIFO`/`SCHED_RR`).
fn stat_rt_priority(text: &str) -> Option<u8> {
    let rest = &text[text.rfind(')')? + 1..];
    rest.split_whitespace().nth(37)?.parse().ok()
}

/// Every process's utime + stime (ticks), by pid.
fn all_ticks() -> HashMap<u32, u64> {
    let mut out = HashMap::new();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else { continue };
            if let Some(t) = std::fs::read_to_string(e.path().join("stat")).ok().as_deref().and_then(stat_ticks) {
                out.insert(pid, t);
            }
        }
    }
    out
}

#[derive(Debug, Clone, Default)]
struct Ticks {
    total: u64,
    threads: HashMap<String, u64>,
    /// The lowest and highest real-time priority over the threads.
    rt: [u8; 2],
}

fn ticks(pid: u32) -> Option<Ticks> {
    let total = stat_ticks(&std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?)?;
    let mut threads = HashMap::new();
    let mut rt = [u8::MAX, 0];
    if let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for e in dir.flatten() {
            let Ok(text) = std::fs::read_to_string(e.path().join("stat")) else { continue };
            if let Some(t) = stat_ticks(&text) {
                threads.insert(e.file_name().to_string_lossy().into_owned(), t);
            }
            if let Some(p) = stat_rt_priority(&text) {
                rt = [rt[0].min(p), rt[1].max(p)];
            }
        }
    }
    rt[0] = rt[0].min(rt[1]);
    Some(Ticks { total, threads, rt })
}

/// One sample of a set of named processes.
pub struct Sample {
    at: Instant,
    procs: HashMap<String, Ticks>,
    host: HashMap<u32, u64>,
}

impl Sample {
    pub fn take(pids: &[(String, u32)]) -> Self {
        let procs = pids.iter().filter_map(|(n, p)| ticks(*p).map(|t| (n.clone(), t))).collect();
        Self { at: Instant::now(), procs, host: all_ticks() }
    }

    /// Each process's CPU from `self` to `later` (a process gone by then is left out).
    pub fn until(&self, later: &Sample) -> HashMap<String, ProcessCpu> {
        let wall = later.at.duration_since(self.at).as_secs_f64().max(1e-6);
        let hz = clock_ticks();
        let share = |a: u64, b: u64| b.saturating_sub(a) as f64 / hz / wall;
        let mut out = HashMap::new();
        for (name, a) in &self.procs {
            let Some(b) = later.procs.get(name) else { continue };
            let busiest = b
                .threads
                .iter()
                .map(|(tid, &t)| share(a.threads.get(tid).copied().unwrap_or(0), t))
                .fold(0.0, f64::max);
            out.insert(
                name.clone(),
                ProcessCpu {
                    name: name.clone(),
                    cores: share(a.total, b.total),
                    busiest_thread_cores: busiest,
                    rt_priority: b.rt,
                },
            );
        }
        out
    }

    /// The cores the host's processes kept busy from `self` to `later` (those alive at both).
    pub fn host_busy_cores(&self, later: &Sample) -> f64 {
        let wall = later.at.duration_since(self.at).as_secs_f64().max(1e-6);
        let ticks: u64 =
            later.host.iter().filter_map(|(pid, b)| self.host.get(pid).map(|a| b.saturating_sub(*a))).sum();
        ticks as f64 / clock_ticks() / wall
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stat_line_with_spaces_in_its_name() {
        let line = "4242 (tx (0) x) S 1 2 3 4 5 6 7 8 9 10 250 50 0 0 20 0 9 0 100 2000 300";
        assert_eq!(stat_ticks(line), Some(300));
        assert_eq!(stat_ticks("garbage"), None);
        // a real line (a router's thread under SCHED_FIFO 25): rt_priority is field 40, policy 41
        let fifo = "77 (tx-0) S 1 77 77 0 -1 4194624 90 0 0 0 5 7 0 0 -26 0 12 0 300 1000 200 \
                    18446744073709551615 1 1 0 0 0 0 0 4096 0 0 0 0 17 1 25 1 0 0 0 0 0 0 0 0 0 0 0";
        assert_eq!((stat_ticks(fifo), stat_rt_priority(fifo)), (Some(12), Some(25)));
        assert_eq!(stat_rt_priority(line), None, "too short a line is no priority");
    }

    #[test]
    fn this_process_burns_what_it_burns() {
        // the kernel's own count of this thread's time on a CPU (ns), the reference: a busy host
        // gives the spinning thread less than a core, so the test spins for 300 ms of CPU, not
        // of wall time (spun for 300 ms of wall time it got 0.46 of a core beside a build)
        let on_cpu = || -> Option<f64> {
            let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
            Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
        };
        let me = vec![("me".to_string(), std::process::id())];
        let a = Sample::take(&me);
        let (t, c0) = (Instant::now(), on_cpu());
        let mut x = 0u64;
        let spun = |c0: Option<f64>| match (c0, on_cpu()) {
            (Some(c0), Some(c)) => c - c0,
            _ => t.elapsed().as_secs_f64(),
        };
        while spun(c0) < 0.3 {
            for _ in 0..1000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
        }
        std::hint::black_box(x);
        let reference = spun(c0);
        let b = Sample::take(&me);
        let cpu = &a.until(&b)["me"];
        let wall = b.at.duration_since(a.at).as_secs_f64();
        // the accounting's CPU seconds against the kernel's (the tick is 10 ms: ±2 ticks, and the
        // test harness's other threads)
        let counted = cpu.cores * wall;
        assert!((counted - reference).abs() < 0.05, "{counted} s counted, {reference} s on a CPU: {cpu:?}");
        assert!((cpu.busiest_thread_cores * wall - reference).abs() < 0.05, "{cpu:?}");
        // the test runs under the normal scheduler
        assert_eq!(cpu.rt_priority, [0, 0], "{cpu:?}");
        let host = a.host_busy_cores(&b);
        assert!(host >= cpu.cores * 0.9, "the host ({host}) holds this process ({cpu:?})");
    }
}
