//! The instantaneous problem (eq. 12): `qdot = argmin || W (A qdot - rhs) ||²`, weights squared
//! in the cost as in eq. 19, solved through the SVD of `W A` with damping that switches on only
//! near a singularity (`sigma_min < sigma_threshold`), so that away from singularities the answer
//! is the Moore-Penrose solution the paper uses.

use crate::spd::Chol6;
use nalgebra::{DMatrix, DVector, Matrix6, SMatrix, SVector, SymmetricEigen, Vector3, Vector6};

/// The joint count the fixed-size path is built for (the PR2 arm's 7).
pub const FAST_DOF: usize = 7;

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

/// The stacked rows of one step in task space. Every row of a station's loops is a combination
/// of the one tool Jacobian, `a = cᵀ J` (`Jchi = diag(R1ᵀ, E⁻¹R1ᵀ) J`, loop f's row `[nᵀ 0] J`),
/// so the stack is `A = C J` and only the 6 × 6 `G = CᵀW²C` and `g = CᵀW² rhs` are kept.
///
/// When `G` and `J Jᵀ` are positive definite, `W A = (W C) J` is a full-column-rank factor
/// times a full-row-rank one, so `(W A)⁺ = J⁺ (W C)⁺` and the Moore-Penrose answer is
/// `qdot = Jᵀ (J Jᵀ)⁻¹ G⁻¹ g`: two 6 × 6 Cholesky solves, no decomposition of `A`. Whether
/// damping is due is decided on a certified bound: the nonzero `σ²` of `W A` are the eigenvalues
/// of `P = Lᵀ (J Jᵀ) L` (`G = L Lᵀ`), and `λ_min(P) ≥ 1 / tr(P⁻¹) = 1 / tr((J Jᵀ)⁻¹ G⁻¹)`.
/// If that bound is at or above the threshold, no damping is due and the answer is exact; the
/// reported `sigma_min` is then that lower bound (`exact_sigma = false`). Otherwise (near a
/// singularity, or a stack of fewer than 6 independent rows) the normal equations
/// `Jᵀ G J qdot = Jᵀ g` go through one symmetric eigen-decomposition, with the damping and the
/// exact `sigma_min` of [`solve`] (fixed-size for a 7-joint arm, allocating otherwise).
#[derive(Debug, Clone, Default)]
pub struct TaskRows {
    count: usize,
    g: Matrix6<f64>,
    gv: Vector6<f64>,
    finite: bool,
}

/// What [`TaskRows::solve`] found besides `qdot`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSolution {
    pub sigma_min: f64,
    pub damping: f64,
    /// `sigma_min` is exact (the eigen path), not the certified lower bound.
    pub exact_sigma: bool,
}

/// Eigenvalues of the normal matrix below this fraction of the largest are the structural zeros
/// of a rank-deficient stack (7 joints, rank 6), not directions: their rounding noise (about
/// 1e-16 of the largest) would otherwise be divided by itself.
const RELATIVE_ZERO: f64 = 1e-12;

/// From the normal matrix's eigenvalues (sorted here, largest first): `sigma_min` (the `r`-th
/// singular value), the damping² due at it ([`solve`]'s rule), and the structural-zero cut.
fn spectrum(eigenvalues: &mut [f64], r: usize, cfg: &SolverConfig) -> (f64, f64, f64) {
    eigenvalues.sort_by(|x, y| y.total_cmp(x));
    let sigma_min = eigenvalues[r - 1].max(0.0).sqrt();
    let ratio = (sigma_min / cfg.sigma_threshold).min(1.0);
    let damping2 = if sigma_min < cfg.sigma_threshold { (1.0 - ratio * ratio) * cfg.max_damping.powi(2) } else { 0.0 };
    (sigma_min, damping2, eigenvalues[0] * RELATIVE_ZERO)
}

impl TaskRows {
    pub fn new() -> Self {
        Self { count: 0, g: Matrix6::zeros(), gv: Vector6::zeros(), finite: true }
    }

    pub fn clear(&mut self) {
        *self = Self::new();
    }

    pub fn len(&self) -> usize {
        self.count
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// One row `cᵀ J qdot = rhs` with weight `w`.
    pub fn push(&mut self, c: &Vector6<f64>, rhs: f64, w: f64) {
        self.count += 1;
        let wc = c * w;
        let wb = w * rhs;
        self.finite &= wb.is_finite() && wc.iter().all(|x| x.is_finite());
        for r in 0..6 {
            for c in r..6 {
                self.g[(r, c)] += wc[r] * wc[c];
            }
        }
        self.gv += wc * wb;
    }

    /// A row whose `c` is `c3` on one half (`half` 0: the linear rows, 1: the angular) and zero
    /// on the other, as every loop row is (`Jchi`'s `diag(R1ᵀ, E⁻¹R1rᵀ)`): the same as
    /// [`TaskRows::push`], touching only that 3 × 3 block.
    pub fn push_half(&mut self, half: usize, c3: &Vector3<f64>, rhs: f64, w: f64) {
        self.count += 1;
        let wc = c3 * w;
        let wb = w * rhs;
        self.finite &= wb.is_finite() && wc.iter().all(|x| x.is_finite());
        let o = 3 * half.min(1);
        for r in 0..3 {
            for c in r..3 {
                self.g[(o + r, o + c)] += wc[r] * wc[c];
            }
            self.gv[o + r] += wc[r] * wb;
        }
    }

    /// Solve for `qdot` (n entries) with the tool Jacobian `jac` (6 x n).
    pub fn solve(
        &self,
        jac: &DMatrix<f64>,
        cfg: &SolverConfig,
        task_rank: usize,
        qdot: &mut DVector<f64>,
    ) -> TaskSolution {
        let n = jac.ncols();
        if self.count == 0 {
            qdot.fill(0.0);
            return TaskSolution { sigma_min: f64::INFINITY, damping: 0.0, exact_sigma: true };
        }
        if !(self.finite && jac.iter().all(|x| x.is_finite())) {
            qdot.fill(f64::NAN);
            return TaskSolution { sigma_min: f64::NAN, damping: f64::NAN, exact_sigma: true };
        }
        // push filled the upper triangle
        let mut g = self.g;
        for r in 0..6 {
            for c in 0..r {
                g[(r, c)] = g[(c, r)];
            }
        }
        let mut jjt = Matrix6::zeros();
        for c in 0..n {
            let col = jac.fixed_view::<6, 1>(0, c);
            jjt += col * col.transpose();
        }
        if task_rank >= 6 && n >= 6 {
            if let (Some(cg), Some(cj)) = (Chol6::new(&g), Chol6::new(&jjt)) {
                let (gi, ji) = (cg.inverse(), cj.inverse());
                let trace: f64 = gi.component_mul(&ji).sum();
                let bound = (1.0 / trace).sqrt();
                if bound.is_finite() && bound >= cfg.sigma_threshold {
                    let y = cj.solve(&cg.solve(&self.gv));
                    qdot.fill(0.0);
                    for c in 0..n {
                        qdot[c] = jac.fixed_view::<6, 1>(0, c).dot(&y);
                    }
                    return TaskSolution { sigma_min: bound, damping: 0.0, exact_sigma: false };
                }
            }
        }
        self.solve_normal(&g, jac, cfg, task_rank, qdot)
    }

    /// The eigen path on `Jᵀ G J qdot = Jᵀ g`.
    fn solve_normal(
        &self,
        g: &Matrix6<f64>,
        jac: &DMatrix<f64>,
        cfg: &SolverConfig,
        task_rank: usize,
        qdot: &mut DVector<f64>,
    ) -> TaskSolution {
        let n = jac.ncols();
        let r = self.count.min(n).min(task_rank).max(1);
        if n == FAST_DOF {
            // fixed-size: no allocation on this path either
            let j = SMatrix::<f64, 6, FAST_DOF>::from_fn(|a, c| jac[(a, c)]);
            let eig = SymmetricEigen::new(j.transpose() * g * j);
            let b = j.transpose() * self.gv;
            let mut sorted: [f64; FAST_DOF] = eig.eigenvalues.into();
            let (sigma_min, damping2, zero) = spectrum(&mut sorted, r, cfg);
            let mut x = SVector::<f64, FAST_DOF>::zeros();
            for (i, l) in eig.eigenvalues.iter().enumerate() {
                if *l > zero && *l > 0.0 {
                    let v = eig.eigenvectors.column(i);
                    x += v * (v.dot(&b) / (l + damping2));
                }
            }
            qdot.copy_from_slice(x.as_slice());
            return TaskSolution { sigma_min, damping: damping2.sqrt(), exact_sigma: true };
        }
        let eig = SymmetricEigen::new(jac.transpose() * g * jac);
        let b = jac.transpose() * self.gv;
        let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        let (sigma_min, damping2, zero) = spectrum(&mut sorted, r, cfg);
        qdot.fill(0.0);
        for (i, l) in eig.eigenvalues.iter().enumerate() {
            if *l > zero && *l > 0.0 {
                let v = eig.eigenvectors.column(i);
                *qdot += v * (v.dot(&b) / (l + damping2));
            }
        }
        TaskSolution { sigma_min, damping: damping2.sqrt(), exact_sigma: true }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Task-space rows (`a = cᵀ J`) give [`solve`]'s answer on the stacked `A = C J`, on both
    /// paths: the Cholesky one (exact answer, `sigma_min` a lower bound) and the eigen one.
    #[test]
    fn task_rows_match_the_svd_solve() {
        let j = DMatrix::from_fn(6, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
        let cs = |m: usize| {
            (0..m)
                .map(|r| {
                    Vector6::from_fn(|k, _| {
                        if k == r % 6 {
                            1.0 + 0.1 * (r / 6) as f64
                        } else {
                            0.05 * ((r + k) as f64).sin()
                        }
                    })
                })
                .collect::<Vec<_>>()
        };
        for (m, thr, eigen) in
            [(12, 0.01, false), (17, 0.01, false), (17, 10.0, true), (5, 0.01, true), (18, 0.01, false)]
        {
            let c = cs(m);
            let a = DMatrix::from_fn(m, 7, |r, k| (c[r].transpose() * j.column(k))[0]);
            let rhs = DVector::from_fn(m, |r, _| ((r as f64) * 0.618).fract() - 0.3);
            let w = DVector::from_fn(m, |r, _| if r >= 12 { 35.0 } else { 1.0 });
            let cfg = SolverConfig { sigma_threshold: thr, max_damping: 0.05 };
            let want = solve(&a, &rhs, &w, &cfg, 6);
            let mut rows = TaskRows::new();
            for r in 0..m {
                rows.push(&c[r], rhs[r], w[r]);
            }
            let mut q = DVector::zeros(7);
            let s = rows.solve(&j, &cfg, 6, &mut q);
            // half rows: the same as full ones with zeros
            let (mut full, mut half) = (TaskRows::new(), TaskRows::new());
            for (r, c3) in [Vector3::new(1.0, 2.0, 0.5), Vector3::new(-0.3, 0.1, 0.9)].iter().enumerate() {
                let c6 = if r == 0 {
                    Vector6::new(c3.x, c3.y, c3.z, 0.0, 0.0, 0.0)
                } else {
                    Vector6::new(0.0, 0.0, 0.0, c3.x, c3.y, c3.z)
                };
                full.push(&c6, 0.7, 3.0);
                half.push_half(r, c3, 0.7, 3.0);
            }
            assert_eq!((full.g, full.gv, full.count), (half.g, half.gv, half.count));
            assert_eq!(s.exact_sigma, eigen, "{m} rows, threshold {thr}: which path");
            assert!((&q - &want.qdot).norm() < 1e-9 * want.qdot.norm().max(1.0), "{m} rows: {q} vs {}", want.qdot);
            assert!((s.damping - want.damping).abs() < 1e-9, "{} vs {}", s.damping, want.damping);
            if eigen {
                assert!((s.sigma_min - want.sigma_min).abs() < 1e-9 * want.sigma_min.max(1.0));
            } else {
                // a certified lower bound, within sqrt(6) of the value
                assert!(s.sigma_min <= want.sigma_min * (1.0 + 1e-12) && s.sigma_min * 6f64.sqrt() >= want.sigma_min);
            }
        }
        let mut rows = TaskRows::new();
        rows.push(&Vector6::new(1.0, f64::NAN, 0.0, 0.0, 0.0, 0.0), 1.0, 1.0);
        let mut q = DVector::zeros(7);
        assert!(rows.solve(&j, &SolverConfig::default(), 6, &mut q).sigma_min.is_nan() && q[0].is_nan());
        // another joint count: 6 x 8, the eigen path allocates but answers the same
        let j8 = DMatrix::from_fn(6, 8, |r, c| ((r * 8 + c) as f64 * 0.7).sin());
        let c = cs(5);
        let a = DMatrix::from_fn(5, 8, |r, k| (c[r].transpose() * j8.column(k))[0]);
        let want = solve(&a, &DVector::repeat(5, 0.1), &DVector::repeat(5, 1.0), &SolverConfig::default(), 6);
        let mut rows = TaskRows::new();
        c.iter().for_each(|c| rows.push(c, 0.1, 1.0));
        let mut q = DVector::zeros(8);
        rows.solve(&j8, &SolverConfig::default(), 6, &mut q);
        assert!((&q - &want.qdot).norm() < 1e-9 * want.qdot.norm().max(1.0), "{q} vs {}", want.qdot);
    }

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
