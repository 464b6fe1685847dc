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
    /// operator moves, and into a contact it pressed the object harder than the operator had
    /// (5.3-6.4 N at the master against 3.3 N before a 0.3-1 s freeze).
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
mod tests {
    use super::*;

    fn msg(p: [f64; 3], r: Rotation3<f64>, v: [f64; 3]) -> PoseMsg {
        PoseMsg::at_rest(Role::Master, 1, 0.0).with_p(p).with_quat(quat(&r)).with_v(v).with_w([0.0, 0.0, 0.3])
    }

    #[test]
    fn registration_90_deg_about_z_turns_x_into_y_and_back() {
        let reg = Pose::new(
            Vector3::new(0.01, 0.0, 0.0),
            Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let map = Mapping { scale: 0.5, registration: reg };
        let m = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.2, 0.0, 0.0]);
        let at_slave = map.to_own(Role::Slave, &m);
        assert!((Vector3::from(at_slave.p) - Vector3::new(0.01, 0.05, 0.0)).norm() < 1e-12, "{:?}", at_slave.p);
        assert!((Vector3::from(at_slave.v) - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
        assert!((Vector3::from(at_slave.w) - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-12, "rotations unscaled");
        let back = map.to_own(Role::Master, &at_slave);
        for (a, b) in back.p.iter().chain(&back.v).chain(&back.quat).zip(m.p.iter().chain(&m.v).chain(&m.quat)) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn a_plane_maps_with_its_stiffness_unchanged() {
        // the slave's plane x_s = 0.7 (normal -x), 5000 N/m, seen at a master at scale 0.5
        let map = Mapping { scale: 0.5, registration: Pose::from_translation(Vector3::new(0.1, 0.0, 0.0)) };
        let mut m = PoseMsg::at_rest(Role::Slave, 1, 0.0);
        m.model[0] = protocol::Constraint { kind: Default::default(), n: [-1.0, 0.0, 0.0], d: -0.7, k: 5000.0 };
        let at_master = map.to_own(Role::Master, &m);
        let c = at_master.model[0];
        // the plane at x_m = (0.7 - 0.1) / 0.5 = 1.2
        assert!((c.d - -1.2).abs() < 1e-12 && c.n == [-1.0, 0.0, 0.0], "{c:?}");
        // f_s = s f_m and f_s = k δx_s = k s δx_m, so the master renders k itself
        assert_eq!(c.k, 5000.0);
        let back = map.to_own(Role::Slave, &at_master).model[0];
        assert!((back.d - -0.7).abs() < 1e-12 && back.k == 5000.0, "{back:?}");
    }

    /// A rotation's angle (through the quaternion: `Rotation3::angle`'s acos is NaN a few ulps
    /// past identity).
    fn ang(r: Rotation3<f64>) -> f64 {
        UnitQuaternion::from_rotation_matrix(&r).angle()
    }

    #[test]
    fn the_offset_makes_the_master_the_slave_and_keeps_increments() {
        let own = msg([0.1, 0.2, 0.0], Rotation3::from_euler_angles(0.1, 0.0, 0.5), [0.0; 3]);
        let peer = msg([0.0, 0.25, 0.05], Rotation3::from_euler_angles(0.0, 0.3, -0.2), [0.0; 3]);
        let off = Offset::between(&own, &peer);
        let mut sent = own;
        off.apply(&mut sent);
        assert!((Vector3::from(sent.p) - Vector3::from(peer.p)).norm() < 1e-12);
        assert!(ang(rot(&sent.quat).inverse() * rot(&peer.quat)) < 1e-9);
        // a rotation of the master about the frame's z is the same rotation of what it sends
        let turn = Rotation3::from_euler_angles(0.0, 0.0, 0.4);
        let mut moved = own;
        moved.quat = quat(&(turn * rot(&own.quat)));
        off.apply(&mut moved);
        assert!((ang(rot(&moved.quat) * rot(&peer.quat).inverse()) - 0.4).abs() < 1e-9);
        let mut back = sent;
        off.remove(&mut back);
        assert!((Vector3::from(back.p) - Vector3::from(own.p)).norm() < 1e-12);
        assert!(ang(rot(&back.quat).inverse() * rot(&own.quat)) < 1e-9);
    }

    #[test]
    fn an_alignment_takes_the_orientation_alone_and_turns_it_back_at_its_rate() {
        let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
        let peer = msg([0.13, 0.0, 0.0], Rotation3::from_euler_angles(0.0, 0.0, 1.0), [0.0; 3]);
        let mut off = MasterOffset::default();
        off.take(crate::mode::Reindex::Align, &own, &peer);
        assert!(off.now.dp == Vector3::zeros() && (off.misalign() - 1.0).abs() < 1e-12, "the orientation alone");
        let (dt, max_turn) = (0.01, 0.2);
        let (mut t, mut last) = (0.0, off.misalign());
        while off.aligning {
            off.align(max_turn, dt);
            t += dt;
            let turned = last - off.misalign();
            // rising to the rate over ALIGN_RISE_S, never past it
            assert!(turned <= max_turn * (t / ALIGN_RISE_S).min(1.0) * dt + 1e-12, "at {t}: {turned} rad");
            last = off.misalign();
            assert!(t < 10.0);
        }
        assert!(off.misalign() == 0.0 && off.now.dp == Vector3::zeros());
        // 1 rad at 0.2 rad/s after a 2 s rise (0.2 rad): 2 + 0.8 / 0.2 = 6 s
        assert!((t - 6.0).abs() < 0.02, "{t} s");
    }

    #[test]
    fn a_washout_steps_at_most_its_bound_and_never_overshoots() {
        let goal = Offset { dp: Vector3::new(0.0, 0.01, 0.0), r: Rotation3::from_euler_angles(0.0, 0.0, 0.1) };
        let mut off = Offset { dp: Vector3::new(0.05, 0.01, 0.0), r: Rotation3::from_euler_angles(0.0, 0.0, 0.4) };
        let (mut steps, mut done) = (0, false);
        while !done {
            let before = off;
            done = off.wash_toward(&goal, 0.004, 0.021);
            let moved = (off.dp - before.dp).norm();
            let turned = ang(before.r.inverse() * off.r);
            assert!(moved <= 0.004 + 1e-15 && turned <= 0.021 + 1e-12, "step {steps}: {moved} m, {turned} rad");
            // every step toward the goal: the distance left falls by the step, no overshoot
            assert!((off.dp - goal.dp).norm() <= (before.dp - goal.dp).norm() - moved + 1e-12);
            assert!(ang(off.r.inverse() * goal.r) <= ang(before.r.inverse() * goal.r) + 1e-12);
            steps += 1;
            assert!(steps < 100);
        }
        // 5 cm at 4 mm a step takes 13 steps, 0.3 rad at 0.021 takes 15: the rotation is last
        assert_eq!(steps, 15);
        assert_eq!(off, goal);
        // the node's keeper: a clutch's offset stays, a rejoin's washes toward it
        let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
        let peer = msg([0.12, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
        let mut kept = MasterOffset::default();
        kept.take(crate::mode::Reindex::Clutch, &own, &peer);
        kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
        assert!(!kept.washing && (kept.now.dp.x - 0.02).abs() < 1e-15);
        kept.take(crate::mode::Reindex::Rejoin, &own, &msg([0.2, 0.0, 0.0], Rotation3::identity(), [0.0; 3]));
        assert!(kept.washing);
        kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
        assert!((kept.now.dp.x - 0.095).abs() < 1e-12, "{}", kept.now.dp.x);
        kept.wash(0.5, 0.0, 0.0, 0.01, &Contact::NONE);
        assert!((kept.now.dp.x - 0.095).abs() < 1e-12, "no motion, no washout");
        for _ in 0..20 {
            kept.wash(0.5, 1.0, 0.0, 0.01, &Contact::NONE);
        }
        assert!(!kept.washing && kept.now == kept.clutch);
        // no motion, no washout
        let mut still = Offset { dp: Vector3::new(0.05, 0.0, 0.0), r: Rotation3::identity() };
        assert!(!still.wash_toward(&Offset::default(), 0.0, 0.0));
        assert_eq!(still.dp, Vector3::new(0.05, 0.0, 0.0));
    }

    /// A rejoin's washout never deepens a contact: with the slave's tool on a plane (the object
    /// beyond x = 0.1, `n = -x`), the step into it is dropped and the step along it kept; the
    /// step out of it is taken; the controls: the same step with the tool 2 mm off the plane,
    /// and with no plane, is taken whole.
    #[test]
    fn a_washout_never_pushes_the_slave_deeper_into_a_contact() {
        let wall = [protocol::Constraint {
            kind: protocol::ConstraintKind::Unilateral,
            n: [-1.0, 0.0, 0.0],
            d: -0.1,
            k: 1000.0,
        }];
        let on = Contact { planes: &wall, slave_p: Vector3::new(0.1003, 0.0, 0.0) };
        let off = Contact { planes: &wall, slave_p: Vector3::new(0.098, 0.0, 0.0) };
        let (deeper, out) = (Vector3::new(0.002, 0.001, 0.0), Vector3::new(-0.002, 0.001, 0.0));
        assert_eq!(on.not_deeper(deeper), Vector3::new(0.0, 0.001, 0.0));
        assert_eq!(on.not_deeper(out), out);
        assert_eq!(off.not_deeper(deeper), deeper);
        assert_eq!(Contact::NONE.not_deeper(deeper), deeper);
        // the keeper: washing toward a clutch offset 1 cm deeper, on the plane it stays where it is
        let own = msg([0.1, 0.0, 0.0], Rotation3::identity(), [0.0; 3]);
        let mut kept = MasterOffset::default();
        kept.take(crate::mode::Reindex::Clutch, &own, &msg([0.11, 0.0, 0.0], Rotation3::identity(), [0.0; 3]));
        kept.take(crate::mode::Reindex::Rejoin, &own, &own);
        for _ in 0..100 {
            kept.wash(0.5, 1.0, 0.0, 0.01, &on);
        }
        assert!(kept.washing && kept.now.dp == Vector3::zeros(), "{:?}", kept.now.dp);
        for _ in 0..100 {
            kept.wash(0.5, 1.0, 0.0, 0.01, &off);
        }
        assert!(!kept.washing && kept.now == kept.clutch);
    }
}
