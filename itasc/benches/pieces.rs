use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix6, SMatrix, SymmetricEigen};
use std::hint::black_box;
fn bench(c: &mut Criterion) {
    let a = SMatrix::<f64, 7, 7>::from_fn(|r, k| ((r * 7 + k) as f64 * 0.37).sin());
    let m7 = a * a.transpose();
    let m6: Matrix6<f64> = m7.fixed_view::<6, 6>(0, 0).into_owned() + Matrix6::identity();
    c.bench_function("eig7", |b| b.iter(|| black_box(SymmetricEigen::new(black_box(m7)))));
    c.bench_function("eig6", |b| b.iter(|| black_box(SymmetricEigen::new(black_box(m6)))));
    c.bench_function("eig6_eigenvalues_only", |b| b.iter(|| black_box(black_box(m6).symmetric_eigenvalues())));
    c.bench_function("chol6_solve", |b| {
        b.iter(|| black_box(black_box(m6).cholesky().unwrap().solve(&nalgebra::Vector6::repeat(1.0))))
    });
    c.bench_function("chol6_inverse", |b| b.iter(|| black_box(black_box(m6).cholesky().unwrap().inverse())));
}
criterion_group!(benches, bench);
criterion_main!(benches);
