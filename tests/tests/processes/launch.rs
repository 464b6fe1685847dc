//! The real binaries on loopback (and on two network namespaces the test creates): scouting
//! off, ports that cannot collide (each test asks the OS for free ones), a timeout on every
//! wait, every child stopped at the end (the process group stops them even when an assertion
//! fails).

use crate::run;
use deploy::group::{free_port, ProcessGroup};
use deploy::{Scenario, TeleopConfig};
use protocol::{encode, keys, PoseMsg, Role};
use setup::plan::plan;
use std::time::{Duration, Instant};
use test_support::*;
use zenoh::Wait;

/// The process tests run one at a time: each starts up to four processes that need the CPU
/// in real time, and the two cores of this machine do not carry two such systems at once.
use crate::serial;

/// A peer of the test, scouting off, connected to each of `ports` on loopback.
pub fn session_to(ports: &[u16]) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", "[\"tcp/127.0.0.1:0\"]").unwrap();
    let eps: Vec<String> = ports.iter().map(|p| format!("\"tcp/127.0.0.1:{p}\"")).collect();
    c.insert_json5("connect/endpoints", &format!("[{}]", eps.join(","))).unwrap();
    zenoh::open(c).wait().unwrap()
}

fn wait_for(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn pose(seq: u64, t: f64) -> PoseMsg {
    PoseMsg::at_rest(Role::Master, seq, t).echoed()
}

fn text<T: serde::Serialize>(v: &T) -> String {
    toml::to_string(v).unwrap()
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// `teleop run teleop` (processes) against the same run in virtual time.
#[test]
fn processes_match_virtual_time() {
    let _serial = serial();
    let (out, real) = run(Scenario::Teleop, "proc-teleop", &[], |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(12.0);
    });
    let (_, virt) = run(Scenario::Teleop, "proc-teleop-virt", &[], |r| r.duration_s = Some(12.0));
    assert_eq!(real.driver, setup::Driver::Processes);
    // the arms' world forces were merged into the stations' rows by name
    assert!(out.trace.col("m_hand_x").iter().all(|v| v.is_finite()), "hand force merged");
    assert!(out.trace.col("s_contact_x").iter().all(|v| v.is_finite()), "contact force merged");
    // one epoch: the rows start at t = 0 and end at the duration
    let t = out.trace.col("t");
    assert!(
        t[0] >= 0.0 && t[0] < 0.5 && t[t.len() - 1] > 11.5 && t[t.len() - 1] <= 12.0,
        "t from {} to {}",
        t[0],
        t[t.len() - 1]
    );
    assert!(real.stable, "{:?}", real.stability);
    let (e_real, e_virt) = (fig!(real.metrics.teleop_error_rms_m), fig!(virt.metrics.teleop_error_rms_m));
    eprintln!("teleop_error_rms_m: processes {e_real:.5}, in-process {e_virt:.5}");
    assert!(e_real <= 2.0 * e_virt, "processes {e_real} vs in-process {e_virt}");
    for (dir, n) in
        [("master_to_slave", &real.network.master_to_slave), ("slave_to_master", &real.network.slave_to_master)]
    {
        let (sent, received) = (n.sent as f64, n.received as f64);
        eprintln!("{dir}: sent {sent}, received {received}");
        assert!(received >= 0.95 * sent, "{dir}: {n:?}");
    }
    // the priority each loop thread was granted, as its process reported it: the defaults
    // (realtime.priority 20, arm_priority 30) where this host grants SCHED_FIFO (CAP_SYS_NICE,
    // bit 23 of CapEff), none where it does not
    let cap_eff = std::fs::read_to_string("/proc/self/status").unwrap();
    let cap_eff = cap_eff.lines().find_map(|l| l.strip_prefix("CapEff:")).map(str::trim).unwrap_or("0");
    let nice = u64::from_str_radix(cap_eff, 16).unwrap_or(0) & (1 << 23) != 0;
    let t = &real.timing;
    let got: Vec<u8> = [&t.master, &t.slave, &t.sim_left, &t.sim_right]
        .iter()
        .map(|f| f.as_ref().expect("timed").rt_priority)
        .collect();
    eprintln!("loop threads' SCHED_FIFO priorities (master, slave, left arm, right arm): {got:?}, CAP_SYS_NICE {nice}");
    assert_eq!(got, if nice { vec![20, 20, 30, 30] } else { vec![0; 4] });
}

/// A master pose published on the session's key reaches slave-station; garbage, truncated,
/// oversized, NaN and wrong-version payloads are counted and ignored, and crash nothing; a pose
/// published under another session's name is never seen.
#[test]
fn slave_station_takes_poses_rejects_garbage_and_keeps_sessions_apart() {
    let _serial = serial();
    let cfg = TeleopConfig::default();
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let p = plan(Scenario::Teleop, &cfg, &rig, "garbage-a", 0.0, teleop_zenoh::unix_now() + 1.0).unwrap();
    let (pa, ps) = (free_port().unwrap(), free_port().unwrap());
    let mut g = ProcessGroup::new(&out_dir("proc-garbage")).unwrap();
    g.spawn("sim-arm-right", "sim-arm", &text(&p.right), pa, &[]).unwrap();
    g.spawn("slave-station", "slave-station", &text(&p.slave), ps, &[pa]).unwrap();
    let z = session_to(&[pa, ps]);
    let other = z.declare_publisher(keys::pose("garbage-b", Role::Master)).wait().unwrap();
    let mine = z.declare_publisher(keys::pose("garbage-a", Role::Master)).wait().unwrap();
    let meas = z.declare_publisher(keys::measurement("garbage-a", "right")).wait().unwrap();
    wait_for("slave-station subscribing", Duration::from_secs(20), || {
        mine.matching_status().wait().unwrap().matching()
    });
    std::thread::sleep(Duration::from_millis(1500)); // past the run's t = 0
    for k in 1..=50 {
        other.put(encode(&pose(k, 0.0))).wait().unwrap();
    }
    let good = encode(&pose(1, 0.0));
    let mut nan = pose(2, 0.0);
    nan.p[0] = f64::NAN;
    let mut wrong_version = good.clone();
    wrong_version[0] = 99;
    let bad: Vec<Vec<u8>> = vec![
        b"garbage".to_vec(),
        good[..good.len() / 2].to_vec(),
        vec![protocol::PROTOCOL_VERSION; protocol::MAX_MESSAGE_BYTES + 100],
        encode(&nan),
        wrong_version,
        [good.clone(), vec![0, 0]].concat(),
    ];
    for b in &bad {
        mine.put(b.clone()).wait().unwrap();
        meas.put(b.clone()).wait().unwrap();
    }
    for k in 10..40 {
        mine.put(encode(&pose(k, 0.0))).wait().unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    let status = g.stop("slave-station", Duration::from_secs(10)).expect("slave-station was running");
    assert!(status.success(), "slave-station exited cleanly after the garbage: {status}");
    let arm_status = g.stop("sim-arm-right", Duration::from_secs(10)).unwrap();
    assert!(arm_status.success(), "{arm_status}");
    let r: station::StationReport = g.report("slave-station").unwrap();
    eprintln!("slave-station report: {r:?}");
    assert_eq!(r.poses_rejected, bad.len() as u64, "every bad pose counted");
    assert!(r.measurements_rejected >= bad.len() as u64 - 1);
    assert_eq!(r.poses_received, 30, "exactly the 30 good poses of this session, none of the other's");
}

/// Kill master-station mid-motion: the slave holds still for 60 s alone (joint speeds within
/// their limits, its real tool within 2 mm of where it comes to rest); restart it: the slave
/// re-engages at bounded speed and follows again.
#[test]
fn slave_holds_alone_for_60_s_and_reengages_gently() {
    let _serial = serial();
    let cfg = TeleopConfig::default();
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let epoch = teleop_zenoh::unix_now() + 2.0;
    let p = plan(Scenario::Teleop, &cfg, &rig, "kill-test", 0.0, epoch).unwrap();
    let ports: Vec<u16> = (0..4).map(|_| free_port().unwrap()).collect();
    let mut g = ProcessGroup::new(&out_dir("proc-kill")).unwrap();
    g.spawn("sim-arm-left", "sim-arm", &text(&p.left), ports[0], &[]).unwrap();
    g.spawn("sim-arm-right", "sim-arm", &text(&p.right), ports[1], &ports[..1]).unwrap();
    g.spawn("slave-station", "slave-station", &text(&p.slave), ports[2], &ports[..2]).unwrap();
    g.spawn("master-station", "master-station", &text(&p.master), ports[3], &ports[..3]).unwrap();
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    let (t_kill, t_back, t_end) = (8.0, 70.0, 78.0);
    clock.sleep_until(t_kill);
    g.kill("master-station");
    clock.sleep_until(t_back);
    g.spawn("master-station-2", "master-station", &text(&p.master), ports[3], &ports[..3]).unwrap();
    clock.sleep_until(t_end);
    for n in ["master-station-2", "slave-station", "sim-arm-left", "sim-arm-right"] {
        let s = g.stop(n, Duration::from_secs(10)).unwrap_or_else(|| panic!("{n} was running"));
        assert!(s.success(), "{n}: {s}");
    }
    let tr = g.trace("slave-station").unwrap();
    let (t, hold, active) = (tr.col("t"), tr.col("s_holding"), tr.col("s_peer_active"));
    let (x, y, z) = (tr.col("s_real_x"), tr.col("s_real_y"), tr.col("s_real_z"));
    let at = |k: usize| [x[k], y[k], z[k]];
    let k_lost = (0..t.len()).find(|k| t[*k] >= t_kill && hold[*k] == 1.0).expect("the slave noticed");
    let k_back = t.iter().position(|v| *v >= t_back).unwrap();
    let rest = at(k_back - 1);
    let from_rest = (k_lost..k_back).map(|k| dist(at(k), rest)).fold(0.0, f64::max);
    // stopping (the arm was moving at ~4 cm/s and rings at ~2 Hz) takes about a second; after
    // that, where it stopped is where it stays
    let k_still = (k_lost..k_back).find(|k| t[*k] >= t[k_lost] + 1.0).unwrap();
    let drift = (k_still..k_back).map(|k| dist(at(k), rest)).fold(0.0, f64::max);
    let speed = tr.col("s_speed_ratio")[k_lost..k_back].iter().copied().fold(0.0, f64::max);
    eprintln!(
        "master killed at {t_kill:.2} s, loss seen at {:.2} s; alone {:.1} s: real tool within {:.2} mm of its rest point ({:.3} mm from 1 s after the loss on), joint speed ratio <= {speed:.3}",
        t[k_lost],
        t[k_back] - t[k_lost],
        from_rest * 1e3,
        drift * 1e3
    );
    // the hold's braking (Cartesian damping through the setpoint): from the detection the real
    // tool moves < 1 mm; from the kill, what the 50 ms watchdog lets it
    let k_kill = t.iter().position(|v| *v >= t_kill).unwrap();
    let moved = |k0: usize| (k0..k_back).map(|k| dist(at(k), at(k0))).fold(0.0, f64::max);
    eprintln!(
        "hold: detected {:.3} s after the kill; real tool moved {:.3} mm from the detection, {:.3} mm from the kill",
        t[k_lost] - t_kill,
        moved(k_lost) * 1e3,
        moved(k_kill) * 1e3
    );
    assert!(moved(k_lost) < 1e-3, "< 1 mm from the detection ({} m)", moved(k_lost));
    assert!(t[k_back] - t[k_lost] >= 60.0);
    assert!(hold[k_lost..k_back].iter().all(|h| *h == 1.0), "held throughout");
    assert!(drift < 0.5e-3, "once stopped, the real tool stays within 0.5 mm ({drift} m)");
    assert!(from_rest < 2.5e-3, "stopping included, within 2.5 mm of where it stopped ({from_rest} m)");
    assert!(speed < 1.0, "joint speeds within their limits ({speed})");
    // re-engagement: the simulated slave tool never moves faster than the cap (+ numerical slack)
    let (sx, sy, sz) = (tr.col("s_sim_x"), tr.col("s_sim_y"), tr.col("s_sim_z"));
    let k_engaged = (k_back..t.len()).find(|k| active[*k] == 1.0).expect("re-engaged");
    let mut vmax: f64 = 0.0;
    for k in k_engaged + 10..(k_engaged + 200).min(t.len()) {
        let d = dist([sx[k], sy[k], sz[k]], [sx[k - 10], sy[k - 10], sz[k - 10]]);
        vmax = vmax.max(d / (t[k] - t[k - 10]).max(1e-3));
    }
    eprintln!("re-engaged at {:.2} s; slave simulated tool speed peak {vmax:.3} m/s in the next 2 s", t[k_engaged]);
    assert!(vmax <= cfg.supervision.ramp_max_speed * 1.3, "bounded re-engagement: {vmax} m/s");
    let m = g.trace("master-station-2").unwrap();
    let (mt, mx) = (m.col("t"), m.col("m_real_x"));
    let k_end = t.len() - 1;
    let km = mt.iter().position(|v| *v >= t[k_end] - 0.05).unwrap_or(mt.len() - 1);
    let gap = (x[k_end] - mx[km]).abs();
    assert!(gap < 0.02, "the slave follows the master again ({gap} m in x)");
}

/// `teleop clutch on|off` is a client like any other: it connects to a station's endpoint and
/// publishes on the session's clutch key, and a station that subscribes gets the command. With
/// no station there it says so and fails, naming the session.
#[test]
fn teleop_clutch_sends_on_the_clutch_key() {
    let _serial = serial();
    let port = free_port().unwrap();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("scouting/gossip/enabled", "false").unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]")).unwrap();
    let z = zenoh::open(c).wait().unwrap();
    let got = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let g = got.clone();
    let _sub = z
        .declare_subscriber(keys::clutch("clutch-cli"))
        .callback(move |s| g.lock().unwrap().push(protocol::decode::<protocol::ClutchCmd>(&s.payload().to_bytes())))
        .wait()
        .unwrap();
    let teleop = deploy::group::binary("teleop").unwrap();
    let run = |state: &str, session: &str| {
        std::process::Command::new(&teleop)
            .args(["clutch", state, "--session", session, "--timeout", "5", "--no-multicast-scouting"])
            .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
            .output()
            .unwrap()
    };
    for state in ["on", "off"] {
        let out = run(state, "clutch-cli");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    wait_for("both commands", Duration::from_secs(5), || got.lock().unwrap().len() == 2);
    let cmds: Vec<bool> = got.lock().unwrap().iter().map(|c| c.as_ref().unwrap().clutched).collect();
    assert_eq!(cmds, [true, false]);
    let out = std::process::Command::new(&teleop)
        .args(["clutch", "on", "--session", "nobody-here", "--timeout", "0.5", "--no-multicast-scouting"])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("nobody-here"), "{err}");
    let out = run("on", "bad/session");
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--session"));
}

/// The first command's end as a person reads it: at most 15 lines, stable or not and why, the
/// headline figures, and last the folder with the plot to open first; `--json` prints the
/// summary.json it wrote, whole.
#[test]
fn teleop_run_ends_with_a_short_summary_and_json_on_request() {
    let teleop = deploy::group::binary("teleop").unwrap();
    let out = out_dir("brief");
    let run = |json: bool, dir: &std::path::Path| {
        let mut c = std::process::Command::new(&teleop);
        c.args(["run", "teleop", "--in-process", "--duration", "35", "--out"]).arg(dir);
        if json {
            c.arg("--json");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let short = run(false, &out.join("short"));
    eprintln!("{short}");
    let lines: Vec<&str> = short.lines().collect();
    assert!(lines.len() <= 15, "{} lines", lines.len());
    assert!(
        lines[0].starts_with("teleop (in-process), 35.0 s at 100 Hz") && lines[0].ends_with(": STABLE"),
        "{}",
        lines[0]
    );
    let last = lines.last().unwrap();
    let folder = out.join("short").display().to_string();
    assert_eq!(
        *last,
        format!("wrote {folder}: open positions_forces.png first (every figure in summary.json; --json prints it)")
    );
    let s: test_support::Summary =
        serde_json::from_str(&std::fs::read_to_string(out.join("short/summary.json")).unwrap()).unwrap();
    let te = fig!(s.metrics.teleop_error_rms_m) * 1e3;
    assert!(short.contains(&format!("teleop error (s.s. − m.s.) RMS {te:.2} mm")), "the figure is summary.json's");
    let sent = s.network.master_to_slave.sent;
    assert!(short.contains(&format!("delivered of {sent} sent")), "the poses are summary.json's");
    let json = run(true, &out.join("json"));
    let printed: serde_json::Value = serde_json::from_str(&json).expect("--json prints JSON alone");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("json/summary.json")).unwrap()).unwrap();
    assert_eq!(printed, written, "--json prints the summary.json it wrote");
}
