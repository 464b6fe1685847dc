//! `teleop run` and `teleop console`: load the configuration, build the scenario, run it on its
//! driver, write DIR. The one `match` on the driver ([`setup::Driver`]): adding a driver is a
//! variant there and its arm here.

use anyhow::{ensure, Result};
use setup::request::RunRequest;
use setup::Driver;

pub use report::run::{fresh_dir, RunOutput};

/// Run a scenario on its driver and write its outputs. Returns where they went.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    let beside = req.live.is_some() || req.ros2_port.is_some() || req.ros2_router.is_some();
    match req.driver {
        Driver::InProcess => {
            ensure!(req.console.is_none(), "the console runs in real time: its in-process driver is real-time");
            let hw = req.config()?.hardware;
            ensure!(
                hw == setup::config::Hardware::default(),
                "hardware.master = {}, hardware.slave = {}: an arm other than sim-arm needs the processes (leave out --in-process): \
                 it runs in real time, beside the stations",
                hw.master.name(),
                hw.slave.name()
            );
            ensure!(
                !beside,
                "--live, --ros2 and --ros2-router need the processes (leave out --in-process): virtual time runs faster than real time"
            );
            report::run::in_process(req)
        }
        Driver::RealTime => {
            ensure!(req.console.is_some(), "the real-time driver is the console's (teleop console --in-process)");
            ensure!(
                !beside,
                "--live, --ros2 and --ros2-router need the processes: the console's in-process run has no session for them"
            );
            crate::console::local::run(req)
        }
        Driver::Processes => {
            let (cfg, duration_s, rig, dir) = report::run::prepare(req)?;
            let (trace, stats) = crate::processes::run(req, &cfg, &rig, duration_s, &dir)?;
            let slave = if cfg.scenario.clutch.is_empty() || !req.scenario.has_slave() {
                None
            } else {
                // the slave station's own rows (as processes the merged trace samples it on the master's)
                Some(report::outputs::read_csv(&dir.join("processes/slave-station.csv"))?)
            };
            report::run::finish(req, &cfg, duration_s, dir, trace, &stats, slave.as_ref())
        }
        Driver::Compose => {
            ensure!(!beside, "--live, --ros2 and --ros2-router run beside the processes on loopback, not on compose");
            let dir = match &req.out {
                Some(d) => d.clone(),
                None => fresh_dir(&format!("compose-{}", req.scenario.name()))?,
            };
            let c = crate::compose::ComposeRequest {
                run: RunRequest { out: None, console: None, ..req.clone() },
                link: Default::default(),
                link_seed: 1,
                faults: Vec::new(),
                console: req.console.clone(),
            };
            crate::compose::run(&c, &dir)
        }
    }
}
