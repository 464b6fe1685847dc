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

/// `Ko = (J Kq⁻¹ Jᵀ)⁻¹`: by Cholesky, and through an eigen-decomposition where that fails, so
/// that a singular arm gives large, finite stiffness rather than a failed inverse.
pub fn operational_stiffness(j: &DMatrix<f64>, kq: &DVector<f64>) -> Matrix6<f64> {
    let c = compliance(j, kq);
    if let Some(ch) = crate::spd::Chol6::new(&c) {
        let ko = ch.inverse();
        if ko.iter().all(|x| x.is_finite()) && ko.diagonal().max() < 1e12 {
            return ko;
        }
    }
    let eig = SymmetricEigen::new(c);
    let inv = eig.eigenvalues.map(|m| 1.0 / m.max(1e-12));
    eig.eigenvectors * Matrix6::from_diagonal(&inv) * eig.eigenvectors.transpose()
}

/// The wrench (force; torque) at the tool frame that joint torques `tau` balance quasi-statically
/// (no allocation). For the momentum observer's external torques `tau = Jᵀ w` it gives back `w`
/// exactly: any left inverse of `Jᵀ` does, and this one is the least-`Kq⁻¹`-norm one.
pub fn tool_wrench(j: &DMatrix<f64>, kq: &DVector<f64>, tau: &DVector<f64>) -> Vector6<f64> {
    operational_stiffness(j, kq) * compliant_motion(j, kq, tau)
}

/// `J Kq⁻¹ tau`: the tool motion the torques `tau` would make through the joints' springs (the
/// quasi-static wrench is `Ko` times it; a caller with several torques computes `Ko` once).
pub fn compliant_motion(j: &DMatrix<f64>, kq: &DVector<f64>, tau: &DVector<f64>) -> Vector6<f64> {
    let mut jt = Vector6::zeros();
    for k in 0..j.ncols() {
        let col: Vector6<f64> = j.fixed_view::<6, 1>(0, k).into();
        jt += col * (tau[k] / kq[k]);
    }
    jt
}

/// `J dq`, the tool displacement of joint displacements `dq`.
pub fn tool_displacement(j: &DMatrix<f64>, dq: &DVector<f64>) -> Vector6<f64> {
    let mut jdq = Vector6::zeros();
    for k in 0..j.ncols() {
        jdq += j.fixed_view::<6, 1>(0, k) * dq[k];
    }
    jdq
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
///
/// `𝒦p Ko = s S s⁻¹` with `s = 𝒦p^½` and `S = s Ko s = T⁻¹`, `T = s⁻¹ C s⁻¹` symmetric. Whether
/// the clip acts is decided exactly without an eigen-decomposition: every eigenvalue of `S` is
/// at most `cap = clip/dt` iff `cap·I - S` is positive definite (one Cholesky). Only when the
/// clip acts is `S` decomposed and its eigenvalues clipped. `max_rate` is then exact; without
/// the clip it is the Rayleigh quotient of `S` after two power iterations from `warm` (the last
/// step's top eigenvector, updated here): a lower bound of the largest eigenvalue that the
/// slowly changing arm makes tight (see the tests), for the report only.
pub fn admittance_gain_warm(
    j: &DMatrix<f64>,
    kq: &DVector<f64>,
    (lin, rot): (f64, f64),
    clip: f64,
    dt: f64,
    warm: &mut Vector6<f64>,
) -> AdmittanceGain {
    let s = Vector6::new(lin, lin, lin, rot, rot, rot).map(f64::sqrt);
    let c = compliance(j, kq);
    let t = Matrix6::from_fn(|r, k| c[(r, k)] / (s[r] * s[k]));
    let cap = clip / dt;
    if let Some(ch) = crate::spd::Chol6::new(&t) {
        let sm = ch.inverse();
        let fits = crate::spd::Chol6::new(&(Matrix6::identity() * cap - sm)).is_some();
        if fits && sm.iter().all(|x| x.is_finite()) {
            let mut x = if warm.norm() > 0.5 { *warm } else { Vector6::repeat(6f64.sqrt().recip()) };
            for _ in 0..2 {
                let y = sm * x;
                let n = y.norm();
                if n > 0.0 && n.is_finite() {
                    x = y / n;
                }
            }
            *warm = x;
            let max_rate = x.dot(&(sm * x));
            let k_op = Matrix6::from_fn(|r, k| s[r] * sm[(r, k)] / s[k]);
            let ko = Matrix6::from_fn(|r, k| sm[(r, k)] / (s[r] * s[k]));
            return AdmittanceGain { k_op, ko, max_rate, clipped: false };
        }
    }
    let g = admittance_gain(j, kq, lin, rot, clip, dt);
    *warm = Vector6::zeros();
    g
}

/// [`admittance_gain_warm`] through the eigen-decomposition always (exact `max_rate`).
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

    /// The Cholesky path gives the eigen path's gains, decides the clip the same way on either
    /// side of it, and its warm-started `max_rate` is tight once the arm moves slowly.
    #[test]
    fn warm_gain_matches_the_eigen_gain() {
        let m = pr2::arm(Side::Right);
        let kq = DVector::from_row_slice(&[240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]);
        let mut warm = Vector6::zeros();
        let mut q = DVector::from_row_slice(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3]);
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            q[1] += 1e-3;
            q[3] -= 5e-4;
            let j = m.jacobian(&q);
            let exact = admittance_gain(&j, &kq, 0.05, 0.1, 1e9, 0.001);
            let fast = admittance_gain_warm(&j, &kq, (0.05, 0.1), 1e9, 0.001, &mut warm);
            assert!(!fast.clipped && !exact.clipped);
            assert!((fast.k_op - exact.k_op).norm() < 1e-9 * exact.k_op.norm());
            assert!((fast.ko - exact.ko).norm() < 1e-9 * exact.ko.norm());
            assert!(fast.max_rate <= exact.max_rate * (1.0 + 1e-12), "a lower bound");
            if k >= 3 {
                worst = worst.max(1.0 - fast.max_rate / exact.max_rate);
            }
        }
        assert!(worst < 1e-6, "max_rate within {worst:e} once warm");
        // either side of the clip: the same decision and gains
        let j = m.jacobian(&q);
        let rate = admittance_gain(&j, &kq, 0.05, 0.1, 1e9, 0.01).max_rate;
        for clip in [rate * 0.01 * 0.99, rate * 0.01 * 1.01] {
            let e = admittance_gain(&j, &kq, 0.05, 0.1, clip, 0.01);
            let f = admittance_gain_warm(&j, &kq, (0.05, 0.1), clip, 0.01, &mut warm);
            assert_eq!(e.clipped, f.clipped, "clip {clip}");
            assert!((f.k_op - e.k_op).norm() < 1e-9 * e.k_op.norm());
        }
    }
}
