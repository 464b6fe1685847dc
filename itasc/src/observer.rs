//! A generalized-momentum observer of the external joint torques (De Luca & Mattone 2005;
//! Haddadin, De Luca, Albu-Schäffer 2017): from the measured joint positions, velocities and the
//! joint controller's torques and the arm's model, the residual
//!
//! ```text
//! r = K_O ( p − p(0) − ∫ (τ_c − h(q, q̇) − D q̇ + Ṁ q̇ + r) dt ),   p = M(q) q̇
//! ```
//!
//! obeys `ṙ = K_O (τ_ext − r)`: a first-order lag of bandwidth `K_O` behind the external torque,
//! exact in motion as at rest (where the quasi-static estimate is exact only at rest). `h` is
//! the model's Coriolis, centrifugal and (for an arm whose gravity is not compensated) gravity
//! torque, `D` its joint damping. Sampled: `Ṁ q̇` by the change of `M` over the sample, the
//! integral by the rectangle rule with each sample's own `dt`. Pure and allocation-free after
//! [`MomentumObserver::new`]. A sample after a gap longer than `2/K_O` (where the sampled update
//! would diverge) restarts the integral so that `r` carries on from its last value.
//!
//! [`ArmObserver`] is what a station holds: the observer with its own copy of the arm's
//! dynamics, optionally from a model that is *not* the plant ([`ModelScales`]: link masses,
//! inertias and joint damping scaled), as a real robot's model is not.

use crate::dynamics::{Dynamics, Workspace};
use crate::model::ArmModel;
use nalgebra::{DMatrix, DVector, Vector3};

#[derive(Debug, Clone)]
pub struct MomentumObserver {
    /// The observer's bandwidth, 1/s.
    pub k_o: f64,
    damping: DVector<f64>,
    ws: Workspace,
    p: DVector<f64>,
    p0: DVector<f64>,
    integral: DVector<f64>,
    m_prev: DMatrix<f64>,
    scratch: DVector<f64>,
    /// The estimated external joint torques, N·m.
    pub r: DVector<f64>,
    started: bool,
}

impl MomentumObserver {
    /// An observer for `dynamics` (its gravity: what the arm feels uncompensated) with the joint
    /// damping `damping` (N·m·s/rad) and bandwidth `k_o` (1/s).
    pub fn new(dynamics: &Dynamics, damping: DVector<f64>, k_o: f64) -> Self {
        let n = dynamics.dof();
        Self {
            k_o,
            damping,
            ws: dynamics.workspace(),
            p: DVector::zeros(n),
            p0: DVector::zeros(n),
            integral: DVector::zeros(n),
            m_prev: DMatrix::zeros(n, n),
            scratch: DVector::zeros(n),
            r: DVector::zeros(n),
            started: false,
        }
    }

    /// One measurement: joints `q`, velocities `qd`, the joint controller's torques `tau_c`, and
    /// the time since the previous measurement `dt`. Returns the external torque estimate.
    pub fn update(
        &mut self,
        dynamics: &Dynamics,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau_c: &DVector<f64>,
        dt: f64,
    ) -> &DVector<f64> {
        dynamics.kinematics_into(q, &mut self.ws.kin);
        dynamics.bias_and_mass_into(&mut self.ws, qd);
        self.p.gemv(1.0, &self.ws.m, qd, 0.0);
        if !self.started {
            self.p0.copy_from(&self.p);
            self.started = true;
        } else if !(dt > 0.0 && dt.is_finite()) {
            // a repeated or out-of-order stamp: nothing to integrate
        } else if self.k_o * dt > 2.0 {
            // a gap (the sampled update would diverge): restart the integral where it gives the last r (p - p0 - ∫ = r / K_O)
            for i in 0..self.p.len() {
                self.integral[i] = self.p[i] - self.p0[i] - self.r[i] / self.k_o;
            }
        } else {
            // Ṁ q̇ ≈ (M − M_prev) q̇ / dt = (p − M_prev q̇) / dt
            self.scratch.gemv(1.0, &self.m_prev, qd, 0.0);
            for i in 0..self.p.len() {
                let m_dot_qd = (self.p[i] - self.scratch[i]) / dt;
                let rate = tau_c[i] - self.ws.h[i] - self.damping[i] * qd[i] + m_dot_qd + self.r[i];
                self.integral[i] += rate * dt;
                self.r[i] = self.k_o * (self.p[i] - self.p0[i] - self.integral[i]);
            }
        }
        self.m_prev.copy_from(&self.ws.m);
        &self.r
    }
}

/// How far the station's model is from the plant: factors on every link's mass, every link's
/// rotational inertia (about its centre of mass) and every joint's damping. `1.0` each: the
/// model is the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelScales {
    pub mass: f64,
    pub inertia: f64,
    pub damping: f64,
}

impl ModelScales {
    pub const EXACT: Self = Self { mass: 1.0, inertia: 1.0, damping: 1.0 };

    /// `model` with its bodies' masses and inertias scaled (the kinematics untouched).
    pub fn apply(&self, model: &ArmModel) -> ArmModel {
        let mut m = model.clone();
        for b in &mut m.bodies {
            b.mass *= self.mass;
            b.inertia *= self.inertia;
        }
        for j in &mut m.joints {
            j.damping *= self.damping;
        }
        m
    }
}

/// A station's momentum observer over its own model of the arm (gravity as the arm feels it:
/// none, for an arm whose gravity is off or compensated, as every arm here is).
#[derive(Debug, Clone)]
pub struct ArmObserver {
    dynamics: Dynamics,
    pub observer: MomentumObserver,
    pub scales: ModelScales,
    /// The joint controller's P gains, when known: the torque it applied *between* two samples
    /// is then taken from its law, `Kq (s(t) - q(t))` averaged over the period, not the
    /// sample `τ_k` ([`ArmObserver::update`]); without it the observer reads a moving arm's
    /// `Kq q̇ dt / 2` as an external torque (0.26 N at the master's tool in `teleop` at 100 Hz).
    kq: Option<DVector<f64>>,
    q_prev: Option<DVector<f64>>,
    tau_mean: DVector<f64>,
}

impl ArmObserver {
    pub fn new(model: &ArmModel, scales: ModelScales, k_o: f64) -> Self {
        let m = scales.apply(model);
        let dynamics = Dynamics::new(&m, Vector3::zeros());
        let damping = DVector::from_iterator(m.dof(), m.joints.iter().map(|j| j.damping));
        let n = m.dof();
        Self {
            observer: MomentumObserver::new(&dynamics, damping, k_o),
            dynamics,
            scales,
            kq: None,
            q_prev: None,
            tau_mean: DVector::zeros(n),
        }
    }

    /// Knowing the joint controller's P gains `kq`, take the torque it applied over each
    /// period (see [`ArmObserver`]) rather than the sample's.
    pub fn with_joint_gains(mut self, kq: &DVector<f64>) -> Self {
        self.kq = Some(kq.clone());
        self
    }

    /// One measurement (see [`MomentumObserver::update`]): the external joint torques.
    /// `setpoint`: when the joint gains are known, where in the period since the last sample
    /// the setpoint changed (`phi`, a fraction of `dt`) and by how much (`step`): the period's
    /// mean torque is then `τ_k + Kq ((q_k - q_{k-1}) / 2 - phi · step)` (the joint moving
    /// linearly, the old setpoint held for `phi`, the new one after).
    pub fn update(
        &mut self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau_c: &DVector<f64>,
        dt: f64,
        setpoint: Option<(f64, &DVector<f64>)>,
    ) -> &DVector<f64> {
        self.tau_mean.copy_from(tau_c);
        if let (Some(kq), Some(prev)) = (&self.kq, &mut self.q_prev) {
            if dt > 0.0 && self.observer.k_o * dt <= 2.0 {
                for i in 0..q.len() {
                    let held = setpoint.map_or(0.0, |(phi, step)| phi.clamp(0.0, 1.0) * step[i]);
                    self.tau_mean[i] += kq[i] * (0.5 * (q[i] - prev[i]) - held);
                }
            }
            prev.copy_from(q);
        } else if self.kq.is_some() {
            self.q_prev = Some(q.clone());
        }
        self.observer.update(&self.dynamics, q, qd, &self.tau_mean, dt)
    }

    /// The model's joint damping, N·m·s/rad.
    pub fn damping(&self) -> &DVector<f64> {
        &self.observer.damping
    }

    /// The last estimate.
    pub fn r(&self) -> &DVector<f64> {
        &self.observer.r
    }
}
