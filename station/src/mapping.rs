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
            // a stiffness k along n: F = k s δx_m, so k s at the master
            (c.n, c.d, c.k) = match own {
                // x_s = R s x_m + t: n · x_s = d  ⇔  (Rᵀ n) · x_m = (d − n · t) / s
                Role::Master => ((r.inverse() * n).into(), (c.d - n.dot(t)) / s, c.k * s),
                Role::Slave => {
                    let ns = r * n;
                    (ns.into(), c.d * s + ns.dot(t), c.k / s)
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
}
