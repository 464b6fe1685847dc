//! The arm node's setpoint rules: the watchdog, and no stale or jumping command.

mod watchdog {
    use crate::node::*;
    use crate::ArmSim;
    use nalgebra::DVector;
    use protocol::JointSetpoint;

    /// A setpoint 0.2 rad away on the shoulder at t = 0, then 3 s of silence: how far it went.
    fn shoulder_after_silence(cfg: crate::ArmConfig) -> (f64, u64) {
        let model = itasc::pr2::try_arm(itasc::pr2::Side::Right).unwrap();
        let q0 = DVector::from_vec(vec![
            0.0,
            1.157263,
            0.0,
            -2.135548,
            std::f64::consts::PI,
            -0.978285,
            std::f64::consts::PI,
        ]);
        let mut node = ArmNode::new(ArmSim::new(model, cfg, q0.clone(), crate::World::default()).unwrap());
        node.tick(0.0);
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
