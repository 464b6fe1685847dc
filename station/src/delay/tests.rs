use super::*;
use protocol::ConstraintKind;

fn coupling() -> Coupling {
    Coupling { ke: Vector3::repeat(400.0), lead: Vector3::zeros() }
}

fn pose(p: [f64; 3], v: [f64; 3]) -> PoseMsg {
    PoseMsg::at_rest(Role::Slave, 1, 0.0).with_p(p).with_v(v)
}

fn wall(d: f64) -> [Constraint; 3] {
    let mut m = [Constraint::default(); 3];
    m[0] = Constraint { kind: ConstraintKind::Unilateral, n: [-1.0, 0.0, 0.0], d, k: 0.0 };
    m
}

/// A mediator switched on (the delay measured over `engage_ms`) and fully blended, in `mode`
/// (no range guard). (No drag model: `damping_prior_n_s_per_m = 0`, and nothing moves to
/// identify one.)
fn engaged(strategy: Strategy) -> LocalModel {
    let cfg = DelaySettings {
        strategy,
        damping_prior_n_s_per_m: 0.0,
        drift_power_w: 0.0,
        guard: false,
        ..Default::default()
    };
    let mut m = LocalModel::new(cfg, coupling());
    for _ in 0..200 {
        m.arrived(0.2, 0.01);
        m.target(pose([0.0; 3], [0.0; 3]), || pose([0.0; 3], [0.0; 3]), 0.01);
    }
    assert!(m.on && m.blend == 1.0);
    m
}

#[test]
fn below_the_switch_the_target_is_the_peer_bit_for_bit() {
    let mut m = LocalModel::new(DelaySettings::default(), coupling());
    let peer = pose([0.01, 0.02, 0.03], [0.1, 0.0, 0.0]);
    for _ in 0..500 {
        m.arrived(0.005, 0.01);
        assert_eq!(m.target(peer, || pose([0.0; 3], [0.0; 3]), 0.01), peer);
    }
    assert!(!m.on && (m.delay.ms.unwrap() - 5.0).abs() < 1e-9);
    // the hysteresis: on above 15 ms, off only below 10 ms
    for _ in 0..500 {
        m.arrived(0.012, 0.01);
    }
    assert!(!m.on, "12 ms does not switch it on");
    for _ in 0..500 {
        m.arrived(0.02, 0.01);
    }
    assert!(m.on);
    for _ in 0..500 {
        m.arrived(0.012, 0.01);
    }
    assert!(m.on, "12 ms does not switch it off");
    for _ in 0..500 {
        m.arrived(0.005, 0.01);
    }
    assert!(!m.on, "5 ms does");
}

#[test]
fn direct_without_its_guard_never_switches() {
    let cfg = DelaySettings { strategy: Strategy::Direct, guard: false, ..Default::default() };
    let mut m = LocalModel::new(cfg, coupling());
    let peer = pose([0.01, 0.0, 0.0], [0.0; 3]);
    for _ in 0..500 {
        m.arrived(0.5, 0.01);
        assert_eq!(m.target(peer, || pose([0.0; 3], [0.0; 3]), 0.01), peer);
    }
    assert!(!m.guarding());
}

/// The range guard: `direct` follows the peer bit for bit up to `direct_range_ms` (the control:
/// 18 ms), hands the target to the mediated model past it (25 ms: the master's own tool, in free
/// motion), blending over `blend_s`, and gives it back, blended out, once the delay is below
/// `release_ms`. With the channel's layer it never acts.
#[test]
fn the_guard_hands_direct_to_the_mediated_model_past_its_range_and_back() {
    let cfg = DelaySettings { strategy: Strategy::Direct, damping_prior_n_s_per_m: 0.0, ..Default::default() };
    let mut m = LocalModel::new(cfg, coupling());
    let (peer, own) = (pose([0.01, 0.0, 0.0], [0.0; 3]), pose([0.0; 3], [0.0; 3]));
    let run = |m: &mut LocalModel, age_s: f64, n: usize| {
        let mut t = peer;
        for _ in 0..n {
            m.arrived(age_s, 0.01);
            t = m.target(peer, || own, 0.01);
        }
        t
    };
    assert_eq!(run(&mut m, 0.018, 500), peer, "within its range");
    assert!(!m.guarding() && !m.on);
    let t = run(&mut m, 0.025, 500);
    assert!(m.guarding() && m.on && m.blend == 1.0);
    assert_eq!(t.p, own.p, "the mediated model: the master's own tool in free motion");
    // back below release_ms: the blend goes out over blend_s, then direct again
    let t = run(&mut m, 0.005, 300);
    assert!(!m.guarding() && m.blend == 0.0 && t == peer, "{} {}", m.blend, t.p[0]);
    // switched live to the channel's layer while guarding: the blend goes out over blend_s
    // (not a jump), then direct again
    run(&mut m, 0.025, 300);
    assert!(m.guarding() && m.blend == 1.0);
    m.set_passivity(crate::passivity::Scheme::TdpaChannel);
    run(&mut m, 0.025, 50);
    assert!(m.guarding() && (m.blend - 0.5).abs() < 1e-9, "halfway out: {}", m.blend);
    assert_eq!(run(&mut m, 0.025, 60), peer);
    assert!(!m.guarding());
    // the channel's layer: direct is stable with it at every delay, the mediated model is not
    let mut m = LocalModel::new(cfg, coupling());
    m.set_passivity(crate::passivity::Scheme::TdpaChannel);
    assert_eq!(run(&mut m, 0.5, 300), peer);
    assert!(!m.guarding());
    // `predicted` has its own range (50 ms): 40 ms stays predicted, 60 ms is handed over
    let mut m = LocalModel::new(DelaySettings { strategy: Strategy::Predicted, ..cfg }, coupling());
    run(&mut m, 0.04, 300);
    assert!(m.on && !m.guarding());
    run(&mut m, 0.06, 300);
    assert!(m.guarding());
}

#[test]
fn a_delay_long_from_the_first_pose_on_starts_blended() {
    let mut m = LocalModel::new(DelaySettings::default(), coupling());
    m.arrived(0.5, 0.01);
    let own = pose([0.02, 0.0, 0.0], [0.0; 3]);
    assert_eq!(m.target(pose([0.0; 3], [0.0; 3]), || own, 0.01).p, own.p);
}

#[test]
fn the_blend_takes_blend_s() {
    let mut m = LocalModel::new(DelaySettings::default(), coupling());
    m.arrived(0.005, 0.01);
    m.arrived(0.2, 0.01);
    m.arrived(0.2, 0.01);
    m.delay.ms = Some(200.0);
    m.arrived(0.2, 0.01);
    let own = pose([0.0; 3], [0.0; 3]);
    for _ in 0..50 {
        m.target(pose([0.01, 0.0, 0.0], [0.0; 3]), || own, 0.01);
    }
    let t = m.target(pose([0.01, 0.0, 0.0], [0.0; 3]), || own, 0.01);
    assert!((m.blend - 0.51).abs() < 1e-9 && (t.p[0] - 0.0049).abs() < 1e-9, "{} {}", m.blend, t.p[0]);
}

#[test]
fn mediated_free_motion_follows_the_master_itself() {
    let mut m = engaged(Strategy::Mediated);
    let own = pose([0.05, 0.01, 0.0], [0.02, 0.0, 0.01]);
    let t = m.target(pose([0.0; 3], [0.0; 3]), || own, 0.01);
    assert_eq!((t.p, t.v), (own.p, own.v), "no plane: the master's own tool");
}

#[test]
fn mediated_contact_projects_on_the_plane_and_stops_the_normal_speed() {
    let mut m = engaged(Strategy::Mediated);
    // the slave reports a wall facing -x at x = 0.05 while the master is still short of it
    let own = pose([0.04, 0.01, 0.0], [0.02, 0.01, 0.0]);
    let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    assert_eq!(t.p, own.p, "short of the wall: no pull");
    assert!(m.penetration == 0.0);
    // 4 mm through it: pulled back to the plane, the speed into it removed
    let own = pose([0.054, 0.01, 0.0], [0.02, 0.01, 0.0]);
    let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    assert!((t.p[0] - 0.05).abs() < 1e-12 && t.p[1] == 0.01, "{:?}", t.p);
    assert!(t.v[0].abs() < 1e-12 && t.v[1] == 0.01);
    assert!((m.penetration - 0.004).abs() < 1e-12);
}

#[test]
fn a_plane_that_appears_inside_the_master_pushes_it_out_with_at_most_the_budget() {
    let mut m = engaged(Strategy::Mediated);
    // the contact's news arrives a round trip late: the master is already 8 mm past it
    let own = pose([0.058, 0.0, 0.0], [0.0; 3]);
    let mut last = 0.0;
    for _ in 0..100 {
        let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
        last = t.p[0];
    }
    // with all of it paid: ½ 400 (0.008)² = 12.8 mJ ≤ 20 mJ, so it reaches the slave's plane
    assert!((last - 0.05).abs() < 1e-12, "{last}");
    assert!((m.model_work_j - 0.0128).abs() < 1e-9, "{}", m.model_work_j);
    // a master 12 mm past it when the news arrives: 28.8 mJ wanted, 20 mJ paid, so the plane
    // stops 10 mm inside the master (½ 400 (0.010)² = 20 mJ)
    let mut m = engaged(Strategy::Mediated);
    let own = pose([0.062, 0.0, 0.0], [0.0; 3]);
    for _ in 0..100 {
        m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    }
    assert!((m.episode_work_j - 0.02).abs() < 1e-12, "{}", m.episode_work_j);
    assert!((m.penetration - 0.010).abs() < 1e-9, "the plane stops where the budget ends: {}", m.penetration);
    // the master clear of the plane: a new budget
    m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || pose([0.04, 0.0, 0.0], [0.0; 3]), 0.01);
    assert_eq!(m.episode_work_j, 0.0);
}

#[test]
fn the_slaves_drag_is_identified_from_its_poses_and_rendered_here() {
    let mut m = engaged(Strategy::Mediated);
    // the slave moving at 4 cm/s reports a 2.5 mm lag behind its target: 400 × 0.0025 / 0.04 = 25 N·s/m
    let slave = pose([0.0; 3], [0.04, 0.0, 0.0]).tap(|p| p.track_err = [-0.0025, 0.0, 0.0]);
    let own = pose([0.05, 0.0, 0.0], [0.02, 0.0, 0.0]);
    for _ in 0..3000 {
        m.target(slave, || own, 0.01);
    }
    assert!((m.damping - 25.0).abs() < 1e-4, "{}", m.damping);
    // rendered as loop a pulling back by b v / Ke: 25 × 0.02 / 400 = 1.25 mm
    let t = m.target(slave, || own, 0.01);
    assert!((t.p[0] - (0.05 - 0.00125)).abs() < 1e-8, "{:?}", t.p);
    // at rest, or in contact, nothing to identify: it keeps its value
    m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.track_err = [0.01, 0.0, 0.0]), || own, 0.01);
    m.target(slave.tap(|p| p.model = wall(-0.05)).tap(|p| p.track_err = [0.01, 0.0, 0.0]), || own, 0.01);
    assert!((m.damping - 25.0).abs() < 1e-4);
}

#[test]
fn the_drift_compensation_brings_a_held_back_plane_to_the_slaves_at_bounded_power() {
    let cfg = DelaySettings { damping_prior_n_s_per_m: 0.0, ..Default::default() };
    let mut m = LocalModel::new(cfg, coupling());
    m.arrived(0.5, 0.01);
    // 12 mm past the plane when it arrives: 20 mJ at once, the plane 10 mm inside the master
    let own = pose([0.062, 0.0, 0.0], [0.0; 3]);
    m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    assert!((m.penetration - 0.010).abs() < 1e-4, "{}", m.penetration);
    // the remaining 8.8 mJ comes at 2 mW: 4.4 s
    for _ in 0..300 {
        m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    }
    assert!(m.penetration < 0.0119, "not yet: {}", m.penetration);
    for _ in 0..200 {
        m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = wall(-0.05)), || own, 0.01);
    }
    assert!((m.penetration - 0.012).abs() < 1e-9, "caught up: {}", m.penetration);
    assert!((m.model_work_j - 0.0288).abs() < 1e-6, "{}", m.model_work_j);
}

#[test]
fn predicted_adds_the_slaves_tracking_error() {
    let mut m = engaged(Strategy::Predicted);
    let own = pose([0.05, 0.0, 0.0], [0.02, 0.0, 0.0]);
    let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.track_err = [-0.003, 0.001, 0.0]), || own, 0.01);
    assert!((t.p[0] - 0.047).abs() < 1e-12 && (t.p[1] - 0.001).abs() < 1e-12);
    assert_eq!(t.v, own.v);
}

#[test]
fn the_slave_models_a_contact_from_its_force_with_hysteresis() {
    let mut e = Environment::new(DelaySettings::default(), Vec::new());
    let x = Vector3::new(0.05, 0.0, 0.0);
    assert_eq!(e.update(&Vector3::new(-0.5, 0.0, 0.0), &x, None, 0.01)[0].kind, ConstraintKind::None);
    let m = e.update(&Vector3::new(-2.0, 0.0, 0.0), &x, None, 0.01);
    assert_eq!(m[0].kind, ConstraintKind::Unilateral);
    assert_eq!((m[0].n, m[0].d, m[0].k), ([-1.0, 0.0, 0.0], -0.05, 0.0), "no stiffness without a target");
    assert!(
        e.update(&Vector3::new(-0.4, 0.0, 0.0), &x, None, 0.01)[0].kind == ConstraintKind::Unilateral && e.in_contact()
    );
    // off the plane, it stays in the model, unchanged
    let left = e.update(&Vector3::new(-0.2, 0.0, 0.0), &Vector3::new(0.03, 0.0, 0.0), None, 0.01);
    assert!(!e.in_contact() && e.has_plane() && left[0] == m[0]);
    // 4 mm behind it with no force: still there; 6 mm: the object is gone
    assert!(e.update(&Vector3::zeros(), &Vector3::new(0.054, 0.0, 0.0), None, 0.01)[0] == m[0]);
    assert_eq!(e.update(&Vector3::zeros(), &Vector3::new(0.056, 0.0, 0.0), None, 0.01)[0].kind, ConstraintKind::None);
}

#[test]
fn the_slave_estimates_the_stiffness_the_master_should_feel() {
    let mut e = Environment::new(DelaySettings::default(), Vec::new());
    let x = Vector3::new(0.05, 0.0, 0.0);
    // the master's pose 10 mm past the plane, 2 N: 200 N/m; 1 mm past: too close to tell
    let f = Vector3::new(-2.0, 0.0, 0.0);
    assert_eq!(e.update(&f, &x, Some(&Vector3::new(0.051, 0.0, 0.0)), 0.01)[0].k, 0.0);
    let m = e.update(&f, &x, Some(&Vector3::new(0.06, 0.0, 0.0)), 0.01);
    assert!((m[0].k - 200.0).abs() < 1e-9, "{}", m[0].k);
    // then low-passed: a 4 N reading moves it 2 % of the way at 10 ms / 0.5 s
    let m = e.update(&(f * 2.0), &x, Some(&Vector3::new(0.06, 0.0, 0.0)), 0.01);
    assert!((m[0].k - 204.0).abs() < 1e-9, "{}", m[0].k);
}

/// While the slave's force limit acts, the force no longer answers the master's depth: the
/// plane may not soften, and is no softer than the limit's force at the simulated tool's depth.
/// The control: the same readings without the limit soften it.
#[test]
fn a_force_limit_keeps_the_plane_from_softening() {
    let x = Vector3::new(0.05, 0.0, 0.0);
    let f = Vector3::new(-3.0, 0.0, 0.0);
    // the limit holds the force at 3 N while the master's target goes from 10 to 60 mm deep
    let run = |limited: Option<Vector3<f64>>| {
        let mut e = Environment::new(DelaySettings::default(), Vec::new());
        let mut k = 0.0;
        for i in 0..200 {
            e.limited(limited.filter(|_| i > 0));
            let depth = 0.01 + 0.05 * f64::from(i) / 199.0;
            k = e.update(&f, &x, Some(&Vector3::new(0.05 + depth, 0.0, 0.0)), 0.01)[0].k;
        }
        k
    };
    let free = run(None);
    assert!(free < 200.0, "without the limit the plane softens toward 3 N / 60 mm: {free}");
    // with it: the first reading's 300 N/m holds, and the simulated tool 5 mm deep sets 600
    let held = run(Some(Vector3::new(0.055, 0.0, 0.0)));
    assert!((held - 600.0).abs() < 1e-9, "{held}");
    let far = run(Some(Vector3::new(0.09, 0.0, 0.0)));
    assert!((far - 300.0).abs() < 1e-9, "no softer than learnt before: {far}");
}

#[test]
fn a_softer_plane_is_rendered_through_part_of_loop_as_spring() {
    let mut m = engaged(Strategy::Mediated);
    let mut model = wall(-0.05);
    model[0].k = 100.0;
    let own = pose([0.054, 0.0, 0.0], [0.0; 3]);
    for _ in 0..10 {
        m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = model), || own, 0.01);
    }
    let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = model), || own, 0.01);
    // 4 mm in at 100 N/m through a 400 N/m spring: pulled a quarter of the way
    assert!((t.p[0] - 0.053).abs() < 1e-12, "{:?}", t.p);
    // a stiffer plane than the coupling is rendered at the coupling's stiffness
    model[0].k = 1e4;
    for _ in 0..10 {
        m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = model), || pose([0.04, 0.0, 0.0], [0.0; 3]), 0.01);
    }
    let t = m.target(pose([0.0; 3], [0.0; 3]).tap(|p| p.model = model), || own, 0.01);
    assert!((t.p[0] - 0.05).abs() < 1e-12, "{:?}", t.p);
}

#[test]
fn the_fixture_is_two_planes_through_its_line() {
    let line = itasc::Pose::new(Vector3::new(0.5, 0.1, 0.2), nalgebra::Rotation3::identity());
    let reg = itasc::Pose::new(Vector3::new(0.5, 0.0, 0.0), nalgebra::Rotation3::identity());
    let planes = fixture_planes(&line, [false, true, true], &reg);
    assert_eq!(planes.len(), 2);
    assert_eq!((planes[0].n, planes[0].d), ([0.0, 1.0, 0.0], 0.1));
    assert_eq!((planes[1].n, planes[1].d), ([0.0, 0.0, 1.0], 0.2));
    let mut e = Environment::new(DelaySettings::default(), planes);
    let m = e.update(&Vector3::zeros(), &Vector3::zeros(), None, 0.01);
    assert_eq!(
        m.iter().map(|c| c.kind).collect::<Vec<_>>(),
        [ConstraintKind::None, ConstraintKind::Bilateral, ConstraintKind::Bilateral]
    );
}

#[test]
fn bad_settings_name_their_key() {
    let bad = DelaySettings { engage_ms: 8.0, ..Default::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("teleop.delay.engage_ms"));
    let bad = DelaySettings { contact_off_n: 1.0, ..Default::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("teleop.delay.contact_on_n"));
    assert!(DelaySettings { blend_s: 0.0, ..Default::default() }.validate().is_err());
}

trait Tap: Sized {
    fn tap(mut self, f: impl FnOnce(&mut Self)) -> Self {
        f(&mut self);
        self
    }
}
impl Tap for PoseMsg {}
