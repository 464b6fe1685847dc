//! The four processes' configuration files for one run, derived from the same scenario rig as a
//! virtual-time run (`teleop plan` writes them; the launcher writes them into `processes/`).

use crate::config::TeleopConfig;
use crate::rig::{Rig, Scenario};
use anyhow::{Context, Result};
use protocol::RunTiming;
use sim_arm::{ArmProcessConfig, HandSpec, MotionSpec};
use station::StationProcessConfig;
use std::path::Path;

pub struct Plan {
    pub master: StationProcessConfig,
    pub slave: StationProcessConfig,
    pub left: ArmProcessConfig,
    pub right: ArmProcessConfig,
}

/// The liveliness names of a scenario's processes (the ones that agree on the epoch).
pub fn process_names(scenario: Scenario) -> Vec<String> {
    let all = ["sim-arm-left", "master-station", "sim-arm-right", "slave-station"];
    let n = if scenario.has_slave() { 4 } else { 2 };
    all[..n].iter().map(|s| s.to_string()).collect()
}

/// Every process's file. `epoch_unix` 0 lets the processes agree on the epoch when they start.
pub fn plan(
    scenario: Scenario,
    cfg: &TeleopConfig,
    rig: &Rig,
    session: &str,
    duration_s: f64,
    epoch_unix: f64,
) -> Result<Plan> {
    let (m, s) = cfg.arms()?;
    let run = RunTiming { epoch_unix, duration_s, processes: process_names(scenario) };
    let station = |arm: &station::config::StationArm,
                   (kq, kd): (&[f64], &[f64]),
                   q_sim: &[f64],
                   channel,
                   teleop,
                   fixture,
                   peer_fixture| {
        StationProcessConfig {
            session: session.into(),
            rate_hz: cfg.rate_hz,
            arm: station::config::StationArm { q0: q_sim.to_vec(), ..arm.clone() },
            kq: kq.to_vec(),
            kd: if kd.iter().all(|d| *d == 0.0) { Vec::new() } else { kd.to_vec() },
            loops: cfg.loops.clone(),
            solver: cfg.solver.clone(),
            supervision: cfg.supervision,
            channel,
            teleop,
            fixture,
            peer_fixture,
            start_from_arm: scenario != Scenario::Admittance,
            run: run.clone(),
            teleop_settings: cfg.teleop,
        }
    };
    // the slave host's clock, ahead by `channel.slave_clock_ms`: its processes' run time is
    // that much ahead, as their epoch that much earlier on the common clock would make it
    let slave_run = RunTiming { epoch_unix: epoch_unix - 1e-3 * cfg.channel.slave_clock_ms, ..run.clone() };
    if cfg.channel.slave_clock_ms != 0.0 && epoch_unix == 0.0 {
        anyhow::bail!(
            "channel.slave_clock_ms = {} needs a plan with an epoch (--epoch-unix): the processes that agree on one \
             through the routers share it",
            cfg.channel.slave_clock_ms
        );
    }
    let m_q = rig.master.station.robot.q.as_slice().to_vec();
    let fixture = scenario == Scenario::Fixture;
    let master =
        station(&cfg.master, (&m.sim.kq, &m.sim.kd), &m_q, cfg.channel.to_master, scenario.has_slave(), false, fixture);
    let mut slave =
        station(&cfg.slave, (&s.sim.kq, &s.sim.kd), &cfg.slave.q0, cfg.channel.to_slave, true, fixture, false);
    slave.run = slave_run.clone();
    let hand = rig.m_arm.sim.world.hand.as_ref().map(|h| HandSpec {
        grasp: h.grasp,
        motion: MotionSpec::from_motion(&h.motion),
        releases: h.releases.clone(),
    });
    let arm = |station: &station::config::StationArm, sim: &sim_arm::ArmConfig, hand, object| ArmProcessConfig {
        session: session.into(),
        side: station.side,
        robot: Some(station.robot.clone()),
        q0: station.q0.clone(),
        setpoint0: None,
        arm: sim.clone(),
        hand,
        object,
        run: run.clone(),
    };
    let object = rig.slave.as_ref().and_then(|(_, a)| a.sim.world.object);
    let mut left = arm(&cfg.master, &m.sim, hand, None);
    // the rig's pre-loaded spring (admittance), as the in-process arm has it
    let s0 = rig.m_arm.sim.setpoint();
    if s0.as_slice() != cfg.master.q0.as_slice() {
        left.setpoint0 = Some(s0.as_slice().to_vec());
    }
    let mut right = arm(&cfg.slave, &s.sim, None, object);
    right.run = slave_run;
    Ok(Plan { master, slave, left, right })
}

impl Plan {
    /// `(process name, file text)` of each process the scenario runs.
    pub fn files(&self, scenario: Scenario) -> Result<Vec<(String, String)>> {
        let mut v = vec![
            ("sim-arm-left".to_string(), toml::to_string(&self.left)?),
            ("master-station".to_string(), toml::to_string(&self.master)?),
        ];
        if scenario.has_slave() {
            v.push(("sim-arm-right".to_string(), toml::to_string(&self.right)?));
            v.push(("slave-station".to_string(), toml::to_string(&self.slave)?));
        }
        Ok(v)
    }

    /// Write `<name>.toml` for each process into `dir`.
    pub fn write(&self, scenario: Scenario, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, text) in self.files(scenario)? {
            let p = dir.join(format!("{name}.toml"));
            std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
        }
        Ok(())
    }
}

/// The binary each process name runs.
pub fn binary_of(name: &str) -> &'static str {
    if name.starts_with("sim-arm") {
        "sim-arm"
    } else if name.starts_with("master") {
        "master-station"
    } else {
        "slave-station"
    }
}
