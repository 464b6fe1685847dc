//! The bridge's wiring: the node's tokens and publishers, the session's subscribers feeding one
//! queue, and the loop that converts and publishes each message as it comes.

use crate::convert::Arm;
use crate::Args;
use anyhow::{bail, Context, Result};
use protocol::{keys, ArmTruth, JointMeasurement, JointSetpoint, Role, StationStatus, StationTelemetry};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use teleop_ros2::msgs::{Bool, JointState, PoseStamped, StringMsg, TfMessage, WrenchStamped};
use teleop_ros2::rmw::{Attachment, Kind, Node, Qos, Topic};
use teleop_zenoh::net::Inbox;
use teleop_zenoh::ros_publisher::RosPublisher;
use zenoh::Wait;

/// The distributions whose wire format is built.
pub const DISTROS: [&str; 1] = ["jazzy"];
/// The clutch topic (std_msgs/Bool): true presses, false releases.
pub const CLUTCH_TOPIC: &str = "/clutch";
/// The node's name in the ROS graph.
pub const NODE_NAME: &str = "teleop_bridge";

enum Event {
    Measurement(usize, JointMeasurement),
    Setpoint(usize, JointSetpoint),
    Telemetry(usize, StationTelemetry),
    Truth(usize, ArmTruth),
    Status(usize, StationStatus),
    Clutch(bool),
}

/// One arm's publishers.
struct ArmTopics {
    joint_states: RosPublisher,
    joint_setpoints: RosPublisher,
    real_pose: RosPublisher,
    sim_pose: RosPublisher,
    wrench_estimate: RosPublisher,
    wrench_true: RosPublisher,
    status: RosPublisher,
}

#[derive(Debug, Default, Serialize)]
pub struct BridgeReport {
    pub session: String,
    pub distro: String,
    pub domain: u32,
    pub epoch_unix: f64,
    /// Messages published per ROS topic.
    pub published: BTreeMap<String, u64>,
    pub clutch_received: u64,
    /// The live view: clients that connected, and messages dropped for a slow one.
    pub live_clients: u64,
    pub live_dropped: u64,
    /// Clutch samples refused: no rmw_zenoh attachment, or not a CDR Bool.
    pub clutch_refused: u64,
    pub publish_errors: u64,
}

/// The run's epoch from the session's epoch tokens, waiting up to `timeout`.
fn find_epoch(z: &zenoh::Session, session: &str, timeout: Duration) -> Result<f64> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        let replies = z.liveliness().get(keys::epoch_all(session)).wait().map_err(|e| anyhow::anyhow!("{e}"))?;
        while let Ok(Some(r)) = replies.recv_timeout(Duration::from_millis(500)) {
            if let Ok(s) = r.into_result() {
                if let Some((ms, _)) = keys::parse_epoch(session, s.key_expr().as_str()) {
                    return Ok(ms as f64 / 1000.0);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    bail!("no epoch token of session '{session}' within {} s (is the run up? or give --epoch-unix)", timeout.as_secs())
}

pub fn run(args: &Args) -> Result<()> {
    if !DISTROS.contains(&args.distro.as_str()) {
        bail!(
            "--distro {}: only {} is built (rmw_zenoh 0.2 and later, RIHS01 type hashes)",
            args.distro,
            DISTROS.join(", ")
        );
    }
    protocol::keys::check_session(&args.session).map_err(|e| anyhow::anyhow!("--session: {e}"))?;
    anyhow::ensure!(args.duration.is_finite() && args.duration >= 0.0, "--duration {}: must be >= 0", args.duration);
    arms_of(args)?;
    let shutdown = teleop_zenoh::cli::shutdown_flag(args.die_with_parent)?;
    // timestamps on every sample, as rmw_zenoh's session config has them: the cache of a
    // transient-local topic (an advanced publisher) needs them
    let mut cfg = args.transport.config()?;
    cfg.insert_json5("timestamping/enabled", "true").map_err(|e| anyhow::anyhow!("timestamping: {e}"))?;
    let z = zenoh::open(cfg).wait().map_err(|e| anyhow::anyhow!("opening the zenoh session: {e}"))?;
    let epoch = match args.epoch_unix {
        Some(e) => e,
        None => find_epoch(&z, &args.session, Duration::from_secs(30))?,
    };
    let sides = [args.master_arm, args.slave_arm];
    let arms = arms_of(args)?;
    let zid = z.zid().to_string();
    let node = Node::new(args.domain, &zid, 0, NODE_NAME);
    let _node_token = z.liveliness().declare_token(node.token()).wait().map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut eid = 0u32;
    let mut next = || {
        eid += 1;
        eid
    };
    let mut topics = Vec::new();
    for a in &arms {
        let p = &a.prefix;
        let decl = |name: &str| format!("/{p}/{name}");
        topics.push(ArmTopics {
            joint_states: RosPublisher::declare::<JointState>(&z, &node, next(), &decl("joint_states"), Qos::DEFAULT)?,
            joint_setpoints: RosPublisher::declare::<JointState>(
                &z,
                &node,
                next(),
                &decl("joint_setpoints"),
                Qos::DEFAULT,
            )?,
            real_pose: RosPublisher::declare::<PoseStamped>(&z, &node, next(), &decl("real_pose"), Qos::DEFAULT)?,
            sim_pose: RosPublisher::declare::<PoseStamped>(&z, &node, next(), &decl("sim_pose"), Qos::DEFAULT)?,
            wrench_estimate: RosPublisher::declare::<WrenchStamped>(
                &z,
                &node,
                next(),
                &decl("wrench_estimate"),
                Qos::DEFAULT,
            )?,
            wrench_true: RosPublisher::declare::<WrenchStamped>(&z, &node, next(), &decl("wrench_true"), Qos::DEFAULT)?,
            status: RosPublisher::declare::<StringMsg>(&z, &node, next(), &decl("status"), Qos::DEFAULT)?,
        });
    }
    let mut tf = RosPublisher::declare::<TfMessage>(&z, &node, next(), "/tf", Qos { depth: 100, ..Qos::DEFAULT })?;
    let mut description = RosPublisher::declare::<StringMsg>(&z, &node, next(), "/robot_description", Qos::LATCHED)?;
    let urdf = teleop_ros2::scene::description("pr2_teleop", &[&arms[0].scene, &arms[1].scene]);
    description.put(&StringMsg { data: urdf })?;

    let (tx, rx) = mpsc::channel::<Event>();
    let clock = teleop_zenoh::RunClock { epoch_unix: epoch };
    let s = &args.session;
    let mut inboxes = Vec::new();
    for (i, (side, role)) in sides.iter().zip([Role::Master, Role::Slave]).enumerate() {
        let t = tx.clone();
        inboxes.push(Inbox::declare(&z, keys::measurement(s, side.name()), clock, move |m, _| {
            let _ = t.send(Event::Measurement(i, m));
        })?);
        let t = tx.clone();
        inboxes.push(Inbox::declare(&z, keys::setpoint(s, side.name()), clock, move |m, _| {
            let _ = t.send(Event::Setpoint(i, m));
        })?);
        let t = tx.clone();
        inboxes.push(Inbox::declare(&z, keys::telemetry(s, role), clock, move |m, _| {
            let _ = t.send(Event::Telemetry(i, m));
        })?);
        let t = tx.clone();
        inboxes.push(Inbox::declare(&z, keys::truth(s, side.name()), clock, move |m, _| {
            let _ = t.send(Event::Truth(i, m));
        })?);
        let t = tx.clone();
        inboxes.push(Inbox::declare(&z, keys::status(s, role), clock, move |m, _| {
            let _ = t.send(Event::Status(i, m));
        })?);
    }
    // the clutch from ROS: rmw_zenoh drops a sample without its attachment, and so does the bridge
    let clutch_topic = Topic::of::<Bool>(CLUTCH_TOPIC, Qos::DEFAULT);
    let _clutch_token = z
        .liveliness()
        .declare_token(node.entity_token(next(), Kind::Subscription, &clutch_topic))
        .wait()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let refused = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let (t, r) = (tx.clone(), refused.clone());
    let clutch_key = teleop_ros2::keys::data_key::<Bool>(args.domain, CLUTCH_TOPIC);
    let _clutch_sub = z
        .declare_subscriber(clutch_key.clone())
        .callback(move |sample| {
            let att = sample.attachment().map(|a| a.to_bytes().to_vec());
            let ok = att.as_deref().map(Attachment::decode).map(|a| a.is_ok()).unwrap_or(false);
            match (ok, Bool::from_cdr(&sample.payload().to_bytes())) {
                (true, Ok(b)) => {
                    let _ = t.send(Event::Clutch(b.data));
                }
                (false, _) => {
                    r.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!("clutch sample without rmw_zenoh's attachment: dropped");
                }
                (_, Err(e)) => {
                    r.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!("clutch sample refused: {e}");
                }
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("subscribing to {clutch_key}: {e}"))?;
    let mut clutch = teleop_zenoh::clutch::ClutchSender::open_on(&z, s)?;
    let view = match &args.live {
        Some(addr) => {
            let v = crate::view::View::serve(addr, &arms, args.object, epoch)?;
            let loopback = v.live.addr.ip().is_loopback();
            eprintln!(
                "teleop-ros2: live view (Foxglove WebSocket) on ws://{}{}",
                v.live.addr,
                if loopback { "" } else { " -- not loopback, and it has no authentication" }
            );
            Some(v)
        }
        None => None,
    };
    drop(tx);
    tracing::info!(session = %s, zid = %zid, epoch, "bridge running");
    eprintln!("teleop-ros2: session {s} on ROS domain {} ({}), node /{NODE_NAME}", args.domain, args.distro);

    let mut report = BridgeReport {
        session: s.clone(),
        distro: args.distro.clone(),
        domain: args.domain,
        epoch_unix: epoch,
        ..Default::default()
    };
    let started = Instant::now();
    let mut errors = 0u64;
    let mut pubres = |r: Result<()>| {
        if let Err(e) = r {
            errors += 1;
            if errors <= 10 || errors.is_power_of_two() {
                tracing::warn!("{e:#}");
            }
        }
    };
    while !shutdown.load(Ordering::Relaxed) && (args.duration <= 0.0 || started.elapsed().as_secs_f64() < args.duration)
    {
        let Ok(ev) = rx.recv_timeout(Duration::from_millis(100)) else { continue };
        match ev {
            Event::Measurement(i, m) => {
                let (a, t) = (&arms[i], &mut topics[i]);
                if let Some(v) = &view {
                    v.measurement(i, a, &m);
                }
                pubres(t.joint_states.put(&a.joint_states(epoch, &m)));
                if let Some(p) = a.tool_pose(epoch, m.t, &m.qr) {
                    pubres(t.real_pose.put(&p));
                }
                pubres(tf.put(&a.tf(epoch, &m)));
            }
            Event::Setpoint(i, sp) => {
                let (a, t) = (&arms[i], &mut topics[i]);
                if let Some(v) = &view {
                    v.setpoint(i, a, &sp);
                }
                pubres(t.joint_setpoints.put(&a.joint_setpoints(epoch, &sp)));
                if let Some(p) = a.tool_pose(epoch, sp.t_send, &sp.q) {
                    pubres(t.sim_pose.put(&p));
                }
            }
            Event::Telemetry(i, w) => {
                if let Some(v) = &view {
                    v.telemetry(i, &w);
                }
                pubres(topics[i].wrench_estimate.put(&arms[i].wrench_estimate(epoch, &w)))
            }
            Event::Truth(i, w) => {
                if let Some(v) = &view {
                    v.truth(i, &w);
                }
                pubres(topics[i].wrench_true.put(&arms[i].wrench_true(epoch, &w)))
            }
            Event::Status(i, st) => {
                if let Some(v) = &view {
                    v.status(i, &st);
                }
                let data = serde_json::to_string(&st).unwrap_or_default();
                pubres(topics[i].status.put(&StringMsg { data }));
            }
            Event::Clutch(pressed) => {
                report.clutch_received += 1;
                match clutch.send(pressed) {
                    Ok(_) => tracing::info!(pressed, "clutch from ROS"),
                    Err(e) => pubres(Err(e.into())),
                }
            }
        }
    }
    for t in &topics {
        for p in [
            &t.joint_states,
            &t.joint_setpoints,
            &t.real_pose,
            &t.sim_pose,
            &t.wrench_estimate,
            &t.wrench_true,
            &t.status,
        ] {
            report.published.insert(p.topic.clone(), p.sent);
        }
    }
    report.published.insert(tf.topic.clone(), tf.sent);
    report.published.insert(description.topic.clone(), description.sent);
    report.clutch_refused = refused.load(Ordering::Relaxed);
    report.publish_errors = errors;
    if let Some(v) = &view {
        report.live_clients = v.live.clients_seen.load(Ordering::Relaxed);
        report.live_dropped = v.live.dropped.load(Ordering::Relaxed);
    }
    let text = serde_json::to_string_pretty(&report)?;
    if let Some(p) = &args.report {
        std::fs::write(p, &text).with_context(|| format!("writing {}", p.display()))?;
    }
    eprintln!("teleop-ros2: stopped: {text}");
    Ok(())
}

/// Each station's arm from its robot profile (`--master-robot`, `--slave-robot`; default: the
/// PR2 arm of its side). A profile that does not load is named with its flag.
pub fn arms_of(args: &crate::Args) -> Result<Vec<Arm>> {
    let given =
        [(&args.master_robot, args.master_arm, "--master-robot"), (&args.slave_robot, args.slave_arm, "--slave-robot")];
    [Role::Master, Role::Slave]
        .iter()
        .zip(given)
        .zip(teleop_ros2::scene::COLORS)
        .map(|((role, (robot, side, flag)), color)| {
            let name = robot.clone().unwrap_or_else(|| side.profile().into());
            let p = itasc::profile::Profile::load(&name).map_err(|e| anyhow::anyhow!("{flag} {name}: {e}"))?;
            Arm::new(role.name(), p.model, &p.urdf, color)
        })
        .collect()
}
