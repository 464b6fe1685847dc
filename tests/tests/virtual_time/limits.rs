//! Issue 36: the slave's constraints hold under delay, in the default delay strategy (`mediated`,
//! the local model on above 10 ms). `force-limit` (a 3 N limit, the operator pushing 6 N) and
//! `fixture` at 0, 20, 50, 100 and 200 ms, with 20 % jitter and 5 % loss above 0, judged on the
//! arm simulator's contact force and the fixture's deviation (ground truth). Before the fix the
//! limit was lost as soon as the local model switched in: 6.0 N at the end, 1.16 J handed back
//! at 20 ms. 500 ms is not met yet (docs/features.md, *Force limit*). The last test runs both in
//! `direct` and `predicted` too.

use setup::Scenario;
use test_support::*;

const DELAYS_MS: [f64; 5] = [0.0, 20.0, 50.0, 100.0, 200.0];

fn at(latency_ms: f64) -> impl FnOnce(&mut setup::RunRequest) {
    move |r| {
        let noisy = latency_ms > 0.0;
        r.latency_ms = Some(latency_ms);
        r.jitter_ms = Some(if noisy { 0.2 * latency_ms } else { 0.0 });
        r.loss = Some(if noisy { 0.05 } else { 0.0 });
        r.seed = Some(1);
    }
}

#[test]
fn the_force_limit_holds_at_every_delay() {
    for ms in DELAYS_MS {
        let (_, s) = run(Scenario::ForceLimit, &format!("flimit-{ms}"), &[], at(ms));
        let (end, peak) = (fig!(s.checks.force_limit_slave_contact_end_n), fig!(s.metrics.slave_contact_force_peak_n));
        let returned = s.stability.energy.ports_returned_max_j;
        eprintln!("force limit 3 N at {ms} ms: end {end:.3} N, peak {peak:.3} N, {returned:.3} J handed back");
        assert!(s.stable, "{ms} ms: {:?}", s.stability);
        assert!((end - 3.0).abs() <= 0.03, "{ms} ms: the contact ends at {end} N");
        // at 0 ms the quasi-static estimate lets the ramping push run 20 % over (features.md);
        // with the local model on, the slave meets the object through it
        let bound = if ms == 0.0 { 1.25 } else { 1.1 };
        assert!(peak <= bound * 3.0, "{ms} ms: peak {peak} N");
        assert!((fig!(s.checks.force_limit_master_hand_end_n) - 6.0).abs() < 0.01, "{ms} ms: the operator pushes on");
    }
}

#[test]
fn the_fixture_holds_at_every_delay() {
    for ms in DELAYS_MS {
        let (_, s) = run(Scenario::Fixture, &format!("fixture-{ms}"), &[], at(ms));
        let dev = fig!(s.metrics.fixture_deviation_max_m);
        eprintln!("fixture at {ms} ms: deviation {:.2} mm", dev * 1e3);
        assert!(s.stable, "{ms} ms: {:?}", s.stability);
        assert!(dev < 0.005, "{ms} ms: deviation {dev} m");
    }
}

/// The same constraints in the other delay strategies (`direct`, `predicted`, with their range guard,
/// which hands them to the mediated model past 20 and 50 ms): the force limit's end within 1 %
/// and its peak within 1.1× (1.25× at 0 ms, as above), the fixture within 5 mm.
#[test]
fn the_constraints_hold_in_every_delay_mode() {
    for mode in ["direct", "predicted"] {
        for ms in [0.0, 20.0, 50.0, 200.0] {
            let set = format!("teleop.delay.strategy={mode}");
            let (_, s) = run(Scenario::ForceLimit, &format!("flimit-{mode}-{ms}"), &[set.as_str()], at(ms));
            let (end, peak) =
                (fig!(s.checks.force_limit_slave_contact_end_n), fig!(s.metrics.slave_contact_force_peak_n));
            let guard = s.delay.guard_share;
            eprintln!("force limit, {mode} at {ms} ms: end {end:.3} N, peak {peak:.3} N, guard {guard:.2}");
            assert!(s.stable, "{mode} at {ms} ms: {:?}", s.stability);
            assert!((end - 3.0).abs() <= 0.03, "{mode} at {ms} ms: the contact ends at {end} N");
            let bound = if ms == 0.0 { 1.25 } else { 1.1 };
            assert!(peak <= bound * 3.0, "{mode} at {ms} ms: peak {peak} N");
            let (_, s) = run(Scenario::Fixture, &format!("fixture-{mode}-{ms}"), &[set.as_str()], at(ms));
            let dev = fig!(s.metrics.fixture_deviation_max_m);
            eprintln!("fixture, {mode} at {ms} ms: deviation {:.2} mm, guard {:.2}", dev * 1e3, s.delay.guard_share);
            assert!(s.stable, "{mode} at {ms} ms: {:?}", s.stability);
            assert!(dev < 0.005, "{mode} at {ms} ms: deviation {dev} m");
        }
    }
}
