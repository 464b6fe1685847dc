use super::*;
use crate::config::{Loops, StationArm};
use crate::{ChannelConfig, Supervision};
use itasc::controller::Controller;
use itasc::pr2::Side;
use nalgebra::DVector;
use protocol::PoseMsg;
use protocol::Role;

fn slave() -> StationNode {
    node(Role::Slave)
}

fn node(role: Role) -> StationNode {
    let side = if role == Role::Slave { Side::Right } else { Side::Left };
    let arm = StationArm::paper(side);
    let loops = Loops::default();
    let model = itasc::pr2::arm(side);
    let kq = vec![240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0];
    let controller = Controller {
        model,
        loops: vec![loops.loop_a(), loops.loop_b()],
        kq: DVector::from_column_slice(&kq),
        solver: Default::default(),
        force_limit: None,
    };
    let mut st = Station::new(role, controller, DVector::from_column_slice(&arm.q0), arm.registration.pose());
    st.hold_on_loss = role == Role::Slave;
    let cfg = NodeSettings {
        rate_hz: 100.0,
        kq,
        supervision: Supervision::default(),
        channel: ChannelConfig::default(),
        start_from_arm: true,
        teleop: Default::default(),
        coupling: crate::passivity::Coupling::of(&loops),
        peer_holds_orientation: false,
    };
    StationNode::new(st, cfg)
}

fn meas(seq: u64, t: f64, q: &[f64]) -> JointMeasurement {
    JointMeasurement { seq, t, qr: q.to_vec(), qr_dot: vec![0.0; 7], tau: vec![0.0; 7] }
}

/// The slave's arm at `q0`, its second joint moving a little (1 mrad at 3 rad/s).
fn wobbling(seq: u64, t: f64, q0: &[f64]) -> JointMeasurement {
    let mut q = q0.to_vec();
    q[1] += 0.001 * (t * 3.0).sin();
    meas(seq, t, &q)
}

fn peer_at(seq: u64, t: f64, x: f64) -> PoseMsg {
    PoseMsg::at_rest(Role::Master, seq, t).with_p([x, 0.0, 0.0]).echoed()
}

#[test]
fn starts_from_the_arm_and_steps_once_per_measurement() {
    let mut n = slave();
    let mut q = StationArm::paper(Side::Right).q0;
    q[0] += 0.1; // the arm is not where the configuration says
    let m = meas(1, 0.0, &q);
    let t = n.tick(0.0, Inputs { measurement: Some((&m, 0.0)), ..Default::default() });
    let sp = t.setpoint.expect("stepped");
    assert!((sp.q[0] - q[0]).abs() < 1e-9, "the simulated robot starts at the arm: {} vs {}", sp.q[0], q[0]);
    assert!(t.row.is_some() && n.columns()[0] == "t" && n.columns().len() == t.row.unwrap().len());
    let p = t.pose.expect("pose out");
    assert!((p.t_send - 0.01).abs() < 1e-12, "stamped with the time it is valid for");
    // the same measurement again: no second step
    let again = n.tick(0.01, Inputs { measurement: Some((&m, 0.0)), ..Default::default() });
    assert!(again.setpoint.is_none() && again.row.is_none());
    assert_eq!(n.report().cycles, 1);
}

#[test]
fn a_silent_arm_holds_and_republishes_the_pose() {
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let m = meas(1, 0.0, &q0);
    let first = n.tick(0.0, Inputs { measurement: Some((&m, 0.0)), ..Default::default() });
    assert!(!first.pose.expect("a pose").holding, "the control: a fresh measurement, not holding");
    // 0.2 s later the same sample is stale (arm_timeout_s = 0.1): no step, a pose per period,
    // each saying it holds (the peer must not pull toward an arm this station cannot move)
    let mut poses = 0;
    for k in 0..10 {
        let t = n.tick(0.2 + 0.01 * k as f64, Inputs { measurement: Some((&m, 0.0)), ..Default::default() });
        assert!(t.setpoint.is_none());
        assert!(t.pose.as_ref().is_none_or(|p| p.holding), "a held pose says so");
        poses += t.pose.is_some() as usize;
    }
    assert!((9..=10).contains(&poses), "{poses}");
    assert!(n.report().held_cycles >= 9);
    // a measurement with the wrong joint count is not fresh either
    let bad = meas(2, 0.3, &[0.0; 3]);
    assert!(n.tick(0.31, Inputs { measurement: Some((&bad, 0.31)), ..Default::default() }).setpoint.is_none());
}

#[test]
fn the_first_engagement_is_speed_capped() {
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let mut prev: Option<[f64; 3]> = None;
    let mut vmax: f64 = 0.0;
    for k in 0..100u64 {
        let t = k as f64 * 0.01;
        let m = meas(k + 1, t, &q0);
        // the master's tool 5 cm away from the first cycle on
        let peer = [(peer_at(k + 1, t, 0.05), t)];
        let tick = n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &peer, ..Default::default() });
        let p = tick.pose.unwrap().p;
        if let Some(q) = prev {
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            vmax = vmax.max(d / 0.01);
        }
        prev = Some(p);
    }
    assert!(vmax <= 0.05 * 1.001, "first engagement capped at 0.05 m/s, peak {vmax}");
    assert!(vmax > 0.04, "and it does move toward the peer ({vmax})");
}

#[test]
fn without_its_peer_the_slave_holds_its_setpoint() {
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let mut last = None;
    for k in 0..300u64 {
        let t = k as f64 * 0.01;
        let m = wobbling(k + 1, t, &q0);
        let peer = if t < 1.0 { vec![(peer_at(k + 1, t, 0.0), t)] } else { vec![] };
        let tick = n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &peer, ..Default::default() });
        let sp = tick.setpoint.unwrap().q;
        if t > 1.3 {
            // the peer is gone (0.2 s timeout): the setpoint is the arm's joints at the loss, constant
            if let Some(prev) = &last {
                assert_eq!(&sp, prev, "constant setpoint while alone at t = {t}");
            }
            last = Some(sp);
        }
    }
    assert!(n.station.holding());
    let i = n.columns().iter().position(|c| c == "s_sim_limited").unwrap();
    let t = 3.0;
    let m = meas(400, t, &q0);
    let row = n.tick(t, Inputs { measurement: Some((&m, t)), ..Default::default() }).row.unwrap();
    assert_eq!(row[i], 0.0, "holding is not a simulated-robot limit");
    assert_eq!(n.report().peer_losses, 1);
}

/// The clutch: the slave holds while its command says so, and also while the master's poses say
/// the master is clutched (before its own command arrives); its status and pose report it.
#[test]
fn the_clutch_holds_the_slave_and_is_reported() {
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let on = protocol::ClutchCmd { seq: 1, clutched: true };
    let m = meas(1, 0.0, &q0);
    let peer = [(peer_at(1, 0.0, 0.0), 0.0)];
    let t =
        n.tick(0.0, Inputs { measurement: Some((&m, 0.0)), peer_poses: &peer, clutch: Some(on), ..Default::default() });
    assert!(t.status.expect("first status").clutched && n.clutched());
    assert!(t.pose.unwrap().clutched);
    assert!(n.station.holding(), "held while clutched, the master present");
    // released: the master's pose (present, not clutched) engages loop a again
    let off = protocol::ClutchCmd { seq: 2, clutched: false };
    let m2 = meas(2, 0.01, &q0);
    let peer = [(peer_at(2, 0.01, 0.0), 0.01)];
    n.tick(0.01, Inputs { measurement: Some((&m2, 0.01)), peer_poses: &peer, clutch: Some(off), ..Default::default() });
    assert!(!n.station.holding() && !n.clutched());
    // the master says it is clutched: the slave holds though its own command is off
    let mut p = peer_at(3, 0.02, 0.0);
    p.clutched = true;
    let m3 = meas(3, 0.02, &q0);
    n.tick(0.02, Inputs { measurement: Some((&m3, 0.02)), peer_poses: &[(p, 0.02)], ..Default::default() });
    assert!(n.station.holding(), "the master let go first");
}

#[test]
fn an_overloaded_host_holds_the_slave_and_re_engages_through_the_ramp() {
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let mut last = None;
    let mut modes = vec![];
    for k in 0..600u64 {
        let t = k as f64 * 0.01;
        let m = wobbling(k + 1, t, &q0);
        // the master stays present throughout; the host is overloaded from 2 s to 3 s
        let peer = [(peer_at(k + 1, t, 0.0), t)];
        let overloaded = (2.0..3.0).contains(&t);
        let tick =
            n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &peer, overloaded, ..Default::default() });
        if modes.last() != Some(&n.mode().wire()) {
            modes.push(n.mode().wire());
        }
        if overloaded {
            // nothing the arm would act on: its watchdog holds it meanwhile
            assert!(tick.setpoint.is_none(), "a setpoint sent while overloaded at t = {t}");
            assert!(n.station.holding() && !n.mode().follows());
        } else {
            // the control: every other step sends one
            last = Some(tick.setpoint.expect("a setpoint").q);
        }
    }
    assert!(last.is_some());
    assert_eq!(n.report().setpoints_withheld, 100, "the 100 steps of the overload");
    use protocol::StationMode as W;
    // the first ramp (2 s) cut by the overload, then `Alone` and at once, within the same tick,
    // the ramp again (the peer is there), and engaged after it
    assert_eq!(modes, [W::Engaging, W::Overloaded, W::Engaging, W::Engaged], "{modes:?}");
    assert_eq!(n.report().peer_losses, 0, "an overload is not a loss");
}

/// A station back from an overload starts again from its arm: a master's arm moved on in the
/// operator's hand meanwhile (its watchdog yields), and the first setpoint after is where the arm
/// is, not a pull back to where the simulated robot was. The control: the same measurement
/// without the overload, the setpoint still 0.01 rad or more short of the arm (0.0198 measured).
#[test]
fn a_station_back_from_an_overload_starts_from_its_arm() {
    let first_after = |overloaded: bool| {
        let mut n = node(Role::Master);
        let q0 = StationArm::paper(Side::Left).q0;
        for k in 0..100u64 {
            let m = meas(k + 1, k as f64 * 0.01, &q0);
            n.tick(k as f64 * 0.01, Inputs { measurement: Some((&m, k as f64 * 0.01)), ..Default::default() });
        }
        let mut moved = q0.clone();
        moved[0] += 0.05;
        let m = meas(101, 1.0, &moved);
        let t = n.tick(1.0, Inputs { measurement: Some((&m, 1.0)), overloaded, ..Default::default() });
        assert_eq!(t.setpoint.is_none(), overloaded, "withheld while overloaded");
        // the next step, the host keeping up again
        let m = meas(102, 1.01, &moved);
        let t = n.tick(1.01, Inputs { measurement: Some((&m, 1.01)), ..Default::default() });
        t.setpoint.expect("stepped").q[0] - moved[0]
    };
    let resynced = first_after(true);
    assert!(resynced.abs() < 1e-9, "the setpoint {resynced} rad from the arm");
    let control = first_after(false);
    assert!(control.abs() > 0.01, "the control: {control} rad from the arm");
}

/// A peer that says it holds (its host overloaded) is absent: no pull toward it, its pose says so
/// from the holding station, and loop a engages again through the ramp when it stops holding.
/// The control: the same poses without the flag keep the pair engaged.
#[test]
fn a_holding_peer_is_absent_and_a_holding_station_says_so() {
    use protocol::StationMode as W;
    let run = |flag: bool| {
        let mut n = slave();
        let q0 = StationArm::paper(Side::Right).q0;
        let mut modes = vec![];
        for k in 0..800u64 {
            let t = k as f64 * 0.01;
            let m = wobbling(k + 1, t, &q0);
            let mut p = peer_at(k + 1, t, 0.0);
            p.holding = flag && (2.5..3.5).contains(&t);
            n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &[(p, t)], ..Default::default() });
            if modes.last() != Some(&n.mode().wire()) {
                modes.push(n.mode().wire());
            }
            if p.holding && t > 2.6 {
                assert!(!n.mode().follows() && n.station.holding(), "no pull toward a holding peer at {t}");
            }
        }
        modes
    };
    assert_eq!(run(true), [W::Engaging, W::Engaged, W::Alone, W::Engaging, W::Engaged]);
    assert_eq!(run(false), [W::Engaging, W::Engaged], "the control");
    // the holding station's own pose carries the flag
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let m = meas(1, 0.0, &q0);
    let t = n.tick(0.0, Inputs { measurement: Some((&m, 0.0)), overloaded: true, ..Default::default() });
    assert!(t.pose.expect("a pose").holding && n.mode() == crate::mode::Mode::Overloaded);
}

/// A console's passivity command: the station runs the mode from that tick (its trace's
/// `pc_scheme` and its status say so, the status at once), and loop b's feed-forward is whole
/// again when it is switched off.
#[test]
fn a_passivity_command_switches_the_mode_and_is_reported() {
    use protocol::{PassivityCmd, PassivityScheme as P};
    let mut n = slave();
    let q0 = StationArm::paper(Side::Right).q0;
    let mut k = 0u64;
    let mut tick = |n: &mut StationNode, cmd: Option<P>| {
        k += 1;
        let t = k as f64 * 0.01;
        let m = meas(k, t, &q0);
        let passivity = cmd.map(|mode| PassivityCmd { seq: k, scheme: mode });
        let peer = [(peer_at(k, t, 0.0), t)];
        n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &peer, passivity, ..Default::default() })
    };
    let first = tick(&mut n, None);
    let i = n.columns().iter().position(|c| c == "s_pc_scheme").unwrap();
    assert_eq!(first.row.as_ref().unwrap()[i], 0.0);
    assert_eq!(first.status.unwrap().passivity, P::Off);
    // tdpa_channel with the delay's local model (the default, mediated) is refused: the mode
    // stays off, the status says so at once, the refusal is counted
    for (mode, runs, index) in [(P::TdpaChannel, P::Off, 0.0), (P::Tdpa, P::Tdpa, 1.0), (P::Off, P::Off, 0.0)] {
        let t = tick(&mut n, Some(mode));
        assert_eq!(t.row.as_ref().unwrap()[i], index, "{mode:?}");
        assert_eq!(t.status.expect("a status at once").passivity, runs);
        let t = tick(&mut n, None);
        assert_eq!((t.row.unwrap()[i], t.status.is_none()), (index, true), "{mode:?}: it stays, no new status");
    }
    assert_eq!(n.report().passivity_refused, 1);
    let b = n.station.loop_b.expect("loop b");
    // the node's stack is [a, b]
    assert_eq!(n.station.controller.loops[1].feed_forward, b.feed_forward(), "off: loop b's feed-forward whole");
    // the control: with the slave's pose as loop a's target (direct) and the guard off (the
    // stability study's plain scheme) it runs
    let mut n = slave();
    n.cfg.teleop.delay.strategy = crate::delay::Strategy::Direct;
    n.cfg.teleop.delay.guard = false;
    tick(&mut n, None);
    let t = tick(&mut n, Some(P::TdpaChannel));
    assert_eq!((t.row.unwrap()[i], n.report().passivity_refused), (2.0, 0));
}

/// A pose older than `supervision.pose_max_age_s` when it arrives (a queue that delivers
/// seconds late) is treated as absent: counted, never followed, so the slave stays alone. The
/// control: the same poses stamped fresh engage it; and a pose before any echo (the peer's clock
/// unknown) is not followed either.
#[test]
fn a_pose_seconds_old_is_absent() {
    let run = |age_s: f64, echoed: bool| {
        let mut n = slave();
        let q0 = StationArm::paper(Side::Right).q0;
        let mut engaged = 0;
        for k in 0..100u64 {
            let t = 3.0 + k as f64 * 0.01;
            let m = meas(k + 1, t, &q0);
            // a peer on this clock whose path takes `age_s` each way: its echo of this
            // station's stamp from a round trip ago (the offset comes out 0)
            let mut p = peer_at(k + 1, t - age_s, 0.0);
            p.echo = echoed.then_some(protocol::Echo { t: t - 2.0 * age_s, held: 0.0 });
            let tick = n.tick(t, Inputs { measurement: Some((&m, t)), peer_poses: &[(p, t)], ..Default::default() });
            engaged += usize::from(tick.peer_stamp.is_some());
        }
        (engaged, n.report())
    };
    let (engaged, r) = run(2.5, true);
    assert_eq!((engaged, r.poses_too_old), (0, 100), "2.5 s old: absent");
    let (engaged, r) = run(0.02, true);
    assert!(engaged > 90 && r.poses_too_old == 0, "the control, 20 ms old: followed on {engaged} steps");
    let (engaged, r) = run(0.02, false);
    assert_eq!((engaged, r.poses_before_sync), (0, 100), "no echo: the peer's clock is unknown");
}
