//! The `sim-arm` process's driver: the run's clock and Zenoh around one [`ArmNode`]. Each
//! joint-interface period, on absolute deadlines of the run's clock: apply the newest setpoint,
//! run the physics to now, publish the sample taken (and the simulation's ground truth of the
//! forces on the tool, for observers). A station that goes silent leaves its last
//! setpoint in force (the joint controller holds the arm where it was told to be).

use crate::net::{self, NetError, Outbox};
use crate::time::RunClock;
use crate::timing::{Histogram, PeriodMeter};
use crate::tracefile::TraceFile;
use protocol::{keys, ArmTruth, HandTarget, JointMeasurement, JointSetpoint};
use sim_arm::node::COLUMNS;
use sim_arm::{ArmNode, ArmProcessConfig, ArmReport};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub fn run(
    cfg: &ArmProcessConfig,
    mut node: ArmNode,
    z: &zenoh::Session,
    clock: RunClock,
    shutdown: &Arc<AtomicBool>,
    mut file: Option<TraceFile>,
    window_s: f64,
) -> Result<ArmReport, NetError> {
    let name = cfg.side.name();
    let (sp_inbox, sp_slot) = net::latest::<JointSetpoint>(z, keys::setpoint(&cfg.session, name), clock)?;
    let mut out = Outbox::<JointMeasurement>::declare(z, keys::measurement(&cfg.session, name))?;
    // the simulation's ground truth of the forces on the tool, for observers (no loop reads it)
    let mut truth = Outbox::<ArmTruth>::declare_for_observers(z, keys::truth(&cfg.session, name))?;
    // a console's target for a live hand (the newest wins; a scripted hand ignores it)
    let (_hand_inbox, hand_slot) = net::latest::<HandTarget>(z, keys::hand(&cfg.session, name), clock)?;
    let mut hand_seq = None::<u64>;
    let names: Vec<String> = COLUMNS.iter().map(|s| s.to_string()).collect();
    let period = node.period();
    let end = cfg.run.duration_s;
    clock.sleep_until(0.0);
    crate::timing::tight_timer_slack();
    tracing::info!(arm = name, session = %cfg.session, "sim-arm running");
    let (mut meter, mut meas_to_setpoint) = (PeriodMeter::new(period), Histogram::new());
    let started_at = Instant::now();
    let label = if name == "left" { "sim-arm-left" } else { "sim-arm-right" };
    let mut window = crate::timing::Window::new(label, window_s, period);
    let mut k = (clock.now() / period).ceil().max(0.0) as u64;
    let (mut refused, mut skipped, mut last_sp) = (0u64, 0u64, None::<u64>);
    while !shutdown.load(Ordering::Relaxed) && (end <= 0.0 || clock.now() < end) {
        let cycle_start = Instant::now();
        let wall = started_at.elapsed().as_secs_f64();
        meter.cycle(wall, skipped);
        window.cycle(wall, skipped, clock.now());
        let newest = sp_slot.lock().ok().and_then(|mut g| g.take());
        if let Some((sp, arrived)) = newest {
            if last_sp != Some(sp.seq) {
                last_sp = Some(sp.seq);
                meas_to_setpoint.record((arrived - sp.t_meas) * 1e6);
            }
            if let Err(e) = node.apply(&sp) {
                refused += 1;
                if refused <= 10 || refused.is_power_of_two() {
                    tracing::warn!("{e}");
                }
            }
        }
        if let Some((h, _)) = hand_slot.lock().ok().and_then(|mut g| g.take()) {
            if hand_seq != Some(h.seq) {
                hand_seq = Some(h.seq);
                if node.set_hand_target(&h).is_none() && h.seq == 1 {
                    tracing::warn!("a hand target came, but this arm's hand is not live: ignored");
                }
            }
        }
        if let Some(m) = node.tick(clock.now()) {
            out.put(m).unwrap_or_else(|e| tracing::warn!("{e}"));
            truth.put(&node.truth()).unwrap_or_else(|e| tracing::warn!("{e}"));
            // the row (its tool pose and energy cost an FK and a CRBA) only when traced
            if let Some(f) = file.as_mut() {
                f.push(&names, &node.row());
            }
        }
        window.step_us.record(cycle_start.elapsed().as_secs_f64() * 1e6);
        // the next period on absolute deadlines; after an overrun, the next one ahead (no
        // burst), the periods passed over counted
        let due = (clock.now() / period).ceil() as u64;
        skipped = due.saturating_sub(k + 1);
        k = (k + 1).max(due);
        crate::timing::sleep_until_unix(clock.epoch_unix + k as f64 * period);
    }
    let trace_rows_dropped = file.as_mut().map_or(0, TraceFile::finish);
    let mut report = node.report();
    report.setpoints_rejected = sp_inbox.rejected();
    report.interrupted = end > 0.0 && clock.now() < end;
    report.timing = meter.figures(Some(&meas_to_setpoint), None);
    report.timing.trace_rows_dropped = trace_rows_dropped;
    Ok(report)
}
