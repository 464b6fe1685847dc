//! The slave's side of the delay's local model: its environment model, sent with every pose
//! (`PoseMsg::model`): the contact plane it touched and the fixture's planes. Pure; time is an
//! input.

use super::DelaySettings;
use nalgebra::Vector3;
use protocol::{Constraint, ConstraintKind};

/// The slave's side: its environment model, sent with every pose.
#[derive(Debug, Clone)]
pub struct Environment {
    cfg: DelaySettings,
    /// The contact's plane (normal, offset), low-passed while touching, and whether it is being
    /// touched now. A plane stays in the model after the tool leaves it (the object is still
    /// there) until the simulated tool is found `forget_m` behind it with no force.
    contact: Option<(Vector3<f64>, f64, f64)>,
    touching: bool,
    /// While the slave's force limit (loop f) acts: the slave's simulated tool, where it
    /// stopped ([`Environment::limited`]).
    limited: Option<Vector3<f64>>,
    /// The fixture's planes (teleoperation frame), from loop c.
    fixture: Vec<Constraint>,
}

impl Environment {
    /// `fixture`: loop c's constrained translational directions through its line's origin,
    /// as planes in the teleoperation frame.
    pub fn new(cfg: DelaySettings, fixture: Vec<Constraint>) -> Self {
        Self { cfg, contact: None, touching: false, limited: None, fixture }
    }

    /// Whether the slave's force limit acts this step, and if so the slave's simulated tool
    /// (teleoperation frame). While it acts the force stays at the limit however deep the
    /// master's target goes, and `|F|` over that depth would soften the plane the master
    /// renders: at 20 ms the master sank 128 mm into the object through a plane that had learnt
    /// 47 N/m, its slave pressing 6 N against a 3 N limit. So the stiffness neither falls nor
    /// stays below `|F|` over the simulated tool's depth: the master is held where the slave
    /// stopped (at the simulated tool's depth it feels the limit's force), and feels the
    /// operator's extra push as the plane's spring, as loop a's spring renders it without delay.
    pub fn limited(&mut self, sim: Option<Vector3<f64>>) {
        self.limited = sim;
    }

    /// One step: the observed force on the real tool, the real tool, and the target loop a
    /// pulled the simulated tool toward (the master's pose as it arrived), all in the
    /// teleoperation frame. Returns the model to send: the contact's plane through the real tool
    /// (where the object is), with the stiffness the pair shows there, `|F|` over how far the
    /// master's pose is past the plane; no stiffness (0) until that is over 2 mm.
    pub fn update(
        &mut self,
        force: &Vector3<f64>,
        x_real: &Vector3<f64>,
        x_target: Option<&Vector3<f64>>,
        dt: f64,
    ) -> [Constraint; 3] {
        let f = force.norm();
        self.touching = if self.touching { f > self.cfg.contact_off_n } else { f > self.cfg.contact_on_n };
        if self.touching {
            let n_now = force / f;
            let a = (dt / self.cfg.model_tau_s).min(1.0);
            let (n, d, k) = match self.contact {
                Some((n, d, k)) => {
                    let n = (n + (n_now - n) * a).normalize();
                    (n, d + (n.dot(x_real) - d) * a, k)
                }
                None => (n_now, n_now.dot(x_real), 0.0),
            };
            let k = match x_target.map(|t| d - n.dot(t)) {
                Some(pen) if pen > 0.002 => {
                    let k_now = f / pen;
                    if k == 0.0 {
                        k_now
                    } else if self.limited.is_some() && k_now < k {
                        k
                    } else {
                        k + (k_now - k) * (dt / self.cfg.stiffness_tau_s).min(1.0)
                    }
                }
                _ => k,
            };
            // held where the slave stopped: no softer than the limit's force at its depth
            let k = match self.limited {
                Some(sim) => k.max(f / (d - n.dot(&sim)).max(0.002)),
                None => k,
            };
            self.contact = Some((n, d, k));
        } else if let Some((n, d, _)) = self.contact {
            if n.dot(x_real) < d - self.cfg.forget_m {
                // the tool went through where the plane was, with no force: the object is gone
                self.contact = None;
            }
        }
        let mut out = [Constraint::default(); 3];
        let mut slots = out.iter_mut();
        if let (Some((n, d, k)), Some(s)) = (self.contact, slots.next()) {
            *s = Constraint { kind: ConstraintKind::Unilateral, n: n.into(), d, k };
        }
        for (s, c) in slots.zip(&self.fixture) {
            *s = *c;
        }
        out
    }

    /// The slave touches the modelled plane now.
    pub fn in_contact(&self) -> bool {
        self.touching
    }

    /// A contact plane is in the model (touched now or before).
    pub fn has_plane(&self) -> bool {
        self.contact.is_some()
    }
}

/// Loop c's fixture as planes in the teleoperation frame: one per constrained translational axis
/// of its line frame (`line` in the arm's base frame, `registration` the teleoperation frame in it).
pub fn fixture_planes(line: &itasc::Pose, constrained: [bool; 3], registration: &itasc::Pose) -> Vec<Constraint> {
    let inv = registration.inverse();
    let origin = inv.r * line.p + inv.p;
    (0..3)
        .filter(|i| constrained[*i])
        .map(|i| {
            let n = (inv.r * line.r) * Vector3::ith(i, 1.0);
            Constraint { kind: ConstraintKind::Bilateral, n: n.into(), d: n.dot(&origin), k: 0.0 }
        })
        .collect()
}

/// A station's fixture planes, from its loop c (none without one).
pub fn station_fixture(st: &crate::Station) -> Vec<Constraint> {
    st.controller
        .loops
        .iter()
        .find_map(|l| match &l.source {
            itasc::Source::Fixture { line, .. } => {
                Some(fixture_planes(line, [l.selection.0[0], l.selection.0[1], l.selection.0[2]], &st.registration))
            }
            _ => None,
        })
        .unwrap_or_default()
}
