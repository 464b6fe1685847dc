//! The physics step's linear solve, in place and without allocation.

use nalgebra::{DMatrix, DVector};

/// Solve `A x = b` in place for a symmetric positive definite `A` (n x n): `A`'s lower triangle
/// becomes its Cholesky factor, `b` becomes `x`. `false` if `A` is not positive definite.
/// Works on the column-major slice (the factor's rows of a column are contiguous).
pub(super) fn cholesky_solve_in_place(a: &mut DMatrix<f64>, b: &mut DVector<f64>) -> bool {
    let n = b.len();
    let (a, b) = (a.as_mut_slice(), b.as_mut_slice());
    for j in 0..n {
        // column j of L: a[j*n + i], i >= j
        let (done, rest) = a.split_at_mut(j * n);
        let col = &mut rest[..n];
        for k in 0..j {
            let ck = &done[k * n..k * n + n];
            let ljk = ck[j];
            for i in j..n {
                col[i] -= ck[i] * ljk;
            }
        }
        let d = col[j];
        // also refuses a NaN
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        col[j] = d;
        let inv = 1.0 / d;
        for v in &mut col[j + 1..] {
            *v *= inv;
        }
    }
    // L y = b (forward, by columns), then Lᵀ x = y (backward, dot products down each column)
    for j in 0..n {
        let col = &a[j * n..j * n + n];
        b[j] /= col[j];
        let bj = b[j];
        for i in j + 1..n {
            b[i] -= col[i] * bj;
        }
    }
    for j in (0..n).rev() {
        let col = &a[j * n..j * n + n];
        let mut v = b[j];
        for i in j + 1..n {
            v -= col[i] * b[i];
        }
        b[j] = v / col[j];
    }
    true
}
