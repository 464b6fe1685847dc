//! The PR2 arm simulator, pure: time is an input, no transport. [`arm`] and [`world`] are the
//! physics, over the arm's dynamics in `itasc::dynamics`; [`node`] is the arm with its joint interface, ticked by every
//! driver; [`files`] is a `sim-arm` process's configuration file. The process itself (Zenoh,
//! flags) is `sim-arm/process`, the `sim-arm` binary.

pub mod arm;
/// The arm's rigid-body dynamics, shared with the stations (`itasc::dynamics`).
pub use itasc::dynamics;
pub mod files;
pub mod node;
pub mod world;

pub use arm::{ArmConfig, ArmError, ArmSim, Gravity, Measurement, Watchdog};
pub use files::{ArmProcessConfig, HandSpec, MotionSpec};
pub use node::{ArmNode, ArmReport};
pub use world::{Hand, HandGrasp, HandMotion, Object, World, WorldWrench};
