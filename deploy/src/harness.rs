//! The virtual-time harness: both stations, both arm simulators and the pose delay line in one
//! process on a simulated clock. The stations and arms are the same code the separate processes
//! run; only the transport (here a [`Channel`] in memory) differs.

use crate::scenario::Rig;
use nalgebra::{DVector, Vector3};
use protocol::PoseMsg;
use sim_arm::ArmSim;
use station::record::{record, Measured};
use station::trace::{RowBuilder, Trace};
use station::{Channel, ChannelStats, PeerLink, Station, StationStep};
use std::time::Instant;

/// What a run produced besides its trace.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    pub wall_s: f64,
    /// Wall time of each station step (both stations), µs.
    pub step_us: Vec<f64>,
    pub to_slave: ChannelStats,
    pub to_master: ChannelStats,
    pub master_clip_cycles: u64,
    pub slave_clip_cycles: u64,
    pub cycles: u64,
    pub physics_faults: u64,
    /// Set by the processes mode (counters from both ends of the zenoh streams).
    pub network: Option<crate::run::Network>,
}

/// Run `rig` for `duration_s` of virtual time at `rate_hz`. The slave steps `slave_phase_s`
/// after the master in each period (unsynchronised stations, as real processes are), so it sees
/// the master's newest pose while the master sees the slave's from the previous period.
/// `progress(t)` is called about 50 times.
pub fn run_in_process(
    mut rig: Rig,
    cfg: &crate::config::TeleopConfig,
    duration_s: f64,
    mut progress: impl FnMut(f64),
) -> (Trace, RunStats) {
    let (rate_hz, slave_phase_s, supervision) = (cfg.rate_hz, cfg.scenario.slave_phase_s, cfg.supervision);
    let (to_slave, to_master) = (cfg.channel.to_slave, cfg.channel.to_master);
    let dt = 1.0 / rate_hz;
    let n = (duration_s * rate_hz).round() as u64;
    let kq = DVector::from_column_slice(&rig.m_arm.config().kq);
    let mut ch_slave: Channel<PoseMsg> = Channel::new(to_slave);
    let mut ch_master: Channel<PoseMsg> = Channel::new(to_master);
    let mut link_m = PeerLink::new(supervision);
    let mut link_s = PeerLink::new(supervision);
    let mut trace: Option<Trace> = None;
    let mut stats = RunStats::default();
    let wall = Instant::now();
    let every = (n / 50).max(1);
    for k in 0..n {
        let t = k as f64 * dt;
        rig.m_arm.advance_to(t);
        if let Some(m) = ch_master.recv(t) {
            link_m.observe(m, t);
        }
        let mm = rig.m_arm.measurement().clone();
        let t0 = Instant::now();
        let ms = rig.master.step(t, dt, &mm.qr, &mm.qr_dot, link_m.target(t).as_ref());
        stats.step_us.push(t0.elapsed().as_secs_f64() * 1e6);
        rig.m_arm.set_setpoint(&ms.setpoint);
        ch_slave.send(t, ms.pose);
        let mut row = RowBuilder::new(trace.is_none());
        row.put("", "t", t);
        record_arm(&mut row, "m", &rig.master, &ms, &rig.m_arm, &kq);
        if let Some((slave, s_arm)) = rig.slave.as_mut() {
            let ts = t + slave_phase_s;
            s_arm.advance_to(ts);
            if let Some(m) = ch_slave.recv(ts) {
                link_s.observe(m, ts);
            }
            let sm = s_arm.measurement().clone();
            let t0 = Instant::now();
            let ss = slave.step(ts, dt, &sm.qr, &sm.qr_dot, link_s.target(ts).as_ref());
            stats.step_us.push(t0.elapsed().as_secs_f64() * 1e6);
            s_arm.set_setpoint(&ss.setpoint);
            ch_master.send(ts, ss.pose);
            record_arm(&mut row, "s", slave, &ss, s_arm, &kq);
        }
        let tr = trace.get_or_insert_with(|| Trace::new(std::mem::take(&mut row.names)));
        tr.push(row.values);
        if k % every == 0 {
            progress(t);
        }
    }
    progress(duration_s);
    stats.wall_s = wall.elapsed().as_secs_f64();
    stats.to_slave = ch_slave.stats;
    stats.to_master = ch_master.stats;
    stats.master_clip_cycles = rig.master.clip_cycles;
    stats.cycles = rig.master.cycles;
    stats.physics_faults = rig.m_arm.faults;
    if let Some((slave, s_arm)) = &rig.slave {
        stats.slave_clip_cycles = slave.clip_cycles;
        stats.physics_faults += s_arm.faults;
    }
    (trace.unwrap_or_default(), stats)
}

/// One arm's columns, from the simulator's measurement and world.
fn record_arm(row: &mut RowBuilder, prefix: &str, st: &Station, step: &StationStep, arm: &ArmSim, kq: &DVector<f64>) {
    let m = arm.measurement();
    let ww = arm.world_wrench();
    let meas = Measured {
        t: m.t,
        qr: &m.qr,
        qr_dot: &m.qr_dot,
        tau: &m.tau,
        hand: Vector3::new(ww.hand[0], ww.hand[1], ww.hand[2]),
        contact: Vector3::new(ww.contact[0], ww.contact[1], ww.contact[2]),
    };
    record(row, prefix, st, step, &meas, kq);
}
