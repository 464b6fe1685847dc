//! Pure analysis: a trace (and the nodes' reports) in, numbers out. No I/O.
//!
//! - [`merge`]: the processes' traces joined on one time base; [`frames`]: both stations in
//!   one frame; [`series`]: columns as vectors, RMS, percentiles.
//! - [`metrics`]: the figures of a run, each declared once ([`metrics::FIGURES`] carries them
//!   to the sweep's tables and plots); [`verdict`]: the stability verdict.
//! - [`forces`]: the stations' force estimates against the simulators' true forces;
//!   [`joint_damping`]: a PD joint controller's D term in them.
//! - [`faults`]: what each fault (or clutch window) did; [`soak`]: a soak's windows;
//!   [`fleet`]: N pairs on one network.
//! - [`summary`]: summary.json as a typed [`summary::Summary`] (serialised and read back);
//!   [`sweep`]: a sweep's rows; [`brief`]: the summary a person reads at a glance.

pub mod brief;
pub mod contact;
pub mod delay;
pub mod fault_matrix;
pub mod faults;
pub mod fleet;
pub mod forces;
pub mod frames;
pub mod joint_damping;
pub mod merge;
pub mod metrics;
pub mod series;
pub mod soak;
pub mod summary;
pub mod sweep;
pub mod transparency;
pub mod verdict;

pub use summary::{summarize, Summary};
