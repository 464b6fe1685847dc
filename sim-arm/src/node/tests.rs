//! The arm node's setpoint rules: the watchdog, and no stale or jumping command.

mod watchdog {
    use crate::node::*;
    use crate::ArmSim;
    use nalgebra::DVector;
    use protocol::JointSetpoint;

    /// The PR2's right arm at rest under `cfg`, ticked once; its start.
    fn pr2(cfg: crate::ArmConfig) -> (ArmNode, DVector<f64>) {
        let model = itasc::pr2::try_arm(itasc::pr2::Side::Right).unwrap();
        let pi = std::f64::consts::PI;
        let q0 = DVector::from_vec(vec![0.0, 1.157263, 0.0, -2.135548, pi, -0.978285, pi]);
        let mut node = ArmNode::new(ArmSim::new(model, cfg, q0.clone(), crate::World::default()).unwrap());
        node.tick(0.0);
        (node, q0)
    }

    /// [`pr2`] given its start as its setpoint at t = 0, then the shoulder set moving at `v` rad/s.
    fn pushed(cfg: crate::ArmConfig, v: f64) -> (ArmNode, DVector<f64>) {
        let (mut node, q0) = pr2(cfg);
        node.apply(&JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q: q0.as_slice().to_vec() }).unwrap();
        let mut qd = DVector::zeros(7);
        qd[0] = v;
        node.sim.set_velocity(qd);
        (node, q0)
    }

    /// A setpoint 0.2 rad away on the shoulder at t = 0, then 3 s of silence: how far it went.
    fn shoulder_after_silence(cfg: crate::ArmConfig) -> (f64, u64) {
        let (mut node, q0) = pr2(cfg);
        let mut q = q0.as_slice().to_vec();
        q[0] += 0.2;
        node.apply(&JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q }).unwrap();
        for k in 1..=300 {
            node.tick(k as f64 * 0.01);
        }
        (node.sim.measurement().qr[0] - q0[0], node.report().watchdog_holds)
    }

    #[test]
    fn a_silent_station_leaves_the_arm_where_it_is() {
        // the 0.2 rad in one setpoint, as a station that jumped would send it (the step limit,
        // tested below, would take it up over ten periods)
        let jump = crate::ArmConfig { setpoint_step_limit: false, ..Default::default() };
        let (moved, holds) = shoulder_after_silence(jump.clone());
        assert_eq!(holds, 1);
        assert!(moved > 0.0 && moved < 0.1, "held 50 ms after the last setpoint, short of 0.2 rad: {moved}");
        // with the watchdog off it goes all the way
        let (moved, holds) = shoulder_after_silence(crate::ArmConfig { setpoint_timeout_ms: 0.0, ..jump });
        assert_eq!(holds, 0);
        assert!((moved - 0.2).abs() < 0.02, "{moved}");
    }

    /// The watchdog's hold is damped: the arm, moving when its station went silent, stops where
    /// it is instead of ringing about it on its joint springs (the PR2 has no D gains). The
    /// control: `hold_damping_s = 0` (0.012 against 0.120 rad/s measured).
    #[test]
    fn the_watchdogs_hold_is_damped() {
        let ring = |hold_damping_s: f64| {
            let (mut node, _) = pushed(crate::ArmConfig { hold_damping_s, ..Default::default() }, 0.3);
            // the watchdog holds at 30 ms; the shoulder's speed from 0.3 s to 1 s after
            let mut late: f64 = 0.0;
            for k in 1..=100 {
                node.tick(k as f64 * 0.01);
                if k >= 30 {
                    late = late.max(node.sim.measurement().qr_dot[0].abs());
                }
            }
            late
        };
        let (damped, undamped) = (ring(0.2), ring(0.0));
        assert!(
            damped < 0.02 && undamped > 0.1,
            "the shoulder after 0.3 s: {damped} rad/s damped, {undamped} undamped"
        );
    }

    /// A master's arm yields when its station goes silent: pushed (the shoulder set moving at
    /// 0.5 rad/s after the watchdog fired), it is not pulled back, and its joint controller
    /// exerts nothing; the control, `hold`, pulls it back.
    #[test]
    fn a_yielding_arm_is_free_and_a_holding_one_springs_back() {
        let push = |watchdog: crate::Watchdog| {
            // the watchdog fires at 30 ms; the push from 50 ms on
            let (mut node, q0) = pr2(crate::ArmConfig { watchdog, ..Default::default() });
            node.apply(&JointSetpoint { seq: 1, t_send: 0.0, t_meas: 0.0, q: q0.as_slice().to_vec() }).unwrap();
            node.tick(0.05);
            assert_eq!(node.report().watchdog_holds, 1);
            let mut v = DVector::zeros(7);
            v[0] = 0.5;
            node.sim.set_velocity(v);
            let mut tau_max: f64 = 0.0;
            for k in 6..=200 {
                node.tick(k as f64 * 0.01);
                tau_max = tau_max.max(node.sim.measurement().tau[0].abs());
            }
            (node.sim.measurement().qr[0] - q0[0], tau_max)
        };
        let (moved, tau) = push(crate::Watchdog::Yield);
        assert!(moved > 0.02 && tau < 1e-9, "yielding: moved {moved} rad, shoulder torque {tau} N·m");
        let (moved, tau) = push(crate::Watchdog::Hold);
        assert!(moved.abs() < 0.02 && tau > 0.1, "holding: moved {moved} rad, shoulder torque {tau} N·m");
    }
}

/// No stale or jumping command reaches the joint controller: a setpoint older than
/// `arm.setpoint_max_age_ms` is refused (and does not feed the watchdog), a step beyond the
/// joints' velocity limits over one to two periods is limited; each counted, each with its
/// control.
mod guard {
    use crate::node::*;
    use crate::ArmSim;
    use nalgebra::DVector;
    use protocol::JointSetpoint;

    fn node() -> (ArmNode, Vec<f64>, f64) {
        let model = itasc::pr2::try_arm(itasc::pr2::Side::Right).unwrap();
        let v0 = model.joints[0].velocity;
        let q0 = vec![0.0, 1.157263, 0.0, -2.135548, std::f64::consts::PI, -0.978285, std::f64::consts::PI];
        let sim =
            ArmSim::new(model, crate::ArmConfig::default(), DVector::from_vec(q0.clone()), crate::World::default());
        let mut n = ArmNode::new(sim.unwrap());
        for k in 0..=100 {
            n.tick(k as f64 * 0.01);
        }
        (n, q0, v0)
    }

    fn sp(seq: u64, t_meas: f64, q: &[f64]) -> JointSetpoint {
        JointSetpoint { seq, t_send: t_meas, t_meas, q: q.to_vec() }
    }

    #[test]
    fn a_stale_setpoint_is_refused_and_a_fresh_one_taken() {
        let (mut n, q0, _) = node();
        let now = n.sim.time();
        assert!((now - 1.0).abs() < 1e-9, "{now}");
        let mut q = q0.clone();
        q[0] += 0.01;
        let max = n.sim.config().setpoint_max_age_ms;
        let e = n.apply(&sp(1, now - (max + 1.0) * 1e-3, &q)).unwrap_err();
        assert!(matches!(e, Refused::Stale { seq: 1, .. }), "{e}");
        assert!(e.to_string().contains("ms old (arm.setpoint_max_age_ms = 30)"), "{e}");
        assert_eq!(n.report().setpoints_stale, 1);
        assert_eq!(n.sim.setpoint()[0], q0[0], "the setpoint in force stays");
        // the control: the same command, one period old, is taken
        n.apply(&sp(2, now - 0.01, &q)).unwrap();
        assert_eq!(n.sim.setpoint()[0], q[0]);
        assert_eq!((n.report().setpoints_stale, n.report().setpoints_limited), (1, 0));
    }

    #[test]
    fn stale_setpoints_do_not_keep_the_watchdog_away() {
        let (mut n, q0, _) = node();
        n.apply(&sp(1, 1.0, &q0)).unwrap();
        // 100 ms of setpoints each computed from the measurement of t = 1 s: all refused
        for k in 1..=10 {
            let t = 1.0 + k as f64 * 0.01;
            let e = n.apply(&sp(1 + k, 1.0 - 0.031, &q0));
            assert!(matches!(e, Err(Refused::Stale { .. })), "{e:?}");
            n.tick(t);
        }
        assert_eq!(n.report().setpoints_stale, 10);
        assert_eq!(n.report().watchdog_holds, 1, "held 50 ms after the last setpoint it took");
    }

    /// After the watchdog acted, a setpoint computed from a measurement before that moment is
    /// refused (the arm has held or yielded since: taken, it would pull the arm back to where
    /// its station last saw it); the control, one from a measurement after, is taken.
    #[test]
    fn after_the_watchdog_only_a_setpoint_from_a_later_measurement_is_taken() {
        let (mut n, q0, _) = node();
        n.apply(&sp(1, 1.0, &q0)).unwrap();
        n.tick(1.05);
        assert_eq!(n.report().watchdog_holds, 1, "held at 1.03 s");
        let mut q = q0.clone();
        q[0] += 0.01;
        // 20 ms old, within the age bound, but from before the hold
        let e = n.apply(&sp(2, 1.03 - 0.001, &q)).unwrap_err();
        assert!(matches!(e, Refused::BeforeHold { seq: 2, .. }), "{e}");
        assert!(e.to_string().contains("before the watchdog acted at 1.030 s"), "{e}");
        assert_eq!((n.report().setpoints_stale, n.sim.setpoint()[0]), (1, q0[0]));
        n.apply(&sp(3, 1.04, &q)).unwrap();
        assert_eq!((n.report().setpoints_stale, n.sim.setpoint()[0]), (1, q[0]));
    }

    #[test]
    fn a_jump_is_taken_up_at_the_joints_velocity_limit() {
        let (mut n, q0, v0) = node();
        let step = v0 * n.period();
        let mut far = q0.clone();
        far[0] += 0.2;
        n.apply(&sp(1, 1.0, &far)).unwrap();
        assert!((n.sim.setpoint()[0] - q0[0] - step).abs() < 1e-12, "one period at {v0} rad/s");
        assert_eq!(n.sim.setpoint()[1], q0[1], "the other joints as asked");
        assert_eq!(n.report().setpoints_limited, 1);
        // the same target each period: the setpoint walks there at the limit, then stops limiting
        let mut k = 1;
        while n.report().setpoints_limited == k {
            k += 1;
            // one period after the one before
            let t = 1.0 + (k - 1) as f64 * 0.01;
            n.tick(t);
            n.apply(&sp(k, t, &far)).unwrap();
            assert!(k < 100, "never got there");
        }
        assert_eq!(n.sim.setpoint()[0], far[0]);
        assert_eq!(n.report().setpoints_limited, (0.2 / step).floor() as u64, "{step}");
        // the control: a step within the limit is not limited
        let before = n.report().setpoints_limited;
        let (mut near, t) = (far.clone(), 1.0 + k as f64 * 0.01);
        near[0] += 0.5 * step;
        n.tick(t);
        n.apply(&sp(k + 1, t, &near)).unwrap();
        assert_eq!((n.sim.setpoint()[0], n.report().setpoints_limited), (near[0], before));
        // a setpoint answering a measurement two periods after the last one taken (the station
        // skipped one) may step twice as far, and no further even after a long silence
        let t = t + 0.02;
        n.tick(t);
        let mut two = near.clone();
        two[0] -= 2.0 * step;
        n.apply(&sp(k + 2, t, &two)).unwrap();
        assert_eq!((n.sim.setpoint()[0], n.report().setpoints_limited), (two[0], before));
        // (25 ms: within the 30 ms watchdog, which would hold the arm and start afresh)
        let t = t + 0.025;
        n.tick(t);
        let mut four = two.clone();
        four[0] += 4.0 * step;
        n.apply(&sp(k + 3, t, &four)).unwrap();
        assert!((n.sim.setpoint()[0] - (two[0] + 2.0 * step)).abs() < 1e-12, "two periods' worth");
        assert_eq!(n.report().setpoints_limited, before + 1);
    }
}
