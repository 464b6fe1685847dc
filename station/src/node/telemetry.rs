//! What a step tells observers beside its control traffic: the trace row (built in a reused
//! buffer), and the telemetry for the ROS 2 bridge and a console.

use super::StationNode;
use crate::trace::RowBuilder;
use protocol::JointMeasurement;

/// The trace's columns (named by the first row) and the row being built.
pub(super) struct Trace {
    pub columns: Vec<String>,
    row: RowBuilder,
    /// A row buffer the driver handed back.
    spare: Option<Vec<f64>>,
}

impl Default for Trace {
    fn default() -> Self {
        Self { columns: Vec::new(), row: RowBuilder::new(true), spare: None }
    }
}

impl Trace {
    /// Keep a row buffer for the next row.
    pub fn spare(&mut self, row: Vec<f64>) {
        self.spare = Some(row);
    }

    /// Start a row (`naming`: the first, which names the columns).
    pub fn begin(&mut self, naming: bool) -> &mut RowBuilder {
        self.row.reset(naming, self.spare.take());
        &mut self.row
    }

    /// The row's values; the first row's names become the columns.
    pub fn end(&mut self, naming: bool) -> Vec<f64> {
        if naming {
            self.columns = std::mem::take(&mut self.row.names);
        }
        self.row.take_values()
    }
}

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
        let quasi_static = || self.station.loop_b.and_then(|b| b.report(out).wrench_torque);
        let (w, observer) = match out.wrench_observer {
            Some(w) => (w, true),
            None => (quasi_static().unwrap_or_else(nalgebra::Vector6::zeros), false),
        };
        protocol::StationTelemetry {
            station: self.station.role,
            seq: self.arm.setpoint_seq,
            t: m.t,
            wrench: [w[0], w[1], w[2], w[3], w[4], w[5]],
            observer,
            // from the peer's publication: a pose is stamped for one period after it
            pose_age_s: peer_stamp.map_or(-1.0, |s| now - (s - self.dt())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_row_names_the_columns_and_later_rows_reuse_the_buffer() {
        let mut t = Trace::default();
        let row = t.begin(true);
        row.put("", "t", 0.0).put("m", "x", 1.0);
        let first = t.end(true);
        assert_eq!((t.columns.clone(), first.clone()), (vec!["t".to_string(), "m_x".into()], vec![0.0, 1.0]));
        let ptr = first.as_ptr();
        t.spare(first);
        t.begin(false).put("", "t", 0.01).put("m", "x", 2.0);
        let second = t.end(false);
        assert_eq!((second.as_slice(), second.as_ptr()), (&[0.01, 2.0][..], ptr));
        assert_eq!(t.columns.len(), 2, "the names stay the first row's");
    }
}
