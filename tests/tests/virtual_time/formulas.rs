//! The paper's formulas on the running system (virtual time): eq. 16 (admittance) and eq. 20
//! (static stiffness of the teleoperation pair), at Table I and at other gains.

use setup::Scenario;
use test_support::*;

#[test]
fn admittance_eq16_at_table_one() {
    let (_, j) = run(Scenario::Admittance, "adm-default", &[], |_| {});
    // the README: 0.049994 m/(s·N), within 0.1 %
    within(
        fig!(j.metrics.measured_admittance_m_per_s_per_n),
        fig!(j.metrics.predicted_admittance_m_per_s_per_n),
        0.001,
        "eq. 16, Kp = 0.05",
    );
    assert!((fig!(j.metrics.predicted_admittance_m_per_s_per_n) - 0.05).abs() < 1e-12);
    assert!(j.checks.admittance_samples.unwrap() >= 5, "enough samples: {:?}", j.checks);
    // against the hand's impulse (the physical input, not the controller's wrench): the
    // operator's push reaches the controller only in part while the arm settles, so the
    // simulated tool closes less gap per newton-second than 𝒦p, never more
    let hand = fig!(j.metrics.measured_admittance_hand_m_per_s_per_n);
    eprintln!("eq. 16 against the hand's impulse: {hand:.5} m/(s·N)");
    assert!(hand > 0.0 && hand < 0.05 * 1.05, "{hand}");
    assert!(fig!(j.checks.admittance_hand_end_speed_mps) < 1e-3, "the arm has come to rest");
}

#[test]
fn admittance_eq16_follows_changed_kp() {
    for kp in ["0.02", "0.035"] {
        let (_, j) =
            run(Scenario::Admittance, &format!("adm-{kp}"), &[&format!("loops.b.admittance_lin={kp}")], |_| {});
        let predicted = fig!(j.metrics.predicted_admittance_m_per_s_per_n);
        assert_eq!(predicted, kp.parse::<f64>().unwrap());
        // the README: within 0.1 %
        within(fig!(j.metrics.measured_admittance_m_per_s_per_n), predicted, 0.001, &format!("eq. 16, Kp = {kp}"));
    }
}

/// 𝒦p = 0.1 makes Kp,b·dt > 1 at 100 Hz (clipped); at 1 kHz the loop is fast enough to follow.
#[test]
fn admittance_eq16_high_gain_at_1khz() {
    let (_, j) = run(Scenario::Admittance, "adm-1k", &["loops.b.admittance_lin=0.1", "arm.physics_hz=2000"], |r| {
        r.rate_hz = Some(1000.0)
    });
    within(fig!(j.metrics.measured_admittance_m_per_s_per_n), 0.1, 0.05, "eq. 16, Kp = 0.1 at 1 kHz");
    assert_eq!(j.loop_b.master_clip_cycles, 0);
}

#[test]
fn stiffness_eq20_at_table_one() {
    let (_, j) = run(Scenario::Stiffness, "stiff-default", &[], |_| {});
    assert_eq!(fig!(j.metrics.predicted_stiffness_n_per_m), 400.0);
    // the README: 400.000 N/m
    within(fig!(j.metrics.measured_stiffness_n_per_m), 400.0, 1e-4, "eq. 20 at Table I");
    // the force measured from the master's joint torques is the force the hand applies
    let f = fig!(j.checks.stiffness_master_force_n);
    assert!((f - 2.0).abs() < 0.02, "master balanced force {f} N vs 2 N applied");
    assert!(j.stable);
}

#[test]
fn stiffness_eq20_follows_gains_and_weights() {
    let cases: [(&[&str], f64); 3] = [
        (&["loops.a.kp=10", "loops.a.weight=2", "loops.b.weight=1.5"], 10.0 * 4.0 / (0.05 * 2.25)),
        (&["loops.a.kp=12"], 12.0 / 0.05),
        (&["loops.b.admittance_lin=0.04", "scenario.stiffness_axis=z", "scenario.stiffness_force_n=1.5"], 20.0 / 0.04),
    ];
    for (i, (sets, want)) in cases.iter().enumerate() {
        let (_, j) = run(Scenario::Stiffness, &format!("stiff-{i}"), sets, |_| {});
        let predicted = fig!(j.metrics.predicted_stiffness_n_per_m);
        assert!((predicted - want).abs() < 1e-9 * want, "{sets:?}: predicted {predicted} vs formula {want}");
        // the README: within 0.01 %
        within(fig!(j.metrics.measured_stiffness_n_per_m), predicted, 1e-4, &format!("eq. 20 with {sets:?}"));
    }
}

/// The printed method (loop b from the pose difference, eq. 17) is offered and named in the
/// summary. It holds eq. 20 for a small push, where the first-order wrench guess is good; at a
/// 2 N push it misses (equations.md §4) and at 3 N it oscillates, while the torque-driven loop b
/// still holds.
#[test]
fn pose_mode_holds_for_small_pushes_only() {
    let (_, small) = run(
        Scenario::Stiffness,
        "stiff-pose-small",
        &["loops.b.wrench=pose", "scenario.stiffness_force_n=0.9"],
        |_| {},
    );
    assert_eq!(small.loop_b.wrench, "pose");
    assert!(small.stable);
    // the README: 399.6 N/m at 0.9 N
    within(fig!(small.metrics.measured_stiffness_n_per_m), 400.0, 0.002, "eq. 20, pose mode, 0.9 N");
    let (_, big) = run(Scenario::Stiffness, "stiff-pose-big", &["loops.b.wrench=pose"], |_| {});
    let (_, exact) = run(Scenario::Stiffness, "stiff-torque-big", &["loops.b.wrench=torque"], |_| {});
    let err = |j: &Summary| (fig!(j.metrics.measured_stiffness_n_per_m) - 400.0).abs() / 400.0;
    eprintln!(
        "2 N push: pose mode error {:.1} % (stable {}), torque mode {:.4} %",
        err(&big) * 100.0,
        big.stable,
        err(&exact) * 100.0
    );
    assert!(err(&exact) < 0.01 && err(&big) > 10.0 * err(&exact));
    // the README: at 2 N the printed eq. 17 is 45 % off but holds; at 3 N it goes unstable
    // (a growing oscillation handing energy back), while the exact wrench holds 400 N/m
    assert!(err(&big) > 0.3, "{}", err(&big));
    let (_, pose3) =
        run(Scenario::Stiffness, "stiff-pose-3", &["loops.b.wrench=pose", "scenario.stiffness_force_n=3"], |_| {});
    let (_, exact3) = run(Scenario::Stiffness, "stiff-torque-3", &["scenario.stiffness_force_n=3"], |_| {});
    assert!(!pose3.stable, "{:?}", pose3.stability);
    assert!(exact3.stable, "{:?}", exact3.stability);
    within(fig!(exact3.metrics.measured_stiffness_n_per_m), 400.0, 1e-4, "eq. 20, torque mode, 3 N");
}

/// `stable` is computed from the run: a set-up found to oscillate (teleoperation weaker than
/// backdrivability, w_a < w_b, with the slave held by the object) is reported unstable. Without
/// the engagement ramp (`ramp_s = 0`) it reaches 27 m/s². Before issue 20 the cap, which never
/// lifted, held the oscillation at 2.3 m/s² RMS, under the 5 m/s² limit; now the cap lifts after
/// its ramp and the run reaches 22.6 m/s². The oscillation bound and the energy handed back at
/// the ports catch it either way.
#[test]
fn stability_verdict_can_fail() {
    let (_, j) = run(Scenario::Stiffness, "stiff-unstable", &["loops.a.weight=0.5", "supervision.ramp_s=0"], |_| {});
    assert!(!j.stable, "{:?}", j.stability);
    assert!(j.stability.max_tool_accel_rms_mps2 > 5.0);
    let (_, capped) = run(Scenario::Stiffness, "stiff-unstable-capped", &["loops.a.weight=0.5"], |_| {});
    let s = &capped.stability;
    assert!(!capped.stable, "{s:?}");
    // the cap lifts after its ramp now: it no longer holds the oscillation under the limit
    assert!(s.max_tool_accel_rms_mps2 > 5.0, "{s:?}");
    assert!(s.oscillation_max_m > 0.005, "{s:?}");
    assert!(s.energy.ports_returned_max_j > 0.1, "{s:?}");
}

/// Backdrivability as the operator feels it (Fig. 4): the hand's force against the real tool's
/// velocity. The arm's own joint damping dominates (the controller's lag force is 1 % of the
/// hand's); a 10 ms setpoint delay adds to it.
#[test]
fn backdrive_apparent_damping() {
    let (_, j) = run(Scenario::Backdrive, "bd", &[], |_| {});
    let (_, late) = run(Scenario::Backdrive, "bd-late", &["arm.setpoint_delay_ms=10"], |_| {});
    let (b, b_late) = (fig!(j.metrics.backdrive_damping_n_s_per_m), fig!(late.metrics.backdrive_damping_n_s_per_m));
    eprintln!("apparent damping {b:.2} N·s/m, with 10 ms setpoint delay {b_late:.2}");
    assert!(b > 0.0 && b_late > b, "{b} {b_late}");
    assert!(fig!(j.metrics.master_force_peak_n) < 0.05 * fig!(j.metrics.backdrive_hand_force_rms_n));
}

/// Motion scaling in contact. With the engagement cap a transient (issue 20), `stiffness` with
/// `teleop.scale` 0.5 or 0.2 is unstable at 0 ms (85 mm and 177 mm of oscillation): the figures
/// this test asserted before (eq. 20 within 5 % in the master's coordinates, the slave's force
/// s times the master's) held only under a cap that never lifted. Under a cap that lasts the
/// whole run they come back (400 N/m), and the verdict judges no row. The slave's force over the
/// master's was 0.49 there too; since the master's cap bounds only its motion beyond its real
/// tool's (issue 36's fault matrix: a whole cap held the operator back), the master under the
/// lasting cap is not held still and it reads 0.549, printed, not asserted. Not fixed
/// (docs/features.md).
#[test]
fn scaled_stiffness_is_eq20_only_under_a_lasting_cap() {
    for s in [0.5, 0.2] {
        let (_, j) = run(Scenario::Stiffness, &format!("scaled-{s}"), &[&format!("teleop.scale={s}")], |_| {});
        eprintln!("scale {s}: {:?}", j.stability);
        assert!(!j.stable && j.stability.oscillation_max_m > 0.05, "scale {s}: {:?}", j.stability);
    }
    // a cap that never lifts holds it still: the figures of before, and a verdict that judged no row
    let (_, j) = run(Scenario::Stiffness, "scaled-capped", &["teleop.scale=0.5", "supervision.ramp_s=1000"], |_| {});
    within(fig!(j.metrics.measured_stiffness_n_per_m), 400.0, 0.05, "Ke with scale 0.5 under the cap");
    let (f_m, f_s) = (fig!(j.checks.stiffness_master_force_n), fig!(j.checks.stiffness_slave_contact_force_n));
    eprintln!("slave force over master force under the lasting cap: {:.3} (s = 0.5)", f_s / f_m);
    assert!(!j.stable && j.stability.oscillation_windows == 0, "{:?}", j.stability);
}
