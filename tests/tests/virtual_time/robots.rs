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
    // whole PD torque's figure beside it, on the arm as printed: without the setpoint's lead
    // (`loops.b.d_compensation = 0`) the spring torque is `Kq (q − qr)`, the law's own
    let no_lead = [&PANDA_PAIR[..], &["loops.b.d_compensation=0"]].concat();
    let (_, a) = run(Scenario::Admittance, "panda-admittance-no-lead", &no_lead, at(RATE_HZ, 0.0));
    assert!(a.stable, "panda admittance without the lead: {:?}", a.stability);
    eq16_within(&a, 0.01, "panda eq. 16");
    eprintln!(
        "panda eq. 16 on the whole PD torque: {:.6}; against the hand's impulse: {:.5} m/(s·N)",
        fig!(a.checks.admittance_pd_torque),
        fig!(a.metrics.measured_admittance_hand_m_per_s_per_n)
    );
    // with the lead (the default) the law still acts on `Kq (q − qr)`, but the arm's reported
    // torque on its light wrist (its D term integrated implicitly) is not the explicit PD that
    // takes the lead out again: the figure from the torques is reported, not asserted
    let a = run_p(Scenario::Admittance);
    eprintln!(
        "panda eq. 16 with the setpoint's lead: {:.6} from the spring torque, {:.6} on the whole PD torque, {:.5} against the hand's impulse",
        fig!(a.metrics.measured_admittance_m_per_s_per_n),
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
    against_pr2("mixed", &MIXED_PAIR, latency_ms, Some(2.0));
    // eq. 20 in the master's coordinates: the hand's push over the simulated tools' separation
    // in the master's frame (the slave's over the scale)
    scaled_stiffness("mixed", &MIXED_PAIR, latency_ms);
}

/// `teleop` and `fixture` for `pair` against the PR2 pair at the same rate and delay: stable,
/// and the teleoperation error within `max_ratio` of the PR2 pair's where one is given (else
/// reported only).
fn against_pr2(what: &str, pair: &[&str], latency_ms: f64, max_ratio: Option<f64>) {
    let tag = format!("{latency_ms}ms");
    for sc in [Scenario::Teleop, Scenario::Fixture] {
        let (_, pr2) = run(sc, &format!("pr2-{}-{tag}", sc.name()), &[], at(RATE_HZ, latency_ms));
        let (_, other) = run(sc, &format!("{what}-{}-{tag}", sc.name()), pair, at(RATE_HZ, latency_ms));
        assert!(other.stable, "{what} {} at {tag}: {:?}", sc.name(), other.stability);
        let (e_o, e_p) = (fig!(other.metrics.teleop_error_rms_m), fig!(pr2.metrics.teleop_error_rms_m));
        eprintln!(
            "{what} pair {} at {tag}: teleop error {:.2} mm against the PR2 pair's {:.2} mm ({:.2}x)",
            sc.name(),
            e_o * 1e3,
            e_p * 1e3,
            e_o / e_p
        );
        if let Some(r) = max_ratio {
            assert!(e_o <= r * e_p, "{what} {} at {tag}: within {r}x the PR2 pair's", sc.name());
        }
    }
}

/// `stiffness` for a scaled pair: stable, eq. 20 in the master's coordinates to 1 %, and the
/// slave's contact force (the object's, ground truth) over the master's push the scale to 1 %.
fn scaled_stiffness(what: &str, pair: &[&str], latency_ms: f64) {
    let tag = format!("{latency_ms}ms");
    let (_, j) = run(Scenario::Stiffness, &format!("{what}-stiffness-{tag}"), pair, at(RATE_HZ, latency_ms));
    assert!(j.stable, "{what} stiffness at {tag}: {:?}", j.stability);
    eq20_within(&j, 0.01, &format!("{what} eq. 20 at {tag}"));
    let sets: Vec<String> = pair.iter().map(|s| s.to_string()).collect();
    let scale = setup::TeleopConfig::load(None, &sets).unwrap().teleop.scale;
    let ratio = fig!(j.checks.stiffness_slave_contact_force_n) / fig!(j.checks.stiffness_master_force_n);
    eprintln!("{what} pair at {tag}: slave contact over master force {ratio:.4}, scale {scale:.4}");
    assert!((ratio - scale).abs() < 0.01 * scale, "{ratio} vs {scale}");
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
    let cfg = setup::TeleopConfig::load(None, &UP_PAIR.map(String::from)).unwrap();
    assert!(cfg.teleop.scale > 1.05, "the PR2 master reaches less than the Panda: {}", cfg.teleop.scale);
    against_pr2("scaled up", &UP_PAIR, latency_ms, None);
    scaled_stiffness("scaled up", &UP_PAIR, latency_ms);
}

#[test]
fn scaled_up_for_a_master_that_reaches_less_without_delay() {
    scaled_up(0.0);
}

#[test]
fn scaled_up_for_a_master_that_reaches_less_at_100_ms() {
    scaled_up(100.0);
}

/// Issue 40: the operator's free-motion push on a Panda master (the RMS of the hand's force on
/// the master's real tool over the circles' free stretch, the simulator's), `teleop` at 1 kHz
/// against the PR2 master's, with the setpoint's lead (`loops.b.d_compensation`, 0.9 by default)
/// and without it (the D term dragged by the hand).
#[test]
fn a_panda_master_is_pushed_within_twice_the_pr2_s_force() {
    let push = |name: &str, sets: &[&str]| {
        let (_, j) = run(Scenario::Teleop, name, sets, at(RATE_HZ, 0.0));
        assert!(j.stable, "{name}: {:?}", j.stability);
        fig!(j.delay.free_hand_force_rms_n)
    };
    let pr2 = push("push-pr2", &[]);
    let lead = push("push-panda", &MIXED_PAIR);
    let dragged = push("push-panda-no-lead", &[&MIXED_PAIR[..], &["loops.b.d_compensation=0"]].concat());
    eprintln!(
        "free-motion push, RMS: PR2 master {pr2:.3} N; Panda master {lead:.3} N with the lead ({:.2}x), {dragged:.3} N without ({:.2}x)",
        lead / pr2,
        dragged / pr2
    );
    assert!(lead <= 2.0 * pr2, "the Panda master with the lead: {lead:.3} N against the PR2's {pr2:.3} N");
    assert!(dragged > 2.0 * pr2, "without the lead the D term is what the hand drags: {dragged:.3} N");
}
