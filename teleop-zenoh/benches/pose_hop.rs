//! Pose-hop latency against a raw zenoh ping of the same payload, in the same run: two zenoh
//! sessions on loopback TCP in one process, ping-pong, one message in flight at a time.
//! - raw: bytes of a pose's length, echoed by a callback;
//! - pose hop: a `PoseMsg` through the project's `Outbox` / `Inbox` (encode, decode and checks on
//!   both sides), echoed as the other station's pose.
//!
//! Prints round-trip p50 / p99 of each and the ratio. A benchmark, not a test.

use protocol::{encode, keys, PoseMsg, Role};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use teleop_zenoh::net::{Inbox, Outbox, TransportArgs};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

const N: usize = 3000;

fn pct(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p) as usize]
}

fn main() {
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let a_args = TransportArgs {
        listen: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast_scouting: true,
        ..Default::default()
    };
    let b_args = TransportArgs {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        no_multicast_scouting: true,
        ..Default::default()
    };
    let a = a_args.open().expect("session a");
    let b = b_args.open().expect("session b");
    let s = format!("bench{}", std::process::id());
    let msg = PoseMsg::at_rest(Role::Master, 1, 0.0).with_p([0.1, 0.2, 0.3]);
    let payload = encode(&msg);

    // raw ping-pong
    let ping = a
        .declare_publisher(format!("{s}/ping"))
        .express(true)
        .priority(Priority::RealTime)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .unwrap();
    let pong = b
        .declare_publisher(format!("{s}/pong"))
        .express(true)
        .priority(Priority::RealTime)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .unwrap();
    let _echo = b
        .declare_subscriber(format!("{s}/ping"))
        .callback(move |sample| {
            let _ = pong.put(sample.payload().to_bytes().into_owned()).wait();
        })
        .wait()
        .unwrap();
    let (tx, rx) = mpsc::sync_channel::<()>(16);
    let _back = a
        .declare_subscriber(format!("{s}/pong"))
        .callback(move |_| {
            let _ = tx.try_send(());
        })
        .wait()
        .unwrap();
    while !ping.matching_status().wait().unwrap().matching() {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let mut raw = Vec::with_capacity(N);
    for _ in 0..N {
        let t = Instant::now();
        ping.put(payload.clone()).wait().unwrap();
        if rx.recv_timeout(Duration::from_secs(1)).is_ok() {
            raw.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }

    // pose hop through the project's adapter
    let epoch = teleop_zenoh::RunClock { epoch_unix: teleop_zenoh::unix_now() };
    let mut out_a = Outbox::<PoseMsg>::declare(&a, keys::pose(&s, Role::Master)).unwrap();
    let out_b = std::sync::Mutex::new(Outbox::<PoseMsg>::declare(&b, keys::pose(&s, Role::Slave)).unwrap());
    let _echo2 = Inbox::declare::<PoseMsg, _>(&b, keys::pose(&s, Role::Master), epoch, move |m, _| {
        let reply = PoseMsg { station: Role::Slave, ..m };
        if let Ok(mut o) = out_b.lock() {
            let _ = o.put(&reply);
        }
    })
    .unwrap();
    let (tx2, rx2) = mpsc::sync_channel::<PoseMsg>(16);
    let _back2 = Inbox::declare::<PoseMsg, _>(&a, keys::pose(&s, Role::Slave), epoch, move |m, _| {
        let _ = tx2.try_send(m);
    })
    .unwrap();
    while !out_a.matched() {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let mut hop = Vec::with_capacity(N);
    for k in 0..N {
        let t = Instant::now();
        out_a.put(&PoseMsg { seq: k as u64, ..msg }).unwrap();
        if rx2.recv_timeout(Duration::from_secs(1)).is_ok() {
            hop.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let (r50, r99) = (pct(&mut raw, 0.5), pct(&mut raw, 0.99));
    let (h50, h99) = (pct(&mut hop, 0.5), pct(&mut hop, 0.99));
    println!(
        "round trip, {} B payload, loopback TCP, {N} pings each (received {} / {})",
        payload.len(),
        raw.len(),
        hop.len()
    );
    println!("raw zenoh   p50 {r50:8.1} us   p99 {r99:8.1} us");
    println!("pose hop    p50 {h50:8.1} us   p99 {h99:8.1} us");
    println!("ratio       p50 {:8.2}      p99 {:8.2}", h50 / r50, h99 / r99);
}
