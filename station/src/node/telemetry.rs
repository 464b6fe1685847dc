//! What a step tells observers (the ROS 2 bridge, a console), beside its control traffic.

use super::StationNode;
use protocol::JointMeasurement;

impl StationNode {
    /// The step's force estimate for observers: the momentum observer's wrench where it runs,
    /// else loop b's quasi-static one (base frame).
    pub(super) fn telemetry(
        &self,
        m: &JointMeasurement,
        now: f64,
        peer_stamp: Option<f64>,
    ) -> protocol::StationTelemetry {
        let out = &self.station.last().out;
        let quasi_static = || out.loops.iter().find(|l| l.name == "b").and_then(|l| l.wrench_torque);
        let (w, observer) = match out.wrench_observer {
            Some(w) => (w, true),
            None => (quasi_static().unwrap_or_else(nalgebra::Vector6::zeros), false),
        };
        protocol::StationTelemetry {
            station: self.station.role,
            seq: self.setpoint_seq,
            t: m.t,
            wrench: [w[0], w[1], w[2], w[3], w[4], w[5]],
            observer,
            // from the peer's publication: a pose is stamped for one period after it
            pose_age_s: peer_stamp.map_or(-1.0, |s| now - (s - self.dt)),
        }
    }
}
