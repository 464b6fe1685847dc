//! The joint interface of a ros2_control robot over rmw_zenoh: `/joint_states` in (mapped onto
//! the profile's chain by name), a `JointGroupPositionController`'s `/<controller>/commands` out
//! (`std_msgs/Float64MultiArray`, with rmw_zenoh's attachment), and the station's node, its
//! subscription and its publisher as liveliness tokens, so that `ros2 node list` and
//! `ros2 topic info` see it. The arm applies any command, so the arm-side contract is kept here
//! ([`station::guard::CommandGuard`]).
//!
//! A measurement is stamped with its arrival on the run's clock, not with the robot's header
//! stamp (another host's clock). A broadcaster faster than the station's rate is taken at most
//! once per period (the others are counted); the measurements' `seq` counts the ones taken.

use crate::net::{NetError, Signal};
use crate::ros_publisher::RosPublisher;
use crate::time::RunClock;
use protocol::{JointInterface, JointMeasurement, JointSetpoint};
use station::config::{ArmDriver, DriverReport, Effort};
use station::guard::CommandGuard;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use teleop_ros2::control::{BadJoints, Float64MultiArray, JointMap};
use teleop_ros2::msgs::JointState;
use teleop_ros2::rmw::{Kind, Node, Qos, Topic};
use zenoh::Wait;

/// Why a ros2_control arm cannot be driven (each names what was wrong, at start).
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error(transparent)]
    Net(#[from] NetError),
    #[error("ros2_control: no /joint_states on '{key}' within {timeout_s} s (is the robot up, in domain {domain}, namespace '{namespace}'?)")]
    Silent { key: String, timeout_s: f64, domain: u32, namespace: String },
    #[error("ros2_control ({topic}): {0}", topic = .1)]
    Joints(BadJoints, String),
    #[error("ros2_control: the driver is not ros2_control")]
    NotRos2,
}

/// What the subscriber's callback shares with the loop.
struct Shared {
    chain: Vec<String>,
    map: Option<JointMap>,
    /// The first message, before the map is made (at start).
    first: Option<JointState>,
    latest: Option<(JointMeasurement, f64)>,
    effort: Effort,
    kq: Vec<f64>,
    /// The last command sent (the servo model's `q_cmd`).
    q_cmd: Option<Vec<f64>>,
    period_s: f64,
    report: DriverReport,
}

impl Shared {
    fn take(&mut self, js: JointState, t: f64) -> Result<bool, BadJoints> {
        let Some(map) = &self.map else {
            self.first.get_or_insert(js);
            return Ok(false);
        };
        if !map.fits(&self.chain, &js) {
            // a broadcaster that changed its order: mapped again (a missing joint is refused)
            self.map = Some(JointMap::new(&self.chain, &js)?);
        }
        if let Some((_, last)) = &self.latest {
            if t - last < 0.9 * self.period_s {
                self.report.joint_states_between += 1;
                return Ok(false);
            }
        }
        let n = self.chain.len();
        let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.map.as_ref().expect("mapped above").pick(&js, &mut q, &mut qd, &mut tau)?;
        if self.effort == Effort::ServoModel {
            // τ = Kq (q_cmd − q), from this station's own last command (the arm's start: none)
            let cmd = self.q_cmd.as_deref().unwrap_or(&q);
            tau = self.kq.iter().zip(cmd).zip(&q).map(|((k, c), q)| k * (c - q)).collect();
        }
        self.report.joint_states_taken += 1;
        let seq = self.report.joint_states_taken;
        self.latest = Some((JointMeasurement { seq, t, qr: q, qr_dot: qd, tau }, t));
        Ok(true)
    }
}

pub struct Ros2Joints {
    pub arrivals: Signal,
    shared: Arc<Mutex<Shared>>,
    guard: CommandGuard,
    clock: RunClock,
    /// The controller's command topic (its token, key and attachments: rmw_zenoh's).
    commands: RosPublisher,
    withheld_logged: u64,
    _sub: zenoh::pubsub::Subscriber<()>,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
    /// The session to the ROS graph's router, when the driver names one (else the station's).
    _ros: Option<zenoh::Session>,
}

fn declare_err(what: &'static str, key: &str, e: zenoh::Error) -> NetError {
    NetError::Declare { what, key: key.into(), message: e.to_string() }
}

impl Ros2Joints {
    /// Subscribe to the robot's `/joint_states`, wait for the first one (up to the driver's
    /// `start_timeout_s`), map its names onto `chain` and check its efforts; then publish the
    /// controller's commands. `node_name`: the station's ROS node (`teleop_slave_station`).
    #[allow(clippy::too_many_arguments)]
    pub fn declare(
        z: &zenoh::Session,
        driver: &ArmDriver,
        node_name: &str,
        chain: Vec<String>,
        velocity: Vec<f64>,
        kq: Vec<f64>,
        rate_hz: f64,
        clock: RunClock,
    ) -> Result<Self, Ros2Error> {
        let ArmDriver::Ros2Control { namespace, domain, router, effort, start_timeout_s, max_age_ms, .. } = driver
        else {
            return Err(Ros2Error::NotRos2);
        };
        let (states_topic, command_topic) = driver.topics().expect("ros2_control");
        let ros = match router {
            Some(r) => {
                let t = crate::TransportArgs {
                    connect: vec![r.clone()],
                    no_multicast_scouting: true,
                    mode: crate::transport::Mode::Client,
                    ..Default::default()
                };
                Some(t.open()?)
            }
            None => None,
        };
        let zs = ros.as_ref().unwrap_or(z);
        let period_s = 1.0 / rate_hz;
        let report = DriverReport {
            joint_states_topic: states_topic.clone(),
            command_topic: command_topic.clone(),
            effort: *effort,
            ..Default::default()
        };
        let shared = Arc::new(Mutex::new(Shared {
            chain: chain.clone(),
            map: None,
            first: None,
            latest: None,
            effort: *effort,
            kq,
            q_cmd: None,
            period_s,
            report,
        }));
        let arrivals = Signal::default();
        let states_key = teleop_ros2::keys::data_key::<JointState>(*domain, &states_topic);
        let (sh, sig) = (shared.clone(), arrivals.clone());
        let sub = zs
            .declare_subscriber(states_key.clone())
            .callback(move |sample| {
                let t = clock.now();
                let Ok(mut g) = sh.lock() else { return };
                let taken = JointState::from_cdr(&sample.payload().to_bytes())
                    .map_err(|e| e.to_string())
                    .and_then(|js| g.take(js, t).map_err(|e| e.to_string()));
                match taken {
                    Ok(true) => {
                        drop(g);
                        sig.raise();
                    }
                    Ok(false) => {}
                    Err(e) => {
                        g.report.joint_states_rejected += 1;
                        let n = g.report.joint_states_rejected;
                        if n <= 10 || n.is_power_of_two() {
                            tracing::warn!(rejected = n, "/joint_states refused: {e}");
                        }
                        g.report.last_rejection = Some(e);
                    }
                }
            })
            .wait()
            .map_err(|e| declare_err("subscriber", &states_key, e))?;
        // at start: the first message decides the map, or names what does not fit
        let started = Instant::now();
        let first = loop {
            if let Some(js) = shared.lock().ok().and_then(|mut g| g.first.take()) {
                break js;
            }
            if started.elapsed().as_secs_f64() > *start_timeout_s {
                return Err(Ros2Error::Silent {
                    key: states_key,
                    timeout_s: *start_timeout_s,
                    domain: *domain,
                    namespace: namespace.clone(),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let map = JointMap::new(&chain, &first).map_err(|e| Ros2Error::Joints(e, states_topic.clone()))?;
        match (map.no_effort(&chain), effort) {
            (Some(e), Effort::Measured) => return Err(Ros2Error::Joints(e, states_topic)),
            (Some(_), Effort::ServoModel) => tracing::warn!(
                topic = %states_topic,
                "the robot reports no effort: the measured torque is the servo model τ = Kq (q_cmd − q) (arm.driver.effort = \"servo_model\")"
            ),
            (None, Effort::ServoModel) => tracing::warn!(
                topic = %states_topic,
                "the robot reports efforts, but arm.driver.effort = \"servo_model\": they are not used"
            ),
            (None, Effort::Measured) => {}
        }
        if let Ok(mut g) = shared.lock() {
            g.map = Some(map);
        }
        // the graph: the node, its subscription and its publisher (rmw_zenoh's tokens)
        let mut node = Node::new(*domain, &zs.zid().to_string(), 0, node_name);
        if !namespace.trim_matches('/').is_empty() {
            node.namespace = format!("/{}", namespace.trim_matches('/'));
        }
        let sub_topic = Topic::of::<JointState>(&states_topic, Qos::DEFAULT);
        let commands = RosPublisher::declare::<Float64MultiArray>(zs, &node, 2, &command_topic, Qos::DEFAULT)
            .map_err(|e| NetError::Declare { what: "publisher", key: command_topic.clone(), message: e.to_string() })?;
        let mut tokens = Vec::new();
        for k in [node.token(), node.entity_token(1, Kind::Subscription, &sub_topic)] {
            tokens.push(
                zs.liveliness().declare_token(k.clone()).wait().map_err(|e| declare_err("liveliness token", &k, e))?,
            );
        }
        tracing::info!(joint_states = %states_topic, commands = %command_topic, "ros2_control arm mapped");
        Ok(Self {
            arrivals,
            shared,
            guard: CommandGuard::new(velocity, period_s, max_age_ms / 1e3),
            clock,
            commands,
            withheld_logged: 0,
            _sub: sub,
            _tokens: tokens,
            _ros: ros,
        })
    }

    /// `/joint_states` payloads refused so far.
    pub fn rejected(&self) -> u64 {
        self.shared.lock().map_or(0, |g| g.report.joint_states_rejected)
    }

    /// What the driver saw and did.
    pub fn report(&self) -> DriverReport {
        let mut r = self.shared.lock().map(|g| g.report.clone()).unwrap_or_default();
        r.commands = self.guard.counts;
        r
    }
}

impl JointInterface for Ros2Joints {
    type Error = NetError;

    fn read(&mut self) -> Option<(JointMeasurement, f64)> {
        self.shared.lock().ok().and_then(|g| g.latest.clone())
    }

    /// Send the setpoint as the controller's command, unless the guard withholds it (counted,
    /// logged at first and then sparsely: the controller keeps its last command).
    fn write(&mut self, sp: &JointSetpoint) -> Result<(), NetError> {
        let now = self.clock.now();
        let q = match self.guard.check(now, sp.t_meas, &sp.q) {
            Ok(q) => q,
            Err(w) => {
                self.withheld_logged += 1;
                if self.withheld_logged <= 5 || self.withheld_logged.is_power_of_two() {
                    tracing::warn!(withheld = self.withheld_logged, "{w}");
                }
                return Ok(());
            }
        };
        let cmd = Float64MultiArray { data: q.to_vec() };
        self.commands
            .put(&cmd)
            .map_err(|e| NetError::Put { key: self.commands.topic.clone(), message: e.to_string() })?;
        if let Ok(mut g) = self.shared.lock() {
            g.q_cmd = Some(cmd.data);
        }
        Ok(())
    }
}
