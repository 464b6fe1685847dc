//! summary.json: its schema, and how a run's trace and reports become one.

use crate::metrics::{self, Checks, Metrics};
use crate::verdict::{self, Stability};
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use setup::rig::Scenario;
use setup::stats::RunStats;
use station::trace::Trace;
use station::StationReport;

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Timing {
    pub wall_s: f64,
    pub controller_step_us_p50: f64,
    pub controller_step_us_p99: f64,
    /// Virtual seconds simulated per wall-clock second (1 for processes).
    pub realtime_factor: f64,
    /// The real-time loops' timing, per process (processes only; see [`protocol::LoopTiming`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub master: Option<LoopFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slave: Option<LoopFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sim_left: Option<LoopFigures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sim_right: Option<LoopFigures>,
}

/// One process's loop timing in summary.json: the period jitter and overruns, and the latency
/// that process sees (an arm: measurement stamp to setpoint arrival; a station: peer pose age).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopFigures {
    pub cycles: u64,
    pub period_jitter_us_p50: f64,
    pub period_jitter_us_p99: f64,
    pub period_jitter_us_max: f64,
    pub overruns: u64,
    /// Trace rows the process's writer thread had no room for (dropped, counted).
    #[serde(default)]
    pub trace_rows_dropped: u64,
    /// Cycles the station spent `Overloaded` (the host not keeping up: loop a out, holding).
    #[serde(default)]
    pub overloaded_cycles: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub meas_to_setpoint_us_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub meas_to_setpoint_us_p99: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose_age_us_p50: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose_age_us_p99: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_age_us_max: Option<f64>,
    /// The `SCHED_FIFO` priority the loop thread was granted (0: the normal scheduler, asked
    /// for or refused).
    #[serde(default)]
    pub rt_priority: u8,
}

impl LoopFigures {
    /// `None` for a loop that was not timed (virtual time); `arm` picks the latency it reports;
    /// `rt_priority` the process reported.
    pub fn of(t: &protocol::LoopTiming, arm: bool, rt_priority: u8) -> Option<Self> {
        (t.cycles > 0).then(|| Self {
            rt_priority,
            cycles: t.cycles,
            period_jitter_us_p50: t.period_jitter_us_p50,
            period_jitter_us_p99: t.period_jitter_us_p99,
            period_jitter_us_max: t.period_jitter_us_max,
            overruns: t.overruns,
            trace_rows_dropped: t.trace_rows_dropped,
            overloaded_cycles: t.overloaded_cycles,
            meas_to_setpoint_us_p50: arm.then_some(t.meas_to_setpoint_us_p50),
            meas_to_setpoint_us_p99: arm.then_some(t.meas_to_setpoint_us_p99),
            pose_age_us_p50: (!arm).then_some(t.pose_age_us_p50),
            pose_age_us_p99: (!arm).then_some(t.pose_age_us_p99),
            pose_age_us_max: (!arm).then_some(t.pose_age_us_max),
        })
    }
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct LoopBReport {
    /// Which wrench estimate drove loop b: "torque" (exact) or "pose" (eq. 17 as printed).
    pub wrench: String,
    pub clip: f64,
    pub master_clip_cycles: u64,
    pub slave_clip_cycles: Option<u64>,
    pub cycles: u64,
    /// Largest eigenvalue of 𝒦p·Ko seen, 1/s.
    pub master_max_rate_per_s: f64,
    pub slave_max_rate_per_s: Option<f64>,
}

/// One direction of the pose stream between the stations.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct NetDirection {
    /// Published by the sender.
    pub sent: u64,
    /// Decoded and accepted by the receiver (put on its injected channel).
    pub received: u64,
    /// Handed to the controller (the newest sample wins each cycle).
    pub delivered: u64,
    /// Older than the last delivered sequence number.
    pub dropped_stale: u64,
    /// Arrived together with a newer one before the controller's cycle.
    pub superseded: u64,
    /// Payloads the decoder refused.
    pub rejected: u64,
    /// Lost on purpose by the injected channel.
    pub lost_injected: u64,
    /// Poses older than `supervision.pose_max_age_s` when they arrived: treated as absent.
    #[serde(default)]
    pub too_old: u64,
    /// Decoded and accepted by the receiver per second of the run.
    #[serde(default)]
    pub received_hz: f64,
    /// The age of the pose loop a followed, each engaged step of the receiver, from the
    /// pose's stamp (its publication, on the receiver's clock through the round trip), ms:
    /// median, 99th percentile and largest. A queue that grows shows here at once.
    #[serde(default)]
    pub pose_age_ms_p50: f64,
    #[serde(default)]
    pub pose_age_ms_p99: f64,
    #[serde(default)]
    pub pose_age_ms_max: f64,
}

impl NetDirection {
    /// From the sender's count and the receiver's report: the same in memory and over Zenoh.
    pub fn between(sender: &StationReport, receiver: &StationReport) -> Self {
        let c = &receiver.channel;
        Self {
            too_old: receiver.poses_too_old,
            received_hz: 0.0,
            pose_age_ms_p50: 0.0,
            pose_age_ms_p99: 0.0,
            pose_age_ms_max: 0.0,
            sent: sender.poses_sent,
            received: receiver.poses_received,
            delivered: c.received,
            dropped_stale: c.dropped_stale,
            superseded: c.superseded,
            rejected: receiver.poses_rejected,
            lost_injected: c.lost_injected,
        }
    }

    /// The receive rate over `duration_s` and the pose age from the receiver's trace column
    /// (`m_pose_age_ms` or `s_pose_age_ms`; its steps with no pose followed, -1, left out).
    pub fn with_age(mut self, tr: &Trace, column: &str, duration_s: f64) -> Self {
        self.received_hz = self.received as f64 / duration_s.max(1e-9);
        if tr.has(column) {
            let ages: Vec<f64> = tr.col(column).into_iter().filter(|a| *a >= 0.0).collect();
            if !ages.is_empty() {
                self.pose_age_ms_p50 = crate::series::percentile(&ages, 0.5);
                self.pose_age_ms_p99 = crate::series::percentile(&ages, 0.99);
                self.pose_age_ms_max = ages.iter().copied().fold(0.0, f64::max);
            }
        }
        self
    }
}

/// What an arm's joint interface did with its station's setpoints (`sim_arm::ArmReport`): none
/// stale or jumping is ever acted on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmGuard {
    /// `master` or `slave`: whose arm.
    pub arm: String,
    pub setpoints_received: u64,
    /// Malformed (wrong length, not finite).
    pub setpoints_refused: u64,
    /// Computed from a measurement older than `arm.setpoint_max_age_ms`: refused.
    pub setpoints_stale: u64,
    /// Stepped beyond the joints' velocity limits over one to two periods: limited.
    pub setpoints_limited: u64,
    /// Times the watchdog held the arm (no setpoint taken for `arm.setpoint_timeout_ms`).
    pub watchdog_holds: u64,
    /// Setpoints its station computed while `Overloaded` and did not send (the station's count).
    #[serde(default)]
    pub setpoints_withheld: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Network {
    pub master_to_slave: NetDirection,
    pub slave_to_master: NetDirection,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    /// What ran it.
    pub driver: setup::Driver,
    pub duration_s: f64,
    pub rate_hz: f64,
    pub latency_ms: f64,
    pub jitter_ms: f64,
    pub loss: f64,
    pub seed: u64,
    pub stable: bool,
    /// Cut short (Ctrl-C): the figures cover what ran.
    pub interrupted: bool,
    pub metrics: Metrics,
    pub timing: Timing,
    pub stability: Stability,
    pub checks: Checks,
    pub loop_b: LoopBReport,
    /// Each station's force estimates against the simulators' true forces, per phase.
    #[serde(default)]
    pub forces: Vec<crate::forces::ForceEstimate>,
    /// What the delay does to the operator (ground truth), and the master's local model.
    #[serde(default)]
    pub delay: crate::delay::DelayFigures,
    /// Contact transparency (ground truth): the operator's force against the object's, along
    /// its normal, and the first contact's peak; `None` without an object and a hand.
    #[serde(default)]
    pub contact: Option<crate::transparency::ContactFigures>,
    pub network: Network,
    /// Each arm's refused, stale and limited setpoints and its watchdog's holds.
    #[serde(default)]
    pub arms: Vec<ArmGuard>,
    pub physics_faults: u64,
    /// `teleop compose`: the link service's report (settings, per-direction counters, events).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<serde_json::Value>,
    /// `teleop compose`: what each fault did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<Vec<crate::faults::FaultFigures>>,
    /// `scenario.clutch`: what each clutch window did (the slave's real tool while clutched,
    /// its simulated tool's speed on re-engaging, the teleop error before and after).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clutch: Option<Vec<crate::faults::FaultFigures>>,
}

fn col_max(tr: &Trace, name: &str) -> Option<f64> {
    tr.has(name).then(|| tr.col(name).into_iter().fold(0.0, f64::max))
}

pub fn summarize(
    scenario: Scenario,
    cfg: &TeleopConfig,
    duration_s: f64,
    tr: &Trace,
    stats: &RunStats,
    driver: setup::Driver,
) -> Summary {
    let (metrics, checks) = metrics::compute(scenario, cfg, tr);
    let stability = verdict::assess(tr, cfg);
    let physics_faults = stats.arms.iter().map(|a| a.physics_faults).sum();
    let none = StationReport::default();
    let slave = stats.slave.as_ref().unwrap_or(&none);
    Summary {
        scenario: scenario.name().to_string(),
        driver,
        duration_s,
        rate_hz: cfg.rate_hz,
        latency_ms: cfg.channel.to_slave.latency_ms,
        jitter_ms: cfg.channel.to_slave.jitter_ms,
        loss: cfg.channel.to_slave.loss,
        seed: cfg.channel.to_slave.seed,
        stable: stability.stable() && physics_faults == 0,
        interrupted: stats.interrupted,
        metrics,
        timing: Timing {
            wall_s: stats.wall_s,
            controller_step_us_p50: stats.step_us_p50,
            controller_step_us_p99: stats.step_us_p99,
            realtime_factor: duration_s / stats.wall_s.max(1e-9),
            master: LoopFigures::of(&stats.master.timing, false, stats.master.rt_priority),
            slave: stats.slave.as_ref().and_then(|s| LoopFigures::of(&s.timing, false, s.rt_priority)),
            sim_left: stats.arms.first().and_then(|a| LoopFigures::of(&a.timing, true, a.rt_priority)),
            sim_right: stats.arms.get(1).and_then(|a| LoopFigures::of(&a.timing, true, a.rt_priority)),
        },
        stability,
        checks,
        loop_b: LoopBReport {
            wrench: cfg.loops.b.wrench.name().to_string(),
            clip: cfg.loops.b.clip,
            master_clip_cycles: stats.master.clip_cycles,
            slave_clip_cycles: stats.slave.as_ref().map(|s| s.clip_cycles),
            cycles: stats.master.cycles,
            master_max_rate_per_s: col_max(tr, "m_kb_max_rate").unwrap_or(0.0),
            slave_max_rate_per_s: col_max(tr, "s_kb_max_rate"),
        },
        forces: crate::forces::compare(tr, cfg),
        network: Network {
            master_to_slave: NetDirection::between(&stats.master, slave).with_age(tr, "s_pose_age_ms", duration_s),
            slave_to_master: NetDirection::between(slave, &stats.master).with_age(tr, "m_pose_age_ms", duration_s),
        },
        arms: stats
            .arms
            .iter()
            .zip([("master", Some(&stats.master)), ("slave", stats.slave.as_ref())])
            .map(|(a, (arm, station))| ArmGuard {
                arm: arm.into(),
                setpoints_withheld: station.map_or(0, |s| s.setpoints_withheld),
                setpoints_received: a.setpoints_received,
                setpoints_refused: a.setpoints_refused,
                setpoints_stale: a.setpoints_stale,
                setpoints_limited: a.setpoints_limited,
                watchdog_holds: a.watchdog_holds,
            })
            .collect(),
        physics_faults,
        link: None,
        faults: None,
        clutch: None,
        contact: crate::transparency::from_trace(tr, scenario, cfg, crate::delay::configured_lag_s(cfg, 0.0)),
        delay: crate::delay::figures(
            tr,
            cfg,
            crate::delay::configured_lag_s(cfg, 0.0),
            if scenario == Scenario::Release { &cfg.scenario.release_windows } else { &[] },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The age distribution leaves out the steps with no pose followed (-1), and the rate is
    /// per second of the run. The control: a column that is all -1 gives no ages at all.
    #[test]
    fn pose_age_is_taken_from_the_receivers_column() {
        let mut tr = Trace::new(vec!["t".into(), "s_pose_age_ms".into(), "m_pose_age_ms".into()]);
        for k in 0..200 {
            let age = if k < 100 { -1.0 } else { 10.0 + (k % 10) as f64 };
            tr.push(vec![k as f64 * 0.01, age, -1.0]);
        }
        let d = NetDirection { received: 150, ..Default::default() };
        let m2s = d.with_age(&tr, "s_pose_age_ms", 2.0);
        assert_eq!(m2s.received_hz, 75.0);
        assert_eq!(m2s.pose_age_ms_max, 19.0);
        assert!((m2s.pose_age_ms_p50 - 14.5).abs() <= 0.5, "{}", m2s.pose_age_ms_p50);
        assert!(m2s.pose_age_ms_p99 >= 19.0 - 1e-9, "{}", m2s.pose_age_ms_p99);
        let s2m = d.with_age(&tr, "m_pose_age_ms", 2.0);
        assert_eq!((s2m.pose_age_ms_p50, s2m.pose_age_ms_p99, s2m.pose_age_ms_max), (0.0, 0.0, 0.0));
    }
}
