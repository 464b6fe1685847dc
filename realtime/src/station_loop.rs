//! The station process's driver: the run's clock and Zenoh around one [`StationNode`]. Reads
//! the newest arm measurement and then the peer poses that arrived (in that order, so a pose
//! published before a measurement is seen with it), ticks the node, sends what it produced, and
//! streams the trace row to its file.

use crate::joints::ZenohJoints;
use crate::net::{NetError, Outbox, Queue};
use crate::time::RunClock;
use crate::tracefile::TraceFile;
use protocol::{keys, ClutchCmd, JointInterface, PoseMsg, StationStatus};
use station::trace::Trace;
use station::{Inputs, StationNode, StationProcessConfig, StationReport};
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
) -> Result<(Trace, StationReport), NetError> {
    let role = node.station.role;
    let mut joints = ZenohJoints::declare(z, &cfg.session, cfg.arm.side.name(), clock)?;
    let peer = Queue::<PoseMsg>::declare(z, keys::pose(&cfg.session, role.peer()), clock)?;
    // the clutch: any client's command on the session's key (the newest wins)
    let (_clutch_sub, clutch) = crate::net::latest::<ClutchCmd>(z, keys::clutch(&cfg.session), clock)?;
    let mut pose_out = Outbox::<PoseMsg>::declare(z, keys::pose(&cfg.session, role))?;
    let mut status_out = Outbox::<StationStatus>::declare(z, keys::status(&cfg.session, role))?;
    clock.sleep_until(0.0);
    tracing::info!(role = role.name(), session = %cfg.session, "station running");
    let (mut trace, mut step_us, mut poses) = (Trace::default(), Vec::new(), Vec::new());
    let poll = Duration::from_secs_f64((0.25 / cfg.rate_hz).min(0.0005));
    let end = cfg.run.duration_s;
    while !shutdown.load(Ordering::Relaxed) && (end <= 0.0 || clock.now() < end) {
        let now = clock.now();
        let meas = joints.read();
        peer.drain(&mut poses);
        let started = Instant::now();
        let rejected = peer.inbox.rejected();
        let clutch = clutch.lock().ok().and_then(|mut g| g.take()).map(|(c, _)| c);
        let inputs = Inputs {
            measurement: meas.as_ref().map(|(m, a)| (m, *a)),
            peer_poses: &poses,
            poses_rejected: rejected,
            clutch,
        };
        let tick = node.tick(now, inputs);
        if let Some(sp) = &tick.setpoint {
            step_us.push(started.elapsed().as_secs_f64() * 1e6);
            joints.write(sp).unwrap_or_else(|e| tracing::warn!("{e}"));
        }
        if let Some(p) = &tick.pose {
            pose_out.put(p).unwrap_or_else(|e| tracing::warn!("{e}"));
        }
        if let Some(s) = &tick.status {
            status_out.put(s).unwrap_or_else(|e| tracing::warn!("{e}"));
        }
        if let Some(row) = tick.row {
            if trace.names.is_empty() {
                trace = Trace::new(node.columns().to_vec());
            }
            if let Some(f) = file.as_mut() {
                f.push(&trace.names, &row);
            }
            trace.push(row);
        }
        std::thread::sleep(poll);
    }
    if let Some(f) = file.as_mut() {
        f.finish(&trace);
    }
    let mut report = node.report();
    report.poses_rejected = peer.inbox.rejected();
    report.measurements_rejected = joints.measurements.rejected();
    report.step_us_p50 = station::percentile(&mut step_us, 0.5);
    report.step_us_p99 = station::percentile(&mut step_us, 0.99);
    report.interrupted = end > 0.0 && clock.now() < end;
    tracing::info!(role = role.name(), cycles = report.cycles, "station stopped");
    Ok((trace, report))
}
