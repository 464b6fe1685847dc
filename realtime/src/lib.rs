//! The adapter: the only library that links Zenoh. The transport flags and the session
//! ([`net`]), the joint interface over Zenoh ([`joints`]), the run's clock ([`time`]) and its
//! agreement ([`clock`]), and the real-time drivers that tick the sans-IO nodes: [`station_loop`] for a
//! `StationNode`, [`arm_loop`] for an `ArmNode`. [`cli`] is what every process binary shares.

pub mod arm_loop;
pub mod cli;
pub mod clock;
pub mod joints;
pub mod net;
pub mod station_loop;
pub mod time;

pub use net::TransportArgs;
pub use time::{unix_now, RunClock};
