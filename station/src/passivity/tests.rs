//! The passivity observers and controllers against energies computed by hand: a spring of
//! 400 N/m per axis (`H = ½ Ke d²`), motion along x only, no lead.

use super::*;
use crate::config::TeleopSettings;
use itasc::Twist;
use nalgebra::{DVector, Vector3, Vector6};
use protocol::{PoseMsg, Role};

const KE: f64 = 400.0;

fn tdpa(scheme: Scheme) -> Tdpa {
    let cfg = TeleopSettings { passivity: scheme, reservoir_j: 1.0, drift_tau_s: 1.0, ..Default::default() };
    Tdpa::new(cfg, Coupling { ke: Vector3::repeat(KE), lead: Vector3::zeros() })
}

fn peer(x: f64, energy: f64) -> Option<PeerTarget> {
    let msg = PoseMsg::at_rest(Role::Master, 1, 0.0).with_p([x, 0.0, 0.0]).with_energy(energy);
    Some(PeerTarget { msg, speed_cap: None, turn_cap: None })
}

fn x(v: f64) -> Vector3<f64> {
    Vector3::new(v, 0.0, 0.0)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// Observe only: what the spring handed this station and what the peer said it sent.
#[test]
fn the_observer_counts_the_spring_energy_by_hand() {
    let mut t = tdpa(Scheme::Off);
    // engagement: the spring starts stretched by 1 cm, ½·400·0.01² = 0.02 J that nobody sent
    let out = t.filter(peer(0.01, 0.0), x(0.0), 0.01).unwrap();
    assert!(close(t.engagement, 0.02) && close(t.sent, 0.0) && close(t.received, 0.0));
    assert_eq!(out.msg.p[0], 0.01);
    // this station moves 5 mm toward the target: the spring gave it 0.02 − 0.005 = 0.015 J
    t.filter(peer(0.01, 0.0), x(0.005), 0.01);
    assert!(close(t.own_work, 0.015), "{}", t.own_work);
    assert!(close(t.received, 0.015) && close(t.sent, 0.0));
    assert!(close(t.observed(), -0.015), "{}", t.observed());
    // the peer moves to 2 cm having sent 0.03 J: the target end stretches the spring from
    // 0.005 J to ½·400·0.015² = 0.045 J, 0.04 J out of the channel into this station's spring
    t.filter(peer(0.02, 0.03), x(0.005), 0.01);
    assert!(close(t.peer_sent, 0.03) && close(t.received, 0.055), "{}", t.received);
    assert!(close(t.observed(), 0.03 - 0.055));
    assert_eq!(t.alpha, 1.0, "observing only, the target is untouched");
    // pulled back by this station: 4 mm more (0.045 → ½·400·0.011² = 0.0242 J), it went out
    // of the spring into the tool, so received grows by 0.0208 J
    t.filter(peer(0.02, 0.03), x(0.009), 0.01);
    assert!(close(t.received, 0.055 + 0.0208), "{}", t.received);
    // the station stretching its own spring is energy *into* the network: sent
    t.filter(peer(0.02, 0.03), x(0.0), 0.01);
    assert!(close(t.sent, 0.5 * KE * (0.02f64.powi(2) - 0.011f64.powi(2))), "{}", t.sent);
    // the peer gone: the spring is released, the next pose is a new engagement
    assert!(t.filter(None, x(0.0), 0.01).is_none());
    t.filter(peer(0.01, 0.03), x(0.0), 0.01);
    assert!(close(t.engagement, 0.04));
}

/// The channel controller lets the target stretch the spring only by the margin the peer sent.
#[test]
fn the_channel_controller_scales_the_target_to_the_margin() {
    let mut t = tdpa(Scheme::TdpaChannel);
    t.filter(peer(0.01, 0.0), x(0.0), 0.01);
    // the peer moves 1 cm further having sent 0.01 J; the spring holds 0.02 J and may reach
    // 0.03 J: ½·400·d² = 0.03, d = √0.00015 = 12.247 mm, so the target takes 22.47 % of the step
    let out = t.filter(peer(0.02, 0.01), x(0.0), 0.01).unwrap();
    let d = 0.00015f64.sqrt();
    assert!((t.alpha - (d - 0.01) / 0.01).abs() < 1e-6, "alpha {}", t.alpha);
    assert!((out.msg.p[0] - d).abs() < 1e-8 && out.msg.v == [0.0; 3], "{:?}", out.msg.p);
    assert!((t.received - 0.01).abs() < 1e-8, "{}", t.received);
    assert!(t.observed() > -1e-8, "received ≤ sent by the peer: {}", t.observed());
    assert!((t.drift() - (0.02 - d)).abs() < 1e-8, "the target behind the peer: {}", t.drift());
}

/// A deficit is burnt from the spring's stored energy, never more than it holds.
#[test]
fn a_deficit_is_dissipated_from_the_spring() {
    let mut t = tdpa(Scheme::TdpaChannel);
    t.filter(peer(0.01, 0.0), x(0.0), 0.01);
    // the station moves 5 mm: a deficit of 0.015 J; the target stays; the spring holds
    // 0.005 J, all of which is burnt (target pulled onto the tool)
    let out = t.filter(peer(0.01, 0.0), x(0.005), 0.01).unwrap();
    assert!(close(t.dissipated, 0.005), "{}", t.dissipated);
    assert!((out.msg.p[0] - 0.005).abs() < 1e-9 && t.alpha == 0.0);
    assert!(close(t.observed(), -0.01), "what is left of the deficit: {}", t.observed());
}

/// The station's ports: coupling work + physical work − the joint controller's stored energy.
#[test]
fn the_station_port_by_hand() {
    let (kq, dt) = (DVector::from_vec(vec![100.0]), 0.01);
    let mut p = StationPort::new(1.0);
    // 0.01 J from the spring; the operator pushes −x (1 N on the tool against v = −0.5 m/s):
    // −f·v dt = +0.005 J in; the controller's first stored energy (½·2²/100 = 0.02 J) is the
    // reference, not a change
    let s = p.update(
        0.01,
        &force(Vector3::new(1.0, 0.0, 0.0)),
        &vel(Vector3::new(-0.5, 0.0, 0.0)),
        &DVector::from_vec(vec![2.0]),
        &kq,
        dt,
    );
    assert!(close(p.margin, 0.015) && s == 1.0);
    // the station does 0.02 J on the hand and stores 0.045 − 0.02 = 0.025 J more: −0.03 J,
    // the feed-forward fades by 0.03 / (0.2 · 1 J)
    let s = p.update(
        0.0,
        &force(Vector3::new(2.0, 0.0, 0.0)),
        &vel(Vector3::new(1.0, 0.0, 0.0)),
        &DVector::from_vec(vec![3.0]),
        &kq,
        dt,
    );
    assert!(close(p.margin, -0.03) && close(s, 0.85), "{} {s}", p.margin);
    // a deficit beyond the fade: no feed-forward at all
    let s = p.update(
        0.0,
        &force(Vector3::new(10.0, 0.0, 0.0)),
        &vel(Vector3::new(2.0, 0.0, 0.0)),
        &DVector::from_vec(vec![3.0]),
        &kq,
        dt,
    );
    assert!(close(p.margin, -0.23) && s == 0.0);
    // energy banked above the reservoir is not kept
    p.update(5.0, &Vector6::zeros(), &Twist::zero(), &DVector::from_vec(vec![3.0]), &kq, dt);
    assert!(close(p.margin, 1.0) && p.scale == 1.0);
    // a moment counts as a force does: the arm's 2 N·m about z turning at 0.5 rad/s with it
    // hands the operator 0.01 J in a step
    let mut p = StationPort::new(1.0);
    let tau = DVector::from_vec(vec![0.0]);
    let twist = Twist { v: Vector3::zeros(), w: Vector3::new(0.0, 0.0, 0.5) };
    p.update(0.0, &Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 2.0), &twist, &tau, &kq, dt);
    assert!(close(p.margin, -0.01), "{}", p.margin);
}

fn force(f: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
}

fn vel(v: Vector3<f64>) -> Twist {
    Twist { v, w: Vector3::zeros() }
}
