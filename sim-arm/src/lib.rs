//! The PR2 arm simulator core (pure: time is an input). See [`arm::ArmSim`].

pub mod arm;
pub mod dynamics;
pub mod world;

pub use arm::{ArmConfig, ArmError, ArmSim, Gravity, Measurement};
pub use world::{Hand, HandGrasp, HandMotion, Object, World, WorldWrench};
