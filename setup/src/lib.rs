//! Pure set-up: what a run is before anything runs. No processes, no network, no plots.
//!
//! - [`config`] (with [`settings`], and [`arms`]: each arm's profile and simulation): the
//!   effective configuration; [`request`]: what a run was
//!   asked for; [`clutch`]: the scripted clutch; [`grid`]: a sweep's points.
//! - [`rig`]: the paper's experiments as rigs of station and arm nodes.
//! - [`harness`]: the virtual-time driver (the pair's tick loop, once, over the in-memory ports);
//!   [`stats`]: what a run produced besides its trace.
//! - [`plan`]: the processes' configuration files.
//! - [`progress`]: the progress line every long run shows.

pub mod arms;
pub mod clutch;
pub mod config;
pub mod grid;
pub mod harness;
pub mod plan;
pub mod progress;
pub mod request;
pub mod rig;
pub mod settings;
pub mod stats;

pub use config::TeleopConfig;
pub use request::RunRequest;
pub use rig::Scenario;
pub use stats::RunStats;
