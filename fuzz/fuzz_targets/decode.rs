//! Any bytes into every message decoder: a typed error or a message, never a panic; and a
//! message that decodes encodes back to bytes that decode to the same message.
#![no_main]
use libfuzzer_sys::fuzz_target;
use protocol::{
    decode, encode, ChannelCmd, ClutchCmd, JointMeasurement, JointSetpoint, Message, PassivityCmd, PoseMsg, StationStatus,
};

fn round_trip<M: Message + PartialEq + std::fmt::Debug>(data: &[u8]) {
    if let Ok(m) = decode::<M>(data) {
        let again = decode::<M>(&encode(&m)).expect("a decoded message re-encodes to a valid one");
        assert_eq!(again, m);
    }
}

fuzz_target!(|data: &[u8]| {
    round_trip::<PoseMsg>(data);
    round_trip::<JointSetpoint>(data);
    round_trip::<JointMeasurement>(data);
    round_trip::<StationStatus>(data);
    round_trip::<ClutchCmd>(data);
    round_trip::<ChannelCmd>(data);
    round_trip::<PassivityCmd>(data);
});
