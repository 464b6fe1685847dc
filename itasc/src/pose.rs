//! Poses and twists in one convention: a pose is `(p, R)` of a frame in the world (the arm base);
//! a twist is `(v, w)`, world-frame linear velocity of the frame's own origin and angular velocity.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Position and orientation of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub p: Vector3<f64>,
    pub r: Rotation3<f64>,
}

/// Velocity of a frame: linear velocity of its origin and angular velocity, both in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    pub fn identity() -> Self {
        Self { p: Vector3::zeros(), r: Rotation3::identity() }
    }

    pub fn new(p: Vector3<f64>, r: Rotation3<f64>) -> Self {
        Self { p, r }
    }

    pub fn from_translation(p: Vector3<f64>) -> Self {
        Self { p, r: Rotation3::identity() }
    }

    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self { p: iso.translation.vector, r: iso.rotation.to_rotation_matrix() }
    }

    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.p), UnitQuaternion::from_rotation_matrix(&self.r))
    }

    /// `self * other`: `other` expressed in `self`'s frame, mapped to the world.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose { p: self.p + self.r * other.p, r: self.r * other.r }
    }

    pub fn inverse(&self) -> Pose {
        let rt = self.r.inverse();
        Pose { p: -(rt * self.p), r: rt }
    }

    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        *self.r.matrix()
    }
}

impl Twist {
    pub fn zero() -> Self {
        Self::default()
    }

    /// From a 6-vector `[v; w]` (a Jacobian times joint velocities).
    pub fn from_stacked(t: &[f64]) -> Twist {
        Twist { v: Vector3::new(t[0], t[1], t[2]), w: Vector3::new(t[3], t[4], t[5]) }
    }

    /// Re-express a twist of a frame when the world frame is rotated by `r` (`new = r * old`).
    pub fn rotated(&self, r: &Rotation3<f64>) -> Twist {
        Twist { v: r * self.v, w: r * self.w }
    }
}

/// Rotation vector (axis * angle) of `r`, the small-angle orientation error.
pub fn rotation_vector(r: &Rotation3<f64>) -> Vector3<f64> {
    r.scaled_axis()
}

/// Angular velocity (world frame) from a central difference of rotations: `before` and `after`
/// are `span` seconds apart around `mid`. Uses the skew part of `dR Rᵀ`, which stays accurate
/// for tiny steps (extracting an angle from a near-identity rotation does not).
pub fn angular_velocity_fd(
    before: &Rotation3<f64>,
    after: &Rotation3<f64>,
    mid: &Rotation3<f64>,
    span: f64,
) -> Vector3<f64> {
    let w = (after.matrix() - before.matrix()) * mid.matrix().transpose() / span;
    Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5
}
