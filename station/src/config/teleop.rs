//! The teleoperation pair's own settings (`teleop.*`): what both stations of a pair agree on,
//! as against one station's loops and arm (the rest of `config`).

use super::pose_from;
use itasc::pose::Pose;
use itasc::Invalid;
use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// The registration between the two teleoperation frames (`teleop.registration`): the master's
/// frame in the slave's, `R = Rrpy(rpy) · rotation` and `xyz`. Give the rotation as roll-pitch-yaw
/// or as a matrix (rows); a matrix that is not a rotation is refused, not orthonormalised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Registration {
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub rotation: [[f64; 3]; 3],
}

impl Default for Registration {
    fn default() -> Self {
        Self { xyz: [0.0; 3], rpy: [0.0; 3], rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] }
    }
}

impl Registration {
    /// Keys are named as `teleop.registration.<key>`.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (k, v) in [("xyz", &self.xyz), ("rpy", &self.rpy)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(Invalid::new(format!("teleop.registration.{k}"), format!("must be finite, got {v:?}")));
            }
        }
        let key = "teleop.registration.rotation";
        let m = nalgebra::Matrix3::from_fn(|r, c| self.rotation[r][c]);
        if m.iter().any(|x| !x.is_finite()) {
            return Err(Invalid::new(key, format!("must be finite, got {:?}", self.rotation)));
        }
        let err = (m.transpose() * m - nalgebra::Matrix3::identity()).abs().max();
        if err > 1e-6 {
            return Err(Invalid::new(
                key,
                format!("is not orthonormal (|RᵀR - I| = {err:.2e} > 1e-6), got {:?}", self.rotation),
            ));
        }
        if m.determinant() < 0.0 {
            return Err(Invalid::new(key, format!("is a reflection (det = -1), not a rotation: {:?}", self.rotation)));
        }
        Ok(())
    }

    pub fn pose(&self) -> Pose {
        let m = nalgebra::Matrix3::from_fn(|r, c| self.rotation[r][c]);
        let r = pose_from(&[0.0; 3], &self.rpy).r * Rotation3::from_matrix_unchecked(m);
        Pose::new(Vector3::from(self.xyz), r)
    }
}

/// The teleoperation pair's own settings (`teleop.*`): the passivity layer, motion scaling and
/// the registration between the two stations' frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeleopSettings {
    /// `off`, `tdpa` or `tdpa_channel` (`crate::passivity`).
    pub passivity: crate::passivity::Scheme,
    /// Drift compensation time constant of the channel controller, s.
    pub drift_tau_s: f64,
    /// Largest margin the passivity controllers may spend, J.
    pub reservoir_j: f64,
    /// Motion scaling s > 0 (above 1 as far as the arms' reaches allow: `setup`'s
    /// `TeleopConfig::check_scale`): the slave's translation is s times the master's (in the
    /// teleoperation frame, about its origin), and the master's target from the slave 1/s times
    /// the slave's. Rotations are not scaled.
    pub scale: f64,
    /// The master's teleoperation frame in the slave's (`crate::mapping`).
    pub registration: Registration,
    /// What the master's loop a follows under delay (`crate::delay`).
    pub delay: crate::delay::DelaySettings,
}

impl Default for TeleopSettings {
    fn default() -> Self {
        Self {
            passivity: crate::passivity::Scheme::Off,
            drift_tau_s: 1.0,
            reservoir_j: 0.005,
            scale: 1.0,
            registration: Registration::default(),
            delay: Default::default(),
        }
    }
}

impl TeleopSettings {
    /// Keys are named as `teleop.<key>`.
    pub fn validate(&self) -> Result<(), Invalid> {
        itasc::invalid::positive("teleop.drift_tau_s", self.drift_tau_s)?;
        itasc::invalid::positive("teleop.reservoir_j", self.reservoir_j)?;
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(Invalid::new("teleop.scale", format!("must be a number > 0, got {}", self.scale)));
        }
        self.registration.validate()?;
        self.delay.validate()?;
        self.allows(self.passivity)
    }

    /// Whether this pair may run the passivity layer `passivity` (at start, and when a console
    /// or any client switches it live). The channel's layer shapes loop a's target from the
    /// peer's pose; under delay the local model replaces that target, and the two together were
    /// unstable in the option grid (docs/delay-and-passivity.md): refused, with the reason.
    /// With `direct` it sat on the verdict's bounds (a growing oscillation at 0 ms that one
    /// engagement tick decides, 0.089 J handed back at 200 ms): refused too, except for the
    /// stability study (`teleop.delay.guard=false`, the plain scheme).
    pub fn allows(&self, passivity: crate::passivity::Scheme) -> Result<(), Invalid> {
        use crate::delay::Strategy;
        if passivity != crate::passivity::Scheme::TdpaChannel {
            return Ok(());
        }
        if self.delay.strategy == Strategy::Direct {
            if !self.delay.guard {
                return Ok(());
            }
            return Err(Invalid::new(
                "teleop.passivity",
                "tdpa_channel with teleop.delay.strategy=direct is not safe at every delay: at 0 ms its oscillation grew (3.3-3.8 mm against the verdict's 3 mm, decided by when the pair engaged), at 200 ms +- 40 ms with 5 % loss it handed back 0.089 J (bound 0.05 J); use tdpa (or teleop.delay.guard=false, the plain scheme, for the stability study only)",
            ));
        }
        let measured = match self.delay.strategy {
            Strategy::Mediated => "0.59-0.64 J handed back at 50, 200 and 500 ms",
            _ => "0.22 J handed back at 500 ms",
        };
        Err(Invalid::new(
            "teleop.passivity",
            format!(
                "tdpa_channel cannot run with teleop.delay.strategy={}: it shapes loop a's target from the slave's pose, which the delay's local model replaces, and the two were unstable together ({measured}, 20 % jitter, 5 % loss); use tdpa, or tdpa_channel with teleop.delay.strategy=direct",
                match self.delay.strategy {
                    Strategy::Mediated => "mediated",
                    _ => "predicted",
                }
            ),
        ))
    }
}
