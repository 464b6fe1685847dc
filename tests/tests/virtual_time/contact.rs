//! Issue 40's contact transparency figures (`summary.contact`, analysis::transparency) on the
//! arm simulators' record, where the scheme is transparent by the paper (0 ms): the baseline
//! docs/results.md reports. The figure's arithmetic is analysis::transparency's unit tests; here
//! it meets a run.

use setup::Scenario;
use test_support::*;

/// `teleop` at 0 ms, no loss: the slave touches the object on each circle from about 40 s. Along the
/// normal the operator feels 1.25× what the slave applies (the master's free-motion drag adds to
/// the contact), an RMS error of 0.35 of the object's RMS force; with no delay the aligned pair
/// is the same pair. Both within 0.05 of the documented figure.
#[test]
fn teleop_at_0_ms_has_the_documented_contact_figures() {
    let (_, j) = run(Scenario::Teleop, "contact-teleop-0", &[], |_| {});
    let c = j.contact.expect("an object and a hand: contact figures");
    eprintln!("{c:?}");
    assert!(c.samples > 300, "{c:?}");
    assert!((fig!(c.felt_over_applied) - 1.25).abs() < 0.05, "{c:?}");
    assert!((fig!(c.rms_error_rel) - 0.35).abs() < 0.05, "{c:?}");
    assert_eq!(c.lag_s, 0.0);
    assert_eq!(c.aligned_felt_over_applied, c.felt_over_applied);
}

/// A scaled pair keeps the contact figures, in the master's coordinates: `teleop.scale = 0.8`
/// with the object moved in by the scale (6.4 cm, so that the slave's circles meet it as the
/// unscaled pair's meet it at 8 cm) reads the unscaled pair's figures within 0.05. The
/// slave's force is divided by the scale (position-position renders `f_s = s f_m`); a figure
/// that did not divide it would read 0.8× the ratio (about 1.0 for 1.25).
#[test]
fn a_scaled_pair_keeps_the_contact_figures_at_0_ms() {
    let (_, plain) = run(Scenario::Teleop, "contact-teleop-0-plain", &[], |_| {});
    let (_, scaled) =
        run(Scenario::Teleop, "contact-teleop-0-scaled", &["teleop.scale=0.8", "object.point=[0.064, 0, 0]"], |_| {});
    let (p, s) = (plain.contact.expect("contact figures"), scaled.contact.expect("contact figures"));
    eprintln!("plain {p:?}\nscaled {s:?}");
    assert!(scaled.stable && s.samples > 300, "{s:?}");
    assert!((fig!(s.felt_over_applied) - fig!(p.felt_over_applied)).abs() < 0.05, "{s:?} against {p:?}");
    assert!((fig!(s.rms_error_rel) - fig!(p.rms_error_rel)).abs() < 0.05, "{s:?} against {p:?}");
}

/// `stiffness` at 0 ms: the 2 N push on the master is the steady force the slave applies (eq. 20
/// at rest, 2.00 N), the first touch overshoots to 1.8× of it and is within 5 % 0.8 s after the
/// touch; the object is the rig's, placed along the push (`setup::rig::slave_object_normal`),
/// not the configured one.
#[test]
fn stiffness_at_0_ms_settles_at_the_push() {
    let (_, j) = run(Scenario::Stiffness, "contact-stiffness-0", &[], |_| {});
    let c = j.contact.expect("contact figures");
    eprintln!("{c:?}");
    assert!((fig!(c.steady_n) - 2.0).abs() < 0.02, "{c:?}");
    assert!((fig!(c.felt_over_applied) - 1.0).abs() < 0.02, "{c:?}");
    assert!((fig!(c.first_peak_over_steady) - 1.78).abs() < 0.1, "{c:?}");
    assert!(fig!(c.settle_s) < 1.5, "{c:?}");
}

/// `stiffness` at 500 ms (the 2 N push from the start, 20 s): the master holds until its first
/// engagement (`Station::hold_until_paired`), so the push no longer carries it 375 mm before the
/// slave's first pose, and the slave is not pulled that deep into the object. The master's real
/// tool (the simulator's) moves less than 10 mm while it holds, and the slave's steady force is
/// within 2.5× the push: 4.1 N on this tree, where the master that free-flew made the slave press
/// 45 N (docs/results.md). The verdict is reported, not asserted: 0.10 J handed back against
/// the bound of 0.1 J, a miss.
#[test]
fn stiffness_at_500_ms_the_master_holds_until_it_is_paired() {
    let (out, j) = run(Scenario::Stiffness, "contact-stiffness-500", &[], |r| r.latency_ms = Some(500.0));
    let tr = &out.trace;
    let (t, held) = (tr.col("t"), tr.col("m_holding"));
    let x = [tr.col("m_real_x"), tr.col("m_real_y"), tr.col("m_real_z")];
    let at = |k: usize| nalgebra::Vector3::new(x[0][k], x[1][k], x[2][k]);
    let rows: Vec<usize> = (0..t.len()).take_while(|k| held[*k] > 0.5).collect();
    assert!(rows.len() > 10, "the master held before it engaged at 500 ms: {} rows", rows.len());
    let moved = rows.iter().map(|k| (at(*k) - at(0)).norm()).fold(0.0, f64::max);
    assert!(held.iter().skip(rows.len()).all(|h| *h < 0.5), "the master never holds once paired");
    let c = j.contact.expect("contact figures");
    eprintln!(
        "stiffness at 500 ms: held {:.2} s, moved {:.1} mm meanwhile; {c:?}; stable {} ({:.3} J handed back)",
        t[rows.len()],
        moved * 1e3,
        j.stable,
        j.stability.energy.ports_returned_max_j
    );
    assert!(moved < 0.010, "the master moved {moved} m while it held");
    assert!(fig!(c.steady_n) < 2.5 * 2.0, "{c:?}");
}
