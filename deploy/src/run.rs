//! `teleop run`: load the configuration, build the scenario, run it in virtual time or as
//! processes, write DIR.

use anyhow::Result;
use setup::request::RunRequest;

pub use report::run::{fresh_dir, RunOutput};

/// Run a scenario and write its outputs (virtual time: [`report::run::in_process`]; processes:
/// [`crate::processes`], then the same outputs). Returns where they went.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    if req.in_process && req.console.is_some() {
        anyhow::ensure!(
            req.live.is_none() && req.ros2_port.is_none() && req.ros2_router.is_none(),
            "--live, --ros2 and --ros2-router need the processes: the console's in-process run has no session for them"
        );
        // the console's real-time run in this process
        return crate::console::local::run(req);
    }
    if req.in_process {
        let hw = req.config()?.hardware;
        anyhow::ensure!(
            hw == setup::config::Hardware::default(),
            "hardware.master = {}, hardware.slave = {}: an arm other than sim-arm needs the processes (leave out --in-process): \
             it runs in real time, beside the stations",
            hw.master.name(),
            hw.slave.name()
        );
        anyhow::ensure!(
            req.live.is_none() && req.ros2_port.is_none() && req.ros2_router.is_none(),
            "--live, --ros2 and --ros2-router need the processes (leave out --in-process): virtual time runs faster than real time"
        );
        return report::run::in_process(req);
    }
    let (cfg, duration_s, rig, dir) = report::run::prepare(req)?;
    let (trace, stats) = crate::processes::run(req, &cfg, &rig, duration_s, &dir)?;
    let slave = if cfg.scenario.clutch.is_empty() || !req.scenario.has_slave() {
        None
    } else {
        // the slave station's own rows (as processes the merged trace samples it on the master's)
        Some(report::outputs::read_csv(&dir.join("processes/slave-station.csv"))?)
    };
    report::run::finish(req, &cfg, duration_s, dir, trace, &stats, "processes", slave.as_ref())
}
