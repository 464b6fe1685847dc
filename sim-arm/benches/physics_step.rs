//! The arm simulator: one joint-interface period (10 physics steps at 1 kHz) of a PR2 arm held
//! by the operator's hand, and the dynamics pieces on their own.

use criterion::{criterion_group, criterion_main, Criterion};
use itasc::pr2::{self, Side};
use nalgebra::{DVector, Vector3};
use sim_arm::dynamics::Dynamics;
use sim_arm::{ArmConfig, ArmSim, Hand, HandGrasp, HandMotion, World};
use std::f64::consts::PI;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = pr2::arm(Side::Right);
    let q0 = DVector::from_row_slice(&[0.0, 1.157263, 0.0, -2.135548, PI, -0.978285, PI]);
    let hand = Hand {
        grasp: HandGrasp::default(),
        motion: HandMotion::Circles {
            radius: 0.05,
            period_s: 8.0,
            ramp_s: 1.0,
            shift: Vector3::zeros(),
            shift_at_s: 0.0,
            shift_ramp_s: 0.0,
        },
        anchor: model.fk(&q0),
        releases: Vec::new(),
        regrasped: Default::default(),
    };
    let mut arm =
        ArmSim::new(model.clone(), ArmConfig::default(), q0.clone(), World { hand: Some(hand), object: None }).unwrap();
    let mut t = 0.0;
    c.bench_function("arm_interface_period_10_physics_steps", |b| {
        b.iter(|| {
            t += 0.01;
            black_box(arm.advance_to(t))
        })
    });
    let d = Dynamics::new(&model, Vector3::zeros());
    let qd = DVector::from_element(7, 0.3);
    c.bench_function("crba_mass_matrix", |b| b.iter(|| black_box(d.mass_matrix(black_box(&q0)))));
    c.bench_function("rnea_bias", |b| b.iter(|| black_box(d.rnea(&q0, &qd, &DVector::zeros(7), true))));
}

criterion_group!(benches, bench);
criterion_main!(benches);
