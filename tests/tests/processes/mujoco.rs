//! An arm nobody here wrote (issue 38): the slave arm in MuJoCo (`sim-mujoco/`, PyPI `mujoco`),
//! a ros2_control robot over rmw_zenoh that the slave station drives through its `ros2_control`
//! driver. MuJoCo integrates the arm, runs its contact and reports the ground truth; its process
//! decodes the station's commands with PyPI `rosbags` on a key built from rosbags' own type hash
//! (an independent ROS 2 client), and finds the station's publisher in the graph by its token.
//! Skipped, naming what is missing, without python3's mujoco, zenoh, rosbags and xxhash
//! (`deploy/install-test-tools.sh --python` installs them).

use crate::run;
use deploy::Scenario;
use std::time::{Duration, Instant};
use test_support::*;

const NEEDS: [&str; 4] = ["mujoco", "zenoh", "rosbags.typesys", "xxhash"];

fn json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_slave_on_mujoco_is_stable_tracks_and_every_command_decodes() {
    test_needs::need!(test_needs::python(&NEEDS));
    let _serial = crate::serial();
    let sets = ["scenario.teleop_contact_s=10", "hardware.slave=mujoco"];
    let (out, j) = run(Scenario::Teleop, "mujoco-slave", &sets, |r| {
        r.driver = setup::Driver::Processes;
        r.duration_s = Some(20.0);
    });
    let teleop = fig!(j.metrics.teleop_error_rms_m);
    let contact = fig!(j.metrics.slave_contact_force_peak_n);
    eprintln!(
        "the slave on MuJoCo, 20 s: stable {}, teleop error {:.2} mm, contact peak {contact:.2} N",
        j.stable,
        teleop * 1e3
    );
    assert!(j.stable, "{:?}", j.stability);
    // the sim-arm pair's 20 s figure is 2.6 mm; the bar is 2x the sim-arm figure
    assert!(teleop < 6e-3, "teleop error {teleop} m");
    assert!(contact > 1.0, "the slave touched MuJoCo's object: {contact} N");
    let dir = out.dir.join("processes");
    let m = json(&dir.join("mujoco-right.json"));
    let mj = &m["mujoco"];
    let station = json(&dir.join("slave-station.json"));
    let sent = station["arm_driver"]["commands"]["sent"].as_u64().unwrap();
    let decoded = mj["commands_decoded"].as_u64().unwrap();
    eprintln!(
        "commands: {sent} sent by the station, {} received and {decoded} decoded by rosbags; withheld {} stale; contact stiffness {} N/m",
        mj["commands_received"], station["arm_driver"]["commands"]["stale"], mj["contact_stiffness_n_per_m"]
    );
    assert!(sent > 1500, "{sent}");
    assert_eq!(decoded, sent, "every command the station sent was received and decoded by rosbags");
    assert_eq!(mj["commands_undecodable"], 0);
    assert_eq!(mj["commands_without_attachment"], 0);
    assert_eq!(mj["commands_wrong_length"], 0);
    assert_eq!(mj["station_publisher_hash_ok"], true, "the station's publisher token carries rosbags' hash: {mj}");
    assert_eq!(station["arm_driver"]["joint_states_rejected"], 0);
    assert!(mj["contact_stiffness_n_per_m"].as_f64().is_some_and(|k| k > 100.0), "MuJoCo's contact was met: {mj}");
}

/// The slave station alone with a MuJoCo arm, from a plan: `station_robot` is the profile the
/// station thinks it drives, `effort` its driver's effort source, `publish_effort` whether the
/// arm puts efforts on `/joint_states`. The station's exit status and its log.
fn station_meets(name: &str, station_robot: &str, effort: &str, publish_effort: bool) -> (bool, String) {
    let cfg = deploy::TeleopConfig::load(None, &["hardware.slave=mujoco".into()]).unwrap();
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let epoch = teleop_zenoh::unix_now() + 5.0;
    let session = format!("mj-{name}-{}", std::process::id());
    let p = setup::plan::plan(Scenario::Teleop, &cfg, &rig, &session, 4.0, epoch).unwrap();
    let dir = std::env::temp_dir().join(format!("teleop-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut g = deploy::group::ProcessGroup::new(&dir).unwrap();
    let ports = [deploy::group::free_port().unwrap(), deploy::group::free_port().unwrap()];
    let plan = deploy::mujoco::plan(&p.right, &p.slave.arm.driver, &dir, "mujoco-right", publish_effort).unwrap();
    deploy::mujoco::spawn(&mut g, "mujoco-right", &plan, ports[0], &[]).unwrap();
    let mut station = p.slave.clone();
    station.arm.robot = station_robot.into();
    if let station::config::ArmDriver::Ros2Control { effort: e, start_timeout_s, .. } = &mut station.arm.driver {
        *e = serde_json::from_value(serde_json::json!(effort)).unwrap();
        *start_timeout_s = 15.0;
    }
    g.spawn("slave-station", "slave-station", &toml::to_string(&station).unwrap(), ports[1], &ports[..1]).unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some((n, s)) = g.exited() {
            if n == "slave-station" {
                break s.success();
            }
            panic!(
                "{n} exited first ({s}): {}",
                std::fs::read_to_string(dir.join(format!("{n}.log"))).unwrap_or_default()
            );
        }
        assert!(started.elapsed() < Duration::from_secs(40), "the station neither failed nor ended");
        std::thread::sleep(Duration::from_millis(100));
    };
    g.stop_all(Duration::from_secs(5));
    (status, std::fs::read_to_string(dir.join("slave-station.log")).unwrap())
}

#[test]
fn a_joint_name_mismatch_and_a_missing_effort_are_named_at_start() {
    test_needs::need!(test_needs::python(&NEEDS));
    let _serial = crate::serial();
    // the station thinks it drives a Panda; the robot on the wire is the PR2's right arm
    let (ok, log) = station_meets("names", "panda", "measured", true);
    eprintln!("a Panda station on the PR2's /joint_states: {}", log.lines().last().unwrap_or(""));
    assert!(!ok && log.contains("no joint 'panda_joint1'") && log.contains("r_shoulder_pan_joint"), "{log}");
    // no effort on the wire: refused by name, unless the servo model is asked for
    let (ok, log) = station_meets("effort", "pr2-right", "measured", false);
    eprintln!("no effort on the wire: {}", log.lines().last().unwrap_or(""));
    assert!(!ok && log.contains("reports no effort for 'r_shoulder_pan_joint'"), "{log}");
    let (ok, log) = station_meets("servo", "pr2-right", "servo_model", false);
    assert!(ok, "with the servo model the station runs: {log}");
    assert!(log.contains("servo model"), "and says so at start: {log}");
}
