//! Issue 36: the passivity layer × the delay strategy (`teleop.passivity` × `teleop.delay.strategy`),
//! each pair either stable on the delay grid or refused at start with the reason. `teleop`, 60 s
//! in virtual time, at 0, 50, 200 and 500 ms with 20 % jitter and 5 % loss above 0, seed 1,
//! judged by the verdict on the arm simulators' record. `direct` and `predicted` with `off` or
//! `tdpa` are unstable past their range (docs/delay-and-passivity.md, *Every option*): their
//! range guard hands them to the mediated model there, which is what keeps them stable, and the
//! test says so (the guard's share of the run, 0 within the range).

use setup::Scenario;
use test_support::*;

/// `teleop` with `passivity` × `mode` at `ms` one way (20 % jitter, 5 % loss above 0), seed 1.
fn at(passivity: &str, mode: &str, ms: f64, label: &str) -> analysis::Summary {
    let sets = [format!("teleop.passivity={passivity}"), format!("teleop.delay.strategy={mode}")];
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let (_, s) = run(Scenario::Teleop, &format!("{label}-{passivity}-{mode}-{ms}"), &sets, |r| {
        let noisy = ms > 0.0;
        r.latency_ms = Some(ms);
        r.jitter_ms = Some(if noisy { 0.2 * ms } else { 0.0 });
        r.loss = Some(if noisy { 0.05 } else { 0.0 });
        r.seed = Some(1);
    });
    s
}

#[test]
fn the_channel_layer_is_refused_with_the_local_model_and_says_why() {
    for mode in ["mediated", "predicted"] {
        let sets = ["teleop.passivity=tdpa_channel".to_string(), format!("teleop.delay.strategy={mode}")];
        let e = setup::TeleopConfig::load(None, &sets).map(|_| ()).unwrap_err().to_string();
        eprintln!("{mode}: {e}");
        assert!(e.contains("teleop.passivity") && e.contains("unstable") && e.contains("use tdpa"), "{e}");
    }
    // with the slave's pose as the target it sat on the verdict's bounds: refused too, with
    // the figures
    let sets = ["teleop.passivity=tdpa_channel".to_string(), "teleop.delay.strategy=direct".to_string()];
    let e = setup::TeleopConfig::load(None, &sets).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("not safe at every delay") && e.contains("0.089 J") && e.contains("use tdpa"), "{e}");
    // the control: the stability study's plain scheme runs it
    let study = [sets[0].clone(), sets[1].clone(), "teleop.delay.guard=false".to_string()];
    assert!(setup::TeleopConfig::load(None, &study).is_ok());
}

#[test]
fn the_allowed_pairs_are_stable_on_the_delay_grid() {
    for (passivity, mode) in [("off", "mediated"), ("tdpa", "mediated")] {
        for ms in [0.0, 50.0, 200.0, 500.0] {
            let s = at(passivity, mode, ms, "grid");
            let returned = s.stability.energy.ports_returned_max_j;
            eprintln!(
                "{passivity} × {mode} at {ms} ms: stable {}, {returned:.3} J handed back, teleop error {:.1} mm",
                s.stable,
                fig!(s.metrics.teleop_error_rms_m) * 1e3
            );
            assert!(s.stable, "{passivity} × {mode} at {ms} ms: {:?}", s.stability);
        }
    }
}

#[test]
fn the_guarded_modes_are_stable_on_the_delay_grid_through_their_guard() {
    for (passivity, mode) in [("off", "direct"), ("tdpa", "direct"), ("off", "predicted"), ("tdpa", "predicted")] {
        for ms in [0.0, 50.0, 200.0, 500.0] {
            let s = at(passivity, mode, ms, "guard");
            let returned = s.stability.energy.ports_returned_max_j;
            let (share, first) = (s.delay.guard_share, s.delay.guard_first_s);
            eprintln!(
                "{passivity} × {mode} at {ms} ms: stable {}, {returned:.3} J handed back, guard on {:.0} % of the run from {first:?} s",
                s.stable,
                100.0 * share
            );
            assert!(s.stable, "{passivity} × {mode} at {ms} ms: {:?}", s.stability);
            // within the range the guard does nothing; past it, it is what acts
            let range = if mode == "direct" { 20.0 } else { 50.0 };
            if ms == 0.0 {
                assert_eq!(share, 0.0, "{passivity} × {mode} at 0 ms");
            } else if ms > range {
                assert!(share > 0.9, "{passivity} × {mode} at {ms} ms: guard on {share}");
            }
        }
    }
}
