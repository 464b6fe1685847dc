use super::*;
use crate::msgs::{JointState, RosMessage, StringMsg};

#[test]
fn node_token_as_ros2_cli_declares_it() {
    // a `ros2 topic echo` node's token as captured from rmw_zenoh: @ros2_lv/0/<zid>/0/0/NN/%/%/_ros2cli_1106
    let n = Node::new(0, "22363ddafe5dc19901b95b42cce0393b", 0, "_ros2cli_1106");
    assert_eq!(n.token(), "@ros2_lv/0/22363ddafe5dc19901b95b42cce0393b/0/0/NN/%/%/_ros2cli_1106");
}

#[test]
fn publisher_token_follows_the_source() {
    let n = Node::new(0, "aac3178e146ba6f1fc6e6a4085e77f21", 0, "teleop_bridge");
    let t = Topic::of::<JointState>("/master/joint_states", Qos::DEFAULT);
    assert_eq!(
        n.entity_token(3, Kind::Publisher, &t),
        "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/3/MP/%/%/teleop_bridge/%master%joint_states/\
         sensor_msgs::msg::dds_::JointState_/\
         RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e/::,10:,:,:,,"
    );
    let mut ns = n.clone();
    ns.namespace = "/lab".into();
    let latched = Topic::of::<StringMsg>("/robot_description", Qos::LATCHED);
    let tok = ns.entity_token(4, Kind::Subscription, &latched);
    assert!(tok.contains("/4/MS/%/%lab/teleop_bridge/%robot_description/std_msgs::msg::dds_::String_/"), "{tok}");
    assert!(tok.ends_with(&format!("/{}/:1:,1:,:,:,,", StringMsg::HASH)), "{tok}");
}

#[test]
fn qos_fields_empty_at_rmw_zenoh_defaults() {
    // rmw_zenoh's own defaults give an all-empty part
    assert_eq!(Qos { reliable: true, transient_local: false, depth: 42 }.keyexpr(), "::,:,:,:,,");
    assert_eq!(Qos::DEFAULT.keyexpr(), "::,10:,:,:,,");
    assert_eq!(Qos { reliable: false, transient_local: false, depth: 5 }.keyexpr(), "2::,5:,:,:,,");
    assert_eq!(Qos { reliable: true, transient_local: false, depth: 0 }.keyexpr(), "::2,:,:,:,,");
}

#[test]
fn attachment_round_trips_and_refuses_other_lengths() {
    let a = Attachment { seq: 7, timestamp_ns: 1_700_000_000_123_456_789, gid: gid("x") };
    let b = a.encode();
    assert_eq!(b.len(), 33);
    assert_eq!(&b[..8], &7i64.to_le_bytes());
    assert_eq!(b[16], 16);
    assert_eq!(Attachment::decode(&b), Ok(a));
    assert_eq!(Attachment::decode(&b[..32]), Err(BadAttachment(32)));
}

#[test]
fn gid_is_the_tokens_xxh3_128() {
    // XXH3-128 of the empty input is 99aa06d3014798d86001c324468d497f (its reference vector)
    let g = gid("");
    let h: u128 = 0x99aa06d3014798d86001c324468d497f;
    assert_eq!(&g[..8], &(h as u64).to_le_bytes());
    assert_eq!(&g[8..], &((h >> 64) as u64).to_le_bytes());
}
