//! The station's momentum observer settings (`loops.observer`).

use itasc::Invalid;
use serde::{Deserialize, Serialize};

/// The station's momentum observer of the external joint torques (`itasc::observer`): every
/// station runs one, for the trace and the summary's ground-truth comparison; loops b and f act
/// on it where their `wrench` says `observer`. The model it uses may be made *not* the plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverSettings {
    /// `K_O`, the observer's bandwidth, 1/s (`K_O / rate_hz` at most 1: at 1 the sampled
    /// observer gives each period's mean external torque, deadbeat).
    pub k_o: f64,
    /// Factors on the model's link masses, link inertias and joint damping (1: the plant's).
    pub mass_scale: f64,
    pub inertia_scale: f64,
    pub damping_scale: f64,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self { k_o: 100.0, mass_scale: 1.0, inertia_scale: 1.0, damping_scale: 1.0 }
    }
}

impl ObserverSettings {
    pub fn scales(&self) -> itasc::observer::ModelScales {
        itasc::observer::ModelScales { mass: self.mass_scale, inertia: self.inertia_scale, damping: self.damping_scale }
    }

    /// Keys named as `loops.observer.<key>`; `rate_hz` the stations' rate.
    pub fn validate(&self, rate_hz: f64) -> Result<(), Invalid> {
        for (n, v) in [
            ("loops.observer.k_o", self.k_o),
            ("loops.observer.mass_scale", self.mass_scale),
            ("loops.observer.inertia_scale", self.inertia_scale),
        ] {
            itasc::invalid::positive(n, v)?;
        }
        itasc::invalid::non_negative("loops.observer.damping_scale", self.damping_scale)?;
        if self.k_o / rate_hz > 1.0 {
            return Err(Invalid::new(
                "loops.observer.k_o",
                format!("{} 1/s is more than the rate ({rate_hz} Hz): the sampled observer would overshoot", self.k_o),
            ));
        }
        Ok(())
    }
}
