//! QUIC with mutual TLS, and access control, on loopback: the two sites' routers (`teleop-router`, deny by
//! default), the slave site's arm and station as their router's clients, and three intruders.
//! - A process with no certificate cannot connect at all (QUIC without a client certificate, or
//!   plain TCP, to the router's mutual-TLS QUIC listener), nor one whose certificate another CA
//!   signed (on the datagram path, `mixed_rel=1`); the lab's own certificate does (the control).
//! - A process with a valid certificate of the wrong identity (the lab's `visitor`, and
//!   `sim-arm-right`'s own, stolen) publishes master poses 5 cm away for 3 s: they never reach
//!   the slave station (loop a never engages), the slave arm does not move, and the remote
//!   router's log names the refusal.
//! - The control: the same poses from the master's certificate, on the operator site's router,
//!   do reach it and move the slave arm (so the test can fail).
//! - The clutch: pressed with a valid certificate of the wrong identity (`sim-arm-left`) on the
//!   operator site's router, it never reaches the slave station, and the router names the
//!   refusal; pressed and released from `operator-console`'s, it clutches the slave and lets go.

use deploy::group::{free_port, read_csv, ProcessGroup};
use deploy::{Scenario, TeleopConfig};
use protocol::{keys, PoseMsg, Role};
use setup::plan::plan;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use teleop_zenoh::net::{Mode, Outbox};
use teleop_zenoh::TransportArgs;
use test_support::{out_dir, wait_until};

fn tls(certs: &Path, name: &str) -> Vec<String> {
    let f = |ext: &str| certs.join(format!("{name}.{ext}")).display().to_string();
    vec![
        "--tls-ca".into(),
        certs.join("ca.pem").display().to_string(),
        "--tls-cert".into(),
        f("pem"),
        "--tls-key".into(),
        f("key"),
    ]
}

fn client(certs: &Path, name: Option<&str>, endpoint: &str) -> TransportArgs {
    TransportArgs {
        connect: vec![endpoint.into()],
        mode: Mode::Client,
        no_multicast_scouting: true,
        tls_ca: Some(certs.join("ca.pem")),
        tls_cert: name.map(|n| certs.join(format!("{n}.pem"))),
        tls_key: name.map(|n| certs.join(format!("{n}.key"))),
        ..Default::default()
    }
}

/// Publish master poses 5 cm ahead of the rest pose at 100 Hz over [from, to) of the run's clock.
fn publish_master_poses(args: &TransportArgs, session: &str, clock: teleop_zenoh::RunClock, from: f64, to: f64) {
    let z = args.open().expect("a valid certificate connects");
    let mut out = Outbox::<PoseMsg>::declare(&z, keys::pose(session, Role::Master)).unwrap();
    // the real master also listens to the slave's poses (the slave starts once its peer listens)
    let _sub = zenoh::Wait::wait(z.declare_subscriber(keys::pose(session, Role::Slave)).callback(|_| {}));
    clock.sleep_until(from);
    let mut seq = 1_000;
    while clock.now() < to {
        let t = clock.now();
        let msg = PoseMsg::at_rest(Role::Master, seq, t).with_p([0.05, 0.0, 0.0]).echoed();
        let _ = out.put(&msg);
        seq += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn motion(tr: &station::trace::Trace, from: f64, to: f64) -> f64 {
    let t = tr.col("t");
    let p: Vec<[f64; 3]> = (0..t.len()).map(|k| ["x", "y", "z"].map(|a| tr.col(&format!("tool_{a}"))[k])).collect();
    let ks: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= from && t[*k] <= to).collect();
    let p0 = p[ks[0]];
    ks.iter().map(|k| (0..3).map(|i| (p[*k][i] - p0[i]).powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max)
}

#[test]
fn only_the_masters_certificate_may_publish_master_poses() {
    test_needs::need!(test_needs::program("openssl", &["version"], "openssl"));
    let _serial = crate::serial();
    let out = out_dir("security");
    let certs: PathBuf = out.join("certs");
    std::fs::create_dir_all(&certs).unwrap();
    let script = certs.join("make-certs.sh");
    std::fs::write(&script, deploy::compose::MAKE_CERTS_SH).unwrap();
    let st = Command::new("bash").arg(script).arg(&certs).arg("visitor").output().unwrap();
    assert!(st.status.success(), "make-certs.sh: {}", String::from_utf8_lossy(&st.stderr));
    let (p_op, p_re) = (free_port().unwrap(), free_port().unwrap());
    let ep = |p: u16| format!("quic/127.0.0.1:{p}");
    let mut kids = ProcessGroup::new(&out).unwrap();
    let router = |kids: &mut ProcessGroup, site: &str, name: &str, listen: u16, connect: Option<u16>| {
        let mut a = vec![
            "--site".into(),
            site.into(),
            "--listen".into(),
            format!("quic/127.0.0.1:{listen}"),
            "--no-multicast-scouting".into(),
        ];
        if let Some(c) = connect {
            a.extend(["--connect".into(), ep(c)]);
        }
        a.extend(tls(&certs, name));
        kids.spawn_plain(name, "teleop-router", &a).unwrap()
    };
    router(&mut kids, "operator", "router-operator", p_op, None);
    router(&mut kids, "remote", "router-remote", p_re, Some(p_op));
    std::thread::sleep(Duration::from_millis(1500));

    // no certificate: no session at all, over QUIC (mutual TLS) or over TCP
    let mut none = client(&certs, None, &ep(p_re));
    let mut cfg = none.config().unwrap();
    cfg.insert_json5("connect/timeout_ms", "3000").unwrap();
    assert!(zenoh::Wait::wait(zenoh::open(cfg)).is_err(), "a client without a certificate connected");
    none.tls_ca = None;
    none.connect = vec![format!("tcp/127.0.0.1:{p_re}")];
    let mut cfg = none.config().unwrap();
    cfg.insert_json5("connect/timeout_ms", "3000").unwrap();
    assert!(zenoh::Wait::wait(zenoh::open(cfg)).is_err(), "plain TCP to the router connected");
    // a rogue certificate: the master's name, signed by another CA, on the datagram path (the
    // adapter's `quic/` endpoints carry `mixed_rel=1`); it trusts the lab's CA, so only the
    // router's check of the client's chain can refuse it
    let rogue_dir = out.join("rogue");
    std::fs::create_dir_all(&rogue_dir).unwrap();
    let st = Command::new("bash").arg(certs.join("make-certs.sh")).arg(&rogue_dir).output().unwrap();
    assert!(st.status.success(), "make-certs.sh (rogue): {}", String::from_utf8_lossy(&st.stderr));
    let mut rogue = client(&certs, Some("master-station"), &ep(p_re));
    rogue.tls_cert = Some(rogue_dir.join("master-station.pem"));
    rogue.tls_key = Some(rogue_dir.join("master-station.key"));
    let mut cfg = rogue.config().unwrap();
    assert!(cfg.get_json("connect/endpoints").unwrap().contains("mixed_rel=1"), "the datagram path");
    cfg.insert_json5("connect/timeout_ms", "3000").unwrap();
    assert!(zenoh::Wait::wait(zenoh::open(cfg)).is_err(), "a certificate of another CA connected");
    // the control: the lab's own master certificate connects
    let mut cfg = client(&certs, Some("master-station"), &ep(p_re)).config().unwrap();
    cfg.insert_json5("connect/timeout_ms", "3000").unwrap();
    assert!(zenoh::Wait::wait(zenoh::open(cfg)).is_ok(), "the lab's master certificate did not connect");

    // the slave site, on an epoch 3 s ahead, for 14 s
    let config = TeleopConfig::default();
    let rig = setup::rig::build(Scenario::Teleop, &config).unwrap();
    let epoch = teleop_zenoh::unix_now() + 3.0;
    let session = "secure";
    let files = plan(Scenario::Teleop, &config, &rig, session, 14.0, epoch).unwrap().files(Scenario::Teleop).unwrap();
    for (bin, name) in [("sim-arm", "sim-arm-right"), ("slave-station", "slave-station")] {
        let text = &files.iter().find(|(n, _)| n == name).expect("the slave site's files").1;
        let mut a =
            vec!["--mode".to_string(), "client".into(), "--connect".into(), ep(p_re), "--no-multicast-scouting".into()];
        a.extend(tls(&certs, name));
        kids.spawn_with(name, bin, text, &a, None).unwrap();
    }
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    // intruders on the remote router, t in [1, 4): the visitor, then a stolen arm certificate
    let visitor = client(&certs, Some("visitor"), &ep(p_re));
    let stolen = client(&certs, Some("sim-arm-right"), &ep(p_re));
    let threads = [(visitor, 1.0, 4.0), (stolen, 1.0, 4.0)]
        .map(|(args, a, b)| std::thread::spawn(move || publish_master_poses(&args, session, clock, a, b)));
    for t in threads {
        t.join().unwrap();
    }
    // the clutch, t in [10.5, 11.5) from the wrong identity, at 12 and 13 from the console
    let press = |name: &'static str, at: &'static [(f64, bool)]| {
        let args = client(&certs, Some(name), &ep(p_op));
        std::thread::spawn(move || {
            let mut s = teleop_zenoh::clutch::ClutchSender::open(&args, session).expect("a valid certificate connects");
            assert!(s.wait_matched(Duration::from_secs(5)), "{name}: the stations' clutch subscriptions are seen");
            for &(t, on) in at {
                clock.sleep_until(t);
                s.send(on).unwrap();
            }
        })
    };
    let wrong = press("sim-arm-left", &[(10.5, true), (10.8, true), (11.1, true), (11.4, true)]);
    let console = press("operator-console", &[(12.0, true), (13.0, false)]);
    // the control: the master's own certificate on the operator site's router, t in [7, 13.5)
    let master = client(&certs, Some("master-station"), &ep(p_op));
    publish_master_poses(&master, session, clock, 7.0, 13.5);
    wrong.join().unwrap();
    console.join().unwrap();
    clock.sleep_until(14.5);
    for name in ["slave-station", "sim-arm-right"] {
        let p = out.join(format!("{name}.json"));
        wait_until(Duration::from_secs(10), &format!("{} written", p.display()), || p.exists()).unwrap();
    }
    kids.stop_all(Duration::from_secs(5));

    let slave = read_csv(&out.join("slave-station.csv")).unwrap();
    let arm = read_csv(&out.join("sim-arm-right.csv")).unwrap();
    let (t, active) = (slave.col("t"), slave.col("s_peer_active"));
    let engaged = |a: f64, b: f64| (0..t.len()).filter(|k| t[*k] >= a && t[*k] < b && active[*k] > 0.5).count();
    let (intruded, controlled) = (engaged(0.0, 6.5), engaged(7.0, 10.5));
    let clutched = slave.col("s_clutched");
    let held = |a: f64, b: f64| (0..t.len()).filter(|k| t[*k] >= a && t[*k] < b && clutched[*k] > 0.5).count();
    let (by_wrong, by_console, after) = (held(10.4, 11.9), held(12.2, 12.9), held(13.3, 14.0));
    eprintln!(
        "clutched cycles: {by_wrong} from the wrong identity, {by_console} from the console, {after} after its release"
    );
    assert_eq!(by_wrong, 0, "a clutch from sim-arm-left's certificate reached the slave station");
    assert!(by_console > 50, "the console's clutch must reach the slave station (the control)");
    assert_eq!(after, 0, "the console's release must reach it too");
    let (still, moved) = (motion(&arm, 0.5, 6.5), motion(&arm, 7.0, 11.0));
    eprintln!(
        "loop a engaged on {intruded} cycles while the intruders published, {controlled} under the master's certificate; \
         slave arm moved {:.4} mm, then {:.1} mm",
        still * 1000.0,
        moved * 1000.0
    );
    assert_eq!(intruded, 0, "an intruder's master pose reached the slave station");
    assert!(still < 1e-4, "the slave arm moved {still} m while the intruders published");
    assert!(controlled > 100 && moved > 0.01, "the control: the master's own poses must reach the slave and move it");
    let log = std::fs::read_to_string(out.join("router-remote.log")).unwrap();
    let put_master = format!("is unauthorized to Put (ingress) on {}", keys::pose(session, Role::Master));
    let lines: Vec<&str> = log.lines().filter(|l| l.contains("access control:")).collect();
    assert!(
        lines.iter().any(|l| l.contains("CertCommonName(sim-arm-right)") && l.contains(&put_master)),
        "the router's log names the stolen certificate's refused put:\n{}",
        lines.join("\n")
    );
    assert!(
        lines.iter().any(|l| l.contains("did not match any configured ACL subject")),
        "the router's log names the unknown visitor:\n{}",
        lines.join("\n")
    );
    let log = std::fs::read_to_string(out.join("router-operator.log")).unwrap();
    let put_clutch = format!("is unauthorized to Put (ingress) on {}", keys::clutch(session));
    assert!(
        log.lines().any(|l| l.contains("CertCommonName(sim-arm-left)") && l.contains(&put_clutch)),
        "the operator site's router names the refused clutch:\n{log}"
    );
}
