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
    /// Filled in by a real-time driver: the loop's wall-clock timing (zeros in virtual time).
    #[serde(default)]
    pub timing: protocol::LoopTiming,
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
pub const COLUMNS: [&str; 22] = [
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
];

#[derive(Debug, Clone)]
pub struct ArmNode {
    pub sim: ArmSim,
    last_setpoint: Option<u64>,
    /// When the newest setpoint came (arm time), and whether the watchdog holds the arm.
    last_setpoint_t: Option<f64>,
    held: bool,
    latest: Option<JointMeasurement>,
    report: ArmReport,
}

/// The refusal of a setpoint the joint controller cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("setpoint {seq} refused: {n} entries (the arm has {dof}) or a non-finite entry")]
pub struct Refused {
    pub seq: u64,
    pub n: usize,
    pub dof: usize,
}

impl ArmNode {
    pub fn new(sim: ArmSim) -> Self {
        Self {
            sim,
            last_setpoint: None,
            last_setpoint_t: None,
            held: false,
            latest: None,
            report: ArmReport::default(),
        }
    }

    /// The joint-interface period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.sim.config().interface_hz
    }

    /// Apply a setpoint from the next physics step (once per sequence number).
    pub fn apply(&mut self, sp: &JointSetpoint) -> Result<(), Refused> {
        if self.last_setpoint == Some(sp.seq) {
            return Ok(());
        }
        self.last_setpoint = Some(sp.seq);
        self.last_setpoint_t = Some(self.sim.time());
        self.held = false;
        self.report.setpoints_received += 1;
        if self.sim.set_setpoint(&DVector::from_column_slice(&sp.q)) {
            Ok(())
        } else {
            self.report.setpoints_refused += 1;
            Err(Refused { seq: sp.seq, n: sp.q.len(), dof: self.sim.model.dof() })
        }
    }

    /// Run the physics up to `now` (the run's clock). Returns the joint-interface sample taken
    /// on the way, if one was (the first tick returns the start state).
    pub fn tick(&mut self, now: f64) -> Option<&JointMeasurement> {
        let sampled = self.sim.advance_to(now.max(0.0));
        let timeout = self.sim.config().setpoint_timeout_ms / 1000.0;
        if let (Some(t), false) = (self.last_setpoint_t, self.held) {
            if timeout > 0.0 && self.sim.time() - t > timeout {
                self.sim.hold_here();
                self.held = true;
                self.report.watchdog_holds += 1;
            }
        }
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
    pub fn row(&mut self) -> [f64; 22] {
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
mod watchdog_tests {
    use super::*;

    /// A setpoint 0.2 rad away on the shoulder at t = 0, then 3 s of silence: how far it went.
    fn shoulder_after_silence(cfg: crate::ArmConfig) -> (f64, u64) {
        let model = itasc::pr2::try_arm(itasc::pr2::Side::Right).unwrap();
        let q0 = DVector::from_vec(vec![
            0.0,
            1.157263,
            0.0,
            -2.135548,
            std::f64::consts::PI,
            -0.978285,
            std::f64::consts::PI,
        ]);
        let mut node = ArmNode::new(ArmSim::new(model, cfg, q0.clone(), crate::World::default()).unwrap());
        node.tick(0.0);
        let mut q = q0.as_slice().to_vec();
        q[0] += 0.2;
        node.apply(&JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q }).unwrap();
        for k in 1..=300 {
            node.tick(k as f64 * 0.01);
        }
        (node.sim.measurement().qr[0] - q0[0], node.report().watchdog_holds)
    }

    #[test]
    fn a_silent_station_leaves_the_arm_where_it_is() {
        let (moved, holds) = shoulder_after_silence(crate::ArmConfig::default());
        assert_eq!(holds, 1);
        assert!(moved > 0.0 && moved < 0.1, "held 50 ms after the last setpoint, short of 0.2 rad: {moved}");
        // with the watchdog off it goes all the way
        let (moved, holds) =
            shoulder_after_silence(crate::ArmConfig { setpoint_timeout_ms: 0.0, ..Default::default() });
        assert_eq!(holds, 0);
        assert!((moved - 0.2).abs() < 0.02, "{moved}");
    }
}
