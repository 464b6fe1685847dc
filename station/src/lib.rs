//! What both stations share: configuration ([`config`]), the station step ([`station`]), and the
//! latency/jitter channel ([`channel`]).

pub mod channel;
pub mod config;
pub mod rng;
pub mod station;
pub mod supervise;

pub use channel::{Channel, ChannelConfig, ChannelStats};
pub use station::{Station, StationStep};
pub use supervise::{PeerLink, PeerTarget, Supervision};
