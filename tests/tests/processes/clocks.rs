//! Two hosts whose clocks disagree, as processes (issue 37): the slave site's arm and station
//! run on an epoch shifted by `channel.slave_clock_ms` (`setup::plan`), as a host whose clock
//! is that far ahead would, with 0 or 150 ms of real (injected) delay each way. The master
//! measures the delay from the round trip (`station::round_trip`), not from the two clocks.
//!
//! The truth is the run with agreeing clocks on the same delay: on one host its stamps share
//! the epoch, so its measured delay is the poses' real age (plus the wait for the receiver's
//! step, which the clocks do not change). Each shifted run must measure within 10 ms of it,
//! switch the delay's local model on exactly when the agreeing run does (on at 150 ms, off at
//! 0), be stable, and estimate an offset within 10 ms of the shift (the control: the stamps
//! really were that far apart). One run per shift: +150 and -150 ms at 150 ms of delay, +1 s
//! and -1 s at none (the virtual-time test runs all eight).

use crate::run;
use deploy::Scenario;
use test_support::*;

fn at(name: &str, latency_ms: f64, slave_clock_ms: f64) -> Summary {
    let set = format!("channel.slave_clock_ms={slave_clock_ms}");
    let (_, j) = run(Scenario::Teleop, name, &[&set], |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(12.0);
        r.latency_ms = Some(latency_ms);
    });
    assert_eq!(j.driver, setup::Driver::Processes);
    j
}

#[test]
fn the_delay_is_measured_whatever_the_hosts_clocks_say() {
    let _serial = crate::serial();
    for (lat, shifts) in [(150.0, [150.0, -150.0]), (0.0, [1000.0, -1000.0])] {
        let agree = at(&format!("p-clocks-{lat}-0"), lat, 0.0);
        let truth = fig!(agree.delay.master_delay_estimate_ms);
        let on = agree.delay.delay_on_share;
        eprintln!("{lat} ms, clocks agreeing: measured {truth:.1} ms, model on {on:.3}");
        assert!(agree.stable, "{lat} ms, agreeing: {:?}", agree.stability);
        assert!(if lat > 0.0 { on > 0.5 } else { on == 0.0 }, "{lat} ms, agreeing: model on {on}");
        for theta in shifts {
            let j = at(&format!("p-clocks-{lat}-{theta}"), lat, theta);
            let est = fig!(j.delay.master_delay_estimate_ms);
            let off = fig!(j.delay.master_clock_offset_ms);
            let share = j.delay.delay_on_share;
            eprintln!(
                "{lat} ms, slave clock {theta:+} ms: measured {est:.1} ms, offset {off:.1} ms, rtt {:?} ms, \
                 model on {share:.3}, stable {}",
                j.delay.master_rtt_ms, j.stable
            );
            assert!(j.stable, "{lat} ms, {theta} ms: {:?}", j.stability);
            assert!((est - truth).abs() <= 10.0, "{lat} ms, {theta} ms: measured {est} ms, agreeing {truth} ms");
            assert!((off - theta).abs() <= 10.0, "{lat} ms, {theta} ms: offset {off} ms");
            assert!(
                (share > 0.5) == (on > 0.5) && (share == 0.0) == (on == 0.0),
                "{lat} ms, {theta} ms: model on {share} vs {on}"
            );
        }
    }
}
