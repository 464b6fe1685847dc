//! How one station's teleoperation frame maps onto the other's (`teleop.scale`,
//! `teleop.registration`), and the clutch's offset.
//!
//! - **Registration and scaling.** A master pose `(p, R)` is the slave's `(Rr s p + t, Rr R)`:
//!   `Rr, t` is the master's teleoperation frame in the slave's, `s` the motion scale.
//!   Twists: `v -> Rr s v`, `w -> Rr w` (rotations are not scaled). The master maps the slave's
//!   poses back with the inverse. Each station maps what it *receives*; what it sends is in its
//!   own teleoperation frame.
//! - **The clutch's offset** lives in the master only. On release the master takes
//!   `dp = p_slave - p_master` and `R_off = R_masterᵀ R_slave` (the slave's pose as the master
//!   sees it, mapped into the master's frame; the slave holds still while clutched, so that
//!   pose is exact whatever the delay). From then on the master sends `(p + dp, R R_off)` and
//!   removes the offset from what it receives. `R_off` multiplies on the right, so the master's
//!   rotations (in the teleoperation frame) are the slave's rotations, and its translations are
//!   the slave's translations: the operator re-centres the master without the mapping turning.
//! - **A rejoin's offset washes out.** After a loss the master re-indexes too (no jolt), but that
//!   offset is only how far it moved during the outage. While engaged it moves back toward the
//!   clutch's offset by at most `supervision.reindex_washout` times the master's own tool speed
//!   per second ([`Offset::wash_toward`]): it moves only while the operator does, and the slave
//!   then moves at `1 ± washout` times the master's speed along it.

use crate::config::TeleopSettings;
use itasc::pose::Pose;
use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};
use protocol::{PoseMsg, Role};

fn rot(q: &[f64; 4]) -> Rotation3<f64> {
    let [w, x, y, z] = *q;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).to_rotation_matrix()
}

fn quat(r: &Rotation3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(r);
    [q.w, q.i, q.j, q.k]
}

/// Master frame → slave frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mapping {
    pub scale: f64,
    /// The master's teleoperation frame in the slave's.
    pub registration: Pose,
}

impl Mapping {
    pub fn of(t: &TeleopSettings) -> Self {
        Self { scale: t.scale, registration: t.registration.pose() }
    }

    /// A peer's pose message in the frame of the station with role `own`.
    pub fn to_own(&self, own: Role, m: &PoseMsg) -> PoseMsg {
        let (r, t, s) = (&self.registration.r, &self.registration.p, self.scale);
        let mut out = *m;
        let (p, v, w) = (Vector3::from(m.p), Vector3::from(m.v), Vector3::from(m.w));
        let (p, rr, v, w) = match own {
            // the master's pose, at the slave
            Role::Slave => (r * (p * s) + t, r * rot(&m.quat), r * (v * s), r * w),
            // the slave's pose, at the master
            Role::Master => {
                let ri = r.inverse();
                (self.slave_to_master(&p), ri * rot(&m.quat), ri * v / s, ri * w)
            }
        };
        out.p = p.into();
        out.quat = quat(&rr);
        out.v = v.into();
        out.w = w.into();
        // the tracking error and the model's planes `n · x = d` (a slave's, at the master)
        let e = Vector3::from(m.track_err);
        out.track_err = match own {
            Role::Slave => r * (e * s),
            Role::Master => r.inverse() * e / s,
        }
        .into();
        for c in out.model.iter_mut() {
            let n = Vector3::from(c.n);
            // a stiffness k along n keeps its number: position-position with a scale renders
            // f_s = s f_m, and the slave's contact f_s = k δx_s = k s δx_m, so f_m = k δx_m
            (c.n, c.d) = match own {
                // x_s = R s x_m + t: n · x_s = d  ⇔  (Rᵀ n) · x_m = (d − n · t) / s
                Role::Master => ((r.inverse() * n).into(), (c.d - n.dot(t)) / s),
                Role::Slave => {
                    let ns = r * n;
                    (ns.into(), c.d * s + ns.dot(t))
                }
            };
        }
        out
    }

    /// A slave position (slave frame) in the master's frame.
    pub fn slave_to_master(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.registration.r.inverse() * (p - self.registration.p) / self.scale
    }
}

/// The master's clutch offset (identity until the first release).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Offset {
    pub dp: Vector3<f64>,
    pub r: Rotation3<f64>,
}

impl Default for Offset {
    fn default() -> Self {
        Self { dp: Vector3::zeros(), r: Rotation3::identity() }
    }
}

impl Offset {
    /// The offset that makes `own` (the master's pose) coincide with `peer` (the slave's, both in
    /// the master's frame).
    pub fn between(own: &PoseMsg, peer: &PoseMsg) -> Self {
        Self { dp: Vector3::from(peer.p) - Vector3::from(own.p), r: rot(&own.quat).inverse() * rot(&peer.quat) }
    }

    /// What the master sends: its pose with the offset.
    pub fn apply(&self, m: &mut PoseMsg) {
        m.p = (Vector3::from(m.p) + self.dp).into();
        m.quat = quat(&(rot(&m.quat) * self.r));
    }

    /// What the master follows: the slave's pose without the offset.
    pub fn remove(&self, m: &mut PoseMsg) {
        m.p = (Vector3::from(m.p) - self.dp).into();
        for c in m.model.iter_mut() {
            c.d -= Vector3::from(c.n).dot(&self.dp);
        }
        m.quat = quat(&(rot(&m.quat) * self.r.inverse()));
    }

    /// One step of this offset toward `goal`: its translation by at most `max_dp` (m), its
    /// rotation by at most `max_angle` (rad) along the geodesic; never past `goal`. True once
    /// it is there.
    pub fn wash_toward(&mut self, goal: &Offset, max_dp: f64, max_angle: f64) -> bool {
        let d = goal.dp - self.dp;
        let n = d.norm();
        self.dp = if n <= max_dp { goal.dp } else { self.dp + d * (max_dp.max(0.0) / n) };
        let q = UnitQuaternion::from_rotation_matrix(&self.r);
        let g = UnitQuaternion::from_rotation_matrix(&goal.r);
        let angle = q.angle_to(&g);
        self.r = if angle <= max_angle { goal.r } else { q.slerp(&g, max_angle.max(0.0) / angle).to_rotation_matrix() };
        self.dp == goal.dp && self.r == goal.r
    }
}

/// The master's offset as the node keeps it: the one it applies, the operator's (from the last
/// clutch), and whether the applied one is washing out toward it after a rejoin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MasterOffset {
    pub now: Offset,
    pub clutch: Offset,
    pub washing: bool,
    /// The orientation taken at an alignment is turning back to the clutch's ([`Self::align`]),
    /// and for how long it has (s).
    pub aligning: bool,
    pub aligned_for_s: f64,
}

/// An alignment's turn rate rises from 0 to its cap over this long (s): a turn that starts at
/// full rate jerked both simulated tools by 5 mm in 0.3 s.
pub const ALIGN_RISE_S: f64 = 2.0;

impl MasterOffset {
    /// Take the offset between `own` and `peer`, for `why`: the clutch's is kept, a rejoin's
    /// washes out toward the clutch's, an alignment's orientation turns back to the clutch's.
    pub fn take(&mut self, why: crate::mode::Reindex, own: &PoseMsg, peer: &PoseMsg) {
        let between = Offset::between(own, peer);
        self.aligning = false;
        match why {
            crate::mode::Reindex::Clutch => (self.now, self.clutch, self.washing) = (between, between, false),
            crate::mode::Reindex::Rejoin => (self.now, self.washing) = (between, between != self.clutch),
            crate::mode::Reindex::Align => (self.now.r, self.aligning, self.aligned_for_s) = (between.r, true, 0.0),
        }
    }

    /// One step `dt` of an alignment: the orientation turns toward the clutch's at `max_turn`
    /// rad/s (rising to it over [`ALIGN_RISE_S`]), whatever the operator does: the slave's
    /// tool turns to the registered orientation at that speed.
    pub fn align(&mut self, max_turn: f64, dt: f64) {
        if self.aligning {
            self.aligned_for_s += dt;
            let goal = Offset { dp: self.now.dp, r: self.clutch.r };
            let rate = max_turn * (self.aligned_for_s / ALIGN_RISE_S).min(1.0);
            self.aligning = !self.now.wash_toward(&goal, 0.0, rate * dt);
        }
    }

    /// Keep the orientation an alignment took as the operator's, as a clutch does: nothing to
    /// turn back (its peer cannot turn).
    pub fn keep_orientation(&mut self) {
        self.clutch.r = self.now.r;
        self.aligning = false;
    }

    /// How far the applied orientation is from the clutch's (rad): what an alignment has left.
    pub fn misalign(&self) -> f64 {
        UnitQuaternion::from_rotation_matrix(&self.now.r)
            .angle_to(&UnitQuaternion::from_rotation_matrix(&self.clutch.r))
    }

    /// One engaged step of `dt` with the master's tool moving at `speed` (m/s) and `turn`
    /// (rad/s): a rejoin's offset moves toward the clutch's by `rate` times as much.
    pub fn wash(&mut self, rate: f64, speed: f64, turn: f64, dt: f64, contact: &Contact) {
        if self.washing && rate > 0.0 {
            let (clutch, before) = (self.clutch, self.now.dp);
            self.washing = !self.now.wash_toward(&clutch, rate * speed * dt, rate * turn * dt);
            let step = self.now.dp - before;
            let kept = contact.not_deeper(step);
            if kept != step {
                self.now.dp = before + kept;
                self.washing = true;
            }
        }
    }
}

/// What the slave's pose says of its contact, in the master's frame with the offset (the
/// frame the offset moves the slave's target in): its environment model's planes and its tool.
#[derive(Debug, Clone, Copy)]
pub struct Contact<'a> {
    pub planes: &'a [protocol::Constraint],
    pub slave_p: Vector3<f64>,
}

/// The slave's tool counts as on a plane within this of it (m).
pub const ON_PLANE_M: f64 = 1e-3;

impl Contact<'_> {
    pub const NONE: Contact<'static> = Contact { planes: &[], slave_p: Vector3::new(0.0, 0.0, 0.0) };

    /// `step` of the slave's target without the components that would push it deeper into a
    /// contact plane its tool is on: a rejoin's washout moves the slave's target while the
    /// operator moves, and along a contact's normal into it that presses the object harder than
    /// the operator does.
    pub fn not_deeper(&self, mut step: Vector3<f64>) -> Vector3<f64> {
        for c in self.planes.iter().filter(|c| c.kind == protocol::ConstraintKind::Unilateral) {
            let n = Vector3::from(c.n);
            let on = n.dot(&self.slave_p) - c.d < ON_PLANE_M;
            let into = n.dot(&step);
            if on && into < 0.0 {
                step -= n * into;
            }
        }
        step
    }
}

#[cfg(test)]
mod tests;
