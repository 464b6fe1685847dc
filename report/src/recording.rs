//! `run.mcap`: a run as a recording Foxglove (and any MCAP reader) opens. JSON messages with
//! JSON Schemas: Foxglove's own (`ros2/foxglove-schemas/`, embedded) for `foxglove.*`, the fields of
//! ROS's `sensor_msgs/msg/JointState` and `std_msgs/msg/String`, stamped in ns since the run's
//! t = 0, written row by row from the run's trace through the `mcap` crate's chunked writer,
//! zstd-compressed. With a [`RecordingScene`], `/robot_description`, `/tf` and `/scene` let
//! Foxglove's 3D panel draw both arms and the object from the file alone. [`TOPICS`] is the
//! README's table. `teleop replay` reads it back ([`read`]).

use crate::scene::{frame_transforms, object_update, RecordingScene, TF_RATE_HZ};
use analysis::summary::Summary;
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use station::trace::Trace;
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Topic, schema name, what it carries.
pub const TOPICS: [(&str, &str, &str); 20] = [
    (
        "/robot_description",
        "std_msgs/msg/String",
        "both arms' URDF (primitive visuals, frames master/…, slave/…), once",
    ),
    ("/tf", "foxglove.FrameTransforms", "every link of both arms from the measured joints, 50 Hz"),
    ("/scene", "foxglove.SceneUpdate", "the object on the slave's side, once"),
    ("/master/joint_states", "sensor_msgs/msg/JointState", "master arm: measured joints, velocities, torques"),
    ("/slave/joint_states", "sensor_msgs/msg/JointState", "slave arm: measured joints, velocities, torques"),
    ("/master/joint_setpoints", "sensor_msgs/msg/JointState", "master: simulated robot joints (the setpoint)"),
    ("/slave/joint_setpoints", "sensor_msgs/msg/JointState", "slave: simulated robot joints (the setpoint)"),
    ("/master/real_pose", "foxglove.PoseInFrame", "m.r.: master real tool, in `master/teleop`"),
    ("/master/sim_pose", "foxglove.PoseInFrame", "m.s.: master simulated tool"),
    ("/slave/sim_pose", "foxglove.PoseInFrame", "s.s.: slave simulated tool"),
    ("/slave/real_pose", "foxglove.PoseInFrame", "s.r.: slave real tool"),
    ("/master/force", "foxglove.Vector3", "master joint controller's force at the tool, N"),
    ("/slave/force", "foxglove.Vector3", "slave joint controller's force at the tool, N"),
    ("/master/hand_force", "foxglove.Vector3", "the operator's hand on the master arm (simulator), N"),
    ("/slave/contact_force", "foxglove.Vector3", "the object on the slave arm (simulator), N"),
    ("/master/observer_force", "foxglove.Vector3", "master momentum observer's external force at the tool, N"),
    ("/slave/observer_force", "foxglove.Vector3", "slave momentum observer's external force at the tool, N"),
    ("/master/loop_status", "teleop.LoopStatus", "master: mode (0 alone, 1 engaging, 2 engaged, 3 clutched, 4 overloaded, 5 aligning), peer, hold, caps, clutch, sigma_min, watchdog age"),
    ("/slave/loop_status", "teleop.LoopStatus", "slave loops: the same"),
    ("/network", "teleop.NetworkCounters", "pose stream counters per direction and loop timing (end of run)"),
];

fn schema(name: &str) -> Value {
    let foxglove = |name: &str| {
        let text = teleop_ros2::foxglove::schema(name).expect("a Foxglove schema");
        serde_json::from_str::<Value>(text).expect("the embedded Foxglove schema is JSON")
    };
    let nums = json!({"type": "array", "items": {"type": "number"}});
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
    match name {
        "sensor_msgs/msg/JointState" => json!({"type": "object", "title": name, "properties": {
            "header": {"type": "object", "properties": {"stamp": time, "frame_id": {"type": "string"}}},
            "name": {"type": "array", "items": {"type": "string"}},
            "position": nums, "velocity": nums, "effort": nums}}),
        "std_msgs/msg/String" => json!({"type": "object", "title": name, "properties": {"data": {"type": "string"}}}),
        "foxglove.PoseInFrame" => foxglove(name),
        "foxglove.Vector3" => foxglove(name),
        "foxglove.FrameTransforms" => foxglove(name),
        "foxglove.SceneUpdate" => foxglove(name),
        _ => json!({"type": "object", "title": name}),
    }
}

pub use teleop_ros2::foxglove::micro;

fn stamp(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Column indices of one station's joints (`{p}_{name}_0`, ...).
fn joint_cols(tr: &Trace, p: &str, name: &str) -> Vec<usize> {
    (0..).map_while(|i| tr.index(&format!("{p}_{name}_{i}"))).collect()
}

fn cols3(tr: &Trace, p: &str, name: &str) -> Option<[usize; 3]> {
    let c = |a: &str| tr.index(&format!("{p}_{name}_{a}"));
    Some([c("x")?, c("y")?, c("z")?])
}

/// One station's trace columns and topics, looked up once for the whole recording.
struct Columns {
    frame: String,
    /// The frame of the tool poses (the station's teleoperation frame, `/tf` places it).
    teleop_frame: String,
    names: Vec<String>,
    qr: Vec<usize>,
    qr_dot: Vec<usize>,
    tau: Vec<usize>,
    q: Vec<usize>,
    /// real, sim: x, y, z, qx, qy, qz, qw
    tools: [[Option<usize>; 7]; 2],
    /// the controller's force, the world's (hand or contact), the observer's
    forces: [Option<[usize; 3]>; 3],
    status: Vec<(&'static str, usize)>,
    /// joint_states, joint_setpoints, real_pose, sim_pose, force, the world's force, the
    /// observer's force, loop_status
    topics: [String; 8],
}

impl Columns {
    fn of(tr: &Trace, p: &str, who: &str, world: &str, names: Option<&[String]>) -> Self {
        let qr = joint_cols(tr, p, "qr");
        let tool = |tool: &str| ["x", "y", "z", "qx", "qy", "qz", "qw"].map(|n| tr.index(&format!("{p}_{tool}_{n}")));
        let status = [
            "mode",
            "peer_active",
            "holding",
            "engage_capped",
            "clutched",
            "clip",
            "sigma_min",
            "kb_max_rate",
            "peer_age",
            "speed_ratio",
        ]
        .into_iter()
        .filter_map(|name| tr.index(&format!("{p}_{name}")).map(|i| (name, i)))
        .collect();
        Self {
            frame: format!("{who}_base"),
            teleop_frame: format!("{who}/teleop"),
            names: match names {
                Some(n) if n.len() == qr.len() => n.to_vec(),
                _ => (0..qr.len()).map(|i| format!("{who}_joint_{i}")).collect(),
            },
            qr,
            qr_dot: joint_cols(tr, p, "qr_dot"),
            tau: joint_cols(tr, p, "tau"),
            q: joint_cols(tr, p, "q"),
            tools: [tool("real"), tool("sim")],
            forces: [cols3(tr, p, "force"), cols3(tr, p, world), cols3(tr, p, "west_obs")],
            status,
            topics: [
                format!("/{who}/joint_states"),
                format!("/{who}/joint_setpoints"),
                format!("/{who}/real_pose"),
                format!("/{who}/sim_pose"),
                format!("/{who}/force"),
                format!("/{who}/{world}_force"),
                format!("/{who}/observer_force"),
                format!("/{who}/loop_status"),
            ],
        }
    }
}

/// Write `trace` (and the summary's counters, and with `scene` the arms' description, frames
/// and the object) to `path`. A trace without a slave gives the master's topics only.
pub fn write(path: &Path, trace: &Trace, summary: &Summary, scene: Option<&RecordingScene>) -> Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(9)
        .profile("teleop")
        .library("itasc-teleop");
    let mut w = opts.create(BufWriter::new(file)).context("starting run.mcap")?;
    let mut channels = BTreeMap::new();
    for (topic, name, _) in TOPICS {
        let sid = w.add_schema(name, "jsonschema", schema(name).to_string().as_bytes())?;
        channels.insert(topic, w.add_channel(sid, topic, "json", &BTreeMap::new())?);
    }
    let t_col = trace.index("t").context("trace has no column 't'")?;
    let mut seq = 0u32;
    let mut put = |w: &mut mcap::Writer<_>, topic: &str, t: f64, v: &Value| -> Result<()> {
        seq = seq.wrapping_add(1);
        let ns = (t.max(0.0) * 1e9).round() as u64;
        let header =
            mcap::records::MessageHeader { channel_id: channels[topic], sequence: seq, log_time: ns, publish_time: ns };
        w.write_to_known_channel(&header, &serde_json::to_vec(v)?)?;
        Ok(())
    };
    let names_of = |p: &str| scene.and_then(|s| s.arms.iter().find(|(q, _, _)| *q == p)).map(|(_, _, n)| n.as_slice());
    let stations: Vec<Columns> = [("m", "master", "hand"), ("s", "slave", "contact")]
        .into_iter()
        .filter(|(p, _, _)| trace.has(&format!("{p}_real_x")))
        .map(|(p, who, world)| Columns::of(trace, p, who, world, names_of(p)))
        .collect();
    let t0 = trace.rows.first().map_or(0.0, |r| r[t_col]);
    if let Some(sc) = scene {
        put(&mut w, "/robot_description", t0, &json!({"data": sc.description()}))?;
        if let Some((o, frame)) = &sc.object {
            put(&mut w, "/scene", t0, &object_update(t0, o, frame))?;
        }
    }
    // each arm's measured-joint columns, for /tf
    let tf_cols: Vec<(&teleop_ros2::scene::ArmScene, Vec<usize>)> = scene
        .map(|sc| {
            sc.arms.iter().map(|(p, s, _)| (s, joint_cols(trace, p, "qr"))).filter(|(_, c)| !c.is_empty()).collect()
        })
        .unwrap_or_default();
    let mut next_tf = f64::NEG_INFINITY;
    for row in &trace.rows {
        let t = row[t_col];
        if !tf_cols.is_empty() && t >= next_tf {
            next_tf = t + 1.0 / TF_RATE_HZ - 1e-9;
            let mut frames: Vec<_> = tf_cols
                .iter()
                .flat_map(|(s, cols)| s.frames(&cols.iter().map(|i| row[*i]).collect::<Vec<f64>>()))
                .collect();
            frames.extend(scene.map_or(&[][..], |s| &s.teleop_frames[..]).iter().cloned());
            put(&mut w, "/tf", t, &frame_transforms(t, &frames))?;
        }
        for c in &stations {
            let at = |cols: &[usize]| cols.iter().map(|i| micro(row[*i])).collect::<Vec<f64>>();
            let header = json!({"stamp": stamp(t), "frame_id": c.frame});
            let js = json!({"header": header, "name": c.names, "position": at(&c.qr),
                "velocity": at(&c.qr_dot), "effort": at(&c.tau)});
            put(&mut w, &c.topics[0], t, &js)?;
            let sp = json!({"header": header, "name": c.names, "position": at(&c.q), "velocity": [], "effort": []});
            put(&mut w, &c.topics[1], t, &sp)?;
            for (k, tool) in c.tools.iter().enumerate() {
                let v = |n: usize| tool[n].map_or(f64::NAN, |i| micro(row[i]));
                let pose = json!({"timestamp": stamp(t), "frame_id": c.teleop_frame, "pose": {
                    "position": {"x": v(0), "y": v(1), "z": v(2)},
                    "orientation": {"x": v(3), "y": v(4), "z": v(5), "w": v(6)}}});
                put(&mut w, &c.topics[2 + k], t, &pose)?;
            }
            for (k, f) in c.forces.iter().enumerate() {
                if let Some([x, y, z]) = *f {
                    put(
                        &mut w,
                        &c.topics[4 + k],
                        t,
                        &json!({"x": micro(row[x]), "y": micro(row[y]), "z": micro(row[z])}),
                    )?;
                }
            }
            let mut status = serde_json::Map::new();
            for (name, i) in &c.status {
                status.insert((*name).into(), json!(row[*i]));
            }
            put(&mut w, &c.topics[7], t, &Value::Object(status))?;
        }
    }
    let end = trace.rows.last().map_or(0.0, |r| r[t_col]);
    let net = json!({"network": summary.network, "timing": summary.timing});
    put(&mut w, "/network", end, &net)?;
    w.finish().context("finishing run.mcap")?;
    Ok(())
}

/// The positions and forces of a recording, as the plots' trace columns (`t`, `m_real_x`, ...).
pub fn read(path: &Path) -> Result<Trace> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut series: BTreeMap<String, Vec<(f64, [f64; 3])>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).with_context(|| format!("{}: not an MCAP file", path.display()))? {
        let m = m.with_context(|| format!("{}: a damaged record", path.display()))?;
        let topic = m.channel.topic.as_str();
        let Some((who, what)) = topic.trim_start_matches('/').split_once('/') else { continue };
        let p = match who {
            "master" => "m",
            "slave" => "s",
            _ => continue,
        };
        let col = match what {
            "real_pose" => "real",
            "sim_pose" => "sim",
            "force" => "force",
            _ => continue,
        };
        let v: Value = serde_json::from_slice(&m.data).with_context(|| format!("{topic}: not JSON"))?;
        let xyz = if col == "force" { &v } else { &v["pose"]["position"] };
        let get = |a: &str| xyz[a].as_f64().unwrap_or(f64::NAN);
        series
            .entry(format!("{p}_{col}"))
            .or_default()
            .push((m.log_time as f64 * 1e-9, [get("x"), get("y"), get("z")]));
    }
    let Some(base) = series.get("m_real") else { bail!("{}: no /master/real_pose messages", path.display()) };
    let n = base.len();
    let mut names = vec!["t".to_string()];
    let keys: Vec<String> = series.keys().cloned().collect();
    for k in &keys {
        if series[k].len() != n {
            bail!("{}: {} has {} messages, /master/real_pose {n}", path.display(), k, series[k].len());
        }
        names.extend(["x", "y", "z"].iter().map(|a| format!("{k}_{a}")));
    }
    let mut tr = Trace::new(names);
    for i in 0..n {
        let mut row = vec![base[i].0];
        for k in &keys {
            row.extend_from_slice(&series[k][i].1);
        }
        tr.push(row);
    }
    Ok(tr)
}

/// `teleop replay`: re-plot a recording into `out` (positions_forces.png).
pub fn replay(file: &Path, out: &Path) -> Result<std::path::PathBuf> {
    let tr = read(file)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let png = out.join("positions_forces.png");
    let title = format!("replay of {} ({} samples)", file.display(), tr.len());
    crate::plot::experiment(&tr, &png, &title, None)?;
    let mut f = std::fs::File::create(out.join("replay.txt"))?;
    writeln!(f, "{}: {} rows, columns {:?}", file.display(), tr.len(), tr.names)?;
    Ok(png)
}
