//! rmw_zenoh's data key of a topic: `<domain id>/<topic without its leading and trailing
//! '/'>/<DDS type name>/<type hash>`. A subscriber declares exactly this key, so the type name
//! and the hash must match byte for byte.

use crate::msgs::RosMessage;

/// The distribution the keys and hashes are for (its type hashes are RIHS01, Jazzy and later).
pub const DISTRIBUTION: &str = "jazzy";

/// The data key of `topic` carrying `M` in `domain`.
pub fn data_key<M: RosMessage>(domain: u32, topic: &str) -> String {
    format!("{domain}/{}/{}/{}", topic.trim_matches('/'), M::dds_name(), M::HASH)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Bool, JointState, TfMessage};

    #[test]
    fn keys_follow_rmw_zenoh() {
        // the form of the design document's example: 0/<topic>/<pkg>::msg::dds_::<Type>_/RIHS01_...
        assert_eq!(
            data_key::<JointState>(0, "/master/joint_states"),
            "0/master/joint_states/sensor_msgs::msg::dds_::JointState_/\
             RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert!(data_key::<TfMessage>(7, "tf/").starts_with("7/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_"));
        assert!(data_key::<Bool>(0, "/teleop/clutch").contains("/std_msgs::msg::dds_::Bool_/"));
    }
}
