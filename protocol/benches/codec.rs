//! Encode and decode of the pose (the only inter-station message) and the joint measurement.

use criterion::{criterion_group, criterion_main, Criterion};
use protocol::{decode, encode, JointMeasurement, PoseMsg, Role};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = PoseMsg::at_rest(Role::Master, 123_456, 12.5).with_p([0.1, 0.2, 0.3]).with_v([0.01; 3]).with_w([0.02; 3]);
    let pb = encode(&p);
    c.bench_function("pose_encode", |b| b.iter(|| black_box(encode(black_box(&p)))));
    c.bench_function("pose_decode", |b| b.iter(|| black_box(decode::<PoseMsg>(black_box(&pb)).unwrap())));
    let m = JointMeasurement { seq: 1, t: 1.0, qr: vec![0.1; 7], qr_dot: vec![0.2; 7], tau: vec![0.3; 7] };
    let mb = encode(&m);
    c.bench_function("measurement_decode", |b| {
        b.iter(|| black_box(decode::<JointMeasurement>(black_box(&mb)).unwrap()))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
