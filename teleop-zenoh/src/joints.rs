//! The joint interface over Zenoh: the arm's newest measurement in, setpoints out. The same
//! [`JointInterface`] the simulator implements in memory.

use crate::net::{self, Inbox, Latest, NetError, Outbox};
use crate::time::RunClock;
use protocol::{keys, JointInterface, JointMeasurement, JointSetpoint};

pub struct ZenohJoints {
    pub measurements: Inbox,
    /// Raised on every measurement that arrives: the station's loop wakes on it.
    pub arrivals: net::Signal,
    latest: Latest<JointMeasurement>,
    setpoints: Outbox<JointSetpoint>,
}

impl ZenohJoints {
    /// Subscribe to `arm`'s measurements and publish its setpoints, in session `session`.
    pub fn declare(z: &zenoh::Session, session: &str, arm: &str, clock: RunClock) -> Result<Self, NetError> {
        let arrivals = net::Signal::default();
        let (measurements, latest) =
            net::latest_waking(z, keys::measurement(session, arm), clock, Some(arrivals.clone()))?;
        let setpoints = Outbox::declare(z, keys::setpoint(session, arm))?;
        Ok(Self { measurements, arrivals, latest, setpoints })
    }

    /// Whether the arm has been heard.
    pub fn heard(&self) -> bool {
        self.latest.lock().map(|g| g.is_some()).unwrap_or(false)
    }
}

impl JointInterface for ZenohJoints {
    type Error = NetError;

    fn read(&mut self) -> Option<(JointMeasurement, f64)> {
        self.latest.lock().ok().and_then(|g| g.clone())
    }

    fn write(&mut self, setpoint: &JointSetpoint) -> Result<(), NetError> {
        self.setpoints.put(setpoint)
    }
}

/// A station's arm, whatever carries its joint interface (`arm.driver`).
pub enum ArmJoints {
    SimArm(ZenohJoints),
    Ros2(crate::ros2_joints::Ros2Joints),
}

impl ArmJoints {
    /// The joint interface `cfg.arm.driver` names: `sim-arm`'s keys in `z`'s session, or a
    /// ros2_control robot (which must answer at start: a missing joint or effort is an error).
    pub fn open(
        z: &zenoh::Session,
        cfg: &station::StationProcessConfig,
        node_name: &str,
        clock: RunClock,
    ) -> anyhow::Result<Self> {
        use station::config::ArmDriver;
        match &cfg.arm.driver {
            ArmDriver::SimArm => Ok(Self::SimArm(ZenohJoints::declare(z, &cfg.session, cfg.arm.side.name(), clock)?)),
            d @ ArmDriver::Ros2Control { .. } => {
                let p = cfg.arm.profile()?;
                let chain = p.model.joints.iter().map(|j| j.name.clone()).collect();
                let velocity = p.model.joints.iter().map(|j| j.velocity).collect();
                let j = crate::ros2_joints::Ros2Joints::declare(
                    z,
                    d,
                    node_name,
                    chain,
                    velocity,
                    p.kq,
                    cfg.rate_hz,
                    clock,
                )?;
                Ok(Self::Ros2(j))
            }
        }
    }

    pub fn arrivals(&self) -> &net::Signal {
        match self {
            Self::SimArm(j) => &j.arrivals,
            Self::Ros2(j) => &j.arrivals,
        }
    }

    /// Measurement payloads refused so far.
    pub fn rejected(&self) -> u64 {
        match self {
            Self::SimArm(j) => j.measurements.rejected(),
            Self::Ros2(j) => j.rejected(),
        }
    }

    /// A ros2_control driver's report.
    pub fn driver_report(&self) -> Option<station::config::DriverReport> {
        match self {
            Self::SimArm(_) => None,
            Self::Ros2(j) => Some(j.report()),
        }
    }
}

impl JointInterface for ArmJoints {
    type Error = NetError;

    fn read(&mut self) -> Option<(JointMeasurement, f64)> {
        match self {
            Self::SimArm(j) => j.read(),
            Self::Ros2(j) => j.read(),
        }
    }

    fn write(&mut self, setpoint: &JointSetpoint) -> Result<(), NetError> {
        match self {
            Self::SimArm(j) => j.write(setpoint),
            Self::Ros2(j) => j.write(setpoint),
        }
    }
}
