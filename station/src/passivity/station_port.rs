//! The station's own passivity observer and controller. The channel's observer
//! ([`super::Tdpa`]) keeps the delay lines passive; this one watches the station itself, with its
//! arm, at its two ports:
//! - the coupling port: the work loop a's spring does on the simulated tool ([`super::Tdpa::own_work`]);
//! - the physical port: the operator's (or the object's) wrench on the real tool, estimated
//!   sensorless (loop b's estimate: the joint controller's tool wrench, or the force observer's
//!   blend), times the real tool's twist, force by velocity and moment by angular velocity;
//!
//! less what the arm's joint controller stores, `½ τᵀ Kq⁻¹ τ`. Loop b's feed-forward of the
//! real tool's twist (`t_u` of eq. 16) makes a station active below its arm's resonance; while
//! the observed energy is negative the controller fades that feed-forward out (to 0 at a deficit
//! of `fade_j`), which leaves loop b a pure admittance, passive. The margin is capped at the
//! reservoir like the channel's.

use itasc::Twist;
use nalgebra::{DVector, Vector6};

#[derive(Debug, Clone)]
pub struct StationPort {
    reservoir_j: f64,
    fade_j: f64,
    stored: Option<f64>,
    /// The observed margin, J (< 0: the station generated energy).
    pub margin: f64,
    /// The share of loop b's configured feed-forward in use, [0, 1].
    pub scale: f64,
}

impl StationPort {
    pub fn new(reservoir_j: f64) -> Self {
        Self { reservoir_j, fade_j: 0.2 * reservoir_j, stored: None, margin: 0.0, scale: 1.0 }
    }

    /// One step of `dt`: the spring's work on the simulated tool, the wrench the arm exerts at
    /// its tool (force, moment), the real tool's twist, the measured torques and the gains.
    /// Returns the feed-forward scale for the next step.
    pub fn update(
        &mut self,
        coupling_work: f64,
        wrench: &Vector6<f64>,
        twist: &Twist,
        tau: &DVector<f64>,
        kq: &DVector<f64>,
        dt: f64,
    ) -> f64 {
        let stored: f64 = tau.iter().zip(kq.iter()).map(|(t, k)| 0.5 * t * t / k).sum();
        let physical = -(wrench.fixed_rows::<3>(0).dot(&twist.v) + wrench.fixed_rows::<3>(3).dot(&twist.w)) * dt;
        let prev = self.stored.replace(stored).unwrap_or(stored);
        self.margin = (self.margin + coupling_work + physical - (stored - prev)).min(self.reservoir_j);
        self.scale = (1.0 + self.margin / self.fade_j).clamp(0.0, 1.0);
        self.scale
    }
}
