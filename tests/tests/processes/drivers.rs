//! The two drivers agree: the same station node, fed the same measurements and peer poses,
//! gives the same setpoints in memory (the virtual-time driver's way) and through the Zenoh
//! driver on loopback (`teleop_zenoh::station_loop`, the process's loop).
//!
//! Where the transport's timing could differ, the test pins it: the peer poses carry no twist,
//! so loop a's carry-to-now (the one place the step reads the clock) adds nothing, and the run
//! stays inside the first engagement's 2 s ramp in both (its end is measured on the clock), and
//! the delay's local model stays out (`teleop.delay.strategy = direct`, no range guard: the poses' ages, which it
//! measures, are the transport's). The setpoints' `t_send` stamps are the drivers' clocks and
//! differ; their joints must not.

use deploy::group::free_port;
use deploy::{Scenario, TeleopConfig};
use protocol::{decode, encode, keys, JointInterface, JointMeasurement, JointSetpoint, PoseMsg, Role};
use station::Inputs;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;
use zenoh::Wait;

const N: u64 = 100;

fn peer(k: u64, t: f64) -> PoseMsg {
    let x = 0.02 * (3.0 * t).sin();
    PoseMsg::at_rest(Role::Master, k + 1, t).with_p([x, 0.01 * t, 0.0]).echoed()
}

#[test]
fn in_memory_and_zenoh_drivers_give_the_same_setpoints() {
    let _serial = crate::serial();
    let mut cfg = TeleopConfig::default();
    cfg.teleop.delay.strategy = station::delay::Strategy::Direct;
    cfg.teleop.delay.guard = false;
    // in memory: the slave node and its arm node, ticked on the virtual clock
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let (mut node, mut arm) = rig.slave.unwrap();
    let mut inputs: Vec<(PoseMsg, JointMeasurement)> = Vec::new();
    let mut want: Vec<Vec<f64>> = Vec::new();
    for k in 0..N {
        let t = k as f64 * 0.01;
        arm.tick(t);
        let (m, at) = arm.read().unwrap();
        let p = peer(k, t);
        let tick = node.tick(
            t,
            Inputs {
                measurement: Some((&m, at)),
                peer_poses: &[(p, t)],
                poses_rejected: 0,
                clutch: None,
                channel: None,
                passivity: None,
                overloaded: false,
            },
        );
        let sp = tick.setpoint.expect("a step per measurement");
        arm.write(&sp).unwrap();
        want.push(sp.q);
        inputs.push((p, m));
    }
    // over Zenoh: a fresh node of the same rig under the process's driver, fed the recorded inputs
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let node = rig.slave.unwrap().0;
    let epoch = teleop_zenoh::unix_now();
    let plan = setup::plan::plan(
        Scenario::Teleop,
        &cfg,
        &setup::rig::build(Scenario::Teleop, &cfg).unwrap(),
        "agree",
        0.0,
        epoch,
    )
    .unwrap();
    let port = free_port().unwrap();
    let args = teleop_zenoh::TransportArgs {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast_scouting: true,
        ..Default::default()
    };
    let z_station = args.open().unwrap();
    let shutdown = Arc::new(AtomicBool::new(false));
    let stop = shutdown.clone();
    let scfg = plan.slave.clone();
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    let driver =
        std::thread::spawn(move || teleop_zenoh::station_loop::run(&scfg, node, &z_station, clock, &stop, None, 0.0));
    let test_args = teleop_zenoh::TransportArgs {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast_scouting: true,
        listen: vec!["tcp/127.0.0.1:0".into()],
        ..Default::default()
    };
    let z = test_args.open().unwrap();
    let pose_pub = z.declare_publisher(keys::pose("agree", Role::Master)).wait().unwrap();
    let meas_pub = z.declare_publisher(keys::measurement("agree", "right")).wait().unwrap();
    let (tx, rx) = mpsc::channel::<JointSetpoint>();
    let _sub = z
        .declare_subscriber(keys::setpoint("agree", "right"))
        .callback(move |s| {
            if let Ok(sp) = decode::<JointSetpoint>(&s.payload().to_bytes()) {
                let _ = tx.send(sp);
            }
        })
        .wait()
        .unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while !(pose_pub.matching_status().wait().unwrap().matching()
        && meas_pub.matching_status().wait().unwrap().matching())
    {
        assert!(std::time::Instant::now() < deadline, "timed out waiting for the driver to subscribe");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200)); // the setpoint subscription reaches the driver
    let mut got: Vec<Vec<f64>> = Vec::new();
    let t_first = clock.now();
    for (p, m) in &inputs {
        pose_pub.put(encode(p)).wait().unwrap();
        meas_pub.put(encode(m)).wait().unwrap();
        let sp = rx.recv_timeout(Duration::from_secs(2)).expect("a setpoint for each measurement");
        got.push(sp.q);
        std::thread::sleep(Duration::from_millis(10)); // paced as the arm would
    }
    let elapsed = clock.now() - t_first;
    shutdown.store(true, Ordering::Relaxed);
    let report = driver.join().unwrap().unwrap();
    assert!(elapsed < cfg.supervision.ramp_s, "the Zenoh run stayed inside the engagement ramp ({elapsed:.2} s)");
    assert_eq!(report.cycles, N, "one step per measurement");
    let first_diff = (0..N as usize).find(|k| got[*k] != want[*k]);
    eprintln!("{N} setpoints over Zenoh in {elapsed:.2} s; first difference from the in-memory driver: {first_diff:?}");
    assert_eq!(first_diff, None, "the drivers agree bit for bit");
}
