use super::*;
use itasc::pr2::{arm, Side};
use nalgebra::{DVector, Translation3, UnitQuaternion};

fn scene(side: Side, prefix: &str) -> ArmScene {
    ArmScene::new(prefix, side.urdf(), &arm(side).joint_names(), [0.2, 0.4, 0.9, 1.0]).unwrap()
}

/// Compose the frames from `world` to `link` (parents come first in the list).
fn world_pose(frames: &[Frame], link: &str) -> nalgebra::Isometry3<f64> {
    let mut poses: HashMap<String, nalgebra::Isometry3<f64>> = HashMap::new();
    poses.insert(WORLD.into(), nalgebra::Isometry3::identity());
    for f in frames {
        let [x, y, z, w] = f.rotation;
        let local = nalgebra::Isometry3::from_parts(
            Translation3::from(Vector3::from(f.translation)),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        );
        let parent = poses[&f.parent];
        poses.insert(f.child.clone(), parent * local);
    }
    poses[link]
}

#[test]
fn the_tool_frame_composed_from_tf_equals_the_arms_fk() {
    for (side, prefix) in [(Side::Left, "master"), (Side::Right, "slave")] {
        let model = arm(side);
        let s = scene(side, prefix);
        for k in 0..5 {
            let q: Vec<f64> = (0..model.dof()).map(|i| 0.3 * ((i + k) as f64).sin()).collect();
            let frames = s.frames(&q);
            let tool = world_pose(&frames, &format!("{prefix}/{}", side.tip_link()));
            let fk = model.fk(&DVector::from_column_slice(&q));
            assert!((tool.translation.vector - fk.p).norm() < 1e-12, "{side:?} {k}");
            let r = tool.rotation.to_rotation_matrix();
            assert!((r.matrix() - fk.r.matrix()).norm() < 1e-12);
        }
    }
}

#[test]
fn every_link_has_a_frame_and_the_description_parses() {
    let (m, s) = (scene(Side::Left, "master"), scene(Side::Right, "slave"));
    let frames = m.frames(&[0.0; 7]);
    let children: Vec<&str> = frames.iter().map(|f| f.child.as_str()).collect();
    for l in m.links() {
        assert!(children.contains(&l.as_str()), "{l}");
    }
    assert_eq!(m.links().len(), 16, "the PR2 arm URDF's 16 links");
    let text = description("pr2_teleop", &[&m, &s]);
    let robot = urdf_rs::read_from_string(&text).unwrap();
    assert_eq!(robot.links.len(), 1 + 32);
    assert!(robot.links.iter().filter(|l| !l.visual.is_empty()).count() >= 32);
}

#[test]
fn a_moving_joint_outside_the_joint_vector_is_named() {
    let e = ArmScene::new("master", Side::Left.urdf(), &["x".to_string()], [1.0; 4]).unwrap_err();
    assert!(e.to_string().contains("moving joint 'l_shoulder_pan_joint'"), "{e}");
    let e = ArmScene::new("master", "<robot", &[], [1.0; 4]).unwrap_err();
    assert!(e.to_string().contains("cannot parse"), "{e}");
}

#[test]
fn joints_off_the_chain_are_drawn_locked() {
    // the Panda's fingers are prismatic and off its chain: fixed at zero, as its model has them
    let p = itasc::profile::Profile::load("panda").unwrap();
    let scene = ArmScene::new("master", &p.urdf, &p.model.joint_names(), [0.0; 4]).unwrap();
    assert!(scene.links().iter().any(|l| l == "master/panda_leftfinger"), "{:?}", scene.links());
    // a prismatic joint on the chain is still refused
    let mut names = p.model.joint_names();
    names.push("panda_finger_joint1".into());
    let e = ArmScene::new("master", &p.urdf, &names, [0.0; 4]).unwrap_err().to_string();
    assert!(e.contains("panda_finger_joint1") && e.contains("Prismatic"), "{e}");
}
