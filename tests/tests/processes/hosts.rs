//! Two hosts on one machine: two network namespaces joined by a veth pair that this test creates
//! (and deletes). It runs deploy/README.md's two-host commands: the lab certificates, a plan with
//! no epoch, and `deploy/hosts/site.sh` on each host a second apart (a router per site, joined
//! over mutual TLS with access control; the arm and station clients of their router). The four
//! processes must agree on one epoch through the routers, run on it, deliver their poses, stay
//! stable and stop together at its duration. Needs root and `ip` (iproute2); without them it skips, naming them.

use deploy::{Scenario, TeleopConfig};
use setup::plan::plan;
use std::process::Command;
use std::time::{Duration, Instant};
use test_support::out_dir;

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

// Both children are reaped: by try_wait once they exit, or kill + wait before the deadline's panic.
#[allow(clippy::zombie_processes)]
#[test]
fn two_hosts_with_a_router_each_over_mutual_tls_share_one_epoch_and_run_stably() {
    test_needs::need!(test_needs::netns(), test_needs::program("openssl", &["version"], "openssl"));
    let _serial = crate::serial();
    let id = std::process::id() % 10_000;
    let (a, b) = (format!("tele-a{id}"), format!("tele-b{id}"));
    assert!(ip(&["netns", "add", &a]), "ip netns add {a}, after the probe could");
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
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let duration = 8.0;
    let out = out_dir("two-hosts");
    // deploy/README.md, "Two hosts": certificates (the operator router's with host A's address),
    // a plan with no epoch, then deploy/hosts/site.sh on each host
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let certs = out.join("certs");
    let st = Command::new("bash")
        .arg(root.join("deploy/certs/make-certs.sh"))
        .arg(&certs)
        .arg(format!("router-operator=IP:{ip_a}"))
        .output()
        .unwrap();
    assert!(st.status.success(), "make-certs.sh: {}", String::from_utf8_lossy(&st.stderr));
    let plan_dir = out.join("plan");
    plan(Scenario::Teleop, &cfg, &rig, "two-hosts", duration, 0.0).unwrap().write(Scenario::Teleop, &plan_dir).unwrap();
    let bin = deploy::group::binary("teleop-router").unwrap().parent().unwrap().to_path_buf();
    let site = |ns: &str, which: &str| {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns, "bash"]).arg(root.join("deploy/hosts/site.sh")).arg(which);
        c.env("BIN", &bin).env("PLAN", &plan_dir).env("CERTS", &certs).env("OUT", out.join(which));
        c.env("OPERATOR_HOST", &ip_a).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null());
        c.spawn().unwrap()
    };
    let mut operator = site(&a, "operator");
    std::thread::sleep(Duration::from_secs(1)); // started by hand, one after the other
    let mut remote = site(&b, "remote");
    let deadline = Instant::now() + Duration::from_secs(60);
    let (mut op_done, mut re_done) = (None, None);
    while op_done.is_none() || re_done.is_none() {
        if Instant::now() > deadline {
            let _ = (operator.kill(), remote.kill(), operator.wait(), remote.wait());
            panic!("the sites did not stop on their own; logs in {}", out.display());
        }
        op_done = op_done.or(operator.try_wait().ok().flatten());
        re_done = re_done.or(remote.try_wait().ok().flatten());
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(op_done.unwrap().success() && re_done.unwrap().success(), "site.sh failed; logs in {}", out.display());
    let dir_of =
        |name: &str| out.join(if name == "sim-arm-left" || name == "master-station" { "operator" } else { "remote" });
    let mut epochs = Vec::new();
    let mut ends = Vec::new();
    for name in ["sim-arm-left", "master-station", "sim-arm-right", "slave-station"] {
        let log = std::fs::read_to_string(dir_of(name).join(format!("{name}.log"))).unwrap();
        let epoch =
            log.lines().find_map(|l| l.split("run epoch ").nth(1)?.split_whitespace().next()?.parse::<f64>().ok());
        epochs.push(epoch.unwrap_or_else(|| panic!("{name} logged no epoch: {log}")));
        let t = deploy::group::read_csv(&dir_of(name).join(format!("{name}.csv"))).unwrap().col("t");
        assert!(t[0] >= 0.0 && t[0] < 1.0, "{name} starts at t = {}", t[0]);
        ends.push(t[t.len() - 1]);
    }
    eprintln!("epochs {epochs:?}, last rows at t = {ends:?}");
    assert!(epochs.iter().all(|e| *e == epochs[0]), "one epoch: {epochs:?}");
    assert!(ends.iter().all(|e| *e > duration - 0.2 && *e <= duration), "all stop at {duration} s: {ends:?}");
    let report = |name: &str| -> station::StationReport {
        serde_json::from_str(&std::fs::read_to_string(dir_of(name).join(format!("{name}.json"))).unwrap()).unwrap()
    };
    let (m, s) = (report("master-station"), report("slave-station"));
    eprintln!(
        "master -> slave: sent {}, received {}; slave -> master: sent {}, received {}",
        m.poses_sent, s.poses_received, s.poses_sent, m.poses_received
    );
    assert!(
        s.poses_received as f64 >= 0.95 * m.poses_sent as f64 && m.poses_received as f64 >= 0.95 * s.poses_sent as f64
    );
    assert!(!m.interrupted && !s.interrupted);
    // a stable run: the slave's real arm tracked its simulated robot within 2 cm throughout
    let tr = deploy::group::read_csv(&dir_of("slave-station").join("slave-station.csv")).unwrap();
    let d = |k: usize| {
        (0..3)
            .map(|i| ["x", "y", "z"][i])
            .map(|a| (tr.col(&format!("s_real_{a}"))[k] - tr.col(&format!("s_sim_{a}"))[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let worst = (0..tr.len()).map(d).fold(0.0, f64::max);
    eprintln!("slave real - simulated tool, worst {:.2} mm", worst * 1000.0);
    assert!(worst.is_finite() && worst < 0.02, "{worst}");
}
