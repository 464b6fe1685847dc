//! The delay layer (`teleop.delay.*`): what the master's loop a pulls toward once the link's
//! delay is measured to be long. One object per station, [`DelayLayer`], owned by the node,
//! which calls [`DelayLayer::target`] once per step for loop a's target; the layer's parts are
//! the local model and its switch ([`local_model`]), the slave's environment model
//! ([`environment`]), the playout of the peer's poses ([`playout`]) and the settings
//! ([`settings`]). Pure; time is an input.
//!
//! Plain position-position pulls the master toward the slave's pose as it arrives, a delay late:
//! in free motion the operator drags the whole round trip (`Ke · v · 2L`), and in contact the
//! spring closes around the round trip, which is what goes unstable. Two local models replace
//! the delayed pose, both built from what the slave's pose messages carry
//! (`PoseMsg::track_err`, `PoseMsg::model`):
//! - **`predicted`** (Smith-style): the master's own simulated tool plus the slave's reported
//!   tracking error. A perfect slave reports no error, so free motion costs nothing; in contact
//!   the error is the contact, a round trip late, so the spring still closes around the delay.
//! - **`mediated`** (model-mediated): the master's own simulated tool projected onto the slave's
//!   environment model (a contact plane from the slave's observed force and its simulated tool,
//!   and the fixture's planes). The spring is rendered here, with no delay: the master in contact
//!   is pulled by eq. 20's `Ke` toward the plane through the slave's simulated tool, which is
//!   where plain position-position pulls it at rest. The model's plane moves with the slave's
//!   penetration only, a loop gain `Ke / (Ke + k_object) < 1` whatever the delay. A plane that
//!   moves *into* the master (it pushes the operator: energy out of the model) may move by at most
//!   `teleop.delay.model_budget_j` of work per contact, a budget that comes back at
//!   `drift_power_w` (2 mW: the drift compensation, not strictly passive but bounded in power
//!   and in what one contact can spend at once); a plane that releases moves freely. The
//!   slave keeps a plane it touched after it leaves it (the object is still there), so the next
//!   touch is rendered at the master with no delay at all; it forgets the plane when its tool is
//!   found behind it with no force.
//!
//! Either is switched in by the measured one-way delay ([`local_model::DelayEstimate`]): above
//! `engage_ms` the target blends from the slave's pose to the local model over `blend_s`, below
//! `release_ms` back. Below the switch the target is the slave's pose untouched, bit for bit.
//!
//! **The range guard** (`teleop.delay.guard`). `direct` and `predicted` are stable only up to a
//! measured delay (`direct_range_ms`, `predicted_range_ms`: the option grid's and the stability
//! map's, docs/delay-and-passivity.md). Past it the target blends to the `mediated` model, which
//! is stable at every delay measured, and stays there until the delay is below `release_ms` and
//! the blend is out again ([`LocalModel::guarding`]). Not with the channel's layer
//! (`tdpa_channel`), with which `direct` is stable at every delay and `mediated` is not.

use crate::passivity::Coupling;
use crate::trace::RowBuilder;
use nalgebra::Vector3;
use protocol::{Constraint, PoseMsg, Role};

/// The delay layer of one station: the measured delay and the switch (both stations), the
/// master's local model, the slave's environment model, the playout, and what the slave's poses
/// carry for the master's model (its tracking error and environment).
#[derive(Debug, Clone)]
pub struct DelayLayer {
    settings: DelaySettings,
    role: Role,
    local: LocalModel,
    /// The slave's, where a master could ever render it (not in `direct` without its guard).
    environment: Option<Environment>,
    playout: Playout,
    /// What this station's poses carry: loop a's tracking error, the environment model.
    track_err: Vector3<f64>,
    model: [Constraint; 3],
}

impl DelayLayer {
    /// `fixture`: the slave's fixture planes (teleoperation frame), asked for only where the
    /// environment model is built; `rate_hz`: the peer's pose rate (the playout's size).
    pub fn new(
        role: Role,
        settings: DelaySettings,
        coupling: Coupling,
        passivity: crate::passivity::Scheme,
        fixture: impl FnOnce() -> Vec<Constraint>,
        rate_hz: f64,
    ) -> Self {
        let mut local = LocalModel::new(settings, coupling);
        local.set_passivity(passivity);
        let environment =
            (role == Role::Slave && settings.may_switch_in()).then(|| Environment::new(settings, fixture()));
        Self {
            settings,
            role,
            local,
            environment,
            playout: Playout::new(2.0, rate_hz),
            track_err: Vector3::zeros(),
            model: Default::default(),
        }
    }

    /// The local model is switched in (the measured delay is long).
    pub fn on(&self) -> bool {
        self.local.on
    }

    /// Whether loop b should read the observer's blend now (the model is in and
    /// `teleop.delay.loop_b_observer`): a station whose loop a no longer closes through its peer
    /// is a free mass on the paper's estimate with the real tool's twist fed forward, and it went
    /// unstable against its own rendered plane (the `stiffness` set-up at 0 ms with the model
    /// forced on).
    pub fn loop_b_on_observer(&self) -> bool {
        self.local.on && self.settings.loop_b_observer
    }

    /// The passivity layer in force (switched live): it decides whether the range guard acts.
    pub fn set_passivity(&mut self, passivity: crate::passivity::Scheme) {
        self.local.set_passivity(passivity);
    }

    /// Start again after this station's own overload: what it measured meanwhile was its own
    /// absence.
    pub fn restart(&mut self) {
        self.local.restart();
        self.playout.clear();
    }

    /// A peer pose arrived `age_s` after its stamp (on this clock).
    pub fn arrived(&mut self, msg: PoseMsg, age_s: f64, dt: f64) {
        self.local.arrived(age_s, dt);
        self.playout.push(msg);
    }

    /// Loop a is out: a trajectory from before the pair engaged again is in another offset's
    /// frame.
    pub fn not_following(&mut self) {
        self.playout.clear();
    }

    /// Loop a's target this step, from the link's pose `carried` (carried to `now`): under
    /// delay the peer's trajectory played out at `now − lag` (`teleop.delay.playout`), put in
    /// this station's frame by `frame` (the master's offset), then at the master blended toward
    /// the local model around `own` (its simulated tool, asked for only while the model is in).
    /// Below the switch, and always in `direct` without its guard, the pose `frame` returns.
    #[allow(clippy::too_many_arguments)]
    pub fn target(
        &mut self,
        now: f64,
        carried: PoseMsg,
        (lag, extrapolate_s): (f64, f64),
        frame: impl FnOnce(PoseMsg) -> PoseMsg,
        own: impl FnOnce() -> PoseMsg,
        dt: f64,
    ) -> PoseMsg {
        let mut msg = carried;
        if self.local.on && self.settings.playout {
            if let Some(m) = self.playout.at(now - lag, extrapolate_s) {
                msg = m;
            }
        }
        let msg = frame(msg);
        match self.role {
            Role::Master => self.local.target(msg, own, dt),
            Role::Slave => msg,
        }
    }

    /// After the step: loop a's tracking error `x − target` (teleoperation frame; zero without a
    /// target), which this station's poses carry.
    pub fn tracked(&mut self, x: &Vector3<f64>, target: Option<&Vector3<f64>>) {
        self.track_err = target.map_or(Vector3::zeros(), |p| x - p);
    }

    /// The slave after its step: its environment model from the observed force on the real tool
    /// `f_world`, the simulated and real tools, whether the force limit acts, and loop a's
    /// target, all in the teleoperation frame.
    pub fn observed(
        &mut self,
        f_world: &Vector3<f64>,
        real: &Vector3<f64>,
        sim: Option<Vector3<f64>>,
        target: Option<&Vector3<f64>>,
        dt: f64,
    ) {
        let Some(env) = self.environment.as_mut() else { return };
        env.limited(sim);
        self.model = env.update(f_world, real, target, dt);
    }

    /// Whether the slave builds its environment model.
    pub fn models_environment(&self) -> bool {
        self.environment.is_some()
    }

    /// What this station's pose carries for the peer's local model.
    pub fn stamp(&self, pose: &mut PoseMsg) {
        pose.track_err = self.track_err.into();
        pose.model = self.model;
    }

    /// The layer's trace columns: the delay estimate, the blend, the master's penetration of
    /// the rendered model and the work its planes' motion did, the switch, the guard, and the
    /// slave's contact flag.
    pub fn record(&self, row: &mut RowBuilder, prefix: &str) {
        let m = &self.local;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        // -1 before the first pose arrived (the verdict reads a NaN as a failure)
        row.put(prefix, "delay_ms", m.delay.ms.unwrap_or(-1.0));
        row.put(prefix, "delay_blend", m.blend);
        row.put(prefix, "model_penetration", m.penetration);
        row.put(prefix, "model_work", m.model_work_j);
        row.put(prefix, "model_damping", m.damping);
        row.put(prefix, "delay_on", flag(m.on));
        // the range guard has handed `direct` or `predicted` to the mediated model
        row.put(prefix, "delay_guard", flag(m.guarding()));
        row.put(prefix, "model_contact", flag(self.environment.as_ref().is_some_and(|e| e.in_contact())));
    }
}

pub use environment::{fixture_planes, station_fixture, Environment};
pub use local_model::{DelayEstimate, LocalModel};
pub use playout::Playout;
pub use settings::{DelaySettings, Strategy};

pub mod environment;
pub mod local_model;
pub mod playout;
pub mod settings;

#[cfg(test)]
mod layer_tests;
#[cfg(test)]
mod tests;
