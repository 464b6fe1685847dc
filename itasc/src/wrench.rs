//! Operational stiffness and the joint controller's wrench at the tool (eqs. 14, 17, 18).
//!
//! `Ko = (J Kq⁻¹ Jᵀ)⁻¹` (eq. 18, the form that holds for a redundant 6 x 7 `J`). The quasi-static
//! wrench behind joint torques `tau` is `w = Ko J Kq⁻¹ tau`: the least-`Kq⁻¹`-norm wrench with
//! `Jᵀ w = tau` on the range of `Jᵀ`. With `tau = Kq (q - qr)` it is `Ko J (q - qr)`.

use nalgebra::{DMatrix, DVector, Matrix6, SymmetricEigen, Vector6};

/// `J Kq⁻¹ Jᵀ`, the operational compliance.
pub fn compliance(j: &DMatrix<f64>, kq: &DVector<f64>) -> Matrix6<f64> {
    let mut c = Matrix6::zeros();
    for k in 0..j.ncols() {
        let col: Vector6<f64> = j.fixed_view::<6, 1>(0, k).into();
        c += col * col.transpose() / kq[k];
    }
    c
}

/// `Ko = (J Kq⁻¹ Jᵀ)⁻¹`, through an eigen-decomposition so that a singular arm gives large,
/// finite stiffness rather than a failed inverse.
pub fn operational_stiffness(j: &DMatrix<f64>, kq: &DVector<f64>) -> Matrix6<f64> {
    let eig = SymmetricEigen::new(compliance(j, kq));
    let inv = eig.eigenvalues.map(|m| 1.0 / m.max(1e-12));
    eig.eigenvectors * Matrix6::from_diagonal(&inv) * eig.eigenvectors.transpose()
}

/// The wrench (force; torque) at the tool frame that joint torques `tau` balance quasi-statically.
pub fn tool_wrench(j: &DMatrix<f64>, kq: &DVector<f64>, tau: &DVector<f64>) -> Vector6<f64> {
    let mut jt = Vector6::zeros();
    for k in 0..j.ncols() {
        let col: Vector6<f64> = j.fixed_view::<6, 1>(0, k).into();
        jt += col * (tau[k] / kq[k]);
    }
    operational_stiffness(j, kq) * jt
}

/// Loop b's gain in operational space, `𝒦p Ko`, with the eigenvalues of `𝒦p Ko · dt` clipped.
#[derive(Debug, Clone)]
pub struct AdmittanceGain {
    /// Clipped `𝒦p Ko` (1/s), in the coordinates of the Jacobian it was built from.
    pub k_op: Matrix6<f64>,
    /// Unclipped `Ko`, same coordinates.
    pub ko: Matrix6<f64>,
    /// Largest eigenvalue of the unclipped `𝒦p Ko`, 1/s.
    pub max_rate: f64,
    /// Whether the clip changed anything this cycle.
    pub clipped: bool,
}

/// `𝒦p = diag(lin·I3, rot·I3)`. `clip` bounds `λ·dt` for every eigenvalue `λ` of `𝒦p Ko`.
pub fn admittance_gain(j: &DMatrix<f64>, kq: &DVector<f64>, lin: f64, rot: f64, clip: f64, dt: f64) -> AdmittanceGain {
    // 𝒦p Ko = s S s⁻¹ with s = 𝒦p^½ and S = s Ko s = (s⁻¹ C s⁻¹)⁻¹ symmetric.
    let s = Vector6::new(lin, lin, lin, rot, rot, rot).map(f64::sqrt);
    let c = compliance(j, kq);
    let t = Matrix6::from_fn(|r, k| c[(r, k)] / (s[r] * s[k]));
    let eig = SymmetricEigen::new(t);
    let v = eig.eigenvectors;
    let lambda = eig.eigenvalues.map(|mu| 1.0 / mu.max(1e-12));
    let max_rate = lambda.max();
    let cap = clip / dt;
    let clipped = max_rate > cap;
    let lambda_c = lambda.map(|l| l.min(cap));
    let s_c = v * Matrix6::from_diagonal(&lambda_c) * v.transpose();
    let k_op = Matrix6::from_fn(|r, k| s[r] * s_c[(r, k)] / s[k]);
    let s_full = v * Matrix6::from_diagonal(&lambda) * v.transpose();
    let ko = Matrix6::from_fn(|r, k| s_full[(r, k)] / (s[r] * s[k]));
    AdmittanceGain { k_op, ko, max_rate, clipped }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pr2::{self, Side};

    fn setup() -> (DMatrix<f64>, DVector<f64>) {
        let m = pr2::arm(Side::Right);
        let q = DVector::from_row_slice(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3]);
        (m.jacobian(&q), DVector::from_row_slice(&[240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]))
    }

    #[test]
    fn stiffness_inverts_compliance_and_wrench_balances_torque() {
        let (j, kq) = setup();
        let ko = operational_stiffness(&j, &kq);
        assert!((ko * compliance(&j, &kq) - Matrix6::identity()).norm() < 1e-8);
        // a wrench w maps to tau = Jᵀ w, and tool_wrench recovers w exactly
        let w = Vector6::new(1.0, -2.0, 0.5, 0.1, 0.2, -0.3);
        let tau = j.transpose() * DVector::from_column_slice(w.as_slice());
        assert!((tool_wrench(&j, &kq, &tau) - w).norm() < 1e-9);
    }

    #[test]
    fn admittance_gain_is_kp_times_ko_and_clips() {
        let (j, kq) = setup();
        let ko = operational_stiffness(&j, &kq);
        let kp = Matrix6::from_diagonal(&Vector6::new(0.05, 0.05, 0.05, 0.1, 0.1, 0.1));
        let g = admittance_gain(&j, &kq, 0.05, 0.1, 1e9, 0.01);
        assert!(!g.clipped);
        assert!((g.k_op - kp * ko).norm() < 1e-6 * (kp * ko).norm());
        assert!((g.ko - ko).norm() < 1e-6 * ko.norm());
        let clipped = admittance_gain(&j, &kq, 0.05, 0.1, 0.5, 0.01);
        assert!(clipped.clipped && clipped.max_rate > 50.0);
        let eig = (clipped.k_op).complex_eigenvalues();
        assert!(eig.iter().all(|l| l.re <= 50.0 + 1e-6 && l.re > 0.0), "{eig:?}");
    }
}
