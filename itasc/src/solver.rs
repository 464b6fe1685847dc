//! The instantaneous problem (eq. 12): `qdot = argmin || W (A qdot - rhs) ||²`, weights squared
//! in the cost as in eq. 19, solved through the SVD of `W A` with damping that switches on only
//! near a singularity (`sigma_min < sigma_threshold`), so that away from singularities the answer
//! is the Moore-Penrose solution the paper uses.

use nalgebra::{DMatrix, DVector};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Below this smallest singular value of `W A`, damping fades in.
    pub sigma_threshold: f64,
    /// Damping at a full singularity.
    pub max_damping: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self { sigma_threshold: 0.01, max_damping: 0.05 }
    }
}

#[derive(Debug, Clone)]
pub struct Solution {
    pub qdot: DVector<f64>,
    pub sigma_min: f64,
    pub damping: f64,
}

/// Solve for `n` joint velocities. `a` is m x n, `rhs` and `w` have m entries. `task_rank` is
/// the most independent directions the rows can span: every row of a station's loops is a
/// combination of one tool twist, so 6 (12 or 17 rows on 7 joints have rank 6, and their 7th
/// singular value is zero by construction, not a singularity). `sigma_min` is the smallest of
/// the first `min(m, n, task_rank)` singular values.
pub fn solve(a: &DMatrix<f64>, rhs: &DVector<f64>, w: &DVector<f64>, cfg: &SolverConfig, task_rank: usize) -> Solution {
    let n = a.ncols();
    if a.nrows() == 0 {
        return Solution { qdot: DVector::zeros(n), sigma_min: f64::INFINITY, damping: 0.0 };
    }
    let mut wa = a.clone();
    for (mut row, wi) in wa.row_iter_mut().zip(w.iter()) {
        row *= *wi;
    }
    let wb = rhs.component_mul(w);
    // nalgebra's SVD never returns on a non-finite matrix: a NaN in is a NaN answer out (the
    // station counts it, the simulated robot holds), never a hung controller
    let nan = || Solution { qdot: DVector::from_element(n, f64::NAN), sigma_min: f64::NAN, damping: f64::NAN };
    if !(wa.iter().all(|x| x.is_finite()) && wb.iter().all(|x| x.is_finite())) {
        return nan();
    }
    let Some(svd) = wa.try_svd(true, true, f64::EPSILON * 5.0, 100_000) else {
        return nan();
    };
    let (u, vt) = (svd.u.as_ref().expect("u"), svd.v_t.as_ref().expect("v_t"));
    let mut sorted: Vec<f64> = svd.singular_values.iter().copied().collect();
    sorted.sort_by(|x, y| y.total_cmp(x));
    let r = a.nrows().min(n).min(task_rank).max(1);
    let sigma_min = sorted[r - 1];
    let ratio = (sigma_min / cfg.sigma_threshold).min(1.0);
    let damping2 = if sigma_min < cfg.sigma_threshold { (1.0 - ratio * ratio) * cfg.max_damping.powi(2) } else { 0.0 };
    let utb = u.transpose() * wb;
    let mut qdot = DVector::zeros(n);
    for (i, s) in svd.singular_values.iter().enumerate() {
        let f = s / (s * s + damping2);
        if f.is_finite() && *s > 1e-14 {
            qdot += vt.row(i).transpose() * (f * utb[i]);
        }
    }
    Solution { qdot, sigma_min, damping: damping2.sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-finite entry is a NaN answer, at once (nalgebra's SVD would loop for ever on it).
    #[test]
    fn a_nan_in_is_a_nan_out_not_a_hang() {
        let mut a = DMatrix::from_element(12, 7, 0.5);
        a[(3, 2)] = f64::NAN;
        let s =
            solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 6);
        assert!(s.qdot.iter().all(|v| v.is_nan()) && s.sigma_min.is_nan());
        let a = DMatrix::from_element(12, 7, 0.5);
        let mut rhs = DVector::from_element(12, 1.0);
        rhs[0] = f64::INFINITY;
        assert!(solve(&a, &rhs, &DVector::from_element(12, 1.0), &SolverConfig::default(), 6).qdot[0].is_nan());
    }

    /// Two rows on one unknown: the weighted mean, with weights squared.
    #[test]
    fn weighted_mean_with_squared_weights() {
        let a = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        let rhs = DVector::from_row_slice(&[1.0, 4.0]);
        let w = DVector::from_row_slice(&[1.0, 2.0]);
        let s = solve(&a, &rhs, &w, &SolverConfig::default(), 6);
        // argmin (x-1)² + 4 (x-4)²  =>  x = (1 + 16) / 5
        assert!((s.qdot[0] - 17.0 / 5.0).abs() < 1e-12, "{}", s.qdot[0]);
    }

    /// Underdetermined: the minimum-norm solution.
    #[test]
    fn minimum_norm_when_redundant() {
        let a = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let s =
            solve(&a, &DVector::from_row_slice(&[2.0]), &DVector::from_row_slice(&[1.0]), &SolverConfig::default(), 6);
        assert!((s.qdot - DVector::from_row_slice(&[1.0, 1.0])).norm() < 1e-12);
    }

    /// Against the normal equations on a random well-conditioned problem.
    #[test]
    fn matches_normal_equations() {
        let a = DMatrix::from_fn(12, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
        let rhs = DVector::from_fn(12, |r, _| (r as f64 * 0.3819660113).fract());
        let w = DVector::from_fn(12, |r, _| if r < 6 { 1.0 } else { 3.0 });
        let s = solve(&a, &rhs, &w, &SolverConfig { sigma_threshold: 1e-6, max_damping: 0.0 }, 6);
        let w2 = DMatrix::from_diagonal(&w.component_mul(&w));
        let want = (a.transpose() * &w2 * &a).try_inverse().unwrap() * a.transpose() * w2 * rhs;
        assert!((&s.qdot - &want).norm() < 1e-9 * want.norm(), "{} vs {}, sigma_min {}", s.qdot, want, s.sigma_min);
        assert_eq!(s.damping, 0.0);
    }

    /// At an exact singularity the damped answer stays bounded.
    #[test]
    fn singular_stays_bounded() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0 + 1e-12]);
        let s = solve(
            &a,
            &DVector::from_row_slice(&[1.0, -1.0]),
            &DVector::from_element(2, 1.0),
            &SolverConfig::default(),
            6,
        );
        assert!(s.qdot.norm() < 100.0 && s.damping > 0.0, "{:?}", s.qdot);
    }

    /// Two loops on one tool (rows [J; J], rank 6 on 7 joints): the structural 7th singular
    /// value (zero) is not a singularity, so no damping comes in.
    #[test]
    fn stacked_loops_are_not_singular() {
        let j = DMatrix::from_fn(6, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
        let a = DMatrix::from_fn(12, 7, |r, c| j[(r % 6, c)]);
        let s =
            solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 6);
        assert!(s.sigma_min > 0.01, "sigma_min {}", s.sigma_min);
        assert_eq!(s.damping, 0.0);
        let all =
            solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 7);
        assert!(all.sigma_min < 1e-9 && all.damping > 0.0, "with rank 7 the zero is counted");
    }
}
