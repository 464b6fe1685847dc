//! Issue 9's features on the running processes (two sim-arm, master-station, slave-station over
//! Zenoh on loopback, in real time): the scripted clutch sent on its key, motion scaling's
//! stiffness, registration, and the force limit. (The hold after a killed master is in
//! `processes.rs`.) One at a time: four real-time processes need the two cores.

use crate::run;
use deploy::Scenario;
use test_support::*;

fn processes(scenario: Scenario, name: &str, sets: &[&str], duration_s: f64) -> Summary {
    let _serial = crate::serial();
    let (_, j) = run(scenario, name, sets, |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(duration_s);
    });
    assert_eq!(j.driver, setup::Driver::Processes);
    j
}

/// The launcher sends the clutch on `teleop/<session>/cmd/clutch` as `teleop clutch` does; both
/// stations report it in their trace (and status).
#[test]
fn clutch_as_processes() {
    let j = processes(Scenario::Teleop, "p-clutch", &["scenario.clutch=[[20, 21]]"], 30.0);
    check_clutch(&j, "clutch, processes", 1.3);
    let c = &j.clutch.as_ref().expect("clutch figures")[0];
    assert!(c.fault.start_s - 20.0 < 0.05, "the command arrived within 50 ms: {c:?}");
}

/// `teleop.scale = 0.5`: eq. 20's Ke between the master's tool and the slave's over s, and the
/// slave's contact force s times the master's, **under an engagement cap that lasts the run**
/// (`supervision.ramp_s = 1000`): with the cap a transient the scaled set-up oscillates
/// (virtual time: `scaled_stiffness_is_eq20_only_under_a_lasting_cap`; docs/features.md).
#[test]
fn scaled_stiffness_as_processes() {
    let sets = ["teleop.scale=0.5", "supervision.ramp_s=1000"];
    let j = processes(Scenario::Stiffness, "p-scaled", &sets, 20.0);
    within(
        fig!(j.metrics.measured_stiffness_n_per_m),
        fig!(j.metrics.predicted_stiffness_n_per_m),
        0.05,
        "Ke, s = 0.5, processes",
    );
    let (fs, fm) = (fig!(j.checks.stiffness_slave_contact_force_n), fig!(j.checks.stiffness_master_force_n));
    within(fs / fm, 0.5, 0.05, "slave contact / master force, s = 0.5, processes");
}

/// The 90° registration as processes: the pair follows (teleop error in the master's frame).
#[test]
fn registration_as_processes() {
    let q0 = slave_q0_turned(std::f64::consts::FRAC_PI_2);
    let q0s = format!("slave.q0=[{}]", q0.iter().map(|v| format!("{v:.12}")).collect::<Vec<_>>().join(","));
    let j = processes(Scenario::Teleop, "p-reg90", &["teleop.registration.rpy=[0, 0, 1.5707963267948966]", &q0s], 20.0);
    assert!(j.stable, "{:?}", j.stability);
    let e = fig!(j.metrics.teleop_error_rms_m);
    eprintln!("registration 90°, processes: teleop error {:.2} mm", e * 1e3);
    assert!(e < 0.005, "{e}");
}

/// Loop f as processes: the contact force settles at the threshold under twice the push.
#[test]
fn force_limit_as_processes() {
    let j = processes(Scenario::ForceLimit, "p-flimit", &[], 20.0);
    assert!(j.stable, "{:?}", j.stability);
    let peak = fig!(j.metrics.slave_contact_force_peak_n);
    let end = fig!(j.checks.force_limit_slave_contact_end_n);
    eprintln!("force limit 3 N, push 6 N, processes: peak {peak:.3} N, end {end:.3} N");
    assert!((end - 3.0).abs() < 0.05 && peak <= 1.25 * 3.0, "{peak} {end}");
}
