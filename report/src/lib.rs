//! A run's outputs, from the analysis' numbers: the plots ([`plot`], [`estimates_plot`],
//! [`fault_plot`], [`soak_plot`], [`fleet_plot`]), the run's folder ([`outputs`]), the MCAP recording ([`recording`]) and a
//! sweep's tables ([`sweep_table`]).

pub mod estimates_plot;
pub mod fault_matrix_plot;
pub mod fault_plot;
pub mod fleet_plot;
pub mod outputs;
pub mod plot;
pub mod recording;
pub mod run;
pub mod scene;
pub mod soak_plot;
pub mod sweep_table;
pub mod window;
