//! The poses ride QUIC datagrams, not the reliable stream (issue 37), on loopback: two zenoh
//! sessions under mutual TLS, a router and its client, joined through the link service's UDP
//! relay (`link::udp`, the compose link's code) at 100 ms ± 20 ms with 10 % loss. The client
//! publishes poses at 100 Hz for 6 s with the adapter's publisher (`Outbox`, best effort for a
//! `Delivery::Newest` message); the router's subscriber stamps each arrival on the same clock.
//!
//! With the adapter's endpoints (`mixed_rel=1` and the fixed congestion window,
//! `teleop_zenoh::transport::with_datagrams`): the poses' age stays within the link's delay plus
//! its jitter plus 15 ms at the 99th percentile (a lost datagram costs that pose alone, and
//! nothing queues them), and as many arrive as the injected channel's model of the same link
//! predicts: each datagram delayed on its own by `L + U(−J, J)` and lost with probability
//! `loss`, and a pose that arrives after a newer one dropped (zenoh's best-effort channel drops
//! a frame older than the last it received; the stations' channel keeps the newest alike), the
//! fraction averaged over 200 draws, within 6 points. The control, the same link with
//! `mixed_rel=0` (the reliable stream): each loss becomes a retransmission a round trip later
//! that holds every pose behind it, and the 99th percentile is over 300 ms — so the test can
//! fail, and the first run really took the datagram path.

use protocol::{keys, PoseMsg, Role};
use std::net::UdpSocket;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use teleop_zenoh::net::{Inbox, Mode, Outbox};
use teleop_zenoh::{RunClock, TransportArgs};
use test_support::out_dir;

const DELAY_MS: f64 = 100.0;
const JITTER_MS: f64 = 20.0;
const LOSS: f64 = 0.10;

fn args(certs: &Path, name: &str, mode: Mode, endpoint: String, listen: bool) -> TransportArgs {
    TransportArgs {
        connect: if listen { vec![] } else { vec![endpoint.clone()] },
        listen: if listen { vec![endpoint] } else { vec![] },
        mode,
        no_multicast_scouting: true,
        tls_ca: Some(certs.join("ca.pem")),
        tls_cert: Some(certs.join(format!("{name}.pem"))),
        tls_key: Some(certs.join(format!("{name}.key"))),
        ..Default::default()
    }
}

/// The poses' ages at the router (ms) and how many were sent, over a link with `mixed_rel`.
fn ages_through_the_link(certs: &Path, mixed_rel: &str) -> (Vec<f64>, usize) {
    let up = deploy::group::free_port().unwrap();
    let relay = UdpSocket::bind("127.0.0.1:0").unwrap();
    let relay_port = relay.local_addr().unwrap().port();
    let settings =
        link::lane::LinkSettings { delay_ms: DELAY_MS, jitter_ms: JITTER_MS, loss: LOSS, ..Default::default() };
    let l = link::relay::Link::new(settings, 11, None);
    std::thread::spawn(move || link::udp::serve(relay, format!("127.0.0.1:{up}"), l));
    let ep = |p: u16| format!("quic/127.0.0.1:{p}?mixed_rel={mixed_rel}");
    let router = args(certs, "router-operator", Mode::Router, ep(up), true).open().expect("the router opens");
    let clock = RunClock { epoch_unix: teleop_zenoh::unix_now() };
    let ages = Arc::new(Mutex::new(Vec::new()));
    let a = ages.clone();
    let key = keys::pose("datagrams", Role::Master);
    let _inbox = Inbox::declare(&router, key.clone(), clock, move |m: PoseMsg, at| {
        a.lock().unwrap().push(1e3 * (at - m.t_send));
    })
    .unwrap();
    let client =
        args(certs, "master-station", Mode::Client, ep(relay_port), false).open().expect("the client connects");
    let mut out = Outbox::<PoseMsg>::declare(&client, key).unwrap();
    std::thread::sleep(Duration::from_millis(1500)); // the subscription reaches the client
    ages.lock().unwrap().clear();
    let n = 600;
    let start = clock.now();
    for k in 0..n {
        clock.sleep_until(start + 0.01 * k as f64);
        out.put(&PoseMsg::at_rest(Role::Master, k as u64 + 1, clock.now())).unwrap();
    }
    std::thread::sleep(Duration::from_millis(1500)); // the last ones arrive
    let got = ages.lock().unwrap().clone();
    drop(client);
    drop(router);
    (got, n)
}

/// The fraction of `n` poses at 100 Hz that arrive newer than every pose before them, on the
/// injected channel's model of the link, averaged over `draws`.
fn in_order_share(n: usize, draws: u64) -> f64 {
    let mut total = 0.0;
    for seed in 1..=draws {
        let mut rng = protocol::rng::SplitMix64::new(seed);
        let arrivals: Vec<Option<f64>> = (0..n)
            .map(|k| {
                let lost = rng.uniform() < LOSS;
                let d = DELAY_MS + JITTER_MS * (2.0 * rng.uniform() - 1.0);
                (!lost).then_some(10.0 * k as f64 + d)
            })
            .collect();
        // a pose is taken if it arrives before every later one that arrives
        let (mut earliest_later, mut taken) = (f64::INFINITY, 0usize);
        for a in arrivals.iter().rev().flatten() {
            if *a < earliest_later {
                taken += 1;
            }
            earliest_later = earliest_later.min(*a);
        }
        total += taken as f64 / n as f64;
    }
    total / draws as f64
}

fn p(xs: &[f64], q: f64) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN)
}

#[test]
fn poses_cross_a_lossy_link_as_datagrams_without_head_of_line_blocking() {
    test_needs::need!(test_needs::program("openssl", &["version"], "openssl"));
    let _serial = crate::serial();
    let out = out_dir("datagrams");
    let certs = out.join("certs");
    std::fs::create_dir_all(&certs).unwrap();
    let script = certs.join("make-certs.sh");
    std::fs::write(&script, deploy::compose::MAKE_CERTS_SH).unwrap();
    let st = std::process::Command::new("bash").arg(script).arg(&certs).output().unwrap();
    assert!(st.status.success(), "make-certs.sh: {}", String::from_utf8_lossy(&st.stderr));

    let (dgram, n) = ages_through_the_link(&certs, "1");
    let (stream, _) = ages_through_the_link(&certs, "0");
    for (what, a) in [("datagrams (mixed_rel=1)", &dgram), ("reliable stream (mixed_rel=0)", &stream)] {
        eprintln!(
            "{what}: {} of {n} poses arrived, age p50 {:.1} / p99 {:.1} / max {:.1} ms",
            a.len(),
            p(a, 0.5),
            p(a, 0.99),
            p(a, 1.0)
        );
    }
    let bound = DELAY_MS + JITTER_MS + 15.0;
    let predicted = in_order_share(n, 200);
    let share = dgram.len() as f64 / n as f64;
    eprintln!(
        "the channel's model of the link predicts {:.1} % in order; {:.1} % arrived",
        1e2 * predicted,
        1e2 * share
    );
    assert!((share - predicted).abs() <= 0.06, "datagrams: {share:.3} arrived, the model predicts {predicted:.3}");
    assert!(dgram.len() < n, "datagrams: none lost on a 10 % lossy link ({}): not the datagram path", dgram.len());
    assert!(p(&dgram, 0.99) <= bound, "datagrams: age p99 {:.1} ms over {bound} ms", p(&dgram, 0.99));
    assert!(p(&stream, 0.99) > 300.0, "the control: the reliable stream's p99 {:.1} ms", p(&stream, 0.99));
}
