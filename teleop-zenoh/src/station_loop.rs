//! The station process's driver: the run's clock and Zenoh around one [`StationNode`], its
//! ports the Zenoh ones ([`ZenohPorts`]). Reads the newest arm measurement and then the peer
//! poses that arrived (in that order, so a pose
//! published before a measurement is seen with it), ticks the node, sends what it produced, and
//! hands the trace row to its file's writer thread. Wakes on the arm's measurement (the subscriber's
//! [`crate::net::Signal`]), not on a polling sleep, and measures its period jitter, the
//! measurements it missed, and the age of the peer poses it used ([`crate::timing`]).

use crate::joints::ArmJoints;
use crate::ports::ZenohPorts;
use crate::time::RunClock;
use crate::timing::{Histogram, PeriodMeter};
use crate::tracefile::TraceFile;
use protocol::JointInterface;
use station::ports::{deliver, Inbox, Ports};
use station::{StationNode, StationProcessConfig, StationReport, Tick};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub fn run(
    cfg: &StationProcessConfig,
    mut node: StationNode,
    z: &zenoh::Session,
    clock: RunClock,
    shutdown: &Arc<AtomicBool>,
    mut file: Option<TraceFile>,
    window_s: f64,
) -> anyhow::Result<StationReport> {
    let role = node.station.role;
    let mut joints = ArmJoints::open(z, cfg, &format!("teleop_{}_station", role.name()), clock)?;
    let mut ports = ZenohPorts::declare(z, &cfg.session, role, clock)?;
    clock.sleep_until(0.0);
    crate::timing::tight_timer_slack();
    tracing::info!(role = role.name(), session = %cfg.session, "station running");
    let mut inbox = Inbox::default();
    let (mut names, mut step_us) = (Vec::new(), Histogram::new());
    let period = 1.0 / cfg.rate_hz;
    let (mut meter, mut pose_age) = (PeriodMeter::new(period), Histogram::new());
    let started_at = Instant::now();
    let mut window = crate::timing::Window::new(role.name(), window_s, period);
    // Event-driven: wake on the arm's measurement. Without one for a period (the arm silent),
    // tick anyway: the node holds, republishes its pose, and its status stays due.
    let wait = Duration::from_secs_f64(period);
    let (mut seen, mut last_seq, mut last_wall) = (0u64, None::<u64>, None::<f64>);
    let mut tick = Tick::default();
    // the host keeping up: overrun periods over a window (`Mode::Overloaded` while it is not)
    let mut overload = station::overload::OverloadMeter::new(&cfg.supervision, cfg.rate_hz);
    let (mut overloaded, mut overloaded_cycles) = (false, 0u64);
    let end = cfg.run.duration_s;
    while !shutdown.load(Ordering::Relaxed) && (end <= 0.0 || clock.now() < end) {
        seen = joints.arrivals().wait_past(seen, wait);
        let now = clock.now();
        let meas = joints.read();
        inbox.fill(&mut ports);
        let started = Instant::now();
        // a new measurement is a cycle: the periods it skipped are judged before the node steps
        // on it, so that the first step after a freeze already holds
        let new = meas.as_ref().map(|(m, _)| m.seq).filter(|s| last_seq != Some(*s));
        let skipped = new.map_or(0, |seq| last_seq.map_or(0, |l| seq.saturating_sub(l + 1)));
        let wall = started_at.elapsed().as_secs_f64();
        if let Some(seq) = new {
            last_seq = Some(seq);
            // the periods this station was away, by its own clock, whatever measurement came
            // first after (after a SIGSTOP the first may be an old one from the backlog, no
            // gap); counted only beyond `peer_timeout_s`, as long as it would wait for its peer:
            // a wake late by a period or two is the sequence gap's to count, as before
            let gap = last_wall.map_or(0.0, |w: f64| wall - w);
            let away = if gap > cfg.supervision.peer_timeout_s { (gap / period).round() as u64 - 1 } else { 0 };
            last_wall = Some(wall);
            let was = overloaded;
            overloaded = overload.cycle(wall, skipped.max(away));
            if overloaded != was {
                let share = 100.0 * overload.share();
                if overloaded {
                    tracing::warn!(
                        t = now,
                        "the host is not keeping up ({share:.1} % of periods overran): loop a out, holding"
                    );
                } else {
                    tracing::warn!(
                        t = now,
                        "the host keeps up again ({share:.1} % overran): re-engaging through the ramp"
                    );
                }
            }
        }
        let mut inputs = inbox.inputs(meas.as_ref().map(|(m, a)| (m, *a)));
        inputs.overloaded = overloaded;
        node.tick_into(now, inputs, &mut tick);
        // the node stepped (a wake without a measurement steps nothing); an overloaded step
        // sends no setpoint, but it is a cycle of the loop all the same
        if tick.row.is_some() {
            overloaded_cycles += u64::from(overloaded);
            let us = started.elapsed().as_secs_f64() * 1e6;
            step_us.record(us);
            window.step_us.record(us);
            if let Some(sp) = &tick.setpoint {
                joints.write(sp).unwrap_or_else(|e| tracing::warn!("{e}"));
            }
            meter.cycle(wall, skipped);
            window.cycle(wall, skipped, now);
            if let Some(stamp) = tick.peer_stamp {
                // from the peer's publication: a pose is stamped for one period after it
                pose_age.record((now - (stamp - period)) * 1e6);
            }
        }
        if let Some(s) = tick.status.as_mut() {
            s.timing = meter.figures(None, Some(&pose_age));
            s.timing.trace_rows_dropped = file.as_ref().map_or(0, TraceFile::dropped);
            s.timing.overloaded_cycles = overloaded_cycles;
        }
        deliver(&mut ports, now, &tick).unwrap_or_else(|e| tracing::warn!("{e}"));
        if let Some(row) = &tick.row {
            if names.is_empty() {
                names = node.columns().to_vec();
            }
            // streamed: the process keeps no trace in memory
            if let Some(f) = file.as_mut() {
                f.push(&names, row);
            }
        }
    }
    let trace_rows_dropped = file.as_mut().map_or(0, TraceFile::finish);
    let mut report = node.report();
    report.poses_rejected = ports.poses_rejected();
    report.measurements_rejected = joints.rejected();
    report.arm_driver = joints.driver_report();
    report.step_us_p50 = step_us.percentile(0.5);
    report.step_us_p99 = step_us.percentile(0.99);
    report.timing = meter.figures(None, Some(&pose_age));
    report.timing.trace_rows_dropped = trace_rows_dropped;
    report.timing.overloaded_cycles = overloaded_cycles;
    report.interrupted = end > 0.0 && clock.now() < end;
    tracing::info!(role = role.name(), cycles = report.cycles, "station stopped");
    Ok(report)
}
