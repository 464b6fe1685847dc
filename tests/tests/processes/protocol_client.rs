//! A client written from docs/protocol.md alone (`deploy/tests/protocol_client.py`, python3's
//! standard library) decodes a real run's traffic: the four processes of `teleop` on loopback for
//! 4 s, every payload under the session captured off Zenoh by a peer of this test, handed to the
//! client as bytes. Each decoded message must equal the protocol crate's own decoding of the same
//! bytes, field by field, for the poses (both stations), the measurements and setpoints (both
//! arms), the statuses and the telemetry; and what they say must be the run's: seven joints, the
//! sequence numbers rising, the stamps inside the run.

use protocol::*;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use test_support::out_dir;
use zenoh::Wait;

/// A sample's key and its bytes, as captured.
type Payload = (String, Vec<u8>);

fn as_json<M: Message>(b: &[u8]) -> serde_json::Value {
    serde_json::to_value(decode::<M>(b).unwrap_or_else(|e| panic!("{}: {e}", M::NAME))).unwrap()
}

#[test]
fn a_client_written_from_the_protocol_page_decodes_a_runs_traffic() {
    test_needs::need!(test_needs::program("python3", &["--version"], "python3"));
    let _serial = crate::serial();
    let session = "wire-page";
    let duration = 4.0;
    let out = out_dir("protocol-client");
    let (mut g, ports) = crate::four(session, duration, teleop_zenoh::unix_now() + 2.0, &out);
    let z = crate::launch::session_to(&ports);
    let got: Arc<Mutex<Vec<Payload>>> = Arc::default();
    let sink = got.clone();
    let _sub = z
        .declare_subscriber(format!("teleop/{session}/**"))
        .callback(move |s| sink.lock().unwrap().push((s.key_expr().to_string(), s.payload().to_bytes().to_vec())))
        .wait()
        .unwrap();
    // 2 s to the epoch, the run, and its end
    let deadline = std::time::Instant::now() + Duration::from_secs_f64(2.0 + duration + 15.0);
    while !g.all_exited() {
        assert!(std::time::Instant::now() < deadline, "the run did not end");
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(_sub);
    let payloads = std::mem::take(&mut *got.lock().unwrap());
    // every message kind the run carries, capped per key so the client's input stays small
    let mut per_key = std::collections::BTreeMap::<String, usize>::new();
    let picked: Vec<Payload> = payloads
        .into_iter()
        .filter(|(k, _)| {
            let n = per_key.entry(k.clone()).or_default();
            *n += 1;
            *n <= 60
        })
        .collect();
    let decoded = test_support::wire::client_decodes(&out.join("client"), &picked);
    assert_eq!(decoded.len(), picked.len());
    let mut seen = std::collections::BTreeMap::<String, usize>::new();
    let mut last_seq = std::collections::BTreeMap::<String, u64>::new();
    for ((key, bytes), d) in picked.iter().zip(&decoded) {
        let want = match bytes.get(1) {
            Some(1) => as_json::<PoseMsg>(bytes),
            Some(2) => as_json::<JointSetpoint>(bytes),
            Some(3) => as_json::<JointMeasurement>(bytes),
            Some(4) => as_json::<StationStatus>(bytes),
            Some(6) => as_json::<StationTelemetry>(bytes),
            Some(7) => as_json::<ArmTruth>(bytes),
            k => panic!("{key}: a kind this run should not carry: {k:?}"),
        };
        test_support::wire::same(key, &want, &d["fields"]);
        let f = &d["fields"];
        let seq = f["seq"].as_u64().unwrap();
        if let Some(prev) = last_seq.insert(key.clone(), seq) {
            assert!(seq > prev, "{key}: seq {seq} after {prev}");
        }
        let t = f.get("t_send").or_else(|| f.get("t")).and_then(|t| t.as_f64()).unwrap();
        assert!((-1.0..=duration + 1.0).contains(&t), "{key}: stamp {t} outside the run");
        for joints in ["q", "qr", "qr_dot", "tau"] {
            if let Some(v) = f.get(joints) {
                assert_eq!(v.as_array().unwrap().len(), 7, "{key}.{joints}: the PR2 arm's seven joints");
            }
        }
        *seen.entry(d["message"].as_str().unwrap().to_string()).or_default() += 1;
    }
    eprintln!("decoded from the page alone, per message: {seen:?}");
    for (name, at_least) in [
        ("PoseMsg", 100),
        ("JointMeasurement", 100),
        ("JointSetpoint", 100),
        ("StationStatus", 4),
        ("StationTelemetry", 50),
    ] {
        assert!(seen.get(name).copied().unwrap_or(0) >= at_least, "{name}: {seen:?}");
    }
    for k in [keys::pose(session, Role::Master), keys::pose(session, Role::Slave), keys::status(session, Role::Slave)] {
        assert!(per_key.contains_key(&k), "nothing captured on {k}");
    }
}
