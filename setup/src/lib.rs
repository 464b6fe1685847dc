//! Pure set-up: what a run is before anything runs. No processes, no network, no plots.
//!
//! - [`config`] (with [`settings`]; [`arms`] resolves each arm's profile and simulation from it): the
//!   effective configuration; [`request`]: what a run was
//!   asked for; [`clutch`]: the scripted clutch; [`grid`]: a sweep's points.
//! - [`driver`]: what runs an experiment's pair (in-process, real-time, processes, compose).
//! - [`rig`]: the paper's experiments as rigs of station and arm nodes.
//! - [`harness`]: the virtual-time driver (the pair's tick loop, once, over the in-memory ports);
//!   [`stats`]: what a run produced besides its trace.
//! - [`plan`]: the processes' configuration files.
//! - [`progress`]: the progress line every long run shows.

pub mod arms;
pub mod clutch;
pub mod config;
pub mod driver;
pub mod grid;
pub mod harness;
pub mod plan;
pub mod progress;
pub mod request;
pub mod rig;
pub mod settings;
pub mod stats;

pub use config::TeleopConfig;
pub use driver::Driver;
pub use request::RunRequest;
pub use rig::Scenario;
pub use stats::RunStats;
