//! The node's share of the passivity layer (`crate::passivity`): the time-domain passivity
//! control on loop a's coupling, and the station port, whose physical work scales loop b's
//! feed-forward once per step.

use super::{NodeSettings, StationNode};
use crate::passivity::{StationPort, Tdpa};
use nalgebra::Vector3;

#[derive(Debug, Clone)]
pub(super) struct Passivity {
    pub tdpa: Tdpa,
    pub port: StationPort,
}

impl Passivity {
    pub fn new(cfg: &NodeSettings) -> Self {
        Self { tdpa: Tdpa::new(cfg.teleop, cfg.coupling), port: StationPort::new(cfg.teleop.reservoir_j) }
    }
}

impl StationNode {
    /// After the step of `dt`: the station port's update on loop b's estimate of the wrench the
    /// arm exerts at its tool (force and moment) times the real tool's twist, and loop b's
    /// feed-forward scaled by it (`teleop.passivity` on the stations). Returns the joint
    /// controller's tool force, for the environment model and the trace.
    pub(super) fn station_port(&mut self, dt: f64) -> Vector3<f64> {
        let out = &self.station.last().out;
        let (tau, kq) = (&self.arm.tau, &self.arm.kq);
        let w_ctrl = crate::record::controller_wrench(out, tau, kq);
        let on_observer = self.station.loop_b.is_some_and(|b| b.reads_observer());
        let w_port = match (on_observer, out.wrench_observer) {
            (true, Some(w)) => -w,
            _ => w_ctrl,
        };
        let p = &mut self.passivity;
        let scale = p.port.update(p.tdpa.own_work, &w_port, &out.o1b_twist, tau, kq, dt);
        if let Some(b) = self.station.loop_b {
            // whole again when the mode is off (a console may switch it off mid-run)
            let s = if p.tdpa.scheme().stations() { scale } else { 1.0 };
            b.scale_feed_forward(&mut self.station.controller, s);
        }
        w_ctrl.fixed_rows::<3>(0).into()
    }
}
