//! Other arms as processes (issue 24): the Panda pair's five scenarios at 500 Hz (two sim-arm,
//! master-station, slave-station over Zenoh on loopback, in real time; 1 kHz is the ignored
//! test below), and the Panda master of the PR2 slave. One at a time.

use crate::run;
use deploy::Scenario;
use test_support::*;

/// The object 5 cm ahead (`virtual_time::robots`: the Panda master lags the hand under its D term).
const PANDA_PAIR: [&str; 5] = [
    "master.robot=panda",
    "slave.robot=panda",
    "object.point=[0.05, 0, 0]",
    "scenario.teleop_contact_s=15",
    "scenario.fixture_contact_s=15",
];

/// One scenario of the Panda pair as processes, with `extra` settings; `None` when the host did
/// not keep the rate during the run (a station `Overloaded`: it held the pair, so the run's
/// figures are the hold's, not the arm's), said by name.
fn panda_processes(sc: Scenario, rate_hz: f64, duration_s: f64, extra: &[&str]) -> Option<Summary> {
    let _serial = crate::serial();
    let sets = [&PANDA_PAIR[..], extra].concat();
    let (_, j) = run(sc, &format!("p-panda-{}-{rate_hz}", sc.name()), &sets, |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(duration_s);
        r.rate_hz = Some(rate_hz);
    });
    assert_eq!(j.driver, setup::Driver::Processes);
    let t = &j.timing;
    let overloaded = [&t.master, &t.slave].iter().flat_map(|s| s.as_ref()).map(|s| s.overloaded_cycles).sum::<u64>();
    if overloaded > 0 {
        eprintln!(
            "NOT JUDGED: panda {} as processes at {rate_hz} Hz: the host did not keep up (the stations held on {overloaded} cycles)",
            sc.name()
        );
        return None;
    }
    eprintln!(
        "panda {} as processes at {rate_hz} Hz: stable {}; loop b clipped on {} master cycles; controller step p99 {:.0} µs",
        sc.name(),
        j.stable,
        j.loop_b.master_clip_cycles,
        t.controller_step_us_p99
    );
    assert!(j.stable, "panda {} as processes at {rate_hz} Hz: {:?}", sc.name(), j.stability);
    Some(j)
}

fn panda_five(rate_hz: f64) {
    // the host's wake-up latency, measured before, not the run's own overload counters
    let serial = crate::serial();
    match host_keeps_up(rate_hz) {
        Ok(p99) => eprintln!("the host wakes a 1 ms sleep {p99:.0} µs late (p99): running at {rate_hz} Hz"),
        Err(why) => {
            test_needs::not_judged(&format!(
                "the Panda pair as processes at {rate_hz} Hz (stable, eq. 16, eq. 20): {why}"
            ));
            return;
        }
    }
    drop(serial);
    panda_processes(Scenario::Backdrive, rate_hz, 10.0, &[]);
    // contact from 15 s, not 30 and 50 (the circles have reached their radius by 3 s)
    for (sc, d) in [(Scenario::Teleop, 25.0), (Scenario::Fixture, 25.0)] {
        if let Some(j) = panda_processes(sc, rate_hz, d, &[]) {
            eprintln!(
                "panda {} as processes: teleop error {:.2} mm",
                sc.name(),
                fig!(j.metrics.teleop_error_rms_m) * 1e3
            );
            assert!(fig!(j.metrics.slave_contact_force_peak_n) > 1.0, "{}: the slave touched the object", sc.name());
        }
    }
    // eq. 16 on the arm's explicit PD torque: without the setpoint's lead (issue 40,
    // `loops.b.d_compensation`), as `virtual_time::robots` asserts it; with the lead the figure
    // from the torques misses the wrist's implicit D (docs/robot-profiles.md)
    if let Some(a) = panda_processes(Scenario::Admittance, rate_hz, 1.0, &["loops.b.d_compensation=0"]) {
        eq16_within(&a, 0.01, &format!("panda eq. 16 without the lead, processes at {rate_hz} Hz"));
    }
    if let Some(s) = panda_processes(Scenario::Stiffness, rate_hz, 20.0, &[]) {
        eq20_within(&s, 0.01, &format!("panda eq. 20, processes at {rate_hz} Hz"));
    }
}

#[test]
fn the_panda_pair_as_processes_at_500_hz() {
    panda_five(500.0);
}

/// The FCI's own rate. Ignored: on two shared cores four 1 kHz processes fall behind when the
/// host is busy (docs/robot-profiles.md); run by hand with `--ignored`.
#[test]
#[ignore]
fn the_panda_pair_as_processes_at_1_khz() {
    panda_five(1000.0);
}

/// The Panda master of the PR2 slave, motion scaled by the reaches, at the PR2's 100 Hz.
#[test]
fn the_mixed_pair_as_processes() {
    let _serial = crate::serial();
    let (_, j) = run(Scenario::Teleop, "p-mixed", &["master.robot=panda", "teleop.scale=reach"], |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(10.0);
    });
    assert!(j.stable, "the mixed pair as processes: {:?}", j.stability);
    eprintln!("the mixed pair as processes: teleop error {:.2} mm", fig!(j.metrics.teleop_error_rms_m) * 1e3);
    assert!(fig!(j.metrics.teleop_error_rms_m) < 0.01);
}
