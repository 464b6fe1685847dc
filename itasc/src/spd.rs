//! Cholesky of a 6 × 6 symmetric positive definite matrix, its solve and its inverse, written
//! out for the fixed size: the controller's task-space solves and `Ko` (nalgebra's generic
//! `Cholesky::inverse` costs 0.8 µs here, this one about a tenth; `benches/pieces.rs`).

use nalgebra::{Matrix6, Vector6};

/// `A = L Lᵀ`, `L` lower triangular.
#[derive(Debug, Clone, Copy)]
pub struct Chol6 {
    l: [[f64; 6]; 6],
}

impl Chol6 {
    /// `None` unless every pivot is positive and finite (the matrix is positive definite).
    pub fn new(a: &Matrix6<f64>) -> Option<Self> {
        let mut l = [[0.0; 6]; 6];
        for j in 0..6 {
            let mut d = a[(j, j)];
            for x in &l[j][..j] {
                d -= x * x;
            }
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let d = d.sqrt();
            l[j][j] = d;
            for i in j + 1..6 {
                let mut s = a[(i, j)];
                for (x, y) in l[i][..j].iter().zip(&l[j][..j]) {
                    s -= x * y;
                }
                l[i][j] = s / d;
            }
        }
        Some(Self { l })
    }

    /// `A⁻¹ b`.
    pub fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let l = &self.l;
        let mut y = [0.0; 6];
        for i in 0..6 {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; 6];
        for i in (0..6).rev() {
            let mut s = y[i];
            for k in i + 1..6 {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        Vector6::from(x)
    }

    /// `A⁻¹ = L⁻ᵀ L⁻¹`.
    pub fn inverse(&self) -> Matrix6<f64> {
        let l = &self.l;
        // m = L⁻¹, lower triangular
        let mut m = [[0.0; 6]; 6];
        for j in 0..6 {
            m[j][j] = 1.0 / l[j][j];
            for i in j + 1..6 {
                let mut s = 0.0;
                for k in j..i {
                    s -= l[i][k] * m[k][j];
                }
                m[i][j] = s / l[i][i];
            }
        }
        let mut inv = Matrix6::zeros();
        for i in 0..6 {
            for j in 0..=i {
                let s: f64 = m[i..].iter().map(|r| r[i] * r[j]).sum();
                inv[(i, j)] = s;
                inv[(j, i)] = s;
            }
        }
        inv
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_nalgebra_and_refuses_indefinite() {
        let b = Matrix6::from_fn(|r, c| ((r * 6 + c) as f64 * 0.37).sin());
        let a = b * b.transpose() + Matrix6::identity() * 0.1;
        let c = Chol6::new(&a).unwrap();
        let v = Vector6::new(1.0, -2.0, 0.5, 0.3, 0.0, 4.0);
        assert!((a * c.solve(&v) - v).norm() < 1e-10);
        assert!((a * c.inverse() - Matrix6::identity()).norm() < 1e-10);
        assert!((c.inverse() - a.cholesky().unwrap().inverse()).norm() < 1e-9);
        let mut bad = a;
        bad[(3, 3)] = -1.0;
        assert!(Chol6::new(&bad).is_none());
        assert!(Chol6::new(&(a * f64::NAN)).is_none());
    }
}
