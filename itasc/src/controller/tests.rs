use super::*;
use crate::loops::Selection;
use crate::pr2::{self, Side};
use crate::sim_robot::SimRobot;
use nalgebra::{Rotation3, Vector3};

fn kq() -> DVector<f64> {
    DVector::from_row_slice(&[240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0])
}

fn q0() -> DVector<f64> {
    DVector::from_row_slice(&[-0.4, 0.3, -1.0, -1.2, 0.7, -0.5, 0.3])
}

fn loop_b(mode: WrenchEstimate) -> LoopSpec {
    LoopSpec {
        name: "b".into(),
        source: Source::Real,
        selection: Selection::ALL,
        gain: Gain::Admittance { lin: 0.05, rot: 0.1, wrench: mode, clip: 1.0 },
        weight: 1.0,
        feed_forward: 1.0,
    }
}

fn controller(loops: Vec<LoopSpec>) -> Controller {
    Controller { model: pr2::arm(Side::Right), loops, kq: kq(), solver: Default::default(), force_limit: None }
}

/// Loop a alone drives the simulated tool onto a fixed target exponentially at rate Kp.
#[test]
fn loop_a_converges_at_its_gain() {
    let kp = 7.0;
    let c = controller(vec![LoopSpec {
        name: "a".into(),
        source: Source::Peer,
        selection: Selection::ALL,
        gain: Gain::Fixed([kp; 6]),
        weight: 1.0,
        feed_forward: 1.0,
    }]);
    let m = &c.model;
    let mut robot = SimRobot::new(q0(), m.lower_limits(), m.upper_limits(), m.velocity_limits() * 100.0);
    let start = m.fk(&q0());
    let target =
        Pose::new(start.p + Vector3::new(0.02, -0.01, 0.015), Rotation3::from_euler_angles(0.05, 0.0, -0.04) * start.r);
    let dt = 1e-3;
    let e0 = (start.p - target.p).norm();
    let zero = DVector::zeros(7);
    for _ in 0..200 {
        let q = robot.q.clone();
        let out = c.step(&ControllerInput {
            q: &q,
            qr: &q,
            qr_dot: &zero,
            peer: Some((target, Twist::zero())),
            tau_ext: None,
            tau_loop_b: None,
            dt,
        });
        robot.step(&out.qdot, dt);
    }
    let e = (m.fk(&robot.q).p - target.p).norm();
    let want = e0 * (-kp * 0.2f64).exp();
    assert!((e - want).abs() < 0.03 * want, "error {e}, expected {want}");
}

/// With the feed-forward, a target moving at constant twist is tracked with no lag once settled.
#[test]
fn feed_forward_removes_lag() {
    let c = controller(vec![LoopSpec {
        name: "a".into(),
        source: Source::Peer,
        selection: Selection::ALL,
        gain: Gain::Fixed([5.0; 6]),
        weight: 1.0,
        feed_forward: 1.0,
    }]);
    let m = &c.model;
    let start = m.fk(&q0());
    let v = Vector3::new(0.0, 0.05, 0.02);
    let mut robot = SimRobot::new(q0(), m.lower_limits(), m.upper_limits(), m.velocity_limits());
    let zero = DVector::zeros(7);
    let dt = 1e-3;
    let mut t = 0.0;
    for _ in 0..1000 {
        let q = robot.q.clone();
        let target = Pose::new(start.p + v * t, start.r);
        let out = c.step(&ControllerInput {
            q: &q,
            qr: &q,
            qr_dot: &zero,
            peer: Some((target, Twist { v, w: Vector3::zeros() })),
            tau_ext: None,
            tau_loop_b: None,
            dt,
        });
        robot.step(&out.qdot, dt);
        t += dt;
    }
    let lag = (m.fk(&robot.q).p - (start.p + v * t)).norm();
    // without feed-forward the lag would be |v| / Kp = 11 mm; what remains is the Euler step
    assert!(lag < 1e-4, "lag {lag}");
}

/// Eq. 16 at the controller: with the real arm still, the commanded simulated tool twist equals
/// 𝒦p times the wrench the joint controller balances (torque mode, no clip, one loop).
#[test]
fn loop_b_is_an_admittance() {
    for (lin, rot) in [(0.05, 0.1), (0.02, 0.3)] {
        let mut spec = loop_b(WrenchEstimate::Torque);
        spec.gain = Gain::Admittance { lin, rot, wrench: WrenchEstimate::Torque, clip: 1e9 };
        let c = controller(vec![spec]);
        let qr = q0();
        let q = &qr + DVector::from_row_slice(&[0.01, -0.02, 0.015, 0.01, -0.03, 0.02, 0.01]);
        let zero = DVector::zeros(7);
        let out = c.step(&ControllerInput {
            q: &q,
            qr: &qr,
            qr_dot: &zero,
            peer: None,
            tau_ext: None,
            tau_loop_b: None,
            dt: 0.01,
        });
        let t = &out.jacobian * &out.qdot;
        let w = out.loops[0].wrench_torque.unwrap();
        let tau = kq().component_mul(&(&q - &qr));
        let w_direct = -wrench::tool_wrench(&c.model.jacobian(&qr), &kq(), &tau);
        assert!((w - w_direct).norm() < 1e-9 * w.norm());
        // t is the twist of o2 with the linear velocity at o2; the relation holds for the
        // relative twist expressed at o2, which for a still real arm is t itself.
        let kp = Vector6::new(lin, lin, lin, rot, rot, rot);
        let want = w.component_mul(&kp);
        let got = Vector6::from_iterator(t.iter().copied());
        assert!((got - want).norm() < 1e-6 * want.norm(), "got {got:?}\nwant {want:?}");
    }
}

/// Loop b on the observer's wrench: fed the external torque `Jᵀ w` that balances the joint
/// controller's (`w = -Ko J (q - qr)`), it commands exactly what the torque estimate does, with
/// the eigenvalue clip off and on (the clip bounds both the same way); and the observer's tool
/// wrench gives back `w`.
#[test]
fn loop_b_on_the_observer_matches_the_torque_estimate_on_its_wrench() {
    for clip in [1e9, 0.05] {
        let qr = q0();
        let q = &qr + DVector::from_row_slice(&[0.01, -0.02, 0.015, 0.01, -0.03, 0.02, 0.01]);
        let zero = DVector::zeros(7);
        let run = |mode| {
            let mut spec = loop_b(mode);
            spec.gain = Gain::Admittance { lin: 0.05, rot: 0.1, wrench: mode, clip };
            controller(vec![spec])
        };
        let torque = run(WrenchEstimate::Torque);
        let a = torque.step(&ControllerInput {
            q: &q,
            qr: &qr,
            qr_dot: &zero,
            peer: None,
            tau_ext: None,
            tau_loop_b: None,
            dt: 0.01,
        });
        let w = a.loops[0].wrench_torque.unwrap();
        let tau_ext = torque.model.jacobian(&qr).transpose() * w;
        let obs = run(WrenchEstimate::Observer);
        let inp = ControllerInput {
            q: &q,
            qr: &qr,
            qr_dot: &zero,
            peer: None,
            tau_ext: Some(&tau_ext),
            tau_loop_b: None,
            dt: 0.01,
        };
        let b = obs.step(&inp);
        assert_eq!(a.loops[0].clipped, clip < 1.0, "the clip acts only when asked to");
        assert!((b.wrench_observer.unwrap() - w).norm() < 1e-9 * w.norm());
        assert!((&a.qdot - &b.qdot).norm() < 1e-9 * a.qdot.norm(), "clip {clip}: {} vs {}", a.qdot, b.qdot);
    }
}

/// A peer loop without a peer is inactive and contributes no rows.
#[test]
fn absent_peer_drops_loop_a() {
    let a = LoopSpec {
        name: "a".into(),
        source: Source::Peer,
        selection: Selection::ALL,
        gain: Gain::Fixed([20.0; 6]),
        weight: 1.0,
        feed_forward: 1.0,
    };
    let c = controller(vec![a, loop_b(WrenchEstimate::Torque)]);
    let qr = q0();
    let zero = DVector::zeros(7);
    let out = c.step(&ControllerInput {
        q: &qr,
        qr: &qr,
        qr_dot: &zero,
        peer: None,
        tau_ext: None,
        tau_loop_b: None,
        dt: 0.01,
    });
    assert!(!out.loops[0].active && out.loops[1].active);
    assert!(out.qdot.norm() < 1e-12);
}

/// The fixture loop pulls the tool onto its line along the constrained axes only.
#[test]
fn fixture_constrains_all_but_x() {
    let m = pr2::arm(Side::Right);
    let start = m.fk(&q0());
    let line = Pose::new(start.p + Vector3::new(0.0, 0.01, -0.01), Rotation3::identity());
    let c = controller(vec![LoopSpec {
        name: "c".into(),
        source: Source::Fixture { line, hold: start.r },
        selection: Selection::from_names(&["y", "z", "rz", "ry", "rx"]).unwrap(),
        gain: Gain::Fixed([4.0; 6]),
        weight: 35.0,
        feed_forward: 1.0,
    }]);
    let zero = DVector::zeros(7);
    let q = q0();
    let out = c.step(&ControllerInput {
        q: &q,
        qr: &q,
        qr_dot: &zero,
        peer: None,
        tau_ext: None,
        tau_loop_b: None,
        dt: 0.01,
    });
    let t = &out.jacobian * &out.qdot;
    // rates: y -> +0.04, z -> -0.04, x free (minimum norm gives ~0 but not forced)
    assert!((t[1] - 0.04).abs() < 1e-9 && (t[2] + 0.04).abs() < 1e-9, "{t:?}");
    assert!(t.rows(3, 3).norm() < 1e-9);
}
