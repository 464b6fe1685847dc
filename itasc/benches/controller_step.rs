//! The hot step: one iTaSC controller cycle for the master (loops a + b, 12 rows) and for the
//! slave with the fixture (a + b + c, 17 rows), on the PR2 arm, into a reused output as the
//! stations run it.

use criterion::{criterion_group, criterion_main, Criterion};
use itasc::loops::{Gain, LoopSpec, Selection, Source, WrenchEstimate};
use itasc::pose::Twist;
use itasc::pr2::{self, Side};
use itasc::{Controller, ControllerInput};
use nalgebra::{DVector, Vector3};
use std::f64::consts::PI;
use std::hint::black_box;

fn controller(with_fixture: bool) -> Controller {
    let model = pr2::arm(Side::Right);
    let mut loops = vec![
        LoopSpec {
            name: "a".into(),
            source: Source::Peer,
            selection: Selection::ALL,
            gain: Gain::Fixed([20.0; 6]),
            weight: 1.0,
            feed_forward: 1.0,
        },
        LoopSpec {
            name: "b".into(),
            source: Source::Real,
            selection: Selection::ALL,
            gain: Gain::Admittance { lin: 0.05, rot: 0.1, wrench: WrenchEstimate::Torque, clip: 1.0 },
            weight: 1.0,
            feed_forward: 1.0,
        },
    ];
    if with_fixture {
        let q0 = DVector::from_row_slice(&[0.0, 1.157263, 0.0, -2.135548, PI, -0.978285, PI]);
        let line = model.fk(&q0);
        loops.push(LoopSpec {
            name: "c".into(),
            source: Source::Fixture { line, hold: line.r },
            selection: Selection::from_names(&["y", "z", "rz", "ry", "rx"]).unwrap(),
            gain: Gain::Fixed([1.0; 6]),
            weight: 35.0,
            feed_forward: 1.0,
        });
    }
    Controller {
        model,
        loops,
        kq: DVector::from_row_slice(&[240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]),
        solver: Default::default(),
        force_limit: None,
    }
}

fn bench(c: &mut Criterion) {
    let q = DVector::from_row_slice(&[0.01, 1.15, 0.02, -2.13, 3.1, -0.97, 3.1]);
    let qr = DVector::from_row_slice(&[0.0, 1.157263, 0.0, -2.135548, PI, -0.978285, PI]);
    let qr_dot = DVector::from_row_slice(&[0.01, -0.02, 0.03, 0.0, 0.01, 0.02, -0.01]);
    for (name, fixture) in [("controller_step_master_12_rows", false), ("controller_step_slave_17_rows", true)] {
        let ctl = controller(fixture);
        let peer = ctl.model.fk(&qr);
        let tw = Twist { v: Vector3::new(0.01, 0.02, 0.0), w: Vector3::zeros() };
        let inp = ControllerInput {
            q: &q,
            qr: &qr,
            qr_dot: &qr_dot,
            peer: Some((peer, tw)),
            tau_ext: None,
            tau_loop_b: None,
            dt: 0.01,
        };
        // the step as the stations run it: into a reused output (no allocation)
        let mut out = ctl.step(&inp);
        c.bench_function(name, |b| {
            b.iter(|| {
                ctl.step_into(black_box(&inp), &mut out);
                black_box(out.qdot[0])
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
