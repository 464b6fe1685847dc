//! The integration tests of the real processes over Zenoh on loopback (and two network
//! namespaces, and the security set-up): one binary, the launcher linked once.

mod console;
mod console_local;
mod drivers;
mod features_processes;
mod fleet;
mod freeze;
mod hosts;
mod launch;
mod protocol_client;
mod robots_processes;
mod ros2;
mod security;
mod sweep;

use setup::{RunRequest, Scenario};

/// [`test_support::run_by`] through the launcher (processes when `in_process` is false).
pub fn run(
    scenario: Scenario,
    name: &str,
    sets: &[&str],
    tweak: impl FnOnce(&mut RunRequest),
) -> (deploy::RunOutput, test_support::Summary) {
    test_support::run_by(deploy::run, scenario, name, sets, tweak)
}

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Every test of this binary holds this while it runs: one at a time, as when each file was its
/// own binary (cargo runs binaries one after the other), so that real-time processes do not
/// share the two cores with another test's.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}
