//! The node's share of the delay's local model (`crate::mediation`): loop b's switch to the
//! observer while the model is on, and the slave's environment model, once per step.

use super::StationNode;
use nalgebra::Vector3;

impl StationNode {
    /// Under delay (the local model on, `teleop.delay.loop_b_observer`) loop b reads the
    /// observer's blend as an admittance against the world, no feed-forward: a station whose
    /// loop a no longer closes through its peer is a free mass on the paper's estimate with the
    /// real tool's twist fed forward, and it went unstable against its own rendered plane (the
    /// `stiffness` set-up at 0 ms with the model forced on). Back as configured when it is off.
    pub(super) fn switch_loop_b(&mut self) {
        let want = self.mediator.on && self.cfg.teleop.delay.loop_b_observer;
        let Some((i, configured)) = self.b_configured else { return };
        if want == self.b_switched {
            return;
        }
        self.b_switched = want;
        let wrench = if want { itasc::WrenchEstimate::Observer } else { configured };
        if let itasc::Gain::Admittance { wrench: w, .. } = &mut self.station.controller.loops[i].gain {
            *w = wrench;
        }
        self.b_on_observer = wrench == itasc::WrenchEstimate::Observer;
    }

    /// The slave: its environment model from this step's observed force on the real tool (or,
    /// without an observer, minus the joint controller's tool force `f_ctrl`), its real tool,
    /// and loop a's target (`target_p`), all in the teleoperation frame; sent with its pose.
    pub(super) fn update_environment(&mut self, f_ctrl: &Vector3<f64>, target_p: Option<&Vector3<f64>>, dt: f64) {
        let Some(env) = self.environment.as_mut() else { return };
        let out = &self.station.last().out;
        let f_world = out.wrench_observer.map_or(-f_ctrl, |w| Vector3::new(w[0], w[1], w[2]));
        let inv = self.station.registration.inverse();
        let sim = inv.compose(&out.o2).p;
        env.limited(out.force_limit.is_some_and(|l| l.weight > 0.0).then_some(sim));
        let real = inv.compose(&out.o1b).p;
        self.model = env.update(&(inv.r * f_world), &real, target_p, dt);
    }
}
