//! The 100 Hz / 1 kHz puzzle (README, *100 Hz against 1 kHz*): the poses the stations exchange
//! are predictions, ahead of the peer by part of a period, so loop a's P term adds feed-forward
//! and the feed-forward in effect is `ff + Kp·T/2`. Virtual time, 28 s of `teleop`; the physical
//! figure is the master's lag (m.s. behind m.r., from the arm simulator's real tool).

use setup::Scenario;
use test_support::*;

/// (stable, master lag RMS in m) of `teleop` at `rate_hz` with loop a's `kp` and `ff`.
fn lag(rate_hz: f64, kp: f64, ff: f64) -> (bool, f64) {
    let (kp, ff) = (format!("loops.a.kp={kp}"), format!("loops.a.feed_forward={ff}"));
    let name = format!("ff-{rate_hz}-{kp}-{ff}");
    let (_, j) = run(Scenario::Teleop, &name, &[&kp, &ff], |r| {
        r.rate_hz = Some(rate_hz);
        r.duration_s = Some(28.0);
    });
    let l = fig!(j.metrics.master_sim_lag_rms_m);
    eprintln!("{rate_hz} Hz, {kp}, {ff}: stable {}, lag {:.2} mm", j.stable, l * 1e3);
    (j.stable, l)
}

/// At 100 Hz the largest stable `ff` falls as `Kp` rises (1.0 at 10, 0.9 at 20, 0.8 at 40): the
/// boundary is on `ff + Kp·T/2`, not on `ff`. At 1 kHz (`Kp·T/2` ≤ 0.02) 1.0 is stable at 40.
#[test]
fn the_stability_boundary_moves_with_kp_t() {
    assert!(lag(100.0, 10.0, 1.0).0, "Kp 10, ff 1.0 (in effect 1.05) is stable at 100 Hz");
    assert!(!lag(100.0, 20.0, 1.0).0, "Kp 20, ff 1.0 (in effect 1.1) is not");
    assert!(lag(100.0, 20.0, 0.9).0, "Kp 20, ff 0.9 (in effect 1.0) is");
    assert!(!lag(100.0, 40.0, 0.9).0, "Kp 40, ff 0.9 (in effect 1.1) is not");
    assert!(lag(100.0, 40.0, 0.8).0, "Kp 40, ff 0.8 (in effect 1.0) is");
    assert!(lag(1000.0, 40.0, 1.0).0, "at 1 kHz Kp 40, ff 1.0 (in effect 1.02) is");
}

/// With the fixed 0.9 the master lags twice as much at 1 kHz as at 100 Hz (measured 3.12 against
/// 1.56 mm); with `ff = 1 − Kp·T/2` at each rate the lag is the same within the README's spread
/// (1.45-1.79 mm across 100 Hz to 1 kHz at Kp 20; 25 % allowed).
#[test]
fn with_ff_by_the_rule_the_lag_does_not_depend_on_the_rate() {
    let (s100, at100) = lag(100.0, 20.0, 0.9);
    let (s1k, fixed) = lag(1000.0, 20.0, 0.9);
    let (r1k, rule) = lag(1000.0, 20.0, 0.99);
    assert!(s100 && s1k && r1k);
    assert!(fixed > 1.8 * at100, "fixed 0.9: {fixed} at 1 kHz against {at100} at 100 Hz");
    within(rule, at100, 0.25, "the rule at 1 kHz against 100 Hz, Kp 20");
    let (a, at100_kp10) = lag(100.0, 10.0, 0.95);
    let (b, rule_kp10) = lag(1000.0, 10.0, 0.995);
    assert!(a && b);
    within(rule_kp10, at100_kp10, 0.25, "the rule at 1 kHz against 100 Hz, Kp 10");
}
