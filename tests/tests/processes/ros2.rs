//! The ROS 2 bridge during a processes run, seen by an independent ROS 2 subscriber without
//! ROS (`ros2/tests/ros2_subscriber.py`: eclipse-zenoh 1.10 and PyPI rosbags): it finds the
//! bridge in the graph by its liveliness tokens, decodes the joint states on rmw_zenoh's keys
//! (the keys built from rosbags' own type hashes, every sample's attachment decoded by zenoh's
//! own deserialiser), joins `/robot_description` late through the publisher's cache, and presses
//! and releases the clutch with a `std_msgs/Bool`. In the same run a Foxglove WebSocket client
//! (`ros2/tests/live_client.py`, PyPI websockets) subscribes to the live view and decodes a
//! message on every channel it advertises. Skipped, naming what is missing, without python3's
//! zenoh and rosbags (the live view's part without websockets); `.ci/run` installs them.

use std::process::Command;

/// `(t, row)` of a process's trace CSV (`#` lines are its header comments).
fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let names: Vec<String> = lines.next().expect("a header").split(',').map(String::from).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect()).collect();
    (names, rows)
}

#[test]
fn a_ros2_subscriber_decodes_the_joint_states_and_presses_the_clutch() {
    test_needs::need!(test_needs::python(&["zenoh", "rosbags.typesys"]));
    let live_view = test_needs::python(&["websockets"]);
    let _serial = crate::serial();
    let port = deploy::group::free_port().unwrap();
    let live = format!("127.0.0.1:{}", deploy::group::free_port().unwrap());
    let addr = live.clone();
    let runner = std::thread::spawn(move || {
        crate::run(setup::Scenario::Teleop, "ros2", &[], |r| {
            r.driver = setup::Driver::Processes;
            r.duration_s = Some(22.0);
            r.ros2_port = Some(port);
            r.live = Some(addr);
        })
    });
    // the processes start 2 s before t = 0; the subscriber waits for the bridge's token
    std::thread::sleep(std::time::Duration::from_secs(3));
    let live_out = std::env::temp_dir().join(format!("teleop-test-{}-live.json", std::process::id()));
    let viewer = live_view.is_ok().then(|| {
        Command::new("python3")
            .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../ros2/tests/live_client.py"))
            .arg(format!("ws://{live}"))
            .arg(&live_out)
            .args(["--seconds", "8"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("python3 runs")
    });
    let result = std::env::temp_dir().join(format!("teleop-test-{}-ros2-sub.json", std::process::id()));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../ros2/tests/ros2_subscriber.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(format!("tcp/127.0.0.1:{port}"))
        .arg(&result)
        .args(["--seconds", "15", "--press-at", "7", "--release-at", "10"])
        .output()
        .expect("python3 runs");
    eprintln!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the subscriber failed");
    let (run, summary) = runner.join().expect("the run's thread");
    assert!(summary.stable, "{:?}", summary.stability);
    let sub: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let dir = run.dir.join("processes");
    let bridge: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("teleop-ros2.json")).expect("the bridge's report"))
            .unwrap();
    let epoch = bridge["epoch_unix"].as_f64().unwrap();
    assert_eq!(sub["bad_attachments"], 0, "every sample had rmw_zenoh's attachment");
    assert_eq!(sub["decode_errors"], 0, "rosbags decoded every payload");

    // the graph: the node, 16 publishers and the clutch's subscription, rmw_zenoh's format
    let tokens: Vec<&str> = sub["tokens"].as_array().unwrap().iter().filter_map(|t| t.as_str()).collect();
    let ours: Vec<&&str> = tokens.iter().filter(|t| t.contains("/teleop_bridge")).collect();
    assert!(ours.iter().any(|t| t.starts_with("@ros2_lv/0/") && t.ends_with("/0/0/NN/%/%/teleop_bridge")), "{ours:?}");
    assert_eq!(ours.iter().filter(|t| t.contains("/MP/")).count(), 16, "{ours:?}");
    assert_eq!(
        ours.iter().filter(|t| t.contains("/MS/%/%/teleop_bridge/%clutch/std_msgs::msg::dds_::Bool_/")).count(),
        1
    );

    // joint states: at least 95 % of the arm's samples while subscribed, stamps on the arm's clock
    for (topic, arm) in [("/master/joint_states", "sim-arm-left"), ("/slave/joint_states", "sim-arm-right")] {
        let rows = sub["joint_states"][topic].as_array().unwrap_or_else(|| panic!("{topic}: nothing received"));
        let stamps: Vec<f64> = rows.iter().map(|r| r[0].as_f64().unwrap() - epoch).collect();
        let (names, trace) = csv(&dir.join(format!("{arm}.csv")));
        let t = names.iter().position(|n| n == "t").unwrap();
        let times: Vec<f64> = trace.iter().map(|r| r[t]).collect();
        let (first, last) = (stamps[0], *stamps.last().unwrap());
        let sampled = times.iter().filter(|&&x| x >= first - 1e-6 && x <= last + 1e-6).count();
        let share = stamps.len() as f64 / sampled as f64;
        eprintln!(
            "{topic}: {} of the arm's {sampled} samples from t = {first:.2} to {last:.2} s ({:.1} %)",
            stamps.len(),
            100.0 * share
        );
        assert!(share >= 0.95, "{topic}: {share}");
        assert!(last - first > 10.0, "{topic}: received over {first}..{last}");
        let period = 0.01;
        let worst = stamps
            .iter()
            .map(|s| times.iter().map(|x| (x - s).abs()).fold(f64::INFINITY, f64::min))
            .fold(0.0, f64::max);
        assert!(worst < period, "{topic}: a stamp {worst} s from every arm sample");
        assert!(rows.iter().all(|r| r[2] == 7), "seven joints each");
    }
    assert!(sub["wrench_true"].as_u64().unwrap() > 1000, "the slave's true wrench streamed");

    // /tf: every link of both arms; the late-joined description: both arms, every link drawn
    let children: Vec<&str> = sub["tf_children"].as_array().unwrap().iter().filter_map(|t| t.as_str()).collect();
    assert_eq!(children.len(), 32, "{children:?}");
    assert!(children.contains(&"master/l_gripper_tool_frame") && children.contains(&"slave/r_gripper_tool_frame"));
    let links = sub["description_links"].as_array().unwrap();
    assert_eq!(links.len(), 33, "world and the 32 links, from the publisher's cache: {links:?}");
    assert_eq!(sub["description_visual_links"], 32);

    // the clutch: the slave clutched within 0.2 s of the press, until the release
    let sent = sub["clutch_sent"].as_array().unwrap();
    let (press, release) = (sent[0][0].as_f64().unwrap() - epoch, sent[1][0].as_f64().unwrap() - epoch);
    assert_eq!((sent[0][1].as_bool(), sent[1][1].as_bool()), (Some(true), Some(false)));
    let (names, trace) = csv(&dir.join("slave-station.csv"));
    let (t, c) = (names.iter().position(|n| n == "t").unwrap(), names.iter().position(|n| n == "s_clutched").unwrap());
    let clutched =
        |from: f64, to: f64| trace.iter().filter(|r| r[t] >= from && r[t] < to).map(|r| r[c]).collect::<Vec<_>>();
    assert!(clutched(press - 2.0, press).iter().all(|&v| v == 0.0), "not clutched before the press");
    let held = clutched(press + 0.2, release);
    assert!(!held.is_empty() && held.iter().all(|&v| v == 1.0), "clutched from the press to the release");
    assert!(clutched(release + 0.2, release + 2.0).iter().all(|&v| v == 0.0), "released");
    assert_eq!(bridge["clutch_received"], 2);
    eprintln!("clutch: pressed at t = {press:.3} s, released at {release:.3} s");
    let _ = std::fs::remove_file(&result);

    // the live view: every advertised channel decoded, its schema kept, bad input answered
    let Some(viewer) = viewer else {
        test_needs::skip_part("the live view's check", &live_view.unwrap_err());
        return;
    };
    let o = viewer.wait_with_output().unwrap();
    eprintln!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "the live client failed");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&live_out).unwrap()).unwrap();
    assert_eq!(v["subprotocol"], "foxglove.websocket.v1");
    let topics = v["topics"].as_object().unwrap();
    assert_eq!(topics.len(), 17, "{:?}", topics.keys());
    for (topic, t) in topics {
        assert!(t["messages"].as_u64().unwrap() >= 1, "{topic}: nothing decoded");
        assert_eq!(t["schema_errors"], 0, "{topic}");
        let first = t["first"].as_f64().unwrap();
        assert!(first > epoch - 60.0 && first < epoch + 30.0, "{topic}: stamped in Unix time ({first})");
    }
    for streamed in ["/tf", "/master/joint_states", "/slave/force_true", "/master/force_estimate"] {
        assert!(topics[streamed]["messages"].as_u64().unwrap() > 300, "{streamed} at 100 Hz over 8 s");
    }
    let status: Vec<&str> = v["status"].as_array().unwrap().iter().filter_map(|s| s["message"].as_str()).collect();
    assert!(status.iter().any(|m| m.starts_with("not JSON")), "{status:?}");
    assert!(status.iter().any(|m| m.contains("no such channel")), "{status:?}");
    assert_eq!(bridge["live_clients"], 1);
    let _ = std::fs::remove_file(&live_out);
}
