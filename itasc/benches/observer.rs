//! The momentum observer's step (`itasc::observer::ArmObserver::update`: the model's kinematics,
//! `M(q)` and the bias torques, one integration step) on the PR2 arm, as a station runs it on
//! each measurement, next to the controller's step for scale (`controller_step` bench). The
//! whole station tick, observer included, is `setup`'s `node_tick` bench.

use criterion::{criterion_group, criterion_main, Criterion};
use itasc::observer::{ArmObserver, ModelScales};
use nalgebra::DVector;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let model = itasc::pr2::arm(itasc::pr2::Side::Left);
    let kq = DVector::from_element(7, 50.0);
    let mut obs = ArmObserver::new(&model, ModelScales::EXACT, 100.0).with_joint_gains(&kq);
    let mut q = DVector::from_column_slice(&[0.5, 0.3, 0.5, -1.6, 0.0, -0.6, 0.0]);
    let qd = DVector::from_element(7, 0.1);
    let tau = DVector::from_element(7, 0.5);
    let step = DVector::from_element(7, 1e-3);
    obs.update(&q, &qd, &tau, 0.001, None);
    c.bench_function("observer_update_pr2_arm", |b| {
        b.iter(|| {
            q += &qd * 1e-3;
            black_box(obs.update(black_box(&q), &qd, &tau, 0.001, Some((0.5, &step)))[0])
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
