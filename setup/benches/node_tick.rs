//! The station node's tick (everything a station does per cycle: channel, supervision, the
//! iTaSC step, the simulated robot, stamping, the trace row) for the master (loops a + b) and
//! the slave (a + b + c, the fixture's 17 rows), each on its simulated PR2 arm at 1 kHz, the
//! two exchanging poses as in a teleoperation run ([`setup::harness::Pair`], the harness's own
//! loop). Only the station ticks are timed; the arms' physics runs between them, untimed.

use criterion::{criterion_group, criterion_main, Criterion};
use setup::harness::Pair;
use setup::{RunRequest, Scenario};
use std::time::Duration;

const RATE_HZ: f64 = 1000.0;

fn pair() -> Pair {
    let mut req = RunRequest::new(Scenario::Fixture);
    req.rate_hz = Some(RATE_HZ);
    let cfg = req.config().expect("the fixture at 1 kHz is a valid configuration");
    let rig = setup::rig::build(Scenario::Fixture, &cfg).expect("the fixture's rig builds");
    Pair::new(rig, cfg.scenario.slave_phase_s)
}

fn bench(c: &mut Criterion) {
    for (name, who) in [("station_tick_master_12_rows", 0), ("station_tick_slave_17_rows", 1)] {
        let mut p = pair();
        let (mut t, mut us) = (0.0, Vec::with_capacity(2));
        let mut period = |us: &mut Vec<f64>| {
            t += 1.0 / RATE_HZ;
            us.clear();
            p.step(t, None, false, us);
        };
        // warm-up: engaged, past the ramp, buffers grown
        for _ in 0..3000 {
            period(&mut us);
        }
        c.bench_function(name, |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| {
                        period(&mut us);
                        Duration::from_secs_f64(us[who] * 1e-6)
                    })
                    .sum()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
