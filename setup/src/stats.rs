//! What a run produced besides its trace, whichever driver ran it (virtual time or processes).

use sim_arm::ArmReport;
use station::StationReport;

/// What a run produced besides its trace: the nodes' reports and the driver's timing.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    pub wall_s: f64,
    /// Wall time of a station tick that stepped, µs (both stations).
    pub step_us_p50: f64,
    pub step_us_p99: f64,
    pub master: StationReport,
    pub slave: Option<StationReport>,
    pub arms: Vec<ArmReport>,
    /// Cut short (Ctrl-C) before its duration.
    pub interrupted: bool,
}
