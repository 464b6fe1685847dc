//! Feature coordinates of one loop and their velocity closure (equations.md §1 and §3):
//!
//! ```text
//! chi      = ( R1ᵀ (p2 - p1) , angles(R1ᵀ R2) )
//! chidot   = Jchi qdot + u
//! Jchi     = [ R1ᵀ Jv(q) ; E⁻¹ R1ᵀ Jw(q) ]
//! u        = -[ R1ᵀ (v1 + w1 × (p2 - p1)) ; E⁻¹ R1ᵀ w1 ]
//! Jf       = diag(I3, E)     (chidot -> relative twist in o1 coordinates)
//! ```

use crate::angles;
use crate::loops::ObjectFrame;
use crate::pose::Pose;
use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};

/// Everything one loop needs from the geometry at this instant.
#[derive(Debug, Clone)]
pub struct LoopFeatures {
    pub chi: Vector6<f64>,
    /// `Jchi = b J`: `b = diag(R1ᵀ, E⁻¹ R1rᵀ)`, the map from the tool twist to `chidot`.
    pub b: Matrix6<f64>,
    pub u: Vector6<f64>,
    pub jf: Matrix6<f64>,
    pub jf_inv: Matrix6<f64>,
}

/// The features and `Jchi` (6 x n). `None` at the Euler-angle singularity (relative pitch of ±90°).
pub fn loop_features(o2: &Pose, jac: &DMatrix<f64>, o1: &ObjectFrame) -> Option<(LoopFeatures, DMatrix<f64>)> {
    let f = features(o2, o1)?;
    let jchi = DMatrix::from_fn(6, jac.ncols(), |r, c| f.b.row(r).dot(&jac.column(c).transpose()));
    Some((f, jchi))
}

/// The features without `Jchi` (its rows are `b`'s times the tool Jacobian; no allocation).
pub fn features(o2: &Pose, o1: &ObjectFrame) -> Option<LoopFeatures> {
    let r1t = o1.r_lin.inverse();
    let rr_t = o1.r_rot.inverse();
    let d = o2.p - o1.p;
    let p_rel = r1t * d;
    let angles = angles::zyx_from_rotation(&(rr_t * o2.r));
    let e = angles::rate_matrix(&angles);
    let e_inv = angles::rate_matrix_inverse(&angles)?;
    let rl = r1t.matrix();
    let rr = e_inv * rr_t.matrix();
    let mut b = Matrix6::zeros();
    b.fixed_view_mut::<3, 3>(0, 0).copy_from(rl);
    b.fixed_view_mut::<3, 3>(3, 3).copy_from(&rr);
    let t = &o1.twist;
    let u_lin = -(rl * (t.v + t.w.cross(&d)));
    let u_rot = -(rr * t.w);

    let mut jf = Matrix6::identity();
    jf.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
    let mut jf_inv = Matrix6::identity();
    jf_inv.fixed_view_mut::<3, 3>(3, 3).copy_from(&e_inv);
    Some(LoopFeatures { chi: stack(&p_rel, &angles), b, u: stack(&u_lin, &u_rot), jf, jf_inv })
}

pub fn stack(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Block-diagonal rotation `diag(R1ᵀ, R1rᵀ)` that re-expresses a world twist or wrench in `o1`.
pub fn to_object(o1: &ObjectFrame) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let a: Matrix3<f64> = *o1.r_lin.inverse().matrix();
    let b: Matrix3<f64> = *o1.r_rot.inverse().matrix();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&b);
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::Twist;
    use crate::pr2::{self, Side};
    use nalgebra::{DVector, Rotation3};

    /// chidot = Jchi qdot + u, checked against a finite difference of chi while both the arm and
    /// the object frame move.
    #[test]
    fn velocity_closure_matches_finite_difference() {
        let m = pr2::arm(Side::Right);
        let q0 = DVector::from_row_slice(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3]);
        let qdot = DVector::from_row_slice(&[0.2, -0.1, 0.3, 0.05, -0.4, 0.25, 0.1]);
        let v1 = Vector3::new(0.05, -0.02, 0.01);
        let w1 = Vector3::new(0.1, 0.3, -0.2);
        let p1 = Vector3::new(0.55, -0.2, -0.05);
        let r1 = Rotation3::from_euler_angles(0.2, -0.3, 0.5);
        let frame = |t: f64| ObjectFrame {
            p: p1 + v1 * t,
            r_lin: Rotation3::from_scaled_axis(w1 * t) * r1,
            r_rot: Rotation3::from_scaled_axis(w1 * t) * r1,
            twist: Twist { v: v1, w: w1 },
        };
        let chi_at = |t: f64| {
            let q = &q0 + &qdot * t;
            let (o2, jac) = m.fk_jacobian(&q);
            loop_features(&o2, &jac, &frame(t)).unwrap()
        };
        let h = 1e-6;
        let fd = (chi_at(h).0.chi - chi_at(-h).0.chi) / (2.0 * h);
        let (f0, jchi0) = chi_at(0.0);
        let model = &jchi0 * &qdot;
        let pred = Vector6::from_iterator(model.iter().copied()) + f0.u;
        assert!((pred - fd).norm() < 1e-7, "predicted {pred:?}\nnumerical {fd:?}");
    }
}
