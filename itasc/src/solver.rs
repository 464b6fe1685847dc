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
mod tests;
