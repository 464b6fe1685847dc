//! The momentum observer on the running system (issue 19), against the arm simulators' ground
//! truth (the operator's hand on the master, the object on the slave), which a real robot does
//! not have: what the estimates miss, what loop b and loop f on the observer do, and what a
//! model that is not the plant (masses, inertias ±10 %, joint damping ±30 %) changes. The
//! figures are docs/results.md's; the model is the plant unless the test says otherwise.

use analysis::forces::ForceEstimate;
use setup::Scenario;
use test_support::*;

fn estimate<'a>(j: &'a analysis::Summary, station: &str, phase: &str) -> &'a ForceEstimate {
    j.forces
        .iter()
        .find(|f| f.station == station && f.phase == phase)
        .unwrap_or_else(|| panic!("no {station} {phase} estimate in {:?}", j.forces))
}

const OBSERVER: &[&str] = &["loops.b.wrench=observer"];

/// `teleop` with loop b on the paper's estimate (the default): the observer, running beside it,
/// against the quasi-static estimate. 100 Hz: master 0.9 % (quasi-static 45.7 %), slave in
/// contact 8.5 % (39.9 %: the impacts, which a first-order observer lags at 100 Hz); 1 kHz:
/// master 1.1 %, slave 7.0 %.
#[test]
fn the_observer_knows_the_hand_and_the_object() {
    for (hz, master, slave) in [(100.0, 0.02, 0.10), (1000.0, 0.02, 0.08)] {
        let (_, j) = run(Scenario::Teleop, &format!("obs-teleop-{hz}"), &[], |r| r.rate_hz = Some(hz));
        assert!(j.stable);
        let (m, s) = (estimate(&j, "master", "free"), estimate(&j, "slave", "contact"));
        eprintln!("{hz} Hz: master {m:?}\n  slave {s:?}");
        assert!(m.truth_rms_n > 1.0 && m.samples > 1000, "the hand pushes: {m:?}");
        assert!(fig!(m.observer_rel_error) <= master, "{hz} Hz master: {m:?}");
        assert!(fig!(s.observer_rel_error) <= slave, "{hz} Hz slave: {s:?}");
        // the paper's estimate misses by about half, at both rates
        assert!(fig!(m.torque_rel_error) > 0.4 && fig!(s.torque_rel_error) > 0.3, "{m:?} {s:?}");
    }
}

/// Loop b on the observer in all six scenarios at 100 Hz and 1 kHz: stable; eq. 20 exact;
/// the force limit (loop f on the torque estimate, loop b on the observer) peaks at
/// 1.003 × 3 N (100 Hz) and settles within 1 %.
#[test]
fn loop_b_on_the_observer_is_stable_everywhere() {
    for hz in [100.0, 1000.0] {
        for sc in Scenario::ALL {
            let (_, j) = run(sc, &format!("obs-{}-{hz}", sc.name()), OBSERVER, |r| r.rate_hz = Some(hz));
            assert!(j.stable, "{} at {hz} Hz: {:?}", sc.name(), j.stability);
            if sc == Scenario::Stiffness {
                assert!(fig!(j.checks.stiffness_rel_error) < 0.01, "eq. 20 at {hz} Hz: {:?}", j.checks);
            }
            if sc == Scenario::ForceLimit {
                let peak = fig!(j.metrics.slave_contact_force_peak_n);
                let end = fig!(j.checks.force_limit_slave_contact_end_n);
                eprintln!("{hz} Hz force limit: peak {peak:.3} N, end {end:.3} N");
                assert!(peak <= 1.05 * 3.0 && (end - 3.0).abs() <= 0.03, "{peak} {end}");
            }
        }
    }
}

/// A model off the plant (masses and inertias ±10 %, joint damping ±30 %): loop b on the
/// observer stays stable (the blend leaves 30 % of the model's damping to the operator, so a
/// model 30 % too damped still does not feed the arm's velocity back), and the estimate's error
/// grows to what the model's error is: master 27.7 % (damping high) and 15.2 % (low).
#[test]
fn a_model_that_is_not_the_plant() {
    for (m, d, master) in [("1.1", "1.3", 0.30), ("0.9", "0.7", 0.18)] {
        let sets = [
            "loops.b.wrench=observer".to_string(),
            format!("loops.observer.mass_scale={m}"),
            format!("loops.observer.inertia_scale={m}"),
            format!("loops.observer.damping_scale={d}"),
        ];
        let sets: Vec<&str> = sets.iter().map(|s| s.as_str()).collect();
        for sc in [Scenario::Teleop, Scenario::Stiffness, Scenario::ForceLimit] {
            let (_, j) = run(sc, &format!("obs-mis-{m}-{d}-{}", sc.name()), &sets, |_| {});
            assert!(j.stable, "{} with mass {m}, damping {d}: {:?}", sc.name(), j.stability);
            if sc == Scenario::Teleop {
                let e = estimate(&j, "master", "free");
                eprintln!("mass {m}, damping {d}: {e:?}");
                assert!(fig!(e.observer_rel_error) <= master, "{e:?}");
                assert!(fig!(e.observer_rel_error) > 0.05, "a wrong model shows in the estimate: {e:?}");
            }
        }
    }
}
