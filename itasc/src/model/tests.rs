use super::*;
use crate::pr2::{self, Side};
use nalgebra::DVector;
use std::path::PathBuf;

fn q(v: &[f64]) -> DVector<f64> {
    DVector::from_row_slice(v)
}

fn shared_pr2(file: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/pr2").join(file);
    if p.exists() {
        Some(p)
    } else {
        test_needs::skip(&test_needs::Missing {
            what: format!("{} (the paper's files, ../shared beside this clone)", p.display()),
            install: "check the clone out beside ../shared".into(),
        });
        None
    }
}

#[test]
fn pr2_models_load_with_seven_joints() {
    for side in [Side::Left, Side::Right] {
        let m = pr2::arm(side);
        assert_eq!(m.dof(), 7, "{side:?}");
        assert_eq!(m.bodies.len(), 7);
        assert!(m.joints[4].lower.is_infinite() && m.joints[6].upper.is_infinite());
        assert_eq!(m.joints[0].damping, 10.0);
        assert_eq!(m.joints[5].effort, 10.0);
    }
}

/// Poses computed by hand from the link offsets (0.1, 0.4, 0.321, 0.18; shoulder at y = -0.188).
#[test]
fn fk_matches_hand_computed_poses() {
    let m = pr2::arm(Side::Right);
    let reach = 0.4 + 0.321 + 0.18;
    let t = m.fk(&q(&[0.0; 7]));
    assert!((t.p - Vector3::new(0.1 + reach, -0.188, 0.0)).norm() < 1e-12);
    assert!((t.rotation_matrix() - Matrix3::identity()).norm() < 1e-12);

    let half = std::f64::consts::FRAC_PI_2;
    let t = m.fk(&q(&[half, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    assert!((t.p - Vector3::new(0.0, -0.188 + 0.1 + reach, 0.0)).norm() < 1e-12, "{:?}", t.p);

    let th: f64 = 0.7;
    let t = m.fk(&q(&[0.0, th, 0.0, 0.0, 0.0, 0.0, 0.0]));
    let want = Vector3::new(0.1 + reach * th.cos(), -0.188, -reach * th.sin());
    assert!((t.p - want).norm() < 1e-12, "{:?} vs {want:?}", t.p);

    // elbow flexed by -pi/2: forearm points up (+z)
    let t = m.fk(&q(&[0.0, 0.0, 0.0, -half, 0.0, 0.0, 0.0]));
    assert!((t.p - Vector3::new(0.5, -0.188, 0.501)).norm() < 1e-12, "{:?}", t.p);
    // wrist roll spins the tool about its own x axis without moving it
    let t = m.fk(&q(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]));
    assert!((t.p - Vector3::new(1.001, -0.188, 0.0)).norm() < 1e-12);
    assert!((t.r.scaled_axis() - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
}

#[test]
fn left_arm_mirrors_right_arm() {
    let r = pr2::arm(Side::Right);
    let l = pr2::arm(Side::Left);
    let qr = [-0.3, 0.5, -1.2, -1.1, 0.4, -0.6, 0.2];
    let pr = r.fk(&q(&qr)).p;
    let pl = l.fk(&q(&pr2::mirror(&qr))).p;
    assert!((pl - Vector3::new(pr.x, -pr.y, pr.z)).norm() < 1e-12, "{pl:?} vs {pr:?}");
}

#[test]
fn jacobian_matches_finite_differences() {
    let m = pr2::arm(Side::Right);
    let q0 = q(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3]);
    let (t0, jac) = m.fk_jacobian(&q0);
    let h = 1e-6;
    for i in 0..7 {
        let mut qp = q0.clone();
        let mut qm = q0.clone();
        qp[i] += h;
        qm[i] -= h;
        let (tp, tm) = (m.fk(&qp), m.fk(&qm));
        let v = (tp.p - tm.p) / (2.0 * h);
        let w = crate::pose::angular_velocity_fd(&tm.r, &tp.r, &t0.r, 2.0 * h);
        let col = jac.column(i);
        assert!((col.fixed_rows::<3>(0) - v).norm() < 1e-8, "joint {i} linear");
        assert!((col.fixed_rows::<3>(3) - w).norm() < 1e-8, "joint {i} angular");
    }
}

/// The shipped right-arm model against the whole real PR2 URDF, cut at the same links.
#[test]
fn shipped_right_arm_matches_real_pr2_urdf() {
    let Some(path) = shared_pr2("pr2.urdf") else {
        return;
    };
    let real = ArmModel::from_urdf_file(&path, "torso_lift_link", "r_gripper_tool_frame").unwrap();
    let ours = pr2::arm(Side::Right);
    assert_eq!(real.dof(), ours.dof());
    let lo = ours.lower_limits();
    let hi = ours.upper_limits();
    for k in 0..50 {
        // deterministic spread of configurations inside the limits
        let qk = DVector::from_fn(7, |i, _| {
            let s = ((k * 7 + i) as f64 * 0.618_034).fract();
            let (a, b) = (lo[i].max(-3.0), hi[i].min(3.0));
            a + s * (b - a)
        });
        let (a, b) = (real.fk(&qk), ours.fk(&qk));
        assert!((a.p - b.p).norm() < 1e-9, "config {k}: {:?} vs {:?}", a.p, b.p);
        assert!((a.rotation_matrix() - b.rotation_matrix()).norm() < 1e-9);
    }
    for (a, b) in real.joints.iter().zip(&ours.joints) {
        assert_eq!(a.name, b.name);
        assert_eq!(
            (a.lower, a.upper, a.velocity, a.effort, a.damping),
            (b.lower, b.upper, b.velocity, b.effort, b.damping)
        );
    }
}

/// Inertias against the real arm-only URDF: the camera frame (0.01 kg) is the only omission.
#[test]
fn shipped_inertias_match_real_arm_urdf() {
    for (side, file) in [(Side::Right, "pr2_r_arm_only.urdf"), (Side::Left, "pr2_l_arm_only.urdf")] {
        let Some(path) = shared_pr2(file) else { return };
        let real = ArmModel::from_urdf_file(&path, "torso_lift_link", &side.tip_link()).unwrap();
        let ours = pr2::arm(side);
        for (i, (a, b)) in real.bodies.iter().zip(&ours.bodies).enumerate() {
            assert!((a.mass - b.mass).abs() <= 0.0100001, "{side:?} body {i}: {} vs {}", a.mass, b.mass);
            assert!((a.com - b.com).norm() < 2e-3, "{side:?} body {i} com");
            assert!((a.inertia - b.inertia).norm() < 2e-3, "{side:?} body {i} inertia");
        }
    }
}

#[test]
fn any_serial_chain_loads() {
    let urdf = r#"<robot name="two">
      <link name="base"/><link name="a"/><link name="b"/><link name="tool"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
      <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
        <origin xyz="0.5 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.3" effort="5" velocity="1"/></joint>
      <joint name="t" type="fixed"><parent link="b"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>
    </robot>"#;
    let m = ArmModel::from_urdf_str("inline", urdf, "base", "tool").unwrap();
    assert_eq!(m.dof(), 2);
    let t = m.fk(&q(&[std::f64::consts::FRAC_PI_2, 0.2]));
    assert!((t.p - Vector3::new(0.0, 0.8, 0.0)).norm() < 1e-12, "{:?}", t.p);
    let jac = m.jacobian(&q(&[0.0, 0.2]));
    assert!((jac[(1, 0)] - 0.8).abs() < 1e-12 && (jac[(0, 1)] - 1.0).abs() < 1e-12);
}

#[test]
fn bad_urdfs_are_named_errors() {
    let e = ArmModel::from_urdf_str("junk", "<robot", "a", "b").unwrap_err();
    assert!(matches!(e, ModelError::Parse { .. }), "{e}");
    let e = ArmModel::from_urdf_str("emb", pr2::RIGHT_ARM_URDF, "torso_lift_link", "nope").unwrap_err();
    assert!(e.to_string().contains("'nope'"), "{e}");
    let e = ArmModel::from_urdf_str("emb", pr2::RIGHT_ARM_URDF, "r_gripper_tool_frame", "torso_lift_link").unwrap_err();
    assert!(matches!(e, ModelError::NoChain { .. }), "{e}");
    let floating = r#"<robot name="f"><link name="a"/><link name="b"/>
      <joint name="fl" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#;
    let e = ArmModel::from_urdf_str("f", floating, "a", "b").unwrap_err();
    assert!(e.to_string().contains("'fl'") && e.to_string().contains("floating"), "{e}");
    let no_vel = r#"<robot name="v"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let e = ArmModel::from_urdf_str("v", no_vel, "a", "b").unwrap_err();
    assert!(e.to_string().contains("axis"), "{e}");
}
