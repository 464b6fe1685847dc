use super::*;

fn msg(p: [f64; 3], r: Rotation3<f64>, v: [f64; 3]) -> PoseMsg {
    PoseMsg::at_rest(Role::Master, 1, 0.0).with_p(p).with_quat(quat(&r)).with_v(v).with_w([0.0, 0.0, 0.3])
}

#[test]
fn registration_90_deg_about_z_turns_x_into_y_and_back() {
    let reg =
        Pose::new(Vector3::new(0.01, 0.0, 0.0), Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    let map = Mapping { scale: 0.5, registration: reg };
    let m = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.2, 0.0, 0.0]);
    let at_slave = map.to_own(Role::Slave, &m);
    assert!((Vector3::from(at_slave.p) - Vector3::new(0.01, 0.05, 0.0)).norm() < 1e-12, "{:?}", at_slave.p);
    assert!((Vector3::from(at_slave.v) - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
    assert!((Vector3::from(at_slave.w) - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-12, "rotations unscaled");
    let back = map.to_own(Role::Master, &at_slave);
    for (a, b) in back.p.iter().chain(&back.v).chain(&back.quat).zip(m.p.iter().chain(&m.v).chain(&m.quat)) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn a_plane_maps_with_its_stiffness_unchanged() {
    // the slave's plane x_s = 0.7 (normal -x), 5000 N/m, seen at a master at scale 0.5
    let map = Mapping { scale: 0.5, registration: Pose::from_translation(Vector3::new(0.1, 0.0, 0.0)) };
    let mut m = PoseMsg::at_rest(Role::Slave, 1, 0.0);
    m.model[0] = protocol::Constraint { kind: Default::default(), n: [-1.0, 0.0, 0.0], d: -0.7, k: 5000.0 };
    let at_master = map.to_own(Role::Master, &m);
    let c = at_master.model[0];
    // the plane at x_m = (0.7 - 0.1) / 0.5 = 1.2
    assert!((c.d - -1.2).abs() < 1e-12 && c.n == [-1.0, 0.0, 0.0], "{c:?}");
    // f_s = s f_m and f_s = k δx_s = k s δx_m, so the master renders k itself
    assert_eq!(c.k, 5000.0);
    let back = map.to_own(Role::Slave, &at_master).model[0];
    assert!((back.d - -0.7).abs() < 1e-12 && back.k == 5000.0, "{back:?}");
}

/// A rotation's angle (through the quaternion: `Rotation3::angle`'s acos is NaN a few ulps
/// past identity).
fn ang(r: Rotation3<f64>) -> f64 {
    UnitQuaternion::from_rotation_matrix(&r).angle()
}

#[test]
fn the_offset_makes_the_master_the_slave_and_keeps_increments() {
    let own = msg([0.1, 0.2, 0.0], Rotation3::from_euler_angles(0.1, 0.0, 0.5), [0.0; 3]);
    let peer = msg([0.0, 0.25, 0.05], Rotation3::from_euler_angles(0.0, 0.3, -0.2), [0.0; 3]);
    let off = Offset::between(&own, &peer);
    let mut sent = own;
    off.apply(&mut sent);
    assert!((Vector3::from(sent.p) - Vector3::from(peer.p)).norm() < 1e-12);
    assert!(ang(rot(&sent.quat).inverse() * rot(&peer.quat)) < 1e-9);
    // a rotation of the master about the frame's z is the same rotation of what it sends
    let turn = Rotation3::from_euler_angles(0.0, 0.0, 0.4);
    let mut moved = own;
    moved.quat = quat(&(turn * rot(&own.quat)));
    off.apply(&mut moved);
    assert!((ang(rot(&moved.quat) * rot(&peer.quat).inverse()) - 0.4).abs() < 1e-9);
    let mut back = sent;
    off.remove(&mut back);
    assert!((Vector3::from(back.p) - Vector3::from(own.p)).norm() < 1e-12);
    assert!(ang(rot(&back.quat).inverse() * rot(&own.quat)) < 1e-9);
}

#[test]
fn an_alignment_takes_the_orientation_alone_and_turns_it_back_at_its_rate() {
    let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
    let peer = msg([0.13, 0.0, 0.0], Rotation3::from_euler_angles(0.0, 0.0, 1.0), [0.0; 3]);
    let mut off = MasterOffset::default();
    off.take(crate::mode::Reindex::Align, &own, &peer);
    assert!(off.now.dp == Vector3::zeros() && (off.misalign() - 1.0).abs() < 1e-12, "the orientation alone");
    let (dt, max_turn) = (0.01, 0.2);
    let (mut t, mut last) = (0.0, off.misalign());
    while off.aligning {
        off.align(max_turn, dt);
        t += dt;
        let turned = last - off.misalign();
        // rising to the rate over ALIGN_RISE_S, never past it
        assert!(turned <= max_turn * (t / ALIGN_RISE_S).min(1.0) * dt + 1e-12, "at {t}: {turned} rad");
        last = off.misalign();
        assert!(t < 10.0);
    }
    assert!(off.misalign() == 0.0 && off.now.dp == Vector3::zeros());
    // 1 rad at 0.2 rad/s after a 2 s rise (0.2 rad): 2 + 0.8 / 0.2 = 6 s
    assert!((t - 6.0).abs() < 0.02, "{t} s");
}

#[test]
fn a_washout_steps_at_most_its_bound_and_never_overshoots() {
    let goal = Offset { dp: Vector3::new(0.0, 0.01, 0.0), r: Rotation3::from_euler_angles(0.0, 0.0, 0.1) };
    let mut off = Offset { dp: Vector3::new(0.05, 0.01, 0.0), r: Rotation3::from_euler_angles(0.0, 0.0, 0.4) };
    let (mut steps, mut done) = (0, false);
    while !done {
        let before = off;
        done = off.wash_toward(&goal, 0.004, 0.021);
        let moved = (off.dp - before.dp).norm();
        let turned = ang(before.r.inverse() * off.r);
        assert!(moved <= 0.004 + 1e-15 && turned <= 0.021 + 1e-12, "step {steps}: {moved} m, {turned} rad");
        // every step toward the goal: the distance left falls by the step, no overshoot
        assert!((off.dp - goal.dp).norm() <= (before.dp - goal.dp).norm() - moved + 1e-12);
        assert!(ang(off.r.inverse() * goal.r) <= ang(before.r.inverse() * goal.r) + 1e-12);
        steps += 1;
        assert!(steps < 100);
    }
    // 5 cm at 4 mm a step takes 13 steps, 0.3 rad at 0.021 takes 15: the rotation is last
    assert_eq!(steps, 15);
    assert_eq!(off, goal);
    // the node's keeper: a clutch's offset stays, a rejoin's washes toward it
    let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
    let peer = msg([0.12, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
    let mut kept = MasterOffset::default();
    kept.take(crate::mode::Reindex::Clutch, &own, &peer);
    kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
    assert!(!kept.washing && (kept.now.dp.x - 0.02).abs() < 1e-15);
    kept.take(crate::mode::Reindex::Rejoin, &own, &msg([0.2, 0.0, 0.0], Rotation3::identity(), [0.0; 3]));
    assert!(kept.washing);
    kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
    assert!((kept.now.dp.x - 0.095).abs() < 1e-12, "{}", kept.now.dp.x);
    kept.wash(0.5, 0.0, 0.0, 0.01, &Contact::NONE);
    assert!((kept.now.dp.x - 0.095).abs() < 1e-12, "no motion, no washout");
    for _ in 0..20 {
        kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
    }
    assert!(!kept.washing && kept.now == kept.clutch);
    // no motion, no washout
    let mut still = Offset { dp: Vector3::new(0.05, 0.0, 0.0), r: Rotation3::identity() };
    assert!(!still.wash_toward(&Offset::default(), 0.0, 0.0));
    assert_eq!(still.dp, Vector3::new(0.05, 0.0, 0.0));
}

/// A rejoin's washout never deepens a contact: with the slave's tool on a plane (the object
/// beyond x = 0.1, `n = -x`), the step into it is dropped and the step along it kept; the
/// step out of it is taken; the controls: the same step with the tool 2 mm off the plane,
/// and with no plane, is taken whole.
#[test]
fn a_washout_never_pushes_the_slave_deeper_into_a_contact() {
    let wall =
        [protocol::Constraint { kind: protocol::ConstraintKind::Unilateral, n: [-1.0, 0.0, 0.0], d: -0.1, k: 1000.0 }];
    let on = Contact { planes: &wall, slave_p: Vector3::new(0.1003, 0.0, 0.0) };
    let off = Contact { planes: &wall, slave_p: Vector3::new(0.098, 0.0, 0.0) };
    let (deeper, out) = (Vector3::new(0.002, 0.001, 0.0), Vector3::new(-0.002, 0.001, 0.0));
    assert_eq!(on.not_deeper(deeper), Vector3::new(0.0, 0.001, 0.0));
    assert_eq!(on.not_deeper(out), out);
    assert_eq!(off.not_deeper(deeper), deeper);
    assert_eq!(Contact::NONE.not_deeper(deeper), deeper);
    // the keeper: washing toward a clutch offset 1 cm deeper, on the plane it stays where it is
    let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
    let mut kept = MasterOffset::default();
    kept.take(crate::mode::Reindex::Clutch, &own, &msg([0.11, 0.0, 0.0], Rotation3::identity(), [0.0; 3]));
    kept.take(crate::mode::Reindex::Rejoin, &own, &own);
    for _ in 0..100 {
        kept.wash(0.5, 1.0, 0.0, 0.01, &on);
    }
    assert!(kept.washing && kept.now.dp == Vector3::zeros(), "{:?}", kept.now.dp);
    for _ in 0..100 {
        kept.wash(0.5, 1.0, 0.0, 0.01, &off);
    }
    assert!(!kept.washing && kept.now == kept.clutch);
}

/// An alignment against a slave whose fixture holds its orientation keeps the offset it took
/// (nothing turns, nothing left to align); the control, the same alignment, turns it back.
#[test]
fn an_alignment_kept_turns_nothing() {
    let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
    let peer = msg([0.1, 0.0, 0.0], Rotation3::from_euler_angles(0.0, 0.0, 1.0), [0.0; 3]);
    let run = |keep: bool| {
        let mut off = MasterOffset::default();
        off.take(crate::mode::Reindex::Align, &own, &peer);
        if keep {
            off.keep_orientation();
        }
        let taken = off.now.r;
        for _ in 0..100 {
            off.align(0.2, 0.01);
        }
        (ang(taken.inverse() * off.now.r), off.misalign())
    };
    let (turned, left) = run(true);
    assert!(turned == 0.0 && left == 0.0, "{turned} {left}");
    let (turned, left) = run(false);
    assert!(turned > 0.01 && left < 1.0 - 0.01, "the control: {turned} rad turned, {left} left");
}
