use super::*;
use crate::pr2::{self, Side};

fn dynamics() -> Dynamics {
    Dynamics::new(&pr2::arm(Side::Right), Vector3::zeros())
}

fn q0() -> DVector<f64> {
    DVector::from_row_slice(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3])
}

#[test]
fn crba_matches_rnea_columns_and_is_spd() {
    let d = dynamics();
    let q = q0();
    let m = d.mass_matrix(&q);
    let z = DVector::zeros(7);
    for j in 0..7 {
        let mut e = DVector::zeros(7);
        e[j] = 1.0;
        let col = d.rnea(&q, &z, &e, false);
        assert!((m.column(j) - col).norm() < 1e-10, "column {j}");
    }
    assert!((&m - m.transpose()).norm() < 1e-12, "symmetric");
    let eig = m.clone().symmetric_eigenvalues();
    assert!(eig.min() > 0.0, "positive definite: {eig}");
}

/// Power balance: d/dt KE = qdᵀ tau for the bias-free part, i.e. qdᵀ (M qdd + h) with the
/// forces applied; here tested as qdᵀ (h(q, qd) - ½ Ṁ qd) = 0 (skew-symmetry of Ṁ - 2C).
#[test]
fn tool_jacobian_matches_model() {
    let model = pr2::arm(Side::Right);
    let d = dynamics();
    let q = q0();
    let (p, j) = d.tool_jacobian(&d.kinematics(&q));
    let (p2, j2) = model.fk_jacobian(&q);
    assert!((p.p - p2.p).norm() < 1e-12 && (p.rotation_matrix() - p2.rotation_matrix()).norm() < 1e-12);
    assert!((j - j2).norm() < 1e-12);
}

/// The step's path (principal-axis transforms, the in-place Cholesky, the reused workspace)
/// against the generic pieces: Rodrigues rotations, nalgebra's Cholesky of the CRBA's `M`.
#[test]
fn forward_into_matches_the_generic_solve() {
    let d = Dynamics::new(&pr2::arm(Side::Right), Vector3::new(0.0, 0.0, -9.81));
    let mut ws = d.workspace();
    let mut qdd = DVector::zeros(7);
    for (s, q) in [q0(), q0() * -0.7, DVector::from_element(7, 1.3)].iter().enumerate() {
        let qd = DVector::from_fn(7, |i, _| 0.3 * (i as f64 - 3.0) + s as f64 * 0.1);
        let tau = DVector::from_fn(7, |i, _| (i as f64 * 0.7).sin() * 5.0);
        for i in 0..7 {
            let l = &d.links[i];
            let generic =
                l.origin.r * nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(l.axis), q[i]);
            assert!((d.transform(i, q[i]).0 - generic.matrix()).norm() < 1e-14, "joint {i}");
        }
        d.kinematics_into(q, &mut ws.kin);
        assert!(d.forward_into(&mut ws, &qd, &tau, &mut qdd));
        let m = d.mass_matrix(q);
        let h = d.rnea(q, &qd, &DVector::zeros(7), true);
        let reference = m.cholesky().unwrap().solve(&(&tau - &h));
        assert!((&qdd - &reference).norm() < 1e-9 * reference.norm().max(1.0), "{qdd} vs {reference}");
    }
    // the row's tool pose, twist and energy from the workspace, against the allocating ones
    let model = pr2::arm(Side::Right);
    let (q, qd) = (q0(), DVector::from_fn(7, |i, _| 0.2 - 0.1 * i as f64));
    let (pose, twist, e) = d.tool_and_energy(&mut ws, &q, &qd);
    let (p2, j2) = model.fk_jacobian(&q);
    let t2 = &j2 * &qd;
    assert!((pose.p - p2.p).norm() < 1e-12 && (pose.rotation_matrix() - p2.rotation_matrix()).norm() < 1e-12);
    assert!((twist.v - t2.fixed_rows::<3>(0)).norm() < 1e-12 && (twist.w - t2.fixed_rows::<3>(3)).norm() < 1e-12);
    assert!((e - d.kinetic_energy(&q, &qd)).abs() < 1e-12 * e.max(1.0));
    // a matrix that is not positive definite is refused
    let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    assert!(!cholesky_solve_in_place(&mut a, &mut DVector::from_element(2, 1.0)));
}

#[test]
fn coriolis_does_no_work() {
    let d = dynamics();
    let q = q0();
    let qd = DVector::from_row_slice(&[0.5, -0.3, 0.8, 0.2, -0.6, 0.4, 1.0]);
    let h = d.rnea(&q, &qd, &DVector::zeros(7), false);
    let eps = 1e-6;
    let mdot = (d.mass_matrix(&(&q + &qd * eps)) - d.mass_matrix(&(&q - &qd * eps))) / (2.0 * eps);
    let p = qd.dot(&h) - 0.5 * qd.dot(&(mdot * &qd));
    assert!(p.abs() < 1e-7, "{p}");
}

#[test]
fn gravity_torque_matches_potential_gradient() {
    let d = Dynamics::new(&pr2::arm(Side::Right), Vector3::new(0.0, 0.0, -9.81));
    let model = pr2::arm(Side::Right);
    let potential = |q: &DVector<f64>| {
        let frames = model.joint_frames(q);
        frames.iter().zip(&model.bodies).map(|(f, b)| b.mass * 9.81 * (f.p + f.r * b.com).z).sum::<f64>()
    };
    let q = q0();
    let g = d.gravity_torque(&q);
    for i in 0..7 {
        let mut e = DVector::zeros(7);
        e[i] = 1e-6;
        let num = (potential(&(&q + &e)) - potential(&(&q - &e))) / 2e-6;
        assert!((g[i] - num).abs() < 1e-6, "joint {i}: {} vs {num}", g[i]);
    }
}
