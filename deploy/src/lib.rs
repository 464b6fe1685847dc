//! The `teleop` launcher: the I/O around the pure crates ([`setup`], [`analysis`], [`report`]).
//! The binary (`src/bin/teleop.rs`) parses flags and calls [`commands`] or the experiments.
//!
//! - [`run`]: one run in virtual time or as [`processes`] (over [`group`]: spawn, stop,
//!   collect); [`compose`]: the two-site docker-compose stack with faults, over [`images`].
//! - [`sweep`] and [`soak`]: experiments made of runs; [`faults`]: the fault matrix; [`fleet`]: N pairs on one network. Every real-time experiment waits on the
//!   one [`watch`] loop.

pub mod commands;
pub mod compose;
pub mod console;
pub mod faults;
pub mod fleet;
pub mod group;
pub mod images;
pub mod mujoco;
pub mod processes;
pub mod run;
pub mod soak;
pub mod sweep;
pub mod watch;

pub use run::{run, RunOutput};
pub use setup::{RunRequest, Scenario, TeleopConfig};
