//! The simulated robot (equations.md §1): a pure integrator `q += qdot dt` with the real arm's
//! kinematics, keeping joint position and velocity limits. Its `q` is the real arm's setpoint.

use nalgebra::DVector;

#[derive(Debug, Clone)]
pub struct SimRobot {
    pub q: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    vmax: DVector<f64>,
}

/// What the limits did in one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LimitReport {
    /// Uniform factor (≤ 1) applied to `qdot` to respect the velocity limits.
    pub velocity_scale: f64,
    /// Number of joints stopped at a position limit.
    pub joints_at_limit: usize,
}

impl SimRobot {
    pub fn new(q0: DVector<f64>, lower: DVector<f64>, upper: DVector<f64>, vmax: DVector<f64>) -> Self {
        Self { q: q0, lower, upper, vmax }
    }

    /// Integrate one step. Velocity is scaled uniformly (direction kept) to the tightest limit;
    /// a joint that would cross a position limit stops on it. Returns the velocity applied.
    pub fn step(&mut self, qdot: &DVector<f64>, dt: f64) -> (DVector<f64>, LimitReport) {
        let mut applied = qdot.clone();
        let report = self.step_into(&mut applied, dt);
        (applied, report)
    }

    /// [`SimRobot::step`] in place: `qdot` becomes the velocity applied (no allocation).
    pub fn step_into(&mut self, qdot: &mut DVector<f64>, dt: f64) -> LimitReport {
        let mut scale: f64 = 1.0;
        for (v, m) in qdot.iter().zip(self.vmax.iter()) {
            if v.abs() > *m {
                scale = scale.min(m / v.abs());
            }
        }
        if !scale.is_finite() {
            scale = 0.0;
        }
        *qdot *= scale;
        let applied = qdot;
        let mut at_limit = 0;
        for i in 0..self.q.len() {
            let next = self.q[i] + applied[i] * dt;
            let clamped = next.clamp(self.lower[i], self.upper[i]);
            if clamped != next || !next.is_finite() {
                at_limit += 1;
                let c = if next.is_finite() { clamped } else { self.q[i] };
                applied[i] = (c - self.q[i]) / dt;
                self.q[i] = c;
            } else {
                self.q[i] = next;
            }
        }
        LimitReport { velocity_scale: scale, joints_at_limit: at_limit }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> SimRobot {
        SimRobot::new(
            DVector::from_row_slice(&[0.0, 0.9]),
            DVector::from_row_slice(&[-1.0, -1.0]),
            DVector::from_row_slice(&[1.0, 1.0]),
            DVector::from_row_slice(&[2.0, 1.0]),
        )
    }

    #[test]
    fn integrates() {
        let mut r = robot();
        r.step(&DVector::from_row_slice(&[0.5, -0.5]), 0.1);
        assert!((r.q - DVector::from_row_slice(&[0.05, 0.85])).norm() < 1e-15);
    }

    #[test]
    fn velocity_scaled_uniformly() {
        let mut r = robot();
        let (v, rep) = r.step(&DVector::from_row_slice(&[4.0, -1.0]), 0.01);
        assert!((rep.velocity_scale - 0.5).abs() < 1e-15);
        assert!((v - DVector::from_row_slice(&[2.0, -0.5])).norm() < 1e-12);
    }

    #[test]
    fn stops_at_position_limit() {
        let mut r = robot();
        let (v, rep) = r.step(&DVector::from_row_slice(&[0.0, 1.0]), 0.2);
        assert_eq!(rep.joints_at_limit, 1);
        assert_eq!(r.q[1], 1.0);
        assert!((v[1] - 0.5).abs() < 1e-12);
    }
}
