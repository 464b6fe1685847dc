//! The virtual-time driver: both station nodes and both arm nodes in one process on a simulated
//! clock. The nodes are the ones the processes run; only the clock and the transport (here the
//! poses handed straight to the other node, whose injected channel delays them) differ.

use crate::clutch::ClutchScript;
use crate::progress::Progress;
use crate::scenario::Rig;
use crate::settings::ScenarioSettings;
use crate::summary::RunStats;
use protocol::{ClutchCmd, JointInterface, PoseMsg};
use sim_arm::ArmNode;
use station::trace::Trace;
use station::{Inputs, StationNode, Tick};
use std::time::Instant;

/// Tick an arm and its station at `now` into `tick` (its buffers reused); the setpoint goes to
/// the arm.
fn tick(
    node: &mut StationNode,
    arm: &mut ArmNode,
    now: f64,
    peer: &[(PoseMsg, f64)],
    clutch: Option<ClutchCmd>,
    us: &mut Vec<f64>,
    tick: &mut Tick,
) {
    arm.tick(now);
    let meas = arm.read();
    let t0 = Instant::now();
    let inputs =
        Inputs { measurement: meas.as_ref().map(|(m, a)| (m, *a)), peer_poses: peer, poses_rejected: 0, clutch };
    node.tick_into(now, inputs, tick);
    us.push(t0.elapsed().as_secs_f64() * 1e6);
    if let Some(sp) = &tick.setpoint {
        let _ = arm.write(sp); // refused setpoints are counted in the arm's report
    }
}

fn arm_columns(prefix: &str) -> impl Iterator<Item = String> + '_ {
    sim_arm::node::COLUMNS[1..].iter().map(move |c| format!("{prefix}_{c}"))
}

/// Run `rig` for `duration_s` of virtual time. The slave ticks `slave_phase_s` after the master
/// in each period (unsynchronised stations, as real processes are), so it sees the master's
/// newest pose while the master sees the slave's from the previous period.
/// With `master_dies_s` > 0 the master's station stops ticking then (its arm runs on, holding
/// its last setpoint, as a sim-arm does when its station is killed).
pub fn run_in_process(
    mut rig: Rig,
    sc: &ScenarioSettings,
    rate_hz: f64,
    duration_s: f64,
    progress: &mut Progress,
) -> (Trace, RunStats) {
    let slave_phase_s = sc.slave_phase_s;
    let dies = if sc.master_dies_s > 0.0 { sc.master_dies_s } else { f64::INFINITY };
    let dt = 1.0 / rate_hz;
    let n = (duration_s * rate_hz).round() as u64;
    let mut to_slave: Vec<(PoseMsg, f64)> = Vec::new();
    let mut to_master: Vec<(PoseMsg, f64)> = Vec::new();
    let (mut trace, mut us) = (Trace::default(), Vec::new());
    let wall = Instant::now();
    let mut last_m: Vec<f64> = Vec::new();
    let mut clutch = ClutchScript::new(&sc.clutch);
    let (mut mt, mut st) = (Tick::default(), Tick::default());
    let mut width = 0;
    for k in 0..n {
        let t = k as f64 * dt;
        // the operator's clutch reaches both stations in this period
        let cmd = clutch.due(t);
        let mut row = Vec::with_capacity(width);
        if t < dies {
            tick(&mut rig.master, &mut rig.m_arm, t, &to_master, cmd, &mut us, &mut mt);
            let r = mt.row.as_ref().expect("the master steps every period in virtual time");
            last_m.clone_from(r);
            row.extend_from_slice(r);
        } else {
            rig.m_arm.tick(t);
            // its last row stands, as the merge of the processes' traces keeps it
            row.extend_from_slice(&last_m);
            row[0] = t;
        }
        to_master.clear();
        to_slave.extend(mt.pose.take().map(|p| (p, t)));
        row.extend_from_slice(&rig.m_arm.row()[1..]);
        if let Some((slave, s_arm)) = rig.slave.as_mut() {
            let ts = t + slave_phase_s;
            tick(slave, s_arm, ts, &to_slave, cmd, &mut us, &mut st);
            to_slave.clear();
            to_master.extend(st.pose.take().map(|p| (p, ts)));
            row.extend_from_slice(st.row.as_deref().map_or(&[][..], |r| &r[1..]));
            row.extend_from_slice(&s_arm.row()[1..]);
        }
        width = row.len();
        if trace.names.is_empty() {
            let mut names = rig.master.columns().to_vec();
            names.extend(arm_columns("m"));
            if let Some((slave, _)) = &rig.slave {
                names.extend(slave.columns()[1..].iter().cloned());
                names.extend(arm_columns("s"));
            }
            trace = Trace::new(names);
        }
        trace.push(row);
        progress.update(t);
    }
    progress.update(duration_s);
    progress.finish();
    let stats = RunStats {
        wall_s: wall.elapsed().as_secs_f64(),
        step_us_p50: station::percentile(&mut us, 0.5),
        step_us_p99: station::percentile(&mut us, 0.99),
        master: rig.master.report(),
        slave: rig.slave.as_ref().map(|(s, _)| s.report()),
        arms: std::iter::once(&rig.m_arm).chain(rig.slave.as_ref().map(|(_, a)| a)).map(|a| a.report()).collect(),
        interrupted: false,
    };
    (trace, stats)
}
