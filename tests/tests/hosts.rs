//! Two hosts on one machine: two network namespaces joined by a veth pair that this test creates
//! (and deletes). The four processes are started by hand, a second apart, from a plan with no
//! epoch (`teleop plan` writes them so): they must agree on one epoch, run on it, and stop
//! together at its duration. Needs root and `ip`; without them the test says SKIPPED and passes.

mod common;
use common::out_dir;
use deploy::group::ProcessGroup;
use deploy::plan::{binary_of, plan};
use deploy::{Scenario, TeleopConfig};
use std::process::Command;
use std::time::{Duration, Instant};

struct Namespaces(Vec<String>);

impl Drop for Namespaces {
    fn drop(&mut self) {
        for ns in &self.0 {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip").args(args).output().map(|o| o.status.success()).unwrap_or(false)
}

#[test]
fn hand_started_on_two_hosts_share_one_epoch_and_stop_together() {
    let id = std::process::id() % 10_000;
    let (a, b) = (format!("tele-a{id}"), format!("tele-b{id}"));
    if !ip(&["netns", "add", &a]) {
        eprintln!("SKIPPED: cannot create a network namespace here (needs root and iproute2)");
        return;
    }
    let _ns = Namespaces(vec![a.clone(), b.clone()]);
    let net = format!("10.231.{}", id % 250);
    let (va, vb) = (format!("va{id}"), format!("vb{id}"));
    let (ip_a, ip_b) = (format!("{net}.1"), format!("{net}.2"));
    for step in [
        vec!["netns", "add", &b],
        vec!["link", "add", &va, "type", "veth", "peer", "name", &vb],
        vec!["link", "set", &va, "netns", &a],
        vec!["link", "set", &vb, "netns", &b],
    ] {
        assert!(ip(&step), "ip {step:?}");
    }
    for (ns, dev, addr) in [(&a, &va, &ip_a), (&b, &vb, &ip_b)] {
        let cidr = format!("{addr}/24");
        assert!(ip(&["-n", ns, "addr", "add", &cidr, "dev", dev]));
        assert!(ip(&["-n", ns, "link", "set", dev, "up"]) && ip(&["-n", ns, "link", "set", "lo", "up"]));
    }
    let cfg = TeleopConfig::default();
    let rig = deploy::scenario::build(Scenario::Teleop, &cfg).unwrap();
    let duration = 8.0;
    let p = plan(Scenario::Teleop, &cfg, &rig, "two-hosts", duration, 0.0);
    let files: std::collections::HashMap<String, String> = p.files(Scenario::Teleop).unwrap().into_iter().collect();
    let ep = |addr: &str, port: u16| format!("tcp/{addr}:{port}");
    // operator host A: sim-arm-left (7447), master-station (7448); remote host B: sim-arm-right
    // (7449), slave-station; the README's separate-machines commands
    let starts: Vec<(&str, &String, Vec<String>)> = vec![
        ("sim-arm-left", &a, vec!["--listen".into(), ep(&ip_a, 7447)]),
        ("master-station", &a, vec!["--connect".into(), ep(&ip_a, 7447), "--listen".into(), ep(&ip_a, 7448)]),
        (
            "sim-arm-right",
            &b,
            vec![
                "--connect".into(),
                ep(&ip_a, 7447),
                "--connect".into(),
                ep(&ip_a, 7448),
                "--listen".into(),
                ep(&ip_b, 7449),
            ],
        ),
        (
            "slave-station",
            &b,
            vec![
                "--connect".into(),
                ep(&ip_a, 7447),
                "--connect".into(),
                ep(&ip_a, 7448),
                "--connect".into(),
                ep(&ip_b, 7449),
            ],
        ),
    ];
    let mut g = ProcessGroup::new(&out_dir("two-hosts")).unwrap();
    for (name, ns, mut args) in starts {
        args.push("--no-multicast-scouting".into());
        g.spawn_with(name, binary_of(name), &files[name], &args, Some(&["ip", "netns", "exec", ns])).unwrap();
        std::thread::sleep(Duration::from_secs(1)); // started by hand, one after the other
    }
    let deadline = Instant::now() + Duration::from_secs(40);
    while !g.all_exited() {
        assert!(Instant::now() < deadline, "the processes did not stop on their own");
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut epochs = Vec::new();
    let mut ends = Vec::new();
    for name in ["sim-arm-left", "master-station", "sim-arm-right", "slave-station"] {
        let status = g.stop(name, Duration::from_secs(1)).unwrap();
        assert!(status.success(), "{name}: {status}");
        let log = std::fs::read_to_string(g.dir.join(format!("{name}.log"))).unwrap();
        let epoch =
            log.lines().find_map(|l| l.split("run epoch ").nth(1)?.split_whitespace().next()?.parse::<f64>().ok());
        epochs.push(epoch.unwrap_or_else(|| panic!("{name} logged no epoch: {log}")));
        let t = g.trace(name).unwrap().col("t");
        assert!(t[0] >= 0.0 && t[0] < 1.0, "{name} starts at t = {}", t[0]);
        ends.push(t[t.len() - 1]);
    }
    eprintln!("epochs {epochs:?}, last rows at t = {ends:?}");
    assert!(epochs.iter().all(|e| *e == epochs[0]), "one epoch: {epochs:?}");
    assert!(ends.iter().all(|e| *e > duration - 0.2 && *e <= duration), "all stop at {duration} s: {ends:?}");
    let m: station::StationReport = g.report("master-station").unwrap();
    let s: station::StationReport = g.report("slave-station").unwrap();
    eprintln!(
        "master -> slave: sent {}, received {}; slave -> master: sent {}, received {}",
        m.poses_sent, s.poses_received, s.poses_sent, m.poses_received
    );
    assert!(
        s.poses_received as f64 >= 0.95 * m.poses_sent as f64 && m.poses_received as f64 >= 0.95 * s.poses_sent as f64
    );
    assert!(!m.interrupted && !s.interrupted);
}
