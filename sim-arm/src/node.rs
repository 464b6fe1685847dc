//! The arm node: the simulator with its joint interface, once, for every driver. Sans-IO: the
//! driver hands it the time and the setpoints that arrived; it runs the physics up to that time
//! and returns each joint-interface sample once, stamped with its sample time (the run's
//! clock), with a trace row of the world's forces.

use crate::arm::ArmSim;
use nalgebra::DVector;
use protocol::{JointInterface, JointMeasurement, JointSetpoint};
use serde::{Deserialize, Serialize};

/// What an arm did over a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ArmReport {
    pub samples: u64,
    pub setpoints_received: u64,
    /// Filled in by the driver: payloads its decoder refused.
    pub setpoints_rejected: u64,
    /// Wrong length or not finite: refused by the joint controller (the last good one stays).
    pub setpoints_refused: u64,
    pub physics_faults: u64,
    #[serde(default)]
    pub interrupted: bool,
    /// Times the setpoint watchdog held the arm where it was (its station went silent).
    #[serde(default)]
    pub watchdog_holds: u64,
    /// Setpoints refused as stale: computed from a measurement older than
    /// `arm.setpoint_max_age_ms` (the setpoint in force stays).
    #[serde(default)]
    pub setpoints_stale: u64,
    /// Setpoints whose step from the one in force was limited to the joints' velocity limits
    /// over one to two interface periods (`arm.setpoint_step_limit`).
    #[serde(default)]
    pub setpoints_limited: u64,
    /// Filled in by a real-time driver: the loop's wall-clock timing (zeros in virtual time).
    #[serde(default)]
    pub timing: protocol::LoopTiming,
    /// Filled in by a real-time driver: the `SCHED_FIFO` priority its loop thread was granted
    /// (0: the normal scheduler).
    #[serde(default)]
    pub rt_priority: u8,
}

/// The arm trace's columns: the sample time, then the world's forces at the tool (N, arm base
/// frame; known only to a simulated arm).
/// The arm's own trace: the world's forces on the tool, and the tool's position in the arm's base
/// frame (the arm's own record of where it went, whether or not its station is alive).
/// `held`: 1 while the setpoint watchdog holds the arm (its station silent). `tool_v*`: the tool
/// point's velocity (m/s, base frame); `stored`: the energy the arm holds, kinetic plus its joint
/// controller's spring `½ Σ Kq (q_set − q)²` (J): with the world's forces and the tool's
/// velocity, the verdict's passivity observer. `hand_impulse_*`: the hand's force integrated at
/// the physics rate (N·s, base frame), for eq. 16 against the physical input. `grasp`: 1 while
/// the operator's hand holds the arm, 0 while it has let go (`Hand::releases`; 1 with no hand).
/// `hand_work`, `contact_work`: the work the hand's and the object's wrenches did on the tool
/// since the start (J; force and moment, at the physics rate): the ports' ground truth.
/// `driven`: 1 once the arm has taken a setpoint from its station (before, it holds its start:
/// a processes run's first rows, which the verdict's energy does not start from).
/// `sp_stale`, `sp_limited`: the setpoints refused as stale and limited in their step so far
/// ([`ArmReport::setpoints_stale`], [`ArmReport::setpoints_limited`]).
pub const COLUMNS: [&str; 24] = [
    "t",
    "hand_x",
    "hand_y",
    "hand_z",
    "contact_x",
    "contact_y",
    "contact_z",
    "tool_x",
    "tool_y",
    "tool_z",
    "held",
    "tool_vx",
    "tool_vy",
    "tool_vz",
    "stored",
    "hand_impulse_x",
    "hand_impulse_y",
    "hand_impulse_z",
    "grasp",
    "hand_work",
    "contact_work",
    "driven",
    "sp_stale",
    "sp_limited",
];

#[derive(Debug, Clone)]
pub struct ArmNode {
    pub sim: ArmSim,
    last_setpoint: Option<u64>,
    /// When the newest setpoint came (arm time), and whether the watchdog holds the arm.
    last_setpoint_t: Option<f64>,
    held: bool,
    /// When the watchdog last acted (arm time): a setpoint computed from a measurement before it
    /// answers an arm that has since held or yielded, and is refused.
    held_at: Option<f64>,
    /// The `t_meas` of the setpoint last taken (the step limit's time span).
    last_t_meas: Option<f64>,
    latest: Option<JointMeasurement>,
    report: ArmReport,
}

/// The refusal of a setpoint: one the joint controller cannot take, or one too old to act on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refused {
    #[error("setpoint {seq} refused: {n} entries (the arm has {dof}) or a non-finite entry")]
    Malformed { seq: u64, n: usize, dof: usize },
    #[error("setpoint {seq} refused as stale: computed from a measurement {age_ms:.1} ms old (arm.setpoint_max_age_ms = {max_ms})")]
    Stale { seq: u64, age_ms: f64, max_ms: f64 },
    #[error("setpoint {seq} refused as stale: computed from the measurement of {t_meas:.3} s, before the watchdog acted at {held_at:.3} s (the arm has held or yielded since)")]
    BeforeHold { seq: u64, t_meas: f64, held_at: f64 },
}

impl ArmNode {
    pub fn new(sim: ArmSim) -> Self {
        Self {
            sim,
            last_setpoint: None,
            last_setpoint_t: None,
            held: false,
            held_at: None,
            last_t_meas: None,
            latest: None,
            report: ArmReport::default(),
        }
    }

    /// The joint-interface period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.sim.config().interface_hz
    }

    /// Apply a setpoint from the next physics step (once per sequence number), unless it is
    /// malformed or stale (refused: the setpoint in force stays, and only an applied one feeds
    /// the watchdog); its step from the setpoint in force limited to the joints' velocity limits
    /// over one to two interface periods. Every refusal and every limited step is counted.
    pub fn apply(&mut self, sp: &JointSetpoint) -> Result<(), Refused> {
        if self.last_setpoint == Some(sp.seq) {
            return Ok(());
        }
        self.last_setpoint = Some(sp.seq);
        self.report.setpoints_received += 1;
        let dof = self.sim.model.dof();
        if sp.q.len() != dof || sp.q.iter().any(|v| !v.is_finite()) {
            self.report.setpoints_refused += 1;
            return Err(Refused::Malformed { seq: sp.seq, n: sp.q.len(), dof });
        }
        let max_ms = self.sim.config().setpoint_max_age_ms;
        let age_ms = (self.sim.time() - sp.t_meas) * 1e3;
        if max_ms > 0.0 && age_ms > max_ms {
            self.report.setpoints_stale += 1;
            return Err(Refused::Stale { seq: sp.seq, age_ms, max_ms });
        }
        // a yielding arm has moved on in the operator's hand since (and a held one stopped): a
        // setpoint from before would pull it back to where its station last saw it (a master
        // station frozen 3 s: 8.3 N once in six runs)
        if let Some(held_at) = self.held_at.filter(|&h| sp.t_meas < h) {
            self.report.setpoints_stale += 1;
            return Err(Refused::BeforeHold { seq: sp.seq, t_meas: sp.t_meas, held_at });
        }
        let mut q = DVector::from_column_slice(&sp.q);
        if self.sim.config().setpoint_step_limit && self.limit_step(&mut q, sp.t_meas) {
            self.report.setpoints_limited += 1;
        }
        let taken = self.sim.set_setpoint(&q);
        debug_assert!(taken, "checked above");
        self.last_t_meas = Some(sp.t_meas);
        self.last_setpoint_t = Some(self.sim.time());
        self.held = false;
        Ok(())
    }

    /// Limit `q`'s step from the setpoint in force to `velocity · span` per joint (a joint
    /// without a finite, positive limit is not limited), `span` the time between the
    /// measurements the two setpoints answer, one to two periods: a station steps at most two
    /// periods' worth (its `dt` clamp), after a measurement it never stepped on, or when the arm
    /// took only the newer of two; after a freeze, two. Whether any joint was limited (beyond
    /// rounding: a station's simulated robot at its speed limit steps exactly that far).
    fn limit_step(&self, q: &mut DVector<f64>, t_meas: f64) -> bool {
        let t = self.period();
        let period = self.last_t_meas.map_or(t, |prev| (t_meas - prev).clamp(t, 2.0 * t));
        let from = self.sim.commanded();
        let mut limited = false;
        for (i, j) in self.sim.model.joints.iter().enumerate() {
            if !(j.velocity.is_finite() && j.velocity > 0.0) {
                continue;
            }
            let max = j.velocity * period;
            let step = q[i] - from[i];
            if step.abs() > max * (1.0 + 1e-9) {
                q[i] = from[i] + max.copysign(step);
                limited = true;
            }
        }
        limited
    }

    /// Run the physics up to `now` (the run's clock). Returns the joint-interface sample taken
    /// on the way, if one was (the first tick returns the start state).
    pub fn tick(&mut self, now: f64) -> Option<&JointMeasurement> {
        let timeout = self.sim.config().setpoint_timeout_ms / 1000.0;
        let mut sampled = false;
        if let (Some(t), false) = (self.last_setpoint_t, self.held) {
            if timeout > 0.0 && now - t > timeout {
                // the watchdog is the hardware's: it acts at its own time even when this tick
                // comes late (the node's process frozen), not after the physics caught up under
                // the last setpoint
                let at = (t + timeout).max(0.0);
                sampled = self.sim.advance_to(at);
                self.held_at = Some(self.sim.time());
                match self.sim.config().watchdog {
                    crate::arm::Watchdog::Hold => self.sim.hold_damped(),
                    crate::arm::Watchdog::Yield => self.sim.yield_here(),
                }
                self.held = true;
                self.report.watchdog_holds += 1;
            }
        }
        sampled |= self.sim.advance_to(now.max(0.0));
        if !sampled && self.report.samples > 0 {
            return None;
        }
        self.report.samples += 1;
        let m = self.sim.measurement();
        self.latest = Some(JointMeasurement {
            seq: self.report.samples,
            t: m.t,
            qr: m.qr.as_slice().to_vec(),
            qr_dot: m.qr_dot.as_slice().to_vec(),
            tau: m.tau.as_slice().to_vec(),
        });
        self.latest.as_ref()
    }

    /// The trace row for the newest sample ([`COLUMNS`]).
    pub fn row(&mut self) -> [f64; 24] {
        let w = self.sim.world_wrench();
        let (h, c) = (w.hand, w.contact);
        let (pose, twist, kinetic) = self.sim.tool_and_energy();
        let (p, v) = (pose.p, twist.v);
        let held = if self.held { 1.0 } else { 0.0 };
        let (q, _) = self.sim.state();
        let kq = &self.sim.config().kq;
        let spring: f64 =
            self.sim.setpoint().iter().zip(q.iter()).zip(kq).map(|((s, q), k)| 0.5 * k * (s - q).powi(2)).sum();
        let stored = kinetic + spring;
        let i = self.sim.hand_impulse();
        let work = self.sim.port_work();
        let t = self.sim.measurement().t;
        let grasp = match &self.sim.world.hand {
            Some(h) if h.released(t) => 0.0,
            _ => 1.0,
        };
        [
            self.sim.measurement().t,
            h[0],
            h[1],
            h[2],
            c[0],
            c[1],
            c[2],
            p.x,
            p.y,
            p.z,
            held,
            v.x,
            v.y,
            v.z,
            stored,
            i.x,
            i.y,
            i.z,
            grasp,
            work.0,
            work.1,
            if self.last_setpoint.is_some() { 1.0 } else { 0.0 },
            self.report.setpoints_stale as f64,
            self.report.setpoints_limited as f64,
        ]
    }

    /// An operator's target for a live hand (base frame, from where it grasped the arm): the
    /// offset applied (clamped), or `None` when this arm's hand is scripted or absent.
    pub fn set_hand_target(&mut self, t: &protocol::HandTarget) -> Option<nalgebra::Vector3<f64>> {
        self.sim.world.hand.as_mut()?.set_live(nalgebra::Vector3::from(t.offset))
    }

    /// The world's wrenches on the tool at the newest sample (the simulation's ground truth).
    pub fn truth(&self) -> protocol::ArmTruth {
        let w = self.sim.world_wrench();
        let six = |v: &nalgebra::Vector6<f64>| [v[0], v[1], v[2], v[3], v[4], v[5]];
        protocol::ArmTruth {
            seq: self.report.samples,
            t: self.sim.measurement().t,
            hand: six(&w.hand),
            contact: six(&w.contact),
        }
    }

    pub fn report(&self) -> ArmReport {
        ArmReport { physics_faults: self.sim.faults, ..self.report.clone() }
    }
}

/// In memory, a sample arrives when it is taken.
impl JointInterface for ArmNode {
    type Error = Refused;

    fn read(&mut self) -> Option<(JointMeasurement, f64)> {
        self.latest.clone().map(|m| {
            let t = m.t;
            (m, t)
        })
    }

    fn write(&mut self, setpoint: &JointSetpoint) -> Result<(), Refused> {
        self.apply(setpoint)
    }
}

#[cfg(test)]
mod tests;
