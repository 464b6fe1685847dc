//! Issue 36: an engagement never yanks an arm. A registration turned 90° about z (a camera
//! frame turned, the slave's wrist left where it was) at 0 ms and at 200 ms ± 40 ms with 5 %
//! loss: the master takes the orientation between the two tools as an offset and turns it back
//! to the registration's at `supervision.align_max_turn` (`Aligning`), and the engagement caps
//! the simulated tools' angular speed as well as their speed. Judged on the arm simulators'
//! own record (`*_tool_*`, ground truth): stable, at most 0.05 J handed back, and neither real
//! tool moving more than 5 mm beyond what it does in the same run unturned (the operator's
//! hand is the same) in the first second of its engagement. The control: an alignment so fast
//! it is a jump (`align_max_turn` and `ramp_max_turn` 100 rad/s) fails the same bound.

use setup::Scenario;
use test_support::*;

const TURNED: &str = "teleop.registration.rpy=[0, 0, 1.5707963267948966]";

/// How far a real tool (the arm simulator's record) gets from where it was when its station
/// engaged (its mode left `alone`), in the first second after.
fn first_second_motion(tr: &station::trace::Trace, side: &str) -> (f64, f64) {
    let (t, mode, p) = (tr.col("t"), tr.col(&format!("{side}_mode")), v3(tr, &format!("{side}_tool")));
    let k0 = (0..t.len()).find(|k| mode[*k] != 0.0).unwrap_or_else(|| panic!("{side} never engaged"));
    let moved = (k0..t.len()).take_while(|k| t[*k] <= t[k0] + 1.0).map(|k| (p[k] - p[k0]).norm()).fold(0.0, f64::max);
    (t[k0], moved)
}

struct Engagement {
    stable: bool,
    returned_j: f64,
    beyond_m: [f64; 2],
    aligned: bool,
}

/// The channel: one-way latency and jitter (ms) and loss.
type Channel = (f64, f64, f64);

fn engage(name: &str, (latency, jitter, loss): Channel, extra: &[&str]) -> Engagement {
    let set_up = |r: &mut setup::RunRequest| {
        r.duration_s = Some(20.0);
        (r.latency_ms, r.jitter_ms, r.loss, r.seed) = (Some(latency), Some(jitter), Some(loss), Some(1));
    };
    let (plain, _) = run(Scenario::Teleop, &format!("{name}-plain"), &[], set_up);
    let sets: Vec<&str> = extra.iter().copied().chain([TURNED]).collect();
    let (out, s) = run(Scenario::Teleop, name, &sets, set_up);
    let mut beyond_m = [0.0; 2];
    for (i, side) in ["m", "s"].into_iter().enumerate() {
        let ((te, turned), (_, unturned)) =
            (first_second_motion(&out.trace, side), first_second_motion(&plain.trace, side));
        beyond_m[i] = turned - unturned;
        eprintln!(
            "{name}: {side} engages at {te:.2} s; its real tool moves {:.1} mm in the first second (unturned {:.1} mm)",
            turned * 1e3,
            unturned * 1e3
        );
    }
    // the master's mode went through `aligning` (5) and came out of it
    let mode = out.trace.col("m_mode");
    let aligned = mode.contains(&5.0) && mode.last() == Some(&2.0);
    let returned_j = s.stability.energy.ports_returned_max_j;
    eprintln!("{name}: stable {}, {returned_j:.4} J handed back, aligned {aligned}", s.stable);
    Engagement { stable: s.stable, returned_j, beyond_m, aligned }
}

fn assert_gentle(e: &Engagement, what: &str) {
    assert!(e.stable, "{what}: unstable");
    assert!(e.returned_j <= 0.05, "{what}: {} J handed back", e.returned_j);
    assert!(e.beyond_m.iter().all(|b| *b < 0.005), "{what}: tools moved {:?} m beyond the unturned run", e.beyond_m);
    assert!(e.aligned, "{what}: the master never went through aligning to engaged");
}

#[test]
fn a_turned_registration_engages_without_a_yank_at_0_ms() {
    assert_gentle(&engage("turned-0", (0.0, 0.0, 0.0), &[]), "0 ms");
    // the control: the alignment and the engagement's turn both as good as a jump
    let jump =
        engage("turned-0-jump", (0.0, 0.0, 0.0), &["supervision.align_max_turn=100", "supervision.ramp_max_turn=100"]);
    assert!(
        jump.beyond_m[1] > 0.005 || jump.returned_j > 0.05,
        "an alignment and a turn at 100 rad/s must yank the slave: {:?} m, {} J",
        jump.beyond_m,
        jump.returned_j
    );
}

#[test]
fn a_turned_registration_engages_without_a_yank_at_200_ms_with_jitter_and_loss() {
    assert_gentle(&engage("turned-200", (200.0, 40.0, 0.05), &[]), "200 ms ± 40 ms, 5 % loss");
}

/// After a clutch the master re-indexes (translation and orientation, the operator's offset):
/// with the registration turned the pair re-engages under the cap, the slave held still while
/// clutched, and nothing is handed back.
#[test]
fn a_turned_registration_re_engages_after_a_clutch_without_a_yank() {
    let (out, s) =
        run(Scenario::Teleop, "turned-clutch", &[TURNED, "scenario.clutch=[[20, 21]]"], |r| r.duration_s = Some(30.0));
    check_clutch(&out.summary, "turned registration, clutch", 1.0);
    assert!(
        s.stability.energy.ports_returned_max_j <= 0.05,
        "{} J handed back",
        s.stability.energy.ports_returned_max_j
    );
}

/// With the fixture, which holds the slave's orientation, a turned registration's alignment keeps
/// the offset it takes instead of turning the master round against the hand (2.87 J handed back
/// at 0 ms before, unstable). 60 s at 0 and 50 ms (20 % jitter, 5 % loss), seed 1: stable, at
/// most 0.05 J, the fixture's deviation under 5 mm (the arm simulators' record).
#[test]
fn a_turned_registration_with_the_fixture_does_not_fight_it() {
    for ms in [0.0, 50.0] {
        let (_, s) = run(Scenario::Fixture, &format!("turned-fixture-{ms}"), &[TURNED], |r| {
            r.latency_ms = Some(ms);
            r.jitter_ms = Some(0.2 * ms);
            r.loss = Some(if ms > 0.0 { 0.05 } else { 0.0 });
            r.seed = Some(1);
        });
        let (returned, dev) = (s.stability.energy.ports_returned_max_j, fig!(s.metrics.fixture_deviation_max_m));
        eprintln!("turned fixture at {ms} ms: stable {}, {returned:.3} J, deviation {:.2} mm", s.stable, dev * 1e3);
        assert!(s.stable, "{ms} ms: {:?}", s.stability);
        assert!(returned <= 0.05 && dev < 0.005, "{ms} ms: {returned} J, {dev} m");
    }
}
