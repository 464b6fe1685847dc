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
}

/// The arm trace's columns: the sample time, then the world's forces at the tool (N, arm base
/// frame; known only to a simulated arm).
/// The arm's own trace: the world's forces on the tool, and the tool's position in the arm's base
/// frame (the arm's own record of where it went, whether or not its station is alive).
pub const COLUMNS: [&str; 10] =
    ["t", "hand_x", "hand_y", "hand_z", "contact_x", "contact_y", "contact_z", "tool_x", "tool_y", "tool_z"];

#[derive(Debug, Clone)]
pub struct ArmNode {
    pub sim: ArmSim,
    last_setpoint: Option<u64>,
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
        Self { sim, last_setpoint: None, latest: None, report: ArmReport::default() }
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
    pub fn row(&self) -> [f64; 10] {
        let w = self.sim.world_wrench();
        let (h, c) = (w.hand, w.contact);
        let p = self.sim.tool().0.p;
        [self.sim.measurement().t, h[0], h[1], h[2], c[0], c[1], c[2], p.x, p.y, p.z]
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
