//! This machine's floor for a 1 kHz loop: how late a thread wakes from an absolute 1 ms sleep
//! (`teleop_zenoh::timing::sleep_until_unix`, 1 ns timer slack), under the normal scheduler and under
//! SCHED_FIFO, with the CPUs free to idle and with the idle-latency request held at 0 µs
//! (`teleop_zenoh::idle::CpuLatency`), `PERIODS` periods each, in this one run. No network, no work:
//! whatever the processes add (zenoh's threads, the other processes) comes on top of this.

use teleop_zenoh::idle::CpuLatency;
use teleop_zenoh::timing::{loop_priority, sleep_until_unix, tight_timer_slack, Histogram, PeriodMeter};
use teleop_zenoh::unix_now;

const PERIODS: u64 = 5000;

fn measure(label: &str) {
    let mut late = Histogram::new();
    let mut meter = PeriodMeter::new(0.001);
    let t0 = unix_now().ceil() + 1.0;
    for k in 0..PERIODS {
        let due = t0 + k as f64 * 0.001;
        sleep_until_unix(due);
        let now = unix_now();
        late.record((now - due) * 1e6);
        meter.cycle(now, 0);
    }
    let f = meter.figures(None, None);
    println!(
        "{label:<34} wake late p50 {:>7.1} p99 {:>7.1} max {:>8.1} us | period jitter p50 {:>6.1} p99 {:>7.1} us",
        late.percentile(0.5),
        late.percentile(0.99),
        late.max(),
        f.period_jitter_us_p50,
        f.period_jitter_us_p99
    );
}

fn main() {
    tight_timer_slack();
    measure("normal scheduler, CPUs idle");
    {
        let held = CpuLatency::hold(0);
        measure(if held.is_some() { "normal scheduler, idle latency 0" } else { "normal (idle request refused)" });
    }
    let _ = loop_priority(20);
    measure("SCHED_FIFO 20, CPUs idle");
    let held = CpuLatency::hold(0);
    measure(if held.is_some() { "SCHED_FIFO 20, idle latency 0" } else { "SCHED_FIFO (idle request refused)" });
}
