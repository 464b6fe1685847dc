//! Other arms than the PR2 (issue 24, docs/robot-profiles.md), in virtual time: the Franka
//! Emika Panda as both arms of a pair in the paper's five scenarios, and the heterogeneous pair
//! (a Panda master, a PR2 slave, motion scaled by the arms' reaches) in `teleop`, `fixture` and
//! `stiffness`, at 0 and 100 ms of delay; and scaled up, the PR2 master of a Panda slave. The figures are the simulators' ground truth: the real
//! tools, the arms' measured torques, the hand's known push.

use setup::Scenario;
use test_support::*;

/// The Panda's joint interface at 1 kHz (the FCI's rate; at 100 Hz loop b's rate limit cuts
/// `𝒦p Ko`, 630 1/s on this arm, to 100: docs/robot-profiles.md).
const RATE_HZ: f64 = 1000.0;
/// The object 5 cm ahead, not 8: under its D term (about 300 N·s/m at the tool) the Panda master
/// lags the operator's hand by up to 3.8 cm, so its circles' edge reaches 8.2 cm and the slave's
/// 7.1 cm, short of the PR2's object (docs/robot-profiles.md).
const PANDA_PAIR: [&str; 3] = ["master.robot=panda", "slave.robot=panda", "object.point=[0.05, 0, 0]"];
const MIXED_PAIR: [&str; 2] = ["master.robot=panda", "teleop.scale=reach"];
/// The PR2 master of a Panda slave: scaled up by the reaches' ratio.
const UP_PAIR: [&str; 2] = ["slave.robot=panda", "teleop.scale=reach"];

fn at(rate: f64, latency_ms: f64) -> impl FnOnce(&mut setup::RunRequest) {
    move |r| {
        r.rate_hz = Some(rate);
        if latency_ms > 0.0 {
            r.latency_ms = Some(latency_ms);
        }
    }
}

#[test]
fn the_panda_runs_the_paper_s_five_scenarios() {
    let run_p = |sc: Scenario| {
        let (_, j) = run(sc, &format!("panda-{}", sc.name()), &PANDA_PAIR, at(RATE_HZ, 0.0));
        assert!(j.stable, "panda {}: {:?}", sc.name(), j.stability);
        j
    };
    let b = run_p(Scenario::Backdrive);
    eprintln!("panda backdrive: sim lag {:.2} µm", b.metrics.master_sim_lag_rms_m * 1e6);
    for sc in [Scenario::Teleop, Scenario::Fixture] {
        let j = run_p(sc);
        eprintln!(
            "panda {}: teleop error {:.2} mm; contact {:.2} N peak; force fidelity {:.2} (the controller's) {:.2} (the hand's)",
            sc.name(),
            fig!(j.metrics.teleop_error_rms_m) * 1e3,
            fig!(j.metrics.slave_contact_force_peak_n),
            fig!(j.metrics.force_fidelity_rel_error),
            fig!(j.metrics.force_fidelity_hand_rel_error)
        );
        assert!(fig!(j.metrics.teleop_error_rms_m) < 0.03, "{}", sc.name());
        assert!(fig!(j.metrics.slave_contact_force_peak_n) > 1.0, "{}: the slave touched the object", sc.name());
    }
    // eq. 16 against the spring torque Kq (q_set − q) (the D term's share taken out), and the
    // whole PD torque's figure beside it
    let a = run_p(Scenario::Admittance);
    eq16_within(&a, 0.01, "panda eq. 16");
    eprintln!(
        "panda eq. 16 on the whole PD torque: {:.6}; against the hand's impulse: {:.5} m/(s·N)",
        fig!(a.checks.admittance_pd_torque),
        fig!(a.metrics.measured_admittance_hand_m_per_s_per_n)
    );
    let s = run_p(Scenario::Stiffness);
    eq20_within(&s, 0.01, "panda eq. 20");
    let f = fig!(s.checks.stiffness_master_force_n);
    assert!((f - 2.0).abs() < 0.02, "the force from the Panda master's torques is the hand's 2 N: {f}");
}

/// The Panda master and the PR2 slave against the PR2 pair, at the same rate and delay.
fn mixed_against_pr2(latency_ms: f64) {
    let tag = format!("{latency_ms}ms");
    for sc in [Scenario::Teleop, Scenario::Fixture] {
        let (_, pr2) = run(sc, &format!("pr2-{}-{tag}", sc.name()), &[], at(RATE_HZ, latency_ms));
        let (_, mixed) = run(sc, &format!("mixed-{}-{tag}", sc.name()), &MIXED_PAIR, at(RATE_HZ, latency_ms));
        assert!(mixed.stable, "mixed {} at {tag}: {:?}", sc.name(), mixed.stability);
        let (e_m, e_p) = (fig!(mixed.metrics.teleop_error_rms_m), fig!(pr2.metrics.teleop_error_rms_m));
        eprintln!(
            "mixed pair {} at {tag}: teleop error {:.2} mm against the PR2 pair's {:.2} mm ({:.2}x)",
            sc.name(),
            e_m * 1e3,
            e_p * 1e3,
            e_m / e_p
        );
        assert!(e_m <= 2.0 * e_p, "mixed {} at {tag}: within 2x the PR2 pair's", sc.name());
    }
    // eq. 20 in the master's coordinates: the hand's push over the simulated tools' separation
    // in the master's frame (the slave's over the scale)
    let (_, j) = run(Scenario::Stiffness, &format!("mixed-stiffness-{tag}"), &MIXED_PAIR, at(RATE_HZ, latency_ms));
    assert!(j.stable, "mixed stiffness at {tag}: {:?}", j.stability);
    eq20_within(&j, 0.01, &format!("mixed eq. 20 at {tag}"));
    // the slave's contact force (the object's, ground truth) over the master's is the scale
    let cfg = setup::TeleopConfig::load(None, &MIXED_PAIR.map(String::from)).unwrap();
    let ratio = fig!(j.checks.stiffness_slave_contact_force_n) / fig!(j.checks.stiffness_master_force_n);
    eprintln!("mixed pair at {tag}: slave contact over master force {ratio:.4}, scale {:.4}", cfg.teleop.scale);
    assert!((ratio - cfg.teleop.scale).abs() < 0.01 * cfg.teleop.scale, "{ratio} vs {}", cfg.teleop.scale);
}

#[test]
fn the_mixed_pair_without_delay() {
    mixed_against_pr2(0.0);
}

#[test]
fn the_mixed_pair_at_100_ms() {
    mixed_against_pr2(100.0);
}

/// Scaling up for a master that reaches less than its slave: the PR2 master of a Panda slave
/// at `teleop.scale=reach` (1.0886): stable in `teleop`, `fixture` and `stiffness`; eq. 20 in
/// the master's coordinates; the slave's contact force (the object's, ground truth) over the
/// master's push is the scale. The teleoperation error is reported against the PR2 pair's, not
/// bounded (measured 4.8x at 0 ms, docs/features.md).
fn scaled_up(latency_ms: f64) {
    let tag = format!("{latency_ms}ms");
    let cfg = setup::TeleopConfig::load(None, &UP_PAIR.map(String::from)).unwrap();
    assert!(cfg.teleop.scale > 1.05, "the PR2 master reaches less than the Panda: {}", cfg.teleop.scale);
    for sc in [Scenario::Teleop, Scenario::Fixture] {
        let (_, pr2) = run(sc, &format!("pr2-{}-{tag}", sc.name()), &[], at(RATE_HZ, latency_ms));
        let (_, up) = run(sc, &format!("up-{}-{tag}", sc.name()), &UP_PAIR, at(RATE_HZ, latency_ms));
        assert!(up.stable, "scaled up {} at {tag}: {:?}", sc.name(), up.stability);
        let (e_u, e_p) = (fig!(up.metrics.teleop_error_rms_m), fig!(pr2.metrics.teleop_error_rms_m));
        eprintln!(
            "scaled up ({:.4}) {} at {tag}: teleop error {:.2} mm against the PR2 pair's {:.2} mm ({:.2}x)",
            cfg.teleop.scale,
            sc.name(),
            e_u * 1e3,
            e_p * 1e3,
            e_u / e_p
        );
    }
    let (_, j) = run(Scenario::Stiffness, &format!("up-stiffness-{tag}"), &UP_PAIR, at(RATE_HZ, latency_ms));
    assert!(j.stable, "scaled up stiffness at {tag}: {:?}", j.stability);
    eq20_within(&j, 0.01, &format!("scaled up eq. 20 at {tag}"));
    let ratio = fig!(j.checks.stiffness_slave_contact_force_n) / fig!(j.checks.stiffness_master_force_n);
    eprintln!("scaled up at {tag}: slave contact over master force {ratio:.4}, scale {:.4}", cfg.teleop.scale);
    assert!((ratio - cfg.teleop.scale).abs() < 0.01 * cfg.teleop.scale, "{ratio} vs {}", cfg.teleop.scale);
}

#[test]
fn scaled_up_for_a_master_that_reaches_less_without_delay() {
    scaled_up(0.0);
}

#[test]
fn scaled_up_for_a_master_that_reaches_less_at_100_ms() {
    scaled_up(100.0);
}
