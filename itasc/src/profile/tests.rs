use super::*;
use nalgebra::DVector;

const PANDA: &str = include_str!("../../profiles/panda.toml");
const PANDA_URDF: &str = include_str!("../../models/panda.urdf");

#[test]
fn the_shipped_pr2_profiles_are_the_arms_of_before() {
    for (name, side) in [("pr2-left", crate::pr2::Side::Left), ("pr2-right", crate::pr2::Side::Right)] {
        let p = Profile::load(name).unwrap();
        let before = crate::pr2::arm(side);
        assert_eq!(p.model.joint_names(), before.joint_names(), "{name}");
        assert_eq!(p.kq, [240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]);
        assert!(p.kd.iter().all(|v| *v == 0.0) && p.gravity == Gravity::Off);
        let q = DVector::from_column_slice(&p.rest);
        let (a, b) = (p.model.fk(&q), before.fk(&q));
        assert!((a.p - b.p).norm() < 1e-15 && (a.r.matrix() - b.r.matrix()).norm() < 1e-15, "{name}");
        // the rest pose: the tool at (0.62, ±0.188, -0.10) m, gripper along x (docs/method.md)
        let y = if side == crate::pr2::Side::Left { 0.188 } else { -0.188 };
        assert!((a.p - Vector3::new(0.62, y, -0.10)).norm() < 1e-5, "{name}: {:?}", a.p);
        assert!((a.r.matrix() * Vector3::x() - Vector3::x()).norm() < 1e-5, "{name}");
    }
    let (l, r) = (Profile::load("pr2-left").unwrap(), Profile::load("pr2-right").unwrap());
    assert_eq!(l.rest, crate::pr2::mirror(&r.rest), "the left arm's rest is the right's, mirrored");
}

#[test]
fn the_panda_profile() {
    let p = Profile::load("panda").unwrap();
    let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    assert_eq!(p.model.joint_names(), names);
    assert_eq!((p.interface_hz, p.gravity), (1000.0, Gravity::Compensated));
    assert_eq!(p.kd.len(), 7);
    // the ready pose points the hand down, in the base's x-z plane, in front of the base
    let t = p.rest_tool();
    assert!((t.r.matrix() * Vector3::z() + Vector3::z()).norm() < 1e-6, "{:?}", t.r);
    assert!(t.p.y.abs() < 1e-9 && t.p.x > 0.2 && t.p.z > 0.2, "{:?}", t.p);
    // the fingers (prismatic, off the chain) and the hand merge into link 7's body
    let hand_and_fingers = 0.73 + 2.0 * 0.015;
    assert!((p.model.bodies[6].mass - (0.735522 + hand_and_fingers)).abs() < 1e-12, "{}", p.model.bodies[6].mass);
    assert!(p.reach() > 0.8 && p.reach() < 1.3, "{}", p.reach());
}

/// A profile's text with one line replaced (`key = …` by `line`), or one added.
fn with(text: &str, key: &str, line: &str) -> String {
    let mut found = false;
    let mut out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with(&format!("{key} =")) {
                found = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    if !found {
        out.insert(1, line.to_string());
    }
    out.join("\n")
}

fn refused(text: &str, dir: Option<&Path>) -> ProfileError {
    Profile::from_toml_str("test.toml", text, dir).expect_err("refused")
}

/// A profile of the Panda with its URDF edited, in a directory of its own.
fn edited_urdf(tag: &str, edit: impl Fn(&str) -> String, profile: &str) -> ProfileError {
    let dir = std::env::temp_dir().join(format!("itasc-profile-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = edit(PANDA_URDF);
    assert_ne!(urdf, PANDA_URDF, "{tag}: the edit changed the URDF");
    std::fs::write(dir.join("arm.urdf"), urdf).unwrap();
    let e = refused(&with(profile, "urdf", r#"urdf = "arm.urdf""#), Some(&dir));
    std::fs::remove_dir_all(&dir).ok();
    e
}

#[test]
fn each_bad_profile_is_refused_by_its_key() {
    let e = refused(&with(PANDA, "tip_link", r#"tip_link = "panda_tool""#), None);
    assert_eq!(e.key, "tip_link", "{e}");
    assert!(e.to_string().contains("no link named 'panda_tool'"), "{e}");
    let e = refused(&with(PANDA, "tip_link", r#"tip_link = "panda_leftfinger""#), None);
    assert_eq!(e.key, "tip_link", "{e}");
    assert!(e.problem.contains("'panda_finger_joint1'") && e.problem.contains("prismatic"), "{e}");
    let e = edited_urdf(
        "mimic",
        |u| {
            u.replace(
                r#"<joint name="panda_joint7" type="revolute">"#,
                r#"<joint name="panda_joint7" type="revolute"><mimic joint="panda_joint6"/>"#,
            )
        },
        PANDA,
    );
    assert_eq!(e.key, "tip_link", "{e}");
    assert!(e.problem.contains("'panda_joint7'") && e.problem.contains("mimics 'panda_joint6'"), "{e}");
    let e = edited_urdf("zero-mass", |u| u.replace(r#"<mass value="3.228604"/>"#, r#"<mass value="0"/>"#), PANDA);
    assert_eq!(e.key, "urdf", "{e}");
    assert!(e.problem.contains("'panda_joint3'") && e.problem.contains("mass 0"), "{e}");
    let e = edited_urdf(
        "no-inertial",
        |u| {
            let at = u.find(r#"<link name="panda_link5">"#).unwrap();
            let (a, b) = (at + u[at..].find("<inertial>").unwrap(), at + u[at..].find("</inertial>").unwrap());
            format!("{}{}", &u[..a], &u[b + "</inertial>".len()..])
        },
        PANDA,
    );
    assert!(e.key == "urdf" && e.problem.contains("'panda_joint5'"), "{e}");
    let e = refused(&with(PANDA, "kq", "kq = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0]"), None);
    assert_eq!(e.key, "joint_controller.kq", "{e}");
    assert!(e.problem.contains("6 entries") && e.problem.contains("7 joints"), "{e}");
    let e = refused(&with(PANDA, "kd", "kd = [50.0, 50.0, 50.0, 50.0, 30.0, 25.0, -15.0]"), None);
    assert!(e.key == "joint_controller.kd" && e.problem.contains("panda_joint7"), "{e}");
    let e = refused(&with(PANDA, "rest", "rest = [0.0, -0.785, 0.0, 0.0, 0.0, 1.571, 0.785]"), None);
    assert_eq!(e.key, "rest", "{e}");
    assert!(e.problem.contains("'panda_joint4' at 0 is outside its limits [-3.0718, -0.0698]"), "{e}");
    let e = refused(&with(PANDA, "interface_hz", "interface_hz = 0.0"), None);
    assert_eq!(e.key, "interface_hz", "{e}");
    let e = refused(&with(PANDA, "urdf", r#"urdf = "embedded:ur5e""#), None);
    assert!(e.key == "urdf" && e.problem.contains("no embedded URDF 'ur5e'"), "{e}");
    let e = refused(&with(PANDA, "urdf", r#"urdf = "no/such/arm.urdf""#), None);
    assert!(e.key == "urdf" && e.problem.contains("no/such/arm.urdf"), "{e}");
    let e = refused(&with(PANDA, "gravity", r#"gravity = "on""#), None);
    assert!(e.problem.contains("unknown variant `on`") && e.key.starts_with("line "), "{e}");
    let e = refused(&with(PANDA, "colour", r#"colour = "white""#), None);
    assert!(e.problem.contains("colour"), "an unknown key is named: {e}");
    let e = Profile::load("no-such-robot").unwrap_err();
    assert!(e.key == "file" && e.problem.contains("pr2-left, pr2-right, panda"), "{e}");
    let bad_frame = format!("{PANDA}\n[teleop_frame]\nxyz = [0.3, nan, 0.5]\n");
    let e = refused(&bad_frame, None);
    assert!(e.key == "teleop_frame" && e.problem.contains("finite"), "{e}");
}

#[test]
fn the_teleoperation_frame() {
    // the PR2's: the paper's layout, the rest tool position with the torso's axes
    let r = Profile::load("pr2-right").unwrap();
    assert_eq!(r.teleop_frame, ([0.62, -0.188, -0.10], [0.0; 3]));
    // by default the tool's pose at rest: the Panda's hand points down there
    let p = Profile::load("panda").unwrap();
    let (xyz, rpy) = p.teleop_frame;
    let frame = Pose::new(Vector3::from(xyz), Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]));
    let tool = p.rest_tool();
    assert!(
        (frame.p - tool.p).norm() < 1e-15 && (frame.r.matrix() - tool.r.matrix()).norm() < 1e-12,
        "{frame:?} {tool:?}"
    );
}
