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
//! [`MomentumObserver::new`]. It is not yet wired into a station (issue 19).

use crate::dynamics::{Dynamics, Workspace};
use nalgebra::{DMatrix, DVector};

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
        } else if dt > 0.0 {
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
