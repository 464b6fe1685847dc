//! What both stations share: configuration ([`config`]), the station step ([`station`]), and the
//! latency/jitter channel ([`channel`]).

pub mod channel;
pub mod cli;
pub mod config;
pub mod net;
pub mod process;
pub mod record;
pub mod rng;
pub mod station;
pub mod supervise;
pub mod trace;

pub use channel::{Channel, ChannelConfig, ChannelStats};
pub use station::{Station, StationStep};
pub use supervise::{PeerLink, PeerTarget, Supervision};
