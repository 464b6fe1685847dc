//! The integration tests of the real processes over Zenoh on loopback (and two network
//! namespaces, and the security set-up): one binary, the launcher linked once.

mod clocks;
mod console;
mod console_local;
mod datagrams;
mod drivers;
mod faults;
mod features_processes;
mod fleet;
mod freeze;
mod hosts;
mod launch;
mod mujoco;
mod protocol_client;
mod robots_processes;
mod ros2;
mod security;
mod sweep;

use setup::{RunRequest, Scenario};

/// [`test_support::run_by`] through the launcher (processes when its driver says so).
pub fn run(
    scenario: Scenario,
    name: &str,
    sets: &[&str],
    tweak: impl FnOnce(&mut RunRequest),
) -> (deploy::RunOutput, test_support::Summary) {
    test_support::run_by(deploy::run, scenario, name, sets, tweak)
}

/// The four processes of `teleop` started from a plan of `session` (epoch `epoch`, Unix s), each
/// listening on a free loopback port and connecting to the ones before; the group and the ports.
pub fn four(
    session: &str,
    duration_s: f64,
    epoch: f64,
    out: &std::path::Path,
) -> (deploy::group::ProcessGroup, Vec<u16>) {
    fn text<T: serde::Serialize>(v: &T) -> String {
        toml::to_string(v).unwrap()
    }
    let cfg = deploy::TeleopConfig::default();
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let p = setup::plan::plan(Scenario::Teleop, &cfg, &rig, session, duration_s, epoch).unwrap();
    let mut g = deploy::group::ProcessGroup::new(out).unwrap();
    let ports: Vec<u16> = (0..4).map(|_| deploy::group::free_port().unwrap()).collect();
    g.spawn("sim-arm-left", "sim-arm", &text(&p.left), ports[0], &[]).unwrap();
    g.spawn("master-station", "master-station", &text(&p.master), ports[1], &ports[..1]).unwrap();
    g.spawn("sim-arm-right", "sim-arm", &text(&p.right), ports[2], &ports[..2]).unwrap();
    g.spawn("slave-station", "slave-station", &text(&p.slave), ports[3], &ports[..3]).unwrap();
    (g, ports)
}

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Every test of this binary holds this while it runs: one at a time, as when each file was its
/// own binary (cargo runs binaries one after the other), so that real-time processes do not
/// share the two cores with another test's.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}
