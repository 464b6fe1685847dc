//! The delay layer as the node uses it: one object, one target per step.

use super::*;
use protocol::ConstraintKind;

fn coupling() -> Coupling {
    Coupling { ke: Vector3::repeat(400.0), lead: Vector3::zeros() }
}

fn layer(role: Role, settings: DelaySettings) -> DelayLayer {
    let fixture = vec![Constraint { kind: ConstraintKind::Bilateral, n: [0.0, 1.0, 0.0], d: 0.0, k: 0.0 }];
    DelayLayer::new(role, settings, coupling(), crate::passivity::Scheme::Off, || fixture, 100.0)
}

/// The peer's pose at `t` moving along x at 0.1 m/s.
fn peer(t: f64) -> PoseMsg {
    PoseMsg::at_rest(Role::Slave, (t * 100.0) as u64, t).with_p([0.1 * t, 0.0, 0.0]).with_v([0.1, 0.0, 0.0])
}

/// 2 s of the peer's poses arriving `age_s` old; the target at the end, from the newest pose.
fn run(l: &mut DelayLayer, age_s: f64, own: PoseMsg) -> PoseMsg {
    let mut target = peer(0.0);
    for k in 0..200 {
        let t = k as f64 * 0.01;
        let m = peer(t - age_s);
        l.arrived(m, age_s, 0.01);
        target = l.target(t, m, (age_s + 0.02, 0.1), |m| m, || own, 0.01);
    }
    target
}

#[test]
fn direct_without_its_guard_is_the_identity_and_builds_nothing() {
    let settings = DelaySettings { strategy: Strategy::Direct, guard: false, ..Default::default() };
    assert!(!settings.may_switch_in());
    for role in [Role::Master, Role::Slave] {
        let mut l = layer(role, settings);
        assert!(!l.models_environment(), "{role:?}: no environment model");
        let own = PoseMsg::at_rest(Role::Master, 0, 0.0).with_p([0.5, 0.0, 0.0]);
        let carried = peer(1.0);
        let mut asked = false;
        for k in 0..200 {
            l.arrived(peer(k as f64 * 0.01), 0.5, 0.01);
        }
        let t = l.target(
            2.0,
            carried,
            (0.5, 0.1),
            |m| m,
            || {
                asked = true;
                own
            },
            0.01,
        );
        assert_eq!(t, carried, "{role:?}: the carried pose, bit for bit, at 500 ms");
        assert!(!asked, "{role:?}: the local model never asked for the own tool");
        assert!(!l.on() && !l.loop_b_on_observer());
    }
}

#[test]
fn the_slave_models_its_environment_where_a_master_could_render_it() {
    for (settings, builds) in [
        (DelaySettings::default(), true),
        (DelaySettings { strategy: Strategy::Predicted, guard: false, ..Default::default() }, true),
        (DelaySettings { strategy: Strategy::Direct, ..Default::default() }, true), // the guard may hand it over
        (DelaySettings { strategy: Strategy::Direct, guard: false, ..Default::default() }, false),
    ] {
        assert_eq!(layer(Role::Slave, settings).models_environment(), builds, "{settings:?}");
        assert!(!layer(Role::Master, settings).models_environment(), "never at the master");
    }
    // what it models goes out with its poses
    let mut l = layer(Role::Slave, DelaySettings::default());
    l.tracked(&Vector3::new(0.01, 0.0, 0.0), Some(&Vector3::zeros()));
    l.observed(&Vector3::zeros(), &Vector3::zeros(), None, None, 0.01);
    let mut pose = PoseMsg::at_rest(Role::Slave, 1, 0.0);
    l.stamp(&mut pose);
    assert_eq!(pose.track_err, [0.01, 0.0, 0.0]);
    assert_eq!(pose.model[0].kind, ConstraintKind::None, "no contact yet: its slot empty");
    assert_eq!(pose.model[1].kind, ConstraintKind::Bilateral, "the fixture's plane");
}

#[test]
fn under_delay_the_master_follows_its_local_model_and_the_slave_the_played_out_pose() {
    let own = PoseMsg::at_rest(Role::Master, 0, 0.0).with_p([0.5, 0.0, 0.0]);
    // below the switch: the newest pose as it came
    let mut m = layer(Role::Master, DelaySettings::default());
    let t = run(&mut m, 0.005, own);
    assert_eq!(t, peer(1.99 - 0.005), "5 ms: the carried pose, bit for bit");
    assert!(!m.on());
    // 200 ms: the master's target is its own tool (free motion, mediated), blended in
    let mut m = layer(Role::Master, DelaySettings::default());
    let t = run(&mut m, 0.2, own);
    assert!(m.on() && m.loop_b_on_observer());
    assert!((t.p[0] - 0.5).abs() < 1e-9, "the master's own tool: {:?}", t.p);
    // the slave plays out the master's trajectory at the lag (0.22 s behind now, 0.02 s behind
    // the newest pose), not the newest pose
    let mut s = layer(Role::Slave, DelaySettings::default());
    let t = run(&mut s, 0.2, own);
    assert!(s.on());
    assert!((t.p[0] - 0.1 * (1.99 - 0.22)).abs() < 1e-9, "played out 20 ms behind the newest: {:?}", t.p);
    // after an overload it starts again: out, below the switch again until a long delay is measured
    s.restart();
    assert!(!s.on() && !s.loop_b_on_observer());
}

#[test]
fn the_frame_is_applied_between_the_playout_and_the_local_model() {
    let settings = DelaySettings { strategy: Strategy::Direct, guard: false, ..Default::default() };
    let mut l = layer(Role::Master, settings);
    let t = l.target(0.0, peer(0.0), (0.0, 0.1), |m| m.with_p([9.0, 0.0, 0.0]), || peer(0.0), 0.01);
    assert_eq!(t.p, [9.0, 0.0, 0.0]);
}
