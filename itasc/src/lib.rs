//! iTaSC for position-controlled, backdrivable robots (the paper's method, `equations.md`).
//!
//! Pure code: no clock, no transport. Inputs and `dt` in, joint velocities out.
//!
//! - [`model`]: the arm as a serial chain (from URDF), FK of the tool frame, geometric Jacobian.
//! - [`pr2`]: the project's own PR2 arm descriptions.
//! - [`profile`]: a robot profile (one TOML file per arm: URDF, chain, joint controller, rest
//!   pose, limits, gravity, tool frame); shipped: `pr2-left`, `pr2-right`, `panda`.
//! - [`dynamics`]: the arm's rigid-body dynamics (RNEA, CRBA, forward dynamics), allocation-free:
//!   the simulator's physics and, for a station, the model an observer needs.
//! - [`angles`]: Z-Y-X minimal angles and their rate matrix `E` (eq. 3).
//! - [`features`]: feature coordinates `chi` and the loop Jacobians (equations.md §3).
//! - [`loops`]: loops a/b/c as data: selection, gain, weight.
//! - [`solver`]: weighted, damped least squares (eq. 12, weights squared as in eq. 19).
//! - [`spd`]: the 6 × 6 Cholesky the hot path solves with.
//! - [`wrench`]: operational stiffness `Ko` (eq. 18) and the joint controller's tool wrench.
//! - [`controller`]: one iTaSC step for one station.
//! - [`sim_robot`]: the simulated robot, an integrator with limits.

pub mod angles;
pub mod controller;
pub mod dynamics;
pub mod features;
pub mod force_limit;
pub mod invalid;
pub mod loops;
pub mod model;
pub mod observer;
pub mod pose;
pub mod pr2;
pub mod profile;
pub mod sim_robot;
pub mod solver;
pub mod spd;
pub mod wrench;

pub use invalid::Invalid;
pub use model::{ArmModel, ModelError};
pub use pose::{Pose, Twist};

pub use controller::{Controller, ControllerInput, ControllerOutput, LoopReport};
pub use loops::{Gain, LoopSpec, Selection, Source, WrenchEstimate};
pub use sim_robot::SimRobot;
pub use solver::SolverConfig;
