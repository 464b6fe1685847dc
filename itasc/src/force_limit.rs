//! Loop f, the force limit (the paper's §I (v): "keep a force below a given threshold"): one
//! constraint row in the same stacked solve as loops a-c, driven by the sensorless wrench
//! estimate the joint controller's torques give (loop b's `Ko J(qr) (q - qr)`, equations.md §4),
//! or the momentum observer's (`crate::observer`), as [`ForceLimit::estimate`] says.
//!
//! The row acts along `n`, the direction of the estimated force `F` on the tool (out of whatever
//! the tool pushes into), on the simulated tool's linear velocity:
//!
//! `nᵀ J_v qdot = 𝒦f (|F| - F_max)`, with weight `w_f · ramp(|F|)`,
//!
//! an admittance toward the force `F_max` (positive: the simulated tool backs off along `n`).
//! Its weight is zero below `(1 - band) F_max` and reaches `w_f` at `F_max`: below the band the
//! limit is not there; at the threshold it outweighs loop a (w_f = 35 against w_a = 1). In the
//! same proportion loop a's target is bounded along `-n` at the simulated tool
//! ([`ForceLimit::bound_target`]), so the operator can push as hard as they like and the
//! simulated tool, hence the real arm's setpoint, stops where the force is `F_max`. The other
//! directions are untouched: the tool still slides along the surface. The master, whose loop a
//! still sees the slave where it stopped, feels the operator's extra push as loop a's spring.

use crate::loops::WrenchEstimate;
use crate::pose::{Pose, Twist};
use nalgebra::{DMatrix, RowDVector, Vector3, Vector6};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLimit {
    /// `F_max`, N.
    pub threshold: f64,
    /// `𝒦f`, m/(s·N).
    pub admittance: f64,
    /// `w_f`.
    pub weight: f64,
    /// The row fades in over `[(1 - band) F_max, F_max]`.
    pub band: f64,
    /// The wrench it reads: the quasi-static `Torque` estimate or the momentum `Observer`'s.
    pub estimate: WrenchEstimate,
}

/// What loop f did this step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceLimitReport {
    /// `|F|`, N, the estimated force the row acts on.
    pub force: f64,
    /// The row's weight this step (0 while the force is below the band).
    pub weight: f64,
}

/// One constraint row: `a qdot = rhs` with weight `w`.
pub struct Row {
    pub a: RowDVector<f64>,
    pub rhs: f64,
    pub w: f64,
}

/// Loop f's reading of the estimate this step.
#[derive(Debug, Clone, Copy)]
pub struct Estimate {
    /// `F / |F|` (zero when there is no force).
    pub n: Vector3<f64>,
    /// How far up the band `|F|` is, in [0, 1].
    pub ramp: f64,
    pub report: ForceLimitReport,
}

impl ForceLimit {
    /// Read the estimated tool wrench `wrench` (world frame, force first).
    pub fn assess(&self, wrench: &Vector6<f64>) -> Estimate {
        let f: Vector3<f64> = wrench.fixed_rows::<3>(0).into();
        let force = f.norm();
        let start = (1.0 - self.band) * self.threshold;
        let ramp = if !force.is_finite() {
            0.0
        } else if self.band > 0.0 {
            ((force - start) / (self.threshold - start)).clamp(0.0, 1.0)
        } else {
            f64::from(force >= self.threshold)
        };
        let n = if ramp > 0.0 { f / force } else { Vector3::zeros() };
        Estimate { n, ramp, report: ForceLimitReport { force, weight: self.weight * ramp } }
    }

    /// Loop a's target, bounded: while the limit is active it may not lie deeper along `-n`
    /// than the simulated tool `o2` (position) nor move deeper (twist), in proportion to the
    /// band's ramp. Without the bound loop a's pull into the object grows with the operator's
    /// push and, outweighed along `n` by the row, leaks into the other directions of the
    /// weighted solve: the slave's tool slid along the object's face at 2 cm/s and its joint
    /// damping took 0.5 N of contact the torque estimate does not see (3.5 N at a 3 N limit).
    pub fn bound_target(&self, est: &Estimate, o2: &Vector3<f64>, mut p: Pose, mut t: Twist) -> (Pose, Twist) {
        if est.ramp > 0.0 {
            let n = est.n;
            let deeper = -(p.p - o2).dot(&n);
            if deeper > 0.0 {
                p.p += n * (deeper * est.ramp);
            }
            let inward = -t.v.dot(&n);
            if inward > 0.0 {
                t.v += n * (inward * est.ramp);
            }
        }
        (p, t)
    }

    /// The row for the estimate `est` and the simulated tool's Jacobian `jac` (rows `[v; w]`,
    /// world frame); `None` while inactive.
    pub fn row(&self, est: &Estimate, jac: &DMatrix<f64>) -> Option<Row> {
        let (rhs, w) = self.row_target(est)?;
        Some(Row { a: est.n.transpose() * jac.rows(0, 3), rhs, w })
    }

    /// The row's right-hand side and weight (its coefficients are `nᵀ J_v`), `None` while inactive.
    pub fn row_target(&self, est: &Estimate) -> Option<(f64, f64)> {
        (est.ramp > 0.0).then_some((self.admittance * (est.report.force - self.threshold), est.report.weight))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit() -> ForceLimit {
        ForceLimit { threshold: 3.0, admittance: 0.05, weight: 35.0, band: 0.2, estimate: WrenchEstimate::Torque }
    }

    fn w(fx: f64) -> Vector6<f64> {
        Vector6::new(fx, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    #[test]
    fn inactive_below_the_band_full_weight_at_the_threshold() {
        let jac = DMatrix::<f64>::identity(6, 7);
        let l = limit();
        assert!(l.row(&l.assess(&w(2.3)), &jac).is_none(), "below (1 - band) F_max");
        let e = l.assess(&w(2.7));
        assert!((e.report.weight - 17.5).abs() < 1e-9 && l.row(&e, &jac).is_some(), "half way up the band");
        // over the threshold, pushing along -x: the row backs the tool off along -x
        let e = l.assess(&w(-4.0));
        let row = l.row(&e, &jac).unwrap();
        assert_eq!(e.report.weight, 35.0);
        assert!((row.rhs - 0.05).abs() < 1e-12);
        assert_eq!(row.a[0], -1.0, "n = F/|F| = -x");
        assert!(row.a.iter().skip(1).all(|v| *v == 0.0));
    }

    #[test]
    fn no_band_is_a_step_and_nan_is_inactive() {
        let mut l = limit();
        l.band = 0.0;
        let jac = DMatrix::<f64>::identity(6, 7);
        assert!(l.row(&l.assess(&w(2.99)), &jac).is_none());
        assert!(l.row(&l.assess(&w(3.0)), &jac).is_some());
        assert!(l.row(&l.assess(&Vector6::repeat(f64::NAN)), &jac).is_none());
    }

    #[test]
    fn the_target_may_not_lie_deeper_than_the_tool() {
        let l = limit();
        // the object pushes back along +x: deeper is -x
        let e = l.assess(&w(3.5));
        let target = Pose::new(Vector3::new(-0.02, 0.01, 0.0), nalgebra::Rotation3::identity());
        let tw = Twist { v: Vector3::new(-0.1, 0.2, 0.0), w: Vector3::zeros() };
        let (p, t) = l.bound_target(&e, &Vector3::zeros(), target, tw);
        assert!((p.p - Vector3::new(0.0, 0.01, 0.0)).norm() < 1e-12, "{:?}", p.p);
        assert!((t.v - Vector3::new(0.0, 0.2, 0.0)).norm() < 1e-12, "sliding kept, pushing in removed");
        // a target outside the object, or a limit not active, is left alone
        let out = Pose::new(Vector3::new(0.02, 0.0, 0.0), nalgebra::Rotation3::identity());
        assert_eq!(l.bound_target(&e, &Vector3::zeros(), out, tw).0.p, out.p);
        let idle = l.assess(&w(1.0));
        assert_eq!(l.bound_target(&idle, &Vector3::zeros(), target, tw).0.p, target.p);
    }
}
