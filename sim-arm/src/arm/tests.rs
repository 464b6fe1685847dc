use super::*;
use crate::world::{Hand, HandGrasp, HandMotion, Object};
use itasc::pr2::{self, Side};

fn q0() -> DVector<f64> {
    DVector::from_row_slice(&[0.0, 1.157263, 0.0, -2.135548, std::f64::consts::PI, -0.978285, std::f64::consts::PI])
}

fn free_arm(cfg: ArmConfig) -> ArmSim {
    ArmSim::new(pr2::arm(Side::Right), cfg, q0(), World::default()).unwrap()
}

/// With damping and control off, kinetic energy is conserved.
#[test]
fn energy_conserved_without_damping_or_control() {
    let cfg = ArmConfig {
        kq: vec![1e-9; 7],
        urdf_damping: false,
        stop_stiffness: 0.0,
        stop_damping: 0.0,
        ..Default::default()
    };
    let mut arm = free_arm(cfg);
    arm.set_velocity(DVector::from_row_slice(&[0.3, -0.2, 0.5, 0.4, -0.6, 0.8, 1.0]));
    let e0 = arm.kinetic_energy();
    let mut worst: f64 = 0.0;
    for k in 1..=2000 {
        arm.advance_to(k as f64 * 1e-3);
        worst = worst.max((arm.kinetic_energy() - e0).abs() / e0);
    }
    assert!(worst < 0.01, "relative energy error {worst}");
    assert_eq!(arm.faults, 0);
}

/// M(q) is symmetric positive definite across the workspace.
#[test]
fn mass_matrix_spd_across_configurations() {
    let mut arm = free_arm(ArmConfig::default());
    for k in 0..20 {
        let q = DVector::from_fn(7, |i, _| ((k * 7 + i) as f64 * 0.618).sin() * 1.5);
        arm.q = q;
        let m = arm.mass_matrix();
        assert!((&m - m.transpose()).norm() < 1e-12);
        assert!(m.symmetric_eigenvalues().min() > 0.0, "config {k}");
    }
}

/// With no force applied, an arm at rest stays at rest.
#[test]
fn at_rest_stays_at_rest() {
    for gravity in [Gravity::Off, Gravity::Compensated] {
        let mut arm = free_arm(ArmConfig { gravity, ..Default::default() });
        arm.advance_to(2.0);
        let (q, qd) = arm.state();
        assert!((q - q0()).norm() < 1e-9, "{gravity:?} drifted {}", (q - q0()).norm());
        assert!(qd.norm() < 1e-9);
    }
}

/// The joint controller is the spring `Kq`: a constant torque from the world deflects joint i by
/// tau / Kq_i at rest, and the measured torque reports it.
#[test]
fn joint_controller_is_a_spring() {
    let mut arm = free_arm(ArmConfig::default());
    let f = Vector3::new(0.0, 3.0, 0.0);
    arm.world.hand = Some(Hand {
        grasp: HandGrasp::default(),
        motion: HandMotion::Force { force: f, ramp_s: 0.5 },
        anchor: arm.tool().0,
        releases: Vec::new(),
        regrasped: Default::default(),
    });
    arm.advance_to(8.0);
    let m = arm.measurement().clone();
    let (_, j) = arm.model.fk_jacobian(&m.qr);
    let tau_ext = j.transpose() * DVector::from_row_slice(&[f.x, f.y, f.z, 0.0, 0.0, 0.0]);
    // static balance: the controller cancels the hand's torque
    assert!((&m.tau + &tau_ext).norm() < 1e-3 * tau_ext.norm(), "tau {} vs {}", m.tau, tau_ext);
    assert!(m.qr_dot.norm() < 1e-4);
}

/// Measurements come at the interface rate, not the physics rate.
#[test]
fn samples_at_interface_rate() {
    let mut arm = free_arm(ArmConfig::default());
    let mut samples = 0;
    for k in 1..=1000 {
        if arm.advance_to(k as f64 * 1e-3) {
            samples += 1;
        }
    }
    assert_eq!(samples, 100);
    assert!((arm.measurement().t - 1.0).abs() < 1e-12);
}

#[test]
fn object_stops_the_tool() {
    let mut arm = free_arm(ArmConfig::default());
    let p = arm.tool().0.p;
    arm.world.object = Some(Object { point: [p.x + 0.01, p.y, p.z], ..Default::default() });
    // command the arm forward through the object
    let mut q_set = q0();
    q_set[1] -= 0.1;
    q_set[3] += 0.1;
    arm.set_setpoint(&q_set);
    arm.advance_to(3.0);
    let depth = arm.world.object.unwrap().penetration(&arm.tool().0.p);
    let f = arm.world_wrench().contact;
    assert!(depth > 0.0 && depth < 0.01, "depth {depth}");
    assert!((f[0] + 5000.0 * depth).abs() < 0.5, "contact force {f:?}");
}

#[test]
fn bad_config_is_named() {
    let e = ArmSim::new(
        pr2::arm(Side::Right),
        ArmConfig { kq: vec![1.0; 6], ..Default::default() },
        q0(),
        World::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("kq") && e.to_string().contains('6'), "{e}");
    let e = ArmSim::new(
        pr2::arm(Side::Right),
        ArmConfig { physics_hz: 1050.0, ..Default::default() },
        q0(),
        World::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("integer multiple"), "{e}");
}

#[test]
fn setpoint_delay_holds_the_old_setpoint() {
    let mut arm = free_arm(ArmConfig { setpoint_delay_ms: 20.0, ..Default::default() });
    let mut q = q0();
    q[0] += 0.1;
    assert!(arm.set_setpoint(&q));
    arm.advance_to(0.015);
    assert!((arm.setpoint() - q0()).norm() < 1e-15, "not applied before 20 ms");
    arm.advance_to(0.025);
    assert!((arm.setpoint() - &q).norm() < 1e-15, "applied after 20 ms");
    let mut bad = q.clone();
    bad[2] = f64::NAN;
    assert!(!arm.set_setpoint(&bad));
    assert!(!arm.set_setpoint(&DVector::zeros(3)));
}

/// The Panda's PD joint controller at 1 kHz: a 0.05 rad step on the wrist settles without the
/// step-to-step ring explicit Euler gives its light wrist (`Kd dt / M` ≈ 7 on joint 7), and
/// the D term damps (the wrist passes its setpoint less than a spring alone would).
#[test]
fn a_pd_joint_controller_settles_on_a_light_wrist() {
    let p = itasc::profile::Profile::load("panda").unwrap();
    let cfg = ArmConfig {
        kq: p.kq.clone(),
        kd: p.kd.clone(),
        gravity: p.gravity,
        interface_hz: 1000.0,
        ..Default::default()
    };
    let q0 = DVector::from_column_slice(&p.rest);
    let mut arm = ArmSim::new(p.model.clone(), cfg, q0.clone(), World::default()).unwrap();
    let mut set = q0.clone();
    set[6] += 0.05;
    arm.set_setpoint(&set);
    let (mut flips, mut last, mut peak) = (0, 0.0f64, 0.0f64);
    // over-damped: Kd / Kq = 0.3 s on the wrist, so 2 s is nearly seven time constants
    for k in 1..=2000 {
        arm.advance_to(k as f64 * 1e-3);
        let v = arm.measurement().qr_dot[6];
        if v * last < 0.0 {
            flips += 1;
        }
        last = v;
        peak = peak.max(arm.measurement().qr[6] - set[6]);
    }
    let m = arm.measurement();
    assert!((m.qr[6] - set[6]).abs() < 1e-3 && m.qr_dot[6].abs() < 1e-2, "{} {}", m.qr[6] - set[6], m.qr_dot[6]);
    assert!(flips < 10, "the wrist rings: its velocity changed sign {flips} times in 2 s");
    assert!(peak < 0.01, "overshoot {peak} rad of a 0.05 rad step");
    assert_eq!(arm.faults, 0);
}
