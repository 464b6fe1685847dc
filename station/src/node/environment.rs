//! The slave's share of the delay layer after each step: its environment model from the step's
//! observed force on the real tool, sent with its poses (`crate::delay::environment`).

use super::StationNode;
use nalgebra::Vector3;

impl StationNode {
    /// The observed force on the real tool (or, without an observer, minus the joint
    /// controller's tool force `f_ctrl`), the real and simulated tools and loop a's target
    /// (`target_p`), in the teleoperation frame. Nothing where no environment model is built.
    pub(super) fn environment(&mut self, f_ctrl: &Vector3<f64>, target_p: Option<&Vector3<f64>>, dt: f64) {
        if !self.delay.models_environment() {
            return;
        }
        let out = &self.station.last().out;
        let f_world = out.wrench_observer.map_or(-f_ctrl, |w| Vector3::new(w[0], w[1], w[2]));
        let inv = self.station.registration.inverse();
        let sim = inv.compose(&out.o2).p;
        let limited = out.force_limit.is_some_and(|l| l.weight > 0.0).then_some(sim);
        let real = inv.compose(&out.o1b).p;
        self.delay.observed(&(inv.r * f_world), &real, limited, target_p, dt);
    }
}
