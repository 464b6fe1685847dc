//! The Zenoh adapter: the only library that links Zenoh (besides the launcher, whose clutch
//! client is a Zenoh session). The station's ports over Zenoh ([`ports`]), the transport flags, TLS and the session
//! ([`transport`]), publishers and subscribers ([`net`]), a site's router and its access
//! control ([`router`], [`acl`]), the joint interface over Zenoh ([`joints`]), the run's clock ([`time`]) and its
//! agreement ([`clock`]), and the real-time drivers that tick the sans-IO nodes: [`station_loop`] for a
//! `StationNode`, [`arm_loop`] for an `ArmNode`. [`cli`] is what every process binary shares.

pub mod acl;
pub mod arm_loop;
pub mod cli;
pub mod clock;
pub mod clutch;
pub mod idle;
pub mod joints;
pub mod net;
pub mod ports;
pub mod ros2_joints;
pub mod ros_publisher;
pub mod router;
pub mod station_loop;
pub mod time;
pub mod timing;
pub mod tracefile;
pub mod transport;

pub use net::TransportArgs;
pub use time::{unix_now, RunClock};
