//! The node's share of the station's passivity layer (`crate::passivity::StationPort`): the
//! physical port's work once per step, and loop b's feed-forward scaled by what is left.

use super::StationNode;
use nalgebra::Vector3;

impl StationNode {
    /// After the step of `dt`: the station port's update on loop b's estimate of the wrench the
    /// arm exerts at its tool (force and moment) times the real tool's twist, and loop b's
    /// feed-forward scaled by it (`teleop.passivity` on the stations). Returns the joint
    /// controller's tool force, for the environment model and the trace.
    pub(super) fn station_port(&mut self, dt: f64) -> Vector3<f64> {
        let out = &self.station.last().out;
        let w_ctrl = crate::record::controller_wrench(out, &self.tau, &self.kq);
        let w_port = match (self.b_on_observer, out.wrench_observer) {
            (true, Some(w)) => -w,
            _ => w_ctrl,
        };
        let scale = self.port.update(self.tdpa.own_work, &w_port, &out.o1b_twist, &self.tau, &self.kq, dt);
        if let Some((i, ff)) = self.ff_b {
            // whole again when the mode is off (a console may switch it off mid-run)
            let s = if self.tdpa.mode().stations() { scale } else { 1.0 };
            self.station.controller.loops[i].feed_forward = ff * s;
        }
        w_ctrl.fixed_rows::<3>(0).into()
    }
}
