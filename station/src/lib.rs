//! The station, sans-IO: the station node that does everything a station does per cycle
//! ([`node`]), the step it runs ([`station`]), link supervision ([`supervise`]), the injected
//! latency/jitter channel ([`channel`]), the configuration ([`config`], [`files`]) and the trace
//! columns ([`record`], [`trace`]). No transport, no clock: the drivers are `teleop-zenoh`'s
//! station loop (the processes) and `teleop-setup`'s virtual-time harness.

pub mod channel;
pub mod config;
pub mod delay;
pub mod files;
pub mod guard;
pub mod loop_b;
pub mod mapping;
pub mod mode;
pub mod node;
pub mod overload;
pub mod passivity;
pub mod ports;
pub mod record;
pub mod roles;
pub mod round_trip;
pub use protocol::rng;
pub mod station;
pub mod supervise;
pub mod trace;

pub use channel::{Channel, ChannelConfig, ChannelStats};
pub use files::StationProcessConfig;
pub use node::{Inputs, NodeSettings, StationNode, StationReport, Tick};
pub use station::{Station, StationStep};
pub use supervise::{PeerLink, PeerTarget, Supervision};

/// The `p` quantile (0..=1) of `xs` (sorted in place); 0 for none.
pub fn percentile(xs: &mut [f64], p: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(|a, b| a.total_cmp(b));
    xs[((xs.len() - 1) as f64 * p).round() as usize]
}
