//! The station node's tick (everything a station does per cycle: channel, supervision, the
//! iTaSC step, the simulated robot, stamping, the trace row) for the master (loops a + b) and
//! the slave (a + b + c, the fixture's 17 rows), each on its simulated PR2 arm at 1 kHz, the
//! two exchanging poses as in a teleoperation run. Only the tick is timed; the arms' physics
//! runs between ticks, untimed.

use criterion::{criterion_group, criterion_main, Criterion};
use itasc::controller::Controller;
use itasc::pr2::Side;
use nalgebra::{DVector, Vector3};
use protocol::{JointInterface, PoseMsg, Role};
use sim_arm::{ArmConfig, ArmNode, ArmSim, Hand, HandGrasp, HandMotion, World};
use station::config::{Loops, StationArm};
use station::{ChannelConfig, Inputs, NodeSettings, Station, StationNode, Supervision, Tick};
use std::time::{Duration, Instant};

const RATE_HZ: f64 = 1000.0;
const KQ: [f64; 7] = [240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0];

fn node(role: Role, side: Side) -> (StationNode, ArmNode) {
    let arm = StationArm::paper(side);
    let loops = Loops::default();
    let model = itasc::pr2::arm(side);
    let reg = arm.registration.pose();
    let mut specs = vec![loops.loop_a(), loops.loop_b()];
    if role == Role::Slave {
        specs.push(loops.loop_c(&reg));
    }
    let controller = Controller {
        model: model.clone(),
        loops: specs,
        kq: DVector::from_column_slice(&KQ),
        solver: Default::default(),
        force_limit: None,
    };
    let q0 = DVector::from_column_slice(&arm.q0);
    let mut st = Station::new(role, controller, q0.clone(), reg);
    st.hold_on_loss = role == Role::Slave;
    let cfg = NodeSettings {
        rate_hz: RATE_HZ,
        kq: KQ.to_vec(),
        supervision: Supervision::default(),
        channel: ChannelConfig::default(),
        start_from_arm: true,
        teleop: Default::default(),
        coupling: station::passivity::Coupling::of(&loops),
    };
    let hand = (role == Role::Master).then(|| Hand {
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
    });
    let arm_cfg = ArmConfig { interface_hz: RATE_HZ, ..Default::default() };
    let sim = ArmSim::new(model, arm_cfg, q0, World { hand, object: None }).unwrap();
    (StationNode::new(st, cfg), ArmNode::new(sim))
}

/// A master and a slave on their arms; `timed` says whose ticks count.
struct Pair {
    m: (StationNode, ArmNode, Tick),
    s: (StationNode, ArmNode, Tick),
    to_m: Vec<(PoseMsg, f64)>,
    to_s: Vec<(PoseMsg, f64)>,
    t: f64,
}

fn tick_one(n: &mut (StationNode, ArmNode, Tick), t: f64, peer: &[(PoseMsg, f64)], timed: bool) -> Duration {
    n.1.tick(t);
    let meas = n.1.read();
    let inputs = Inputs { measurement: meas.as_ref().map(|(m, a)| (m, *a)), peer_poses: peer, ..Default::default() };
    let t0 = Instant::now();
    n.0.tick_into(t, inputs, &mut n.2);
    let d = if timed { t0.elapsed() } else { Duration::ZERO };
    if let Some(sp) = &n.2.setpoint {
        n.1.write(sp).unwrap();
    }
    d
}

impl Pair {
    fn new() -> Self {
        let (m, ma) = node(Role::Master, Side::Left);
        let (s, sa) = node(Role::Slave, Side::Right);
        let mut p = Self {
            m: (m, ma, Tick::default()),
            s: (s, sa, Tick::default()),
            to_m: Vec::new(),
            to_s: Vec::new(),
            t: 0.0,
        };
        // warm-up: engaged, past the ramp, buffers grown
        for _ in 0..3000 {
            p.period(None);
        }
        p
    }

    fn period(&mut self, timed: Option<Role>) -> Duration {
        self.t += 1.0 / RATE_HZ;
        let t = self.t;
        let dm = tick_one(&mut self.m, t, &self.to_m, timed == Some(Role::Master));
        self.to_m.clear();
        self.to_s.extend(self.m.2.pose.map(|p| (p, t)));
        let ds = tick_one(&mut self.s, t, &self.to_s, timed == Some(Role::Slave));
        self.to_s.clear();
        self.to_m.extend(self.s.2.pose.map(|p| (p, t)));
        dm + ds
    }
}

fn bench(c: &mut Criterion) {
    for (name, role) in [("station_tick_master_12_rows", Role::Master), ("station_tick_slave_17_rows", Role::Slave)] {
        let mut pair = Pair::new();
        c.bench_function(name, |b| b.iter_custom(|iters| (0..iters).map(|_| pair.period(Some(role))).sum()));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
