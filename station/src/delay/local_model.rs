//! The delay layer's local model at both stations: the measured delay, the switch in and out
//! with the range guard, and at the master the blend of loop a's target toward the model
//! (`predicted` or `mediated`, [`super`]'s text). Pure; time is an input.

use super::{DelaySettings, Strategy};
use crate::passivity::Coupling;
use nalgebra::{UnitQuaternion, Vector3};
use protocol::{Constraint, ConstraintKind, PoseMsg};

/// The one-way delay of the peer's poses, from their stamps on the shared epoch: each arrival's
/// age (`now − t_send`, plus the period the stamp runs ahead), low-passed.
#[derive(Debug, Clone, Copy, Default)]
pub struct DelayEstimate {
    pub ms: Option<f64>,
}

impl DelayEstimate {
    pub fn arrived(&mut self, age_s: f64, dt: f64, tau_s: f64) {
        let ms = 1e3 * age_s.max(0.0);
        let a = (dt / tau_s).min(1.0);
        self.ms = Some(self.ms.map_or(ms, |m| m + a * (ms - m)));
    }
}

/// The master's side: the delay estimate, the blend, and the plane it renders.
#[derive(Debug, Clone)]
pub struct LocalModel {
    cfg: DelaySettings,
    coupling: Coupling,
    pub delay: DelayEstimate,
    /// The local model is switched in (the blend runs toward 1).
    pub on: bool,
    /// The local model's share of loop a's target, [0, 1].
    pub blend: f64,
    /// The planes as rendered (the unilateral ones' offsets as far as the budget let them move).
    rendered: [Constraint; 3],
    /// Work the rendered planes' own motion did on the operator this contact, and in all, J.
    pub episode_work_j: f64,
    pub model_work_j: f64,
    /// The master's penetration of the rendered model this step, m.
    pub penetration: f64,
    /// The slave's free-motion drag as the master's local model has it, N·s/m: identified from
    /// the slave's poses (`Ke` times its tracking error against its velocity), from a prior.
    pub damping: f64,
    /// The range guard's delay bound for the mode in force (`None`: no guard).
    range_ms: Option<f64>,
    /// The guard has handed the target to the `mediated` model (the trace's `delay_guard`).
    guarding: bool,
}

impl LocalModel {
    pub fn new(cfg: DelaySettings, coupling: Coupling) -> Self {
        Self {
            cfg,
            coupling,
            delay: DelayEstimate::default(),
            on: false,
            blend: 0.0,
            rendered: [Constraint::default(); 3],
            episode_work_j: 0.0,
            model_work_j: 0.0,
            penetration: 0.0,
            damping: cfg.damping_prior_n_s_per_m,
            range_ms: cfg.range_ms(crate::passivity::Scheme::Off),
            guarding: false,
        }
    }

    /// The passivity layer in force (at start and when it is switched live): it decides whether
    /// the range guard acts.
    pub fn set_passivity(&mut self, passivity: crate::passivity::Scheme) {
        self.range_ms = self.cfg.range_ms(passivity);
    }

    /// Whether the range guard has handed the target to the `mediated` model.
    pub fn guarding(&self) -> bool {
        self.guarding
    }

    /// The model loop a's target comes from now.
    fn strategy(&self) -> Strategy {
        if self.guarding {
            Strategy::Mediated
        } else {
            self.cfg.strategy
        }
    }

    /// Start the delay estimate again, the local model out (after this station's own overload:
    /// the backlog it read after a freeze aged by the freeze; left, it switched the local model
    /// in at 0 ms of network delay). A long delay switches it in again from the next pose.
    pub fn restart(&mut self) {
        self.delay = DelayEstimate::default();
        (self.on, self.blend, self.guarding) = (false, 0.0, false);
    }

    /// A peer pose arrived `age_s` after its stamp.
    pub fn arrived(&mut self, age_s: f64, dt: f64) {
        let first = self.delay.ms.is_none();
        self.delay.arrived(age_s, dt, self.cfg.estimate_tau_s);
        let ms = self.delay.ms.unwrap_or(0.0);
        self.guarding |= self.range_ms.is_some_and(|r| ms > r);
        if self.guarding && self.range_ms.is_none() {
            // the guard no longer applies (switched live to the channel's layer, with which the
            // mediated model is unstable): the blend goes out, then the mode is back
            self.on = false;
        } else if self.strategy() != Strategy::Direct {
            if ms > self.cfg.engage_ms {
                if first {
                    // long from the first pose on: the slave's delayed pose is never followed
                    // (blending from it pulled the master toward where the slave was a delay ago)
                    self.blend = 1.0;
                }
                self.on = true;
            } else if ms < self.cfg.release_ms {
                self.on = false;
            }
        }
    }

    /// Loop a's target this step: the slave's pose `peer` (own frame, carried to now), blended
    /// toward the local model of it around `own` (this station's simulated tool and twist,
    /// computed only while the model is in).
    pub fn target(&mut self, mut peer: PoseMsg, own: impl FnOnce() -> PoseMsg, dt: f64) -> PoseMsg {
        let rate = dt / self.cfg.blend_s;
        self.blend = if self.on { (self.blend + rate).min(1.0) } else { (self.blend - rate).max(0.0) };
        self.penetration = 0.0;
        if self.guarding && !self.on && self.blend == 0.0 {
            // the delay is back below release_ms and the mediated model is out: the mode again
            self.guarding = false;
        }
        if !self.on && self.blend == 0.0 {
            // out (plain position-position, and always in `direct`): nothing to render
            return peer;
        }
        let own = own();
        let x = Vector3::from(own.p);
        self.render(&peer.model, &x, dt);
        self.identify(&peer, dt);
        // `direct` is never in here but through the guard, which hands it to `mediated`
        let (p, v) = if self.strategy() == Strategy::Predicted {
            (x + Vector3::from(peer.track_err), Vector3::from(own.v))
        } else {
            // the slave's drag, rendered here: loop a pulls back by `b v / Ke`
            let v = Vector3::from(own.v);
            let ke = self.coupling.ke.mean().max(1e-9);
            self.project(x - v * (self.damping / ke), v)
        };
        let b = self.blend;
        let mix = |a: [f64; 3], l: Vector3<f64>| (Vector3::from(a) * (1.0 - b) + l * b).into();
        peer.p = mix(peer.p, p);
        peer.v = mix(peer.v, v);
        peer.w = mix(peer.w, Vector3::from(own.w));
        let q = |a: [f64; 4]| UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(a[0], a[1], a[2], a[3]));
        let r = q(peer.quat).slerp(&q(own.quat), b);
        peer.quat = [r.w, r.i, r.j, r.k];
        peer
    }

    /// The slave's drag from its pose: in free motion (no plane in its model) and moving over
    /// 1 cm/s, `b = −Ke (e · v) / |v|²`, low-passed over `damping_tau_s`, within
    /// [0, `damping_max_n_s_per_m`].
    fn identify(&mut self, peer: &PoseMsg, dt: f64) {
        let v = Vector3::from(peer.v);
        let free = peer.model.iter().all(|c| c.kind != ConstraintKind::Unilateral);
        if !free || v.norm() < 0.01 {
            return;
        }
        let ke = self.coupling.ke.mean();
        let b =
            (-ke * Vector3::from(peer.track_err).dot(&v) / v.norm_squared()).clamp(0.0, self.cfg.damping_max_n_s_per_m);
        self.damping += (b - self.damping) * (dt / self.cfg.damping_tau_s).min(1.0);
    }

    /// Update the rendered planes toward the slave's `model` at the master's tool `x`: bilateral
    /// planes as they come; a unilateral plane's offset and stiffness freely where they release
    /// the master, and where they push into it only while this contact's work stays within the
    /// budget (between the old and the new plane, as far as it pays).
    fn render(&mut self, model: &[Constraint; 3], x: &Vector3<f64>, dt: f64) {
        // the drift compensation: the budget comes back at `drift_power_w`, so that a plane
        // held back at the contact's start catches up with the slave's, at that power at most
        self.episode_work_j = (self.episode_work_j - self.cfg.drift_power_w * dt).max(0.0);
        for (r, m) in self.rendered.iter_mut().zip(model) {
            if m.kind != ConstraintKind::Unilateral {
                *r = *m;
                continue;
            }
            let n = Vector3::from(m.n);
            let ke = self.coupling.ke.dot(&n.component_mul(&n));
            let energy = |d: f64, k: f64| {
                let pen = (d - n.dot(x)).max(0.0);
                0.5 * stiffness(k, ke) * pen * pen
            };
            // a new contact appears where the master is, or at the slave's plane if it is not yet there
            let (d0, k0) = if r.kind == ConstraintKind::Unilateral { (r.d, r.k) } else { (m.d.min(n.dot(x)), m.k) };
            let at = |s: f64| (d0 + (m.d - d0) * s, stiffness(k0, ke) + (stiffness(m.k, ke) - stiffness(k0, ke)) * s);
            let room = (self.cfg.model_budget_j - self.episode_work_j).max(0.0);
            let h0 = energy(d0, k0);
            let s = crate::passivity::largest(|s| {
                let (d, k) = at(s);
                energy(d, k) - h0 <= room
            });
            let (d, k) = at(s);
            let done = (energy(d, k) - h0).max(0.0);
            self.episode_work_j += done;
            self.model_work_j += done;
            *r = Constraint { kind: ConstraintKind::Unilateral, n: m.n, d, k };
        }
        // a contact ends where the master is clear of every rendered plane
        let clear =
            self.rendered.iter().all(|r| r.kind != ConstraintKind::Unilateral || Vector3::from(r.n).dot(x) >= r.d);
        if clear {
            self.episode_work_j = 0.0;
        }
    }

    /// `x` projected on the rendered planes, and `v` without its components into them.
    fn project(&mut self, mut x: Vector3<f64>, mut v: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        for c in &self.rendered {
            let n = Vector3::from(c.n);
            let gap = n.dot(&x) - c.d;
            let active = match c.kind {
                ConstraintKind::None => false,
                ConstraintKind::Bilateral => true,
                ConstraintKind::Unilateral => gap < 0.0,
            };
            if active {
                // loop a's spring is `Ke` along n: pulled `k / Ke` of the way, it renders `k`
                let share = match c.kind {
                    ConstraintKind::Unilateral => {
                        self.penetration = self.penetration.max(-gap);
                        let ke = self.coupling.ke.dot(&n.component_mul(&n));
                        stiffness(c.k, ke) / ke.max(1e-9)
                    }
                    _ => 1.0,
                };
                x -= n * (gap * share);
                v -= n * n.dot(&v);
            }
        }
        (x, v)
    }
}

/// A plane's stiffness as rendered with loop a's `ke` along its normal: `k` up to `ke`, or
/// `ke` itself where the slave has no estimate (0).
fn stiffness(k: f64, ke: f64) -> f64 {
    if k > 0.0 {
        k.min(ke)
    } else {
        ke
    }
}
