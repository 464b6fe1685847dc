//! One station's step (equations.md §1): the arm's measurement and the peer's pose in → iTaSC
//! controller → simulated robot → setpoint and own pose out. Pure; time is an input. The
//! per-cycle bookkeeping around it (freshness, supervision, stamping, trace rows) is the
//! [`crate::node::StationNode`]'s.

use crate::supervise::PeerTarget;
use itasc::controller::{Controller, ControllerInput, ControllerOutput};
use itasc::observer::{ArmObserver, ModelScales};
use itasc::pose::{Pose, Twist};
use itasc::sim_robot::{LimitReport, SimRobot};
use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};
use protocol::{PoseMsg, Role};

#[derive(Debug, Clone)]
pub struct Station {
    pub role: Role,
    pub controller: Controller,
    /// Which of the controller's loops is loop b, and the only calls that change it.
    pub loop_b: Option<crate::loop_b::LoopB>,
    pub robot: SimRobot,
    /// The teleoperation frame in this arm's base.
    pub registration: Pose,
    /// The role's policy: hold still rather than backdrive alone while loop a is out (the
    /// slave). Whether loop a is out is the state machine's decision ([`crate::mode`]).
    pub hold_on_loss: bool,
    /// Hold still as `hold_on_loss` does until loop a has run once (the master of a teleoperation
    /// pair): before the first engagement the operator's push would carry a backdrivable master
    /// anywhere (a 2 N push, 375 mm in the first second at 500 ms of delay), and that first
    /// engagement takes no position offset, so the slave was then pulled as deep into the object.
    /// After a loss the master is backdrivable alone, as before.
    pub hold_until_paired: bool,
    /// Loop a has run (a peer target was given to a step).
    paired: bool,
    /// While holding, Cartesian damping `c` (N·s/m) through the setpoint: the setpoint is offset
    /// from the hold point by the joint displacements whose P torques brake the real tool,
    /// `q_hold - c Kq⁻¹ J_vᵀ v_tool`. The arm's own joint controller then brakes like a PD one
    /// and comes to rest at the hold point (where `v_tool = 0`, the setpoint is the hold).
    pub hold_damping_n_s_per_m: f64,
    /// The momentum observer of the external joint torques, on this station's model of the arm
    /// ([`Station::observe`] steps it on each measurement; loops b and f read it where
    /// configured).
    pub observer: ArmObserver,
    /// Loop b's blend on the observer (`loops.b.correction_bandwidth`, 1/s; 0: the observer
    /// alone): the quasi-static torque `τ_qs = -Kq (q - qr)` plus the observer's correction for
    /// the arm's own dynamics `r - τ_qs`, low-passed at this bandwidth. Exact below it, and the
    /// quasi-static (lag-free) stiffness above it.
    pub correction_bandwidth: f64,
    /// The share of the model's joint damping the correction takes off (`loops.b.
    /// damping_compensation`): the operator feels the rest of the arm's own damping, a passive
    /// element, as with the quasi-static estimate.
    pub damping_compensation: f64,
    /// Whether loop b or loop f reads the blend (else it is not computed).
    pub blend_read: bool,
    /// The setpoint's lead on the simulated robot, per joint (s): the setpoint is
    /// `q + lead ∘ q̇r` (`q̇r` the arm's measured joint velocity), so that the arm's joint
    /// controller `Kq (q_set - qr) - Kd q̇r` becomes `Kq (q - qr) - (1 - s) Kd q̇r` for
    /// `lead = s Kq⁻¹ Kd` (`s` = `loops.b.d_compensation`): the operator drags only the share
    /// `1 - s` of the D term. Zero without a D term (the PR2). Led by the simulated robot's
    /// `q̇` instead, `s = 1` was unstable on the Panda (docs/robot-profiles.md).
    pub setpoint_lead: DVector<f64>,
    blend: Blend,
    /// The setpoint before the last one (the observer needs the last step of the setpoint).
    prev_setpoint: DVector<f64>,
    setpoint_step: DVector<f64>,
    /// The simulated robot is frozen at a hold point (set at the arm's joints when a hold
    /// began): the mechanism's memory, so that a hold places it once.
    holding: bool,
    /// The last step's output, whose buffers the next step reuses.
    last: StationStep,
    /// Cycles run, and cycles where loop b's gain clip was active.
    pub cycles: u64,
    pub clip_cycles: u64,
}

/// Everything one step produced.
#[derive(Debug, Clone)]
pub struct StationStep {
    /// The arm's next setpoint: the new simulated-robot joints, plus the lead
    /// ([`Station::setpoint_lead`]) or the hold's damping offset.
    pub setpoint: DVector<f64>,
    /// The simulated robot's joints after the step.
    pub q_sim: DVector<f64>,
    /// The joint velocity applied to the simulated robot.
    pub qdot: DVector<f64>,
    /// This station's simulated tool after the step and its twist, arm base frame.
    pub o2_next: Pose,
    pub twist: Twist,
    pub out: ControllerOutput,
    pub limits: LimitReport,
    /// Loop a's pull on the simulated tool, `Kp,a |p_error|` (m/s), in a capped step with loop a
    /// active (the state machine lifts the engagement cap on it).
    pub pull: Option<f64>,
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
        energy: 0.0,
        clutched: false,
        holding: false,
        track_err: [0.0; 3],
        model: Default::default(),
        echo: None,
    }
}

impl Station {
    pub fn new(role: Role, controller: Controller, q0: DVector<f64>, registration: Pose) -> Self {
        let m = &controller.model;
        let n = m.dof();
        let q0_copy = q0.clone();
        let robot = SimRobot::new(q0.clone(), m.lower_limits(), m.upper_limits(), m.velocity_limits());
        let last = StationStep {
            setpoint: q0.clone(),
            q_sim: q0,
            qdot: DVector::zeros(n),
            o2_next: Pose::identity(),
            twist: Twist::zero(),
            out: ControllerOutput::new(n, &controller.loops),
            limits: LimitReport::default(),
            pull: None,
        };
        let observer = ArmObserver::new(m, ModelScales::EXACT, 20.0);
        Self {
            last,
            observer,
            correction_bandwidth: 0.0,
            damping_compensation: 1.0,
            blend_read: true,
            setpoint_lead: DVector::zeros(n),
            prev_setpoint: q0_copy,
            setpoint_step: DVector::zeros(n),
            blend: Blend { correction: DVector::zeros(n), tau_b: DVector::zeros(n), started: false },
            role,
            loop_b: crate::loop_b::LoopB::of(&controller),
            controller,
            robot,
            registration,
            hold_on_loss: false,
            hold_until_paired: false,
            paired: false,
            hold_damping_n_s_per_m: 0.0,
            holding: false,
            cycles: 0,
            clip_cycles: 0,
        }
    }

    /// Whether the station is holding still (peer gone, `hold_on_loss`, or not yet paired,
    /// `hold_until_paired`).
    pub fn holding(&self) -> bool {
        self.holding
    }

    /// The simulated tool as it is, arm base frame: the last step's `o2_next` while the
    /// simulated robot is where that step left it (the node reads it once per step, before
    /// stepping), else its FK.
    pub fn o2(&self) -> Pose {
        if self.last.q_sim == self.robot.q && self.cycles > 0 && !self.holding {
            return self.last.o2_next;
        }
        self.controller.model.fk(&self.robot.q)
    }

    /// The observer's step on one measurement: joints, velocities, the joint controller's
    /// torques, the time since the previous measurement (its own stamps, unclamped), and
    /// `phi`, where in that period the last setpoint reached the arm (a fraction; it then
    /// held the previous one before).
    pub fn observe(&mut self, qr: &DVector<f64>, qr_dot: &DVector<f64>, tau: &DVector<f64>, dt_meas: f64, phi: f64) {
        self.setpoint_step.copy_from(&self.last.setpoint);
        self.setpoint_step -= &self.prev_setpoint;
        self.observer.update(qr, qr_dot, tau, dt_meas, Some((phi, &self.setpoint_step)));
    }

    /// One cycle with period `dt`, into [`Station::last`]. `peer` is loop a's target (the other
    /// station's pose, teleoperation frame, with the engagement's speed cap if the mode has one),
    /// or `None` while loop a is out (the peer gone or the clutch pressed).
    /// Allocates nothing (the buffers are the last step's).
    ///
    /// Without a peer, a holding station (the slave) holds still: its simulated robot is set
    /// to the real arm's joints once, when the peer goes, and stays there, so the setpoint is
    /// constant and the position-controlled arm comes to rest where it was. (The earlier hold,
    /// loop a on the real tool's pose at the loss together with loop b, grew a 4.3 Hz
    /// oscillation over tens of seconds in the processes; a constant setpoint on the arm's own
    /// joint controller cannot.) The controller still runs, for the trace, but is not applied.
    pub fn step(&mut self, dt: f64, qr: &DVector<f64>, qr_dot: &DVector<f64>, peer: Option<&PeerTarget>) {
        self.prev_setpoint.copy_from(&self.last.setpoint);
        self.paired |= peer.is_some();
        let hold = peer.is_none() && (self.hold_on_loss || (self.hold_until_paired && !self.paired));
        if hold && !self.holding {
            self.robot.q.copy_from(qr);
        }
        self.holding = hold;
        let peer_base = peer.map(|p| msg_to_base(&p.msg, &self.registration));
        let last = &mut self.last;
        let r = self.observer.r();
        let tau_loop_b = (self.correction_bandwidth > 0.0 && self.blend_read).then(|| {
            let d =
                (self.damping_compensation < 1.0).then(|| (self.observer.damping(), qr_dot, self.damping_compensation));
            self.blend.update(r, (&self.robot.q, qr), &self.controller.kq, d, self.correction_bandwidth * dt)
        });
        let inp = ControllerInput { q: &self.robot.q, qr, qr_dot, peer: peer_base, tau_ext: Some(r), tau_loop_b, dt };
        self.controller.step_into(&inp, &mut last.out);
        self.cycles += 1;
        let out = &last.out;
        if out.loops.iter().any(|l| l.clipped) {
            self.clip_cycles += 1;
        }
        last.pull = None;
        if hold {
            last.o2_next = out.o2;
            last.twist = Twist::zero();
            // nothing integrated, so no limit acted (the default report's scale of 0 would say one did)
            last.limits = LimitReport { velocity_scale: 1.0, joints_at_limit: 0 };
            // Cartesian damping through the setpoint: the joint offsets whose P torques are
            // `Jᵀ (-c v_tool)`, `dq = -c Kq⁻¹ J_vᵀ J_v qr_dot` (J at the hold, next to the arm)
            let jv = out.jacobian.fixed_rows::<3>(0);
            let mut v_tool = nalgebra::Vector3::zeros();
            for (c, v) in qr_dot.iter().enumerate() {
                v_tool += jv.column(c) * *v;
            }
            last.q_sim.copy_from(&self.robot.q);
            let c = self.hold_damping_n_s_per_m;
            for (i, sp) in last.setpoint.iter_mut().enumerate() {
                *sp = self.robot.q[i] - c * jv.column(i).dot(&v_tool) / self.controller.kq[i];
            }
            return;
        }
        last.qdot.copy_from(&out.qdot);
        // Engaging: the simulated tool's speed and angular speed capped; the mode lifts the caps
        // on loop a's pull. The slave's whole motion is capped; the master's only beyond its real
        // tool's (what loop a adds), so that the operator is never held back: capped whole, the
        // master's simulated tool lagged an operator faster than the cap and its joint
        // controller pulled the hand back (`teleop faults`, docs/features.md)
        if let Some(cap) = peer.and_then(|p| p.speed_cap) {
            let relative = self.role == Role::Master;
            if relative {
                last.qdot -= qr_dot;
            }
            let (v, w) = tool_speeds(&out.jacobian, &last.qdot);
            let turn_cap = peer.and_then(|p| p.turn_cap).unwrap_or(f64::INFINITY);
            let scale = (cap / v.max(1e-300)).min(turn_cap / w.max(1e-300));
            if scale < 1.0 {
                last.qdot *= scale;
            }
            if relative {
                last.qdot += qr_dot;
            }
            last.pull = peer_pull(&self.controller, out);
        }
        last.limits = self.robot.step_into(&mut last.qdot, dt);
        let mut tw = nalgebra::Vector6::zeros();
        for (c, v) in last.qdot.iter().enumerate() {
            tw += out.jacobian.fixed_view::<6, 1>(0, c) * *v;
        }
        last.twist = Twist::from_stacked(tw.as_slice());
        last.o2_next = self.controller.model.fk(&self.robot.q);
        last.q_sim.copy_from(&self.robot.q);
        for i in 0..last.setpoint.len() {
            last.setpoint[i] = self.robot.q[i] + self.setpoint_lead[i] * qr_dot[i];
        }
    }

    /// What the last [`Station::step`] produced.
    pub fn last(&self) -> &StationStep {
        &self.last
    }
}

/// Loop b's blend of the quasi-static and the observed external torques.
#[derive(Debug, Clone)]
struct Blend {
    correction: DVector<f64>,
    tau_b: DVector<f64>,
    started: bool,
}

impl Blend {
    /// `τ_b = τ_qs + LPF(r - τ_qs)`, the low-pass a forward-Euler step of `a = bandwidth·dt`
    /// (at most 1), the observer's own discretisation.
    fn update(
        &mut self,
        r: &DVector<f64>,
        (q, qr): (&DVector<f64>, &DVector<f64>),
        kq: &DVector<f64>,
        damping: Option<(&DVector<f64>, &DVector<f64>, f64)>,
        a: f64,
    ) -> &DVector<f64> {
        // from the quasi-static estimate: the observer starts at zero and needs a few samples
        let a = if self.started { a.min(1.0) } else { 0.0 };
        self.started = true;
        for i in 0..r.len() {
            let qs = -kq[i] * (q[i] - qr[i]);
            // the share of the model's damping torque left for the operator to feel
            let kept = damping.map_or(0.0, |(d, qd, share)| (1.0 - share) * d[i] * qd[i]);
            self.correction[i] += a * (r[i] - qs - kept - self.correction[i]);
            self.tau_b[i] = qs + self.correction[i];
        }
        &self.tau_b
    }
}

/// `|J_v qdot|` and `|J_w qdot|`, the tool point's speed and angular speed.
fn tool_speeds(jac: &nalgebra::DMatrix<f64>, qdot: &DVector<f64>) -> (f64, f64) {
    let mut t = nalgebra::Vector6::zeros();
    for (c, q) in qdot.iter().enumerate() {
        t += jac.fixed_view::<6, 1>(0, c) * *q;
    }
    (t.fixed_rows::<3>(0).norm(), t.fixed_rows::<3>(3).norm())
}

/// Whether the peer's pose drove loop a in this step (loop a: the loop on the peer's tool).
pub fn peer_active(controller: &Controller, out: &ControllerOutput) -> bool {
    controller.loops.iter().zip(&out.loops).any(|(spec, rep)| spec.source == itasc::Source::Peer && rep.active)
}

/// Loop a's pull on the simulated tool, `Kp,a |p_error|` (m/s), while it is active.
fn peer_pull(controller: &Controller, out: &ControllerOutput) -> Option<f64> {
    controller.loops.iter().zip(&out.loops).find_map(|(spec, rep)| match (&spec.gain, rep.active) {
        (itasc::Gain::Fixed(kp), true) if spec.source == itasc::Source::Peer => {
            Some(kp[0].max(kp[1]).max(kp[2]) * rep.chi.fixed_rows::<3>(0).norm())
        }
        _ => None,
    })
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
