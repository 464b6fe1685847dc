//! The PR2 arm simulator. The core ([`arm`], [`dynamics`], [`world`]) is pure: time is an input,
//! no transport. [`process`] is the adapter that runs it in real time over Zenoh.

pub mod arm;
pub mod dynamics;
pub mod process;
pub mod world;

pub use arm::{ArmConfig, ArmError, ArmSim, Gravity, Measurement};
pub use world::{Hand, HandGrasp, HandMotion, Object, World, WorldWrench};
