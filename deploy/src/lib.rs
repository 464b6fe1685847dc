//! The `teleop` launcher's library. The binary (`src/bin/teleop.rs`) parses flags and calls in.
//!
//! - [`config`] (with [`settings`]): the effective configuration; [`request`]: what a run was asked for.
//! - [`scenario`]: the paper's experiments as rigs of station and arm nodes.
//! - [`harness`]: the virtual-time driver; [`processes`]: the processes driver, over
//!   [`plan`] (the processes' files), [`group`] (spawn, watch, stop, collect) and [`merge`].
//! - [`compose`]: the two-site stack on docker networks with faults, over [`images`] and
//!   [`faults`] (what each fault did).
//! - [`summary`] (schema), [`metrics`] (figures and the stability verdict), [`outputs`] and
//!   [`plot`] (the run's folder), [`progress`].

pub mod clutch;
pub mod compose;
pub mod config;
pub mod faults;
pub mod frames;
pub mod group;
pub mod harness;
pub mod images;
pub mod merge;
pub mod metrics;
pub mod outputs;
pub mod plan;
pub mod plot;
pub mod processes;
pub mod progress;
pub mod recording;
pub mod request;
pub mod run;
pub mod scenario;
pub mod settings;
pub mod soak;
pub mod summary;
pub mod sweep;
pub mod sweep_out;
pub mod verdict;

pub use config::TeleopConfig;
pub use request::RunRequest;
pub use run::{run, RunOutput};
pub use scenario::Scenario;
pub use station::trace;
