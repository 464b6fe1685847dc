//! The `sim-arm` process's driver: the run's clock and Zenoh around one [`ArmNode`]. Each
//! joint-interface period, on absolute deadlines of the run's clock: apply the newest setpoint,
//! run the physics to now, publish the sample taken. A station that goes silent leaves its last
//! setpoint in force (the joint controller holds the arm where it was told to be).

use crate::net::{self, NetError, Outbox};
use crate::time::RunClock;
use crate::tracefile::TraceFile;
use protocol::{keys, JointMeasurement, JointSetpoint};
use sim_arm::node::COLUMNS;
use sim_arm::{ArmNode, ArmProcessConfig, ArmReport};
use station::trace::Trace;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub fn run(
    cfg: &ArmProcessConfig,
    mut node: ArmNode,
    z: &zenoh::Session,
    clock: RunClock,
    shutdown: &Arc<AtomicBool>,
    mut file: Option<TraceFile>,
) -> Result<(Trace, ArmReport), NetError> {
    let name = cfg.side.name();
    let (sp_inbox, sp_slot) = net::latest::<JointSetpoint>(z, keys::setpoint(&cfg.session, name), clock)?;
    let mut out = Outbox::<JointMeasurement>::declare(z, keys::measurement(&cfg.session, name))?;
    let mut trace = Trace::new(COLUMNS.iter().map(|s| s.to_string()).collect());
    let period = node.period();
    let end = cfg.run.duration_s;
    clock.sleep_until(0.0);
    tracing::info!(arm = name, session = %cfg.session, "sim-arm running");
    let mut k = (clock.now() / period).ceil().max(0.0) as u64;
    let mut refused = 0u64;
    while !shutdown.load(Ordering::Relaxed) && (end <= 0.0 || clock.now() < end) {
        if let Some((sp, _)) = sp_slot.lock().ok().and_then(|g| g.clone()) {
            if let Err(e) = node.apply(&sp) {
                refused += 1;
                if refused <= 10 || refused.is_power_of_two() {
                    tracing::warn!("{e}");
                }
            }
        }
        if let Some(m) = node.tick(clock.now()) {
            out.put(m).unwrap_or_else(|e| tracing::warn!("{e}"));
            let row = node.row();
            if let Some(f) = file.as_mut() {
                f.push(&trace.names, &row);
            }
            trace.push(row.to_vec());
        }
        // the next period on absolute deadlines; after an overrun, the next one ahead (no burst)
        k = (k + 1).max((clock.now() / period).ceil() as u64);
        clock.sleep_until(k as f64 * period);
    }
    if let Some(f) = file.as_mut() {
        f.finish(&trace);
    }
    let mut report = node.report();
    report.setpoints_rejected = sp_inbox.rejected();
    report.interrupted = end > 0.0 && clock.now() < end;
    Ok((trace, report))
}
