//! One station's step (equations.md §1): the arm's measurement and the peer's pose in → iTaSC
//! controller → simulated robot → setpoint and own pose out. Pure; time is an input.

use crate::supervise::PeerTarget;
use itasc::controller::{Controller, ControllerInput, ControllerOutput};
use itasc::pose::{Pose, Twist};
use itasc::sim_robot::{LimitReport, SimRobot};
use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};
use protocol::{PoseMsg, Role};

#[derive(Debug, Clone)]
pub struct Station {
    pub role: Role,
    pub controller: Controller,
    pub robot: SimRobot,
    /// The teleoperation frame in this arm's base.
    pub registration: Pose,
    seq: u64,
    /// Cycles run, and cycles where loop b's gain clip was active.
    pub cycles: u64,
    pub clip_cycles: u64,
}

/// Everything one step produced.
#[derive(Debug, Clone)]
pub struct StationStep {
    /// The new simulated-robot joints: the arm's next setpoint.
    pub setpoint: DVector<f64>,
    /// This station's simulated tool after the step, in the teleoperation frame.
    pub pose: PoseMsg,
    pub out: ControllerOutput,
    pub limits: LimitReport,
}

/// A pose message (teleoperation frame) as a pose and twist in the arm base.
pub fn msg_to_base(msg: &PoseMsg, registration: &Pose) -> (Pose, Twist) {
    let [w, x, y, z] = msg.quat;
    let r = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).to_rotation_matrix();
    let local = Pose::new(Vector3::from(msg.p), r);
    let twist = Twist { v: Vector3::from(msg.v), w: Vector3::from(msg.w) };
    (registration.compose(&local), twist.rotated(&registration.r))
}

/// A base pose and twist as a pose message in the teleoperation frame.
pub fn base_to_msg(role: Role, seq: u64, t: f64, pose: &Pose, twist: &Twist, registration: &Pose) -> PoseMsg {
    let inv = registration.inverse();
    let local = inv.compose(pose);
    let tw = twist.rotated(&inv.r);
    let q = UnitQuaternion::from_rotation_matrix(&local.r);
    PoseMsg {
        station: role,
        seq,
        t_send: t,
        p: local.p.into(),
        quat: [q.w, q.i, q.j, q.k],
        v: tw.v.into(),
        w: tw.w.into(),
    }
}

impl Station {
    pub fn new(role: Role, controller: Controller, q0: DVector<f64>, registration: Pose) -> Self {
        let m = &controller.model;
        let robot = SimRobot::new(q0, m.lower_limits(), m.upper_limits(), m.velocity_limits());
        Self { role, controller, robot, registration, seq: 0, cycles: 0, clip_cycles: 0 }
    }

    /// A fresh pose message (new sequence number) for the simulated robot as it is, with no
    /// twist: what a holding station publishes.
    pub fn hold_pose(&mut self, t: f64) -> PoseMsg {
        self.seq += 1;
        self.current_pose(t)
    }

    /// The pose message for the current simulated robot, without stepping.
    pub fn current_pose(&self, t: f64) -> PoseMsg {
        let o2 = self.controller.model.fk(&self.robot.q);
        base_to_msg(self.role, self.seq, t, &o2, &Twist::zero(), &self.registration)
    }

    /// One cycle at time `t` with period `dt`. `peer` is loop a's target (the other station's
    /// pose, teleoperation frame), or `None` while it is absent: loop a then drops out.
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        qr: &DVector<f64>,
        qr_dot: &DVector<f64>,
        peer: Option<&PeerTarget>,
    ) -> StationStep {
        let peer_base = peer.map(|p| msg_to_base(&p.msg, &self.registration));
        let q = self.robot.q.clone();
        let out = self.controller.step(&ControllerInput { q: &q, qr, qr_dot, peer: peer_base, dt });
        let mut qdot = out.qdot.clone();
        if let Some(cap) = peer.and_then(|p| p.speed_cap) {
            let v = (out.jacobian.rows(0, 3) * &qdot).norm();
            if v > cap {
                qdot *= cap / v;
            }
        }
        let (applied, limits) = self.robot.step(&qdot, dt);
        self.cycles += 1;
        if out.loops.iter().any(|l| l.clipped) {
            self.clip_cycles += 1;
        }
        let tw = &out.jacobian * &applied;
        let twist = Twist { v: Vector3::new(tw[0], tw[1], tw[2]), w: Vector3::new(tw[3], tw[4], tw[5]) };
        let o2_next = self.controller.model.fk(&self.robot.q);
        self.seq += 1;
        let pose = base_to_msg(self.role, self.seq, t + dt, &o2_next, &twist, &self.registration);
        StationStep { setpoint: self.robot.q.clone(), pose, out, limits }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn registration_round_trip() {
        let reg = Pose::new(Vector3::new(0.6, 0.188, -0.1), Rotation3::from_euler_angles(0.1, -0.2, 0.3));
        let pose = Pose::new(Vector3::new(0.5, 0.1, 0.0), Rotation3::from_euler_angles(-0.4, 0.2, 1.0));
        let tw = Twist { v: Vector3::new(0.1, -0.2, 0.3), w: Vector3::new(0.5, 0.0, -1.0) };
        let msg = base_to_msg(Role::Master, 3, 1.5, &pose, &tw, &reg);
        let (back, tw2) = msg_to_base(&msg, &reg);
        assert!((back.p - pose.p).norm() < 1e-12);
        assert!((back.rotation_matrix() - pose.rotation_matrix()).norm() < 1e-12);
        assert!((tw2.v - tw.v).norm() < 1e-12 && (tw2.w - tw.w).norm() < 1e-12);
        // at the registration pose itself the message is the identity
        let id = base_to_msg(Role::Slave, 0, 0.0, &reg, &Twist::zero(), &reg);
        assert!(Vector3::from(id.p).norm() < 1e-12 && (id.quat[0].abs() - 1.0).abs() < 1e-12);
    }
}
