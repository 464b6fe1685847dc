//! docs/protocol.md is the wire a third-party client writes to, and stays so: its version is
//! `PROTOCOL_VERSION`, its key table holds every key `protocol/src/keys.rs` builds, its kinds
//! every message kind the crate declares, its enums every variant; and a client written from the
//! page alone (`deploy/tests/protocol_client.py`, python3's standard library) decodes a sample of
//! every kind to the values the protocol crate encoded, field by field. A run's own payloads off
//! Zenoh: `processes/protocol_client.rs`.

use protocol::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn page() -> String {
    std::fs::read_to_string(root().join("docs/protocol.md")).unwrap()
}

/// The key templates `keys.rs` formats (`{ROOT}/{session}/{}/pose` ...), as the page writes
/// them (`teleop/<s>/<role>/pose`): read from the source, so that a new key builder is checked
/// without a line here.
fn key_templates() -> Vec<String> {
    let src = std::fs::read_to_string(root().join("protocol/src/keys.rs")).unwrap();
    let mut out = Vec::new();
    for chunk in src.split("format!(\"").skip(1) {
        let t = chunk.split('"').next().unwrap();
        if !t.starts_with("{ROOT}/{session}/") {
            continue; // the prefix strip of a parser
        }
        let t = t.replace("{ROOT}", "teleop").replace("{session}", "<s>").replace("{}", "<role>");
        let t = t.replace('{', "<").replace('}', ">");
        if !t.ends_with('/') {
            out.push(t);
        }
    }
    out
}

/// `(kind, name)` of every message the crate declares (`const KIND` then `const NAME` in its
/// sources): read from the source, so a new message is checked without a line here.
fn kinds() -> Vec<(u8, String)> {
    let mut out = Vec::new();
    for f in ["protocol/src/codec.rs", "protocol/src/telemetry.rs"] {
        let src = std::fs::read_to_string(root().join(f)).unwrap();
        for chunk in src.split("const KIND: u8 = ").skip(1) {
            let kind: u8 = chunk.split(';').next().unwrap().trim().parse().unwrap();
            let name = chunk.split("const NAME: &'static str = \"").nth(1).unwrap().split('"').next().unwrap();
            out.push((kind, name.to_string()));
        }
    }
    out.sort();
    out
}

/// Every variant of an enum on the wire, by its serde name (an exhaustive match: a new variant
/// does not compile until it is listed here, and then the page is checked for it).
fn variants() -> Vec<(&'static str, Vec<String>)> {
    fn name<T: Serialize>(v: T) -> String {
        serde_json::to_value(v).unwrap().as_str().unwrap().to_string()
    }
    let role = |r: Role| match r {
        Role::Master | Role::Slave => r,
    };
    let mode = |m: StationMode| match m {
        StationMode::Alone
        | StationMode::Engaging
        | StationMode::Engaged
        | StationMode::Clutched
        | StationMode::Overloaded
        | StationMode::Aligning => m,
    };
    let pm = |m: PassivityScheme| match m {
        PassivityScheme::Off | PassivityScheme::Tdpa | PassivityScheme::TdpaChannel => m,
    };
    let ck = |k: ConstraintKind| match k {
        ConstraintKind::None | ConstraintKind::Unilateral | ConstraintKind::Bilateral => k,
    };
    vec![
        ("Role", [Role::Master, Role::Slave].map(role).map(name).to_vec()),
        (
            "StationMode",
            [
                StationMode::Alone,
                StationMode::Engaging,
                StationMode::Engaged,
                StationMode::Clutched,
                StationMode::Overloaded,
                StationMode::Aligning,
            ]
            .map(mode)
            .map(name)
            .to_vec(),
        ),
        (
            "PassivityScheme",
            [PassivityScheme::Off, PassivityScheme::Tdpa, PassivityScheme::TdpaChannel].map(pm).map(name).to_vec(),
        ),
        (
            "ConstraintKind",
            [ConstraintKind::None, ConstraintKind::Unilateral, ConstraintKind::Bilateral].map(ck).map(name).to_vec(),
        ),
    ]
}

#[test]
fn the_protocol_page_has_the_version_every_key_kind_and_variant() {
    let doc = page();
    assert!(
        doc.contains(&format!("[version: u8 = {PROTOCOL_VERSION}]")),
        "docs/protocol.md's byte layout does not say version {PROTOCOL_VERSION}"
    );
    assert!(
        doc.contains(&format!("Protocol version {PROTOCOL_VERSION} (")),
        "the page's history starts at {PROTOCOL_VERSION}"
    );
    let keys = key_templates();
    assert!(keys.len() >= 15, "read {} key templates from keys.rs: {keys:?}", keys.len());
    for k in &keys {
        assert!(
            doc.contains(&format!("`{k}`")),
            "docs/protocol.md's key table lacks `{k}` (built in protocol/src/keys.rs)"
        );
    }
    let kinds = kinds();
    assert_eq!(kinds.len(), 10, "{kinds:?}");
    for (kind, name) in &kinds {
        assert!(doc.contains(&format!("| {kind} | `{name}` |")), "docs/protocol.md lacks kind {kind}, {name}");
        assert!(
            doc.lines().any(|l| l.starts_with("| `teleop/<s>/") && l.ends_with(&format!("| `{name}` |"))),
            "no key in docs/protocol.md carries {name}"
        );
    }
    for (en, names) in variants() {
        let row = doc
            .lines()
            .find(|l| l.starts_with(&format!("| `{en}` |")))
            .unwrap_or_else(|| panic!("docs/protocol.md has no row for enum {en}"));
        for (i, v) in names.iter().enumerate() {
            assert!(row.contains(&format!("{i} `{v}`")), "docs/protocol.md's {en} lacks {i} `{v}`: {row}");
        }
    }
}

/// One sample of every kind, with values that tell the fields apart.
fn samples() -> Vec<(String, Vec<u8>, serde_json::Value)> {
    fn one<M: Message>(key: String, m: M) -> (String, Vec<u8>, serde_json::Value) {
        let b = encode(&m);
        (key, b, serde_json::to_value(&m).unwrap())
    }
    let mut pose = PoseMsg::at_rest(Role::Slave, 300, 12.5)
        .with_p([0.1, -0.2, 0.3])
        .with_quat([0.5, 0.5, -0.5, 0.5])
        .with_v([0.01, 0.02, -0.03])
        .with_w([0.4, -0.5, 0.6])
        .with_energy(-0.25)
        .with_clutched(true);
    pose.holding = true;
    pose.track_err = [1e-3, -2e-3, 3e-3];
    pose.model[1] = Constraint { kind: ConstraintKind::Unilateral, n: [0.0, 0.0, 1.0], d: 0.08, k: 200.0 };
    pose.model[2] = Constraint { kind: ConstraintKind::Bilateral, n: [1.0, 0.0, 0.0], d: -0.01, k: 0.0 };
    pose.echo = Some(Echo { t: 12.38, held: 0.004 });
    let status = StationStatus {
        station: Role::Master,
        seq: 129,
        t: 3.25,
        mode: StationMode::Overloaded,
        changed: true,
        holding: false,
        peer_engaged: true,
        engage_ramp: 0.75,
        arm_present: true,
        clutched: false,
        passivity: PassivityScheme::TdpaChannel,
        cycles: 100_000,
        clip_cycles: 3,
        received: 99_000,
        dropped_stale: 4,
        rejected: 5,
        lost_injected: 6,
        timing: LoopTiming {
            cycles: 100_000,
            period_jitter_us_p50: 11.0,
            period_jitter_us_p99: 120.5,
            period_jitter_us_max: 900.0,
            overruns: 7,
            meas_to_setpoint_us_p50: 310.0,
            meas_to_setpoint_us_p99: 650.0,
            pose_age_us_p50: 1500.0,
            pose_age_us_p99: 2500.0,
            pose_age_us_max: 9000.0,
            trace_rows_dropped: 8,
            overloaded_cycles: 9,
        },
    };
    let s = "lab";
    vec![
        one(keys::pose(s, Role::Slave), pose),
        // the first pose of a run: nothing to echo yet
        one(keys::pose(s, Role::Master), PoseMsg::at_rest(Role::Master, 1, 0.01)),
        one(
            keys::setpoint(s, "right"),
            JointSetpoint { seq: 77, t_send: 1.01, t_meas: 1.0, q: vec![0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7] },
        ),
        one(
            keys::measurement(s, "left"),
            JointMeasurement {
                seq: 200,
                t: 2.0,
                qr: vec![0.5; 7],
                qr_dot: vec![-0.1, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5],
                tau: vec![1.5; 7],
            },
        ),
        one(keys::status(s, Role::Master), status),
        one(keys::clutch(s), ClutchCmd { seq: 2, clutched: true }),
        one(
            keys::telemetry(s, Role::Slave),
            StationTelemetry {
                station: Role::Slave,
                seq: 5,
                t: 0.5,
                wrench: [1.0, 2.0, 3.0, 0.1, 0.2, 0.3],
                observer: true,
                pose_age_s: 0.012,
            },
        ),
        one(
            keys::truth(s, "right"),
            ArmTruth { seq: 6, t: 0.6, hand: [0.0; 6], contact: [-3.0, 0.5, 0.0, 0.0, 0.01, 0.0] },
        ),
        one(keys::hand(s, "left"), HandTarget { seq: 7, offset: [0.05, -0.01, 0.02] }),
        one(keys::channel(s), ChannelCmd { seq: 8, latency_ms: 200.0, jitter_ms: 20.0, loss: 0.05 }),
        one(keys::passivity(s), PassivityCmd { seq: 9, scheme: PassivityScheme::Tdpa }),
    ]
}

#[test]
fn a_client_written_from_the_page_decodes_every_kind() {
    test_needs::need!(test_needs::program("python3", &["--version"], "python3"));
    let samples = samples();
    let payloads: Vec<(String, Vec<u8>)> = samples.iter().map(|(k, b, _)| (k.clone(), b.clone())).collect();
    let got = test_support::wire::client_decodes(&test_support::out_dir("protocol-page"), &payloads);
    assert_eq!(got.len(), samples.len());
    for ((key, bytes, want), g) in samples.iter().zip(&got) {
        assert_eq!(g["kind"].as_u64(), Some(u64::from(bytes[1])), "{key}: {g}");
        test_support::wire::same(key, want, &g["fields"]);
    }
    // and the control: a page one field short decodes nothing of that kind (so the check can fail)
    let doc = page().replace("`holding` bool (the simulated robot frozen at its arm's joints); ", "");
    assert_ne!(doc, page(), "the control's edit applies");
    let dir = test_support::out_dir("protocol-page-control");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("protocol.md"), doc).unwrap();
    let status = samples.iter().find(|(k, _, _)| k.ends_with("/master/status")).expect("a status sample");
    let hex: String = status.1.iter().map(|x| format!("{x:02x}")).collect();
    std::fs::write(dir.join("p.json"), serde_json::json!([{"key": "status", "hex": hex}]).to_string()).unwrap();
    let o = std::process::Command::new("python3")
        .arg(test_support::wire::CLIENT)
        .args([dir.join("protocol.md"), dir.join("p.json"), dir.join("d.json")])
        .output()
        .unwrap();
    let d: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("d.json")).unwrap()).unwrap();
    assert!(!o.status.success() && d[0]["error"].is_string(), "a page without `holding` must not decode a status: {d}");
}
