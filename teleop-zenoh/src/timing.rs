//! A real-time loop's timing, measured as it runs in flat memory: fixed histograms of µs values
//! (1 µs bins up to 1 ms, then 64 bins per octave, about 1.1 %), their percentiles, and the
//! [`LoopTiming`] figures a process reports in its status and its report.
//!
//! And the sleep the loops wake from: `clock_nanosleep` to an absolute time on the realtime
//! clock (the run's clock is Unix time), with the thread's timer slack set to 1 µs (Linux's
//! default 50 µs slack is added to every timed sleep otherwise).

use protocol::LoopTiming;

const LINEAR: usize = 1024;
const SUB: usize = 64;
const OCTAVES: usize = 22; // 1024 µs · 2^22 ≈ 71 min
const BINS: usize = LINEAR + SUB * OCTAVES;

/// Counts of non-negative µs values; negative values count as 0, larger than the last octave
/// as the last bin. No allocation after [`Histogram::new`].
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    n: u64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

fn bin(us: f64) -> usize {
    if us.is_nan() || us <= 0.0 {
        return 0;
    }
    if us < LINEAR as f64 {
        return us as usize;
    }
    let octave = (us / LINEAR as f64).log2().floor().max(0.0) as usize;
    if octave >= OCTAVES {
        return BINS - 1;
    }
    let lo = LINEAR as f64 * (1u64 << octave) as f64;
    let sub = (((us - lo) / lo) * SUB as f64) as usize;
    LINEAR + octave * SUB + sub.min(SUB - 1)
}

/// The bin's middle, µs.
fn value(b: usize) -> f64 {
    if b < LINEAR {
        return b as f64 + 0.5;
    }
    let (octave, sub) = ((b - LINEAR) / SUB, (b - LINEAR) % SUB);
    let lo = LINEAR as f64 * (1u64 << octave) as f64;
    lo * (1.0 + (sub as f64 + 0.5) / SUB as f64)
}

impl Histogram {
    pub fn new() -> Self {
        Self { counts: Box::new([0; BINS]), n: 0, max: 0.0 }
    }

    /// Forget every sample (no allocation).
    pub fn clear(&mut self) {
        self.counts.fill(0);
        self.n = 0;
        self.max = 0.0;
    }

    pub fn record(&mut self, us: f64) {
        if us.is_nan() {
            return;
        }
        self.counts[bin(us)] += 1;
        self.n += 1;
        self.max = self.max.max(us);
    }

    pub fn len(&self) -> u64 {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The exact largest value recorded (0 with none).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The `p` quantile (0..=1), to the bin (1 µs below 1 ms, 1.6 % above); 0 with no samples.
    pub fn percentile(&self, p: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (b, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                // the top rank, and the open-ended last bin, are the exact max
                return if rank == self.n || b == BINS - 1 { self.max } else { value(b).min(self.max) };
            }
        }
        self.max
    }
}

/// The period jitter and overruns of a loop with period `period_s`, from its cycles' wall times.
pub struct PeriodMeter {
    period_us: f64,
    last: Option<f64>,
    pub jitter: Histogram,
    pub overruns: u64,
    pub cycles: u64,
}

impl PeriodMeter {
    pub fn new(period_s: f64) -> Self {
        Self { period_us: period_s * 1e6, last: None, jitter: Histogram::new(), overruns: 0, cycles: 0 }
    }

    /// A cycle ran at wall time `t_s` (s, any monotonic origin); `skipped` periods were missed
    /// before it (an arm's missed deadlines, a station's unseen measurements).
    pub fn cycle(&mut self, t_s: f64, skipped: u64) {
        self.cycles += 1;
        self.overruns += skipped;
        if let Some(last) = self.last {
            // a missed period is an overrun, not jitter: compare with the periods it spans
            let interval = (t_s - last) * 1e6;
            self.jitter.record((interval - (skipped + 1) as f64 * self.period_us).abs());
        }
        self.last = Some(t_s);
    }

    /// Start over (no allocation).
    pub fn reset(&mut self) {
        self.last = None;
        self.jitter.clear();
        self.overruns = 0;
        self.cycles = 0;
    }

    /// The loop's figures, with the latency histograms that apply (others stay 0).
    pub fn figures(&self, meas_to_setpoint: Option<&Histogram>, pose_age: Option<&Histogram>) -> LoopTiming {
        let p = |h: Option<&Histogram>, q| h.map_or(0.0, |h| h.percentile(q));
        LoopTiming {
            cycles: self.cycles,
            period_jitter_us_p50: self.jitter.percentile(0.5),
            period_jitter_us_p99: self.jitter.percentile(0.99),
            period_jitter_us_max: self.jitter.max(),
            overruns: self.overruns,
            meas_to_setpoint_us_p50: p(meas_to_setpoint, 0.5),
            meas_to_setpoint_us_p99: p(meas_to_setpoint, 0.99),
            pose_age_us_p50: p(pose_age, 0.5),
            pose_age_us_p99: p(pose_age, 0.99),
            pose_age_us_max: pose_age.map_or(0.0, Histogram::max),
            // the trace writer's count, filled in by the loop that owns it
            trace_rows_dropped: 0,
            overloaded_cycles: 0,
        }
    }
}

/// A loop's timing over windows of `window_s` (wall clock), printed to stderr as one line per
/// window (`[timing] ...`, the soak's record; the launcher keeps stderr as the process's log):
/// step time, period jitter, overruns, and the process's resident memory.
pub struct Window {
    name: &'static str,
    window_s: f64,
    start: Option<f64>,
    pub step_us: Histogram,
    jitter: PeriodMeter,
}

impl Window {
    /// `window_s` 0: never prints.
    pub fn new(name: &'static str, window_s: f64, period_s: f64) -> Self {
        Self { name, window_s, start: None, step_us: Histogram::new(), jitter: PeriodMeter::new(period_s) }
    }

    /// A cycle at wall time `wall_s` (`skipped` as [`PeriodMeter::cycle`]), the run's time `t`.
    pub fn cycle(&mut self, wall_s: f64, skipped: u64, t: f64) {
        if self.window_s <= 0.0 {
            return;
        }
        let start = *self.start.get_or_insert(wall_s);
        self.jitter.cycle(wall_s, skipped);
        if wall_s - start >= self.window_s {
            let f = self.jitter.figures(None, None);
            eprintln!(
                "[timing] {} t={t:.1} window_s={:.1} cycles={} step_us_p50={:.1} step_us_p99={:.1} jitter_us_p50={:.1} jitter_us_p99={:.1} jitter_us_max={:.1} overruns={} rss_kb={}",
                self.name,
                wall_s - start,
                f.cycles,
                self.step_us.percentile(0.5),
                self.step_us.percentile(0.99),
                f.period_jitter_us_p50,
                f.period_jitter_us_p99,
                f.period_jitter_us_max,
                f.overruns,
                rss_kb().unwrap_or(0),
            );
            self.start = Some(wall_s);
            self.step_us.clear();
            self.jitter.reset();
            self.jitter.cycle(wall_s, 0);
        }
    }
}

/// This process's resident memory, kB (Linux `/proc/self/statm`; `None` elsewhere).
pub fn rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    // SAFETY: sysconf takes a constant and touches no memory.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    Some(pages * page.max(1) as u64 / 1024)
}

/// Set this thread's timer slack to 1 ns (Linux; elsewhere nothing), so that a timed sleep
/// wakes when asked rather than up to 50 µs later.
pub fn tight_timer_slack() {
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with PR_SET_TIMERSLACK takes one integer argument and touches no memory.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}

/// Put this thread under `SCHED_FIFO` at `priority` (0: leave it). A refusal (no privilege, not
/// Linux) is logged and the thread runs on under the normal scheduler. Returns the priority
/// granted (0: none), for the process's report.
pub fn loop_priority(priority: u8) -> u8 {
    if priority == 0 {
        return 0;
    }
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: i32::from(priority) };
        // SAFETY: sched_setscheduler on pid 0 (this thread) with a valid sched_param.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if r == 0 {
            tracing::info!(priority, "loop thread under SCHED_FIFO");
            return priority;
        }
        let e = std::io::Error::last_os_error();
        tracing::warn!("--rt-priority {priority}: SCHED_FIFO refused ({e}); running under the normal scheduler");
        0
    }
    #[cfg(not(target_os = "linux"))]
    {
        tracing::warn!("--rt-priority {priority}: SCHED_FIFO is Linux only; running under the normal scheduler");
        0
    }
}

/// Sleep until Unix time `unix_s` (returns at once if it has passed). On Linux an absolute
/// `clock_nanosleep` on the realtime clock: no drift from computing a relative wait, and an
/// interrupted sleep resumes to the same deadline.
pub fn sleep_until_unix(unix_s: f64) {
    #[cfg(target_os = "linux")]
    {
        if !unix_s.is_finite() || unix_s <= 0.0 {
            return;
        }
        let ts = libc::timespec { tv_sec: unix_s.floor() as libc::time_t, tv_nsec: (unix_s.fract() * 1e9) as _ };
        loop {
            // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
            let r =
                unsafe { libc::clock_nanosleep(libc::CLOCK_REALTIME, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
            if r != libc::EINTR {
                return;
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let wait = unix_s - crate::time::unix_now();
        if wait > 0.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(wait.min(3600.0)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_to_the_bin() {
        let mut h = Histogram::new();
        assert_eq!(h.percentile(0.5), 0.0);
        for v in 1..=1000 {
            h.record(v as f64);
        }
        assert!((h.percentile(0.5) - 500.5).abs() <= 1.0, "{}", h.percentile(0.5));
        assert!((h.percentile(0.99) - 990.5).abs() <= 1.0, "{}", h.percentile(0.99));
        assert_eq!(h.max(), 1000.0);
        // above the linear range: within the octave's 1/64
        let mut g = Histogram::new();
        for _ in 0..99 {
            g.record(5000.0);
        }
        g.record(1e12);
        assert!((g.percentile(0.5) / 5000.0 - 1.0).abs() < 1.0 / 64.0, "{}", g.percentile(0.5));
        assert_eq!(g.percentile(1.0), 1e12, "the top is the exact max");
        g.record(-3.0);
        g.record(f64::NAN);
        assert_eq!(g.len(), 101, "a NaN is not counted, a negative is a 0");
    }

    #[test]
    fn bins_are_monotonic_and_cover_their_values() {
        let mut last = 0;
        let mut v = 0.3;
        while v < 1e9 {
            let b = bin(v);
            assert!(b >= last, "bin({v}) = {b} < {last}");
            assert!((value(b) - v).abs() <= 0.5f64.max(v / 60.0), "value(bin({v})) = {}", value(b));
            last = b;
            v *= 1.01;
        }
    }

    #[test]
    fn a_missed_period_is_an_overrun_not_jitter() {
        let mut m = PeriodMeter::new(0.001);
        m.cycle(0.0, 0);
        m.cycle(0.00101, 0); // 10 µs late
        m.cycle(0.00301, 1); // one period skipped, on time
        let f = m.figures(None, None);
        assert_eq!((f.cycles, f.overruns), (3, 1));
        assert!(f.period_jitter_us_max > 9.0 && f.period_jitter_us_max < 11.0, "{f:?}");
    }
}
