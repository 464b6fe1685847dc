//! The `teleop` launcher's library: configuration, scenarios, the virtual-time harness, metrics,
//! outputs and plots. The binary (`src/bin/teleop.rs`) only parses flags and calls [`run`].

pub mod config;
pub mod harness;
pub mod metrics;
pub mod plot;
pub mod processes;
pub mod run;
pub mod scenario;

pub use config::TeleopConfig;
pub use run::RunOutput;
pub use run::{run, RunRequest};
pub use scenario::Scenario;
pub use station::trace;
