//! The encoder against the bytes `rosbags` serialised for the same values (ros2/tests/golden.py
//! writes them; CI re-derives them with rosbags and checks every file).

use teleop_ros2::msgs::*;

fn golden(name: &str) -> Vec<u8> {
    let path = format!("{}/tests/golden/{name}.hex", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let t = text.trim();
    (0..t.len()).step_by(2).map(|i| u8::from_str_radix(&t[i..i + 2], 16).expect("hex")).collect()
}

fn header(frame: &str) -> Header {
    Header { stamp: Time { sec: 12, nanosec: 345_678_901 }, frame_id: frame.into() }
}

const JOINTS: [&str; 7] = [
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
];

const H: f64 = std::f64::consts::FRAC_1_SQRT_2;

#[test]
fn every_payload_equals_rosbags_bytes() {
    let js = JointState {
        header: header("slave/base_link"),
        name: JOINTS.map(String::from).to_vec(),
        position: (0..7).map(|i| 0.1 * i as f64 - 0.3).collect(),
        velocity: (0..7).map(|i| 0.01 * i as f64).collect(),
        effort: vec![],
    };
    assert_eq!(js.to_cdr(), golden("joint_state"), "JointState");
    let pose = Pose { position: [0.62, -0.188, -0.1], orientation: [0.0, H, 0.0, H] };
    assert_eq!(PoseStamped { header: header("master/teleop_frame"), pose }.to_cdr(), golden("pose_stamped"));
    let w = WrenchStamped {
        header: header("slave/r_gripper_tool_frame"),
        force: [1.5, -2.25, 0.125],
        torque: [0.0, 0.01, -0.02],
    };
    assert_eq!(w.to_cdr(), golden("wrench_stamped"), "WrenchStamped");
    let tf = TfMessage {
        transforms: vec![
            TransformStamped {
                header: header("world"),
                child_frame_id: "master/base_link".into(),
                translation: [0.0, 0.188, 0.0],
                rotation: [0.0, 0.0, 0.0, 1.0],
            },
            TransformStamped {
                header: header("master/base_link"),
                child_frame_id: "master/r_shoulder_pan_link".into(),
                translation: [0.0, -0.188, 0.0],
                rotation: [0.0, 0.0, 0.247403959254523, 0.968912421710645],
            },
        ],
    };
    assert_eq!(tf.to_cdr(), golden("tf_message"), "TFMessage");
    assert_eq!(StringMsg { data: "<robot name=\"pr2_arm\"/>".into() }.to_cdr(), golden("string"));
    assert_eq!(Bool { data: true }.to_cdr(), golden("bool"));
}

#[test]
fn type_names_and_times() {
    assert_eq!(JointState::dds_name(), "sensor_msgs::msg::dds_::JointState_");
    assert_eq!(TfMessage::dds_name(), "tf2_msgs::msg::dds_::TFMessage_");
    assert_eq!(Time::from_secs(12.345678901), Time { sec: 12, nanosec: 345_678_901 });
    assert_eq!(Time::from_secs(-1.0), Time::default());
}

/// ros2_control's two messages: the command as the station writes it, and what a robot's
/// broadcaster sends, read back (rosbags wrote both).
#[test]
fn ros2_control_payloads_equal_rosbags_bytes() {
    use teleop_ros2::control::Float64MultiArray;
    let data: Vec<f64> = (0..7).map(|i| 0.1 * i as f64 - 0.3).collect();
    let cmd = Float64MultiArray { data: data.clone() };
    assert_eq!(cmd.to_cdr(), golden("float64_multi_array"), "Float64MultiArray");
    assert_eq!(Float64MultiArray::from_cdr(&golden("float64_multi_array")), Ok(cmd.clone()));
    assert_eq!(Float64MultiArray::from_cdr(&golden("float64_multi_array_dim")), Ok(cmd), "a labelled dimension");
    let js = JointState::from_cdr(&golden("joint_state_effort")).expect("rosbags' JointState reads");
    assert_eq!(js.header, header("torso_lift_link"));
    let mut names: Vec<String> = JOINTS.iter().rev().map(|s| s.to_string()).collect();
    names.push("r_gripper_joint".into());
    assert_eq!(js.name, names);
    assert_eq!(js.position, (0..8).map(|i| 0.1 * i as f64 - 0.3).collect::<Vec<_>>());
    assert_eq!(js.effort, (0..8).map(|i| 1.5 * i as f64 - 4.0).collect::<Vec<_>>());
    let empty = JointState::from_cdr(&golden("joint_state")).expect("no effort");
    assert!(empty.effort.is_empty() && empty.position.len() == 7);
}
