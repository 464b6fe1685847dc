//! run.mcap read back by an independent reader (the Python `mcap` package from PyPI; that part
//! skipped, naming it, without it), its topics
//! as docs/realtime.md lists them, its values against trace.csv, and `teleop replay`'s reader.

use report::recording::{read, TOPICS};
use setup::Scenario;
use std::process::Command;

const READER: &str = r#"
import csv, json, sys
from mcap.reader import make_reader
path, csv_path, want = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
rows = list(csv.DictReader(open(csv_path)))
seen, msgs = {}, {}
with open(path, "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        seen[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
        msgs.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
assert sorted(seen) == sorted(t for t, _ in want), (sorted(seen), want)
for topic, name in want:
    assert seen[topic] == (name, "jsonschema", "json"), (topic, seen[topic])
    if topic in ("/robot_description", "/scene"):
        assert len(msgs[topic]) == 1, topic
    elif topic == "/tf":
        # decimated to 50 Hz from the 100 Hz rows
        assert abs(len(msgs[topic]) - len(rows) / 2) <= 1, (len(msgs[topic]), len(rows))
    elif topic != "/network":
        assert len(msgs[topic]) == len(rows), (topic, len(msgs[topic]), len(rows))
# values against the trace, row by row: the slave's real tool, the master's force, the joints
for k in range(0, len(rows), 97):
    r = rows[k]
    t, pose = msgs["/slave/real_pose"][k]
    assert abs(t * 1e-9 - float(r["t"])) < 1e-6, (t, r["t"])
    for a in "xyz":
        # rounded to 1e-6 in the recording (trace.csv keeps every digit)
        assert abs(pose["pose"]["position"][a] - float(r["s_real_" + a])) <= 5.1e-7, (k, a)
        assert abs(msgs["/master/force"][k][1][a] - float(r["m_force_" + a])) <= 5.1e-7
    q = pose["pose"]["orientation"]
    assert abs(q["w"]**2 + q["x"]**2 + q["y"]**2 + q["z"]**2 - 1) < 1e-6
    js = msgs["/master/joint_states"][k][1]
    assert js["name"][3] == "l_elbow_flex_joint" and abs(js["position"][3] - float(r["m_qr_3"])) <= 5.1e-7
net = msgs["/network"][0][1]
assert net["network"]["master_to_slave"]["sent"] > 0
print("read back", len(seen), "topics,", sum(len(v) for v in msgs.values()), "messages")
"#;

#[test]
fn run_mcap_opens_in_the_python_reader_and_matches_the_trace() {
    let (out, _) = test_support::run(Scenario::Teleop, "mcap", &[], |r| r.duration_s = Some(6.0));
    let mcap = out.dir.join("run.mcap");
    assert!(mcap.exists(), "teleop run writes run.mcap");
    // teleop replay's reader: the same positions as the trace
    let tr = read(&mcap).unwrap();
    let csv = report::outputs::read_csv(&out.dir.join("trace.csv")).unwrap();
    assert_eq!(tr.len(), csv.len());
    let (a, b) = (tr.col("s_real_y"), csv.col("s_real_y"));
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 5.1e-7), "replay's s_real_y is the trace's to 1e-6");
    let png = report::recording::replay(&mcap, &out.dir.join("replay")).unwrap();
    assert!(std::fs::metadata(png).unwrap().len() > 10_000, "replay plots");
    if let Err(m) = test_needs::python(&["mcap.reader"]) {
        test_needs::skip_part("the independent reader", &m);
        return;
    }
    let want: Vec<(&str, &str)> = TOPICS.iter().map(|(t, s, _)| (*t, *s)).collect();
    let mut c = Command::new("python3");
    c.args(["-c", READER]).arg(&mcap).arg(out.dir.join("trace.csv")).arg(serde_json::to_string(&want).unwrap());
    let o = c.output().unwrap();
    let (so, se) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "the Python reader refused run.mcap:\n{so}\n{se}");
    eprintln!("{}", so.trim());
}

#[test]
fn the_docs_list_every_topic_and_replay_refuses_what_is_not_a_recording() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/realtime.md")).unwrap();
    for (topic, schema, _) in TOPICS {
        assert!(
            doc.contains(&format!("`{topic}`")) && doc.contains(schema),
            "docs/realtime.md lists {topic} ({schema})"
        );
    }
    let dir = test_support::out_dir("not-mcap");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("x.mcap");
    std::fs::write(&f, b"t,m_real_x\n0,1\n").unwrap();
    let e = format!("{:#}", read(&f).unwrap_err());
    assert!(e.contains("x.mcap"), "names the file: {e}");
    let e = format!("{:#}", read(&dir.join("missing.mcap")).unwrap_err());
    assert!(e.contains("missing.mcap"), "{e}");
}

/// The main job's recording for Foxglove (report/tests/check_mcap.py, with PyPI mcap, zstandard
/// and jsonschema; skipped, naming them, without them): every `foxglove.*` message valid against
/// Foxglove's strict schema, zstd chunks, /robot_description a URDF of both arms, /tf every
/// link in every second; and at most a quarter of the 26.7 MB the uncompressed recording of the
/// 60 s main job was.
#[test]
fn the_main_jobs_recording_is_what_foxglove_draws_in_a_quarter_of_the_size() {
    test_needs::need!(test_needs::python(&["mcap.reader", "zstandard", "jsonschema"]));
    let (out, _) = test_support::run(Scenario::Teleop, "mcap-foxglove", &[], |_| {});
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../report/tests/check_mcap.py");
    let o = Command::new("python3")
        .arg(script)
        .arg(out.dir.join("run.mcap"))
        .args(["--max-bytes", &(26_700_000 / 4).to_string()])
        .output()
        .expect("python3 runs");
    let (so, se) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    eprintln!("{}{}", so.trim(), se.trim());
    assert!(o.status.success(), "check_mcap.py refused run.mcap:\n{so}\n{se}");
    assert!(so.starts_with("run.mcap ok"), "the check ran: {so}");
}
