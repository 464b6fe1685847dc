//! One simulated PR2 arm: rigid-body dynamics at the physics rate, the joint position
//! controller `tau = Kq (q_set - qr) - Kd qr_dot` (D off by default) with effort limits, URDF
//! joint damping, joint stops, and the world's wrenches. Measurements (`qr`, `qr_dot`, the
//! controller torque) are sampled at the joint-interface rate. Time is an input: `advance_to(t)`.

use crate::dynamics::{Dynamics, Workspace};
use crate::world::{World, WorldWrench};
use itasc::model::ArmModel;
use itasc::pose::{Pose, Twist};
use nalgebra::{DVector, Vector3};

mod config;
pub use config::{ArmConfig, ArmError, Gravity, Watchdog, SETPOINT_MAX_AGE_MS};

/// One joint-interface sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub t: f64,
    pub qr: DVector<f64>,
    pub qr_dot: DVector<f64>,
    /// The joint controller's torque (after effort limits), N·m.
    pub tau: DVector<f64>,
}

#[derive(Debug, Clone)]
pub struct ArmSim {
    pub model: ArmModel,
    dynamics: Dynamics,
    cfg: ArmConfig,
    kq: DVector<f64>,
    kd: DVector<f64>,
    /// Any D gain: the D term is integrated implicitly ([`Dynamics::forward_damped_into`]).
    implicit_d: bool,
    damping: DVector<f64>,
    effort: DVector<f64>,
    pub world: World,
    q: DVector<f64>,
    qd: DVector<f64>,
    q_set: DVector<f64>,
    /// The setpoint follows the joints ([`ArmSim::yield_here`]) until the next one is set.
    yielding: bool,
    /// Setpoints in transit: (physics step at which it applies, setpoint).
    pending: std::collections::VecDeque<(u64, DVector<f64>)>,
    steps: u64,
    steps_per_sample: u64,
    latest: Measurement,
    last_wrench: WorldWrench,
    /// The hand's force integrated at the physics rate since the start, N·s (base frame): what
    /// the operator pushed, exactly, however fast the grasp rings between two samples.
    hand_impulse: nalgebra::Vector3<f64>,
    /// The work the hand's and the object's wrenches did on the tool since the start, J (all six
    /// axes, at the physics rate).
    hand_work: f64,
    contact_work: f64,
    /// Physics steps where `M(q)` failed to factorise (never seen; counted, not hidden).
    pub faults: u64,
    /// A physics step's buffers (no allocation per step).
    ws: Workspace,
    tau: DVector<f64>,
    qdd: DVector<f64>,
}

impl ArmSim {
    /// An arm at rest at `q0`, its setpoint at `q0`.
    pub fn new(model: ArmModel, cfg: ArmConfig, q0: DVector<f64>, world: World) -> Result<Self, ArmError> {
        let n = model.dof();
        cfg.validate(n, &model.name)?;
        if q0.len() != n {
            return Err(ArmError::WrongLength { field: "q0", got: q0.len(), expected: n, model: model.name.clone() });
        }
        let g = match cfg.gravity {
            Gravity::Off => Vector3::zeros(),
            Gravity::Compensated => Vector3::new(0.0, 0.0, -9.81),
        };
        let dynamics = Dynamics::new(&model, g);
        let ws = dynamics.workspace();
        let damping = if cfg.urdf_damping {
            DVector::from_iterator(n, model.joints.iter().map(|j| j.damping))
        } else {
            DVector::zeros(n)
        };
        let mut sim = Self {
            dynamics,
            kq: DVector::from_vec(cfg.kq.clone()),
            kd: DVector::from_vec(cfg.kd.clone()),
            implicit_d: cfg.kd.iter().any(|d| *d != 0.0),
            damping,
            effort: model.effort_limits(),
            steps_per_sample: (cfg.physics_hz / cfg.interface_hz).round() as u64,
            cfg,
            world,
            q_set: q0.clone(),
            yielding: false,
            pending: std::collections::VecDeque::new(),
            qd: DVector::zeros(n),
            latest: Measurement { t: 0.0, qr: q0.clone(), qr_dot: DVector::zeros(n), tau: DVector::zeros(n) },
            q: q0,
            steps: 0,
            last_wrench: WorldWrench::default(),
            hand_impulse: nalgebra::Vector3::zeros(),
            hand_work: 0.0,
            contact_work: 0.0,
            faults: 0,
            ws,
            tau: DVector::zeros(n),
            qdd: DVector::zeros(n),
            model,
        };
        sim.sample();
        Ok(sim)
    }

    /// Set the joint velocities directly (tests, initial conditions).
    pub fn set_velocity(&mut self, qd: DVector<f64>) {
        self.qd = qd;
        self.sample();
    }

    pub fn config(&self) -> &ArmConfig {
        &self.cfg
    }

    pub fn time(&self) -> f64 {
        self.steps as f64 / self.cfg.physics_hz
    }

    /// A new joint setpoint for the position controller; applied from the next physics step,
    /// or `setpoint_delay_ms` later. A setpoint of the wrong length or with a non-finite entry
    /// is refused (the last good one stays) and reported as `false`.
    pub fn set_setpoint(&mut self, q_set: &DVector<f64>) -> bool {
        if q_set.len() != self.q_set.len() || !q_set.iter().all(|v| v.is_finite()) {
            return false;
        }
        let delay_steps = (self.cfg.setpoint_delay_ms * 1e-3 * self.cfg.physics_hz).round() as u64;
        self.yielding = false;
        self.undamp();
        if delay_steps == 0 {
            self.q_set.copy_from(q_set);
        } else {
            self.pending.push_back((self.steps + delay_steps, q_set.clone()));
        }
        true
    }

    /// Start with the joint controller's setpoint at `q_set` instead of the joints' position (a
    /// spring pre-loaded against what holds the arm: the `admittance` set-up, whose simulated
    /// robot starts away from the arm). False, and nothing changed, for a wrong length or a
    /// non-finite entry.
    pub fn preload(&mut self, q_set: &DVector<f64>) -> bool {
        if q_set.len() != self.q_set.len() || !q_set.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.q_set.copy_from(q_set);
        true
    }

    /// Hold the arm where it is now: the setpoint becomes the joints' position, and setpoints in
    /// transit are dropped.
    pub fn hold_here(&mut self) {
        self.pending.clear();
        self.q_set = self.q.clone();
    }

    /// [`ArmSim::hold_here`], damped: each joint's D gain at least `Kq · hold_damping_s` until
    /// the next setpoint (the watchdog's hold).
    pub fn hold_damped(&mut self) {
        self.hold_here();
        let tau = self.cfg.hold_damping_s;
        if tau > 0.0 {
            for i in 0..self.kd.len() {
                self.kd[i] = self.kd[i].max(self.kq[i] * tau);
            }
            self.implicit_d = true;
        }
    }

    /// The joint controller's own D gains again (after [`ArmSim::hold_damped`]).
    fn undamp(&mut self) {
        if self.cfg.hold_damping_s > 0.0 {
            self.kd.copy_from_slice(&self.cfg.kd);
            self.implicit_d = self.cfg.kd.iter().any(|d| *d != 0.0);
        }
    }

    /// Yield: from now until the next setpoint, the setpoint is the joints' position at every
    /// physics step, so the position term exerts nothing (the D term, the joints' damping and a
    /// compensated gravity stay); setpoints in transit are dropped.
    pub fn yield_here(&mut self) {
        self.hold_here();
        self.yielding = true;
    }

    /// Whether the arm yields ([`ArmSim::yield_here`]).
    pub fn yielding(&self) -> bool {
        self.yielding
    }

    pub fn setpoint(&self) -> &DVector<f64> {
        &self.q_set
    }

    /// The setpoint last commanded: the newest in transit (`setpoint_delay_ms`), else the one in
    /// force (after a hold, the joints' position then).
    pub fn commanded(&self) -> &DVector<f64> {
        self.pending.back().map_or(&self.q_set, |(_, q)| q)
    }

    /// The newest joint-interface sample.
    pub fn measurement(&self) -> &Measurement {
        &self.latest
    }

    /// True state (not rate-limited like the measurement).
    pub fn state(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.q, &self.qd)
    }

    pub fn tool(&self) -> (Pose, Twist) {
        let (p, j) = self.model.fk_jacobian(&self.q);
        let t = &j * &self.qd;
        (p, Twist::from_stacked(t.as_slice()))
    }

    /// [`ArmSim::tool`] and [`ArmSim::kinetic_energy`] at once, without allocating (in the
    /// physics step's workspace, which the next step recomputes).
    pub fn tool_and_energy(&mut self) -> (Pose, Twist, f64) {
        self.dynamics.tool_and_energy(&mut self.ws, &self.q, &self.qd)
    }

    /// The world's wrench on the tool at the last physics step.
    pub fn world_wrench(&self) -> WorldWrench {
        self.last_wrench
    }

    /// The hand's impulse since the start, N·s (base frame).
    pub fn hand_impulse(&self) -> nalgebra::Vector3<f64> {
        self.hand_impulse
    }

    /// The work the hand's and the object's wrenches did on the tool since the start, J: force
    /// times the tool point's velocity and moment times the tool's angular velocity, summed at
    /// the physics rate (the twist the wrench was computed with).
    pub fn port_work(&self) -> (f64, f64) {
        (self.hand_work, self.contact_work)
    }

    pub fn kinetic_energy(&self) -> f64 {
        self.dynamics.kinetic_energy(&self.q, &self.qd)
    }

    pub fn mass_matrix(&self) -> nalgebra::DMatrix<f64> {
        self.dynamics.mass_matrix(&self.q)
    }

    /// The joint controller's torque at the current state into `tau`: `Kq (q_set - q) - Kd qd`,
    /// clamped to the efforts.
    fn control_torque_into(&self, tau: &mut DVector<f64>) {
        for i in 0..tau.len() {
            let t = (self.q_set[i] - self.q[i]) * self.kq[i] - self.qd[i] * self.kd[i];
            tau[i] = t.clamp(-self.effort[i], self.effort[i]);
        }
    }

    /// Take the joint-interface sample into `latest`, reusing its buffers.
    fn sample(&mut self) {
        if self.yielding {
            self.q_set.copy_from(&self.q);
        }
        self.latest.t = self.time();
        self.latest.qr.copy_from(&self.q);
        self.latest.qr_dot.copy_from(&self.qd);
        let mut tau = std::mem::take(&mut self.latest.tau);
        self.control_torque_into(&mut tau);
        self.latest.tau = tau;
    }

    fn physics_step(&mut self) {
        while self.pending.front().is_some_and(|(at, _)| *at <= self.steps) {
            let (_, q) = self.pending.pop_front().expect("checked");
            self.q_set = q;
        }
        if self.yielding {
            self.q_set.copy_from(&self.q);
        }
        let dt = 1.0 / self.cfg.physics_hz;
        let mut tau = std::mem::take(&mut self.tau);
        self.control_torque_into(&mut tau);
        for i in 0..tau.len() {
            tau[i] -= self.qd[i] * self.damping[i];
        }
        if self.cfg.gravity == Gravity::Compensated {
            tau += self.dynamics.gravity_torque(&self.q);
        }
        let n = self.q.len();
        for i in 0..n {
            let j = &self.model.joints[i];
            let (q, v) = (self.q[i], self.qd[i]);
            if q < j.lower {
                tau[i] += self.cfg.stop_stiffness * (j.lower - q) - self.cfg.stop_damping * v.min(0.0);
            } else if q > j.upper {
                tau[i] += self.cfg.stop_stiffness * (j.upper - q) - self.cfg.stop_damping * v.max(0.0);
            }
        }
        self.dynamics.kinematics_into(&self.q, &mut self.ws.kin);
        if !self.world.is_empty() {
            let pose = self.dynamics.tool_into(&mut self.ws);
            let tw: nalgebra::Vector6<f64> = &self.ws.jac * &self.qd;
            let twist = Twist::from_stacked(tw.as_slice());
            self.last_wrench = self.world.wrench(self.time(), &pose, &twist);
            self.hand_impulse += self.last_wrench.hand.fixed_rows::<3>(0) * dt;
            self.hand_work += self.last_wrench.hand.dot(&tw) * dt;
            self.contact_work += self.last_wrench.contact.dot(&tw) * dt;
            let w = self.last_wrench.total();
            tau.gemv_tr(1.0, &self.ws.jac, &w, 1.0);
        }
        // a PD joint controller's D term implicitly: a real servo runs it at its own, faster
        // rate, and explicit Euler at 1 kHz rings on a light wrist (the Panda's joint 7:
        // Kd dt / M ≈ 7); without a D term (the PR2) the step is as it always was
        let ok = if self.implicit_d {
            self.dynamics.forward_damped_into(&mut self.ws, &self.qd, &tau, &self.kd, dt, &mut self.qdd)
        } else {
            self.dynamics.forward_into(&mut self.ws, &self.qd, &tau, &mut self.qdd)
        };
        if ok {
            self.qd.axpy(dt, &self.qdd, 1.0);
            self.q.axpy(dt, &self.qd, 1.0);
        } else {
            self.faults += 1;
        }
        self.tau = tau;
        self.steps += 1;
        if self.steps.is_multiple_of(self.steps_per_sample) {
            self.sample();
        }
    }

    /// Run the physics up to time `t` (seconds since start). Returns true if a new
    /// joint-interface sample was taken.
    pub fn advance_to(&mut self, t: f64) -> bool {
        let before = self.latest.t;
        while (self.steps + 1) as f64 / self.cfg.physics_hz <= t + 1e-9 {
            self.physics_step();
        }
        self.latest.t != before
    }
}

#[cfg(test)]
mod tests;
