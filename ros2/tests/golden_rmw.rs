//! The attachment and the GID against the bytes eclipse-zenoh's serialiser and PyPI xxhash gave
//! for the same inputs (ros2/tests/rmw_oracle.py writes them; CI re-derives and checks them).

use teleop_ros2::rmw::{gid, Attachment, Kind, Node, Qos, Topic};

fn golden(name: &str) -> Vec<u8> {
    let path = format!("{}/tests/golden/{name}.hex", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let t = text.trim();
    (0..t.len()).step_by(2).map(|i| u8::from_str_radix(&t[i..i + 2], 16).expect("hex")).collect()
}

#[test]
fn attachment_and_gid_equal_the_oracles() {
    let node = Node::new(0, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "teleop_bridge");
    let topic = Topic::of::<teleop_ros2::msgs::JointState>("/master/joint_states", Qos::DEFAULT);
    let token = node.entity_token(3, Kind::Publisher, &topic);
    let g = gid(&token);
    assert_eq!(g.to_vec(), golden("gid"), "GID of {token}");
    let a = Attachment { seq: 42, timestamp_ns: 1_700_000_000_123_456_789, gid: g };
    assert_eq!(a.encode().to_vec(), golden("attachment"));
}
