//! The momentum observer (`itasc::observer`) against the arm simulator's ground truth: the
//! operator's hand drags the PR2 arm round 5 cm circles while its joint controller holds the
//! start, and the observer, fed only the joint interface's samples (positions, velocities, the
//! controller's torques, and its P gains for the torque between samples) and the arm's model,
//! estimates the external joint torque `Jᵀ w_hand`
//! that the simulator applied. A real robot has no such ground truth: this checks the observer,
//! not a station.

use itasc::observer::{ArmObserver, ModelScales};
use itasc::pr2::{self, Side};
use nalgebra::{DVector, Vector3};
use sim_arm::{ArmConfig, ArmSim, Hand, HandGrasp, HandMotion, World};

/// RMS error of the observer over the RMS external torque, from 2 s to 12 s, the same for the
/// quasi-static estimate (the joint controller's torque balances the external one: `−τ_c`, exact
/// at rest only), and the RMS torque, at interface rate `hz` with bandwidth `k_o`.
fn tracking(hz: f64, k_o: f64) -> (f64, f64, f64) {
    let model = pr2::arm(Side::Left);
    let q0 = DVector::from_column_slice(&station_q0());
    let motion = HandMotion::Circles {
        radius: 0.05,
        period_s: 8.0,
        ramp_s: 1.0,
        shift: Vector3::zeros(),
        shift_at_s: 0.0,
        shift_ramp_s: 0.0,
    };
    let hand = Hand {
        grasp: HandGrasp::default(),
        motion,
        anchor: model.fk(&q0),
        releases: Vec::new(),
        regrasped: Default::default(),
    };
    let cfg = ArmConfig { interface_hz: hz, ..Default::default() };
    let kq = DVector::from_column_slice(&cfg.kq);
    let mut arm = ArmSim::new(model.clone(), cfg, q0, World { hand: Some(hand), object: None }).unwrap();
    // the joint controller's law between samples: the setpoint never moves here
    let mut obs = ArmObserver::new(&model, ModelScales::EXACT, k_o).with_joint_gains(&kq);
    let still = DVector::zeros(7);
    let (mut err2, mut qs2, mut ref2, mut n, mut last_t) = (0.0, 0.0, 0.0, 0, 0.0);
    for k in 1..=(12.0 * hz) as usize {
        let t = k as f64 / hz;
        if !arm.advance_to(t) {
            continue;
        }
        let m = arm.measurement().clone();
        let r = obs.update(&m.qr, &m.qr_dot, &m.tau, m.t - last_t, Some((0.0, &still))).clone();
        last_t = m.t;
        // the truth: the hand's wrench of the last physics step through the arm's Jacobian
        let (_, jac) = model.fk_jacobian(&m.qr);
        let truth = jac.transpose() * arm.world_wrench().total();
        if t >= 2.0 {
            err2 += (&r - &truth).norm_squared();
            qs2 += (-&m.tau - &truth).norm_squared();
            ref2 += truth.norm_squared();
            n += 1;
        }
    }
    assert!(n > 100, "{n} samples");
    ((err2 / ref2).sqrt(), (qs2 / ref2).sqrt(), (ref2 / n as f64).sqrt())
}

fn station_q0() -> [f64; 7] {
    [0.5, 0.3, 0.5, -1.6, 0.0, -0.6, 0.0]
}

#[test]
fn the_observer_tracks_the_hands_torque() {
    // measured (deterministic: virtual time), K_O = 100 1/s (the stations' default): 0.7 % at
    // 1 kHz, 0.3 % at 100 Hz, where K_O dt = 1 gives each period's mean torque; the quasi-static
    // -tau_c misses by 2.7 % in this held set-up. (K_O = 20 at 100 Hz: 3.4 %.)
    for (hz, k_o, tol) in [(1000.0, 100.0, 0.01), (100.0, 100.0, 0.005)] {
        let (rel, qs, rms) = tracking(hz, k_o);
        eprintln!(
            "{hz} Hz, K_O = {k_o} 1/s: observer RMS error {:.1} %, quasi-static -tau_c {:.1} %, of the RMS external torque {rms:.3} N·m",
            rel * 100.0,
            qs * 100.0
        );
        assert!(rms > 0.05, "the hand pushes: {rms}");
        assert!(rel < tol, "{hz} Hz: {rel}");
        assert!(rel < qs, "the observer beats the quasi-static estimate: {rel} vs {qs}");
    }
}
