//! The delay layer's settings (`teleop.delay.*`) and the choice of local model (`crate::delay`).

use itasc::Invalid;
use serde::{Deserialize, Serialize};

/// What replaces the slave's delayed pose in the master's loop a.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// The slave's pose at any delay (plain position-position).
    Direct,
    /// The master's own tool plus the slave's tracking error.
    Predicted,
    /// The master's own tool projected on the slave's environment model.
    #[default]
    Mediated,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DelaySettings {
    pub strategy: Strategy,
    /// The local model blends in above this measured one-way delay, and out below `release_ms`.
    pub engage_ms: f64,
    pub release_ms: f64,
    /// How long the blend takes either way, s.
    pub blend_s: f64,
    /// The delay estimate's time constant, s.
    pub estimate_tau_s: f64,
    /// The slave's contact: on above this observed force, off below `contact_off_n`.
    pub contact_on_n: f64,
    pub contact_off_n: f64,
    /// The contact plane's low-pass time constant (normal and offset), s, and its stiffness's.
    pub model_tau_s: f64,
    pub stiffness_tau_s: f64,
    /// Work a moving plane may do on the operator per contact, J, and the power at which that
    /// budget comes back (the drift compensation's), W.
    pub model_budget_j: f64,
    pub drift_power_w: f64,
    /// The master's local model of the slave's free-motion drag: its prior, N·s/m, the
    /// identification's time constant, s, and its bound, N·s/m.
    pub damping_prior_n_s_per_m: f64,
    pub damping_tau_s: f64,
    pub damping_max_n_s_per_m: f64,
    /// While the local model is on, loop b reads the observer's blend (`crate::loop_b`), and loop
    /// a follows the peer's poses played out at a steady lag (`crate::delay::playout`).
    pub loop_b_observer: bool,
    pub playout: bool,
    /// A remembered plane is forgotten when the slave's simulated tool is this far behind it
    /// with no force, m.
    pub forget_m: f64,
    /// The range guard: `direct` and `predicted` blend to the `mediated` model past their range
    /// of measured delay (ms). Off only for the stability study of the plain scheme, which is
    /// unstable past it.
    pub guard: bool,
    pub direct_range_ms: f64,
    pub predicted_range_ms: f64,
}

impl Default for DelaySettings {
    fn default() -> Self {
        Self {
            strategy: Strategy::Mediated,
            engage_ms: 15.0,
            release_ms: 10.0,
            blend_s: 1.0,
            estimate_tau_s: 0.5,
            contact_on_n: 0.6,
            contact_off_n: 0.3,
            model_tau_s: 0.05,
            stiffness_tau_s: 0.5,
            model_budget_j: 0.02,
            drift_power_w: 0.002,
            forget_m: 0.005,
            loop_b_observer: true,
            playout: true,
            damping_prior_n_s_per_m: 20.0,
            damping_tau_s: 2.0,
            damping_max_n_s_per_m: 100.0,
            guard: true,
            // plain position-position: stable to 20 ms with 20 ms of jitter (40 ms without), ✗
            // from 50 ms; `predicted`: stable at 50 ms, ✗ at 200 ms
            direct_range_ms: 20.0,
            predicted_range_ms: 50.0,
        }
    }
}

/// `hi` must be above `lo` (both `teleop.delay.<key>`; a NaN is not above anything).
fn above(hi: (&str, f64), lo: (&str, f64)) -> Result<(), Invalid> {
    if hi.1.partial_cmp(&lo.1) == Some(std::cmp::Ordering::Greater) {
        return Ok(());
    }
    Err(Invalid::new(
        format!("teleop.delay.{}", hi.0),
        format!("must be above teleop.delay.{} ({}), got {}", lo.0, lo.1, hi.1),
    ))
}

impl DelaySettings {
    /// Keys are named as `teleop.delay.<key>`.
    pub fn validate(&self) -> Result<(), Invalid> {
        use itasc::invalid::{non_negative, positive};
        non_negative("teleop.delay.release_ms", self.release_ms)?;
        above(("engage_ms", self.engage_ms), ("release_ms", self.release_ms))?;
        positive("teleop.delay.blend_s", self.blend_s)?;
        positive("teleop.delay.estimate_tau_s", self.estimate_tau_s)?;
        positive("teleop.delay.contact_off_n", self.contact_off_n)?;
        above(("contact_on_n", self.contact_on_n), ("contact_off_n", self.contact_off_n))?;
        positive("teleop.delay.model_tau_s", self.model_tau_s)?;
        positive("teleop.delay.stiffness_tau_s", self.stiffness_tau_s)?;
        non_negative("teleop.delay.model_budget_j", self.model_budget_j)?;
        non_negative("teleop.delay.drift_power_w", self.drift_power_w)?;
        positive("teleop.delay.forget_m", self.forget_m)?;
        non_negative("teleop.delay.damping_prior_n_s_per_m", self.damping_prior_n_s_per_m)?;
        positive("teleop.delay.damping_tau_s", self.damping_tau_s)?;
        non_negative("teleop.delay.damping_max_n_s_per_m", self.damping_max_n_s_per_m)?;
        above(("direct_range_ms", self.direct_range_ms), ("release_ms", self.release_ms))?;
        above(("predicted_range_ms", self.predicted_range_ms), ("release_ms", self.release_ms))
    }

    /// Whether the local model can ever be switched in: not in `direct` without its guard, where
    /// the layer is the identity (no environment model, no switch of loop b, no playout).
    pub fn may_switch_in(&self) -> bool {
        self.strategy != Strategy::Direct || self.guard
    }

    /// The delay past which the range guard hands `mode` to the `mediated` model, if it does
    /// (`tdpa_channel`: not, see the module's text).
    pub fn range_ms(&self, passivity: crate::passivity::Scheme) -> Option<f64> {
        if !self.guard || passivity == crate::passivity::Scheme::TdpaChannel {
            return None;
        }
        match self.strategy {
            Strategy::Direct => Some(self.direct_range_ms),
            Strategy::Predicted => Some(self.predicted_range_ms),
            Strategy::Mediated => None,
        }
    }
}
