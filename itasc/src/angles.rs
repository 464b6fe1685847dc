//! Minimal orientation coordinates: Z-Y-X Euler angles `(a, b, c)` with `R = Rz(a) Ry(b) Rx(c)`,
//! and the rate matrix `E` (eq. 3's `J_fII` block) that maps their rates to angular velocity
//! expressed in the reference frame: `w = E(a, b, c) * (a', b', c')`.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// Angles `(a, b, c)` of `r = Rz(a) Ry(b) Rx(c)`. `b` is in `[-pi/2, pi/2]`.
pub fn zyx_from_rotation(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let b = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
    let a = m[(1, 0)].atan2(m[(0, 0)]);
    let c = m[(2, 1)].atan2(m[(2, 2)]);
    Vector3::new(a, b, c)
}

/// `Rz(a) Ry(b) Rx(c)`.
pub fn rotation_from_zyx(angles: &Vector3<f64>) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), angles[0])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), angles[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), angles[2])
}

/// `E(a, b, c)`: columns are `ez`, `Rz(a) ey`, `Rz(a) Ry(b) ex` (eq. 3).
pub fn rate_matrix(angles: &Vector3<f64>) -> Matrix3<f64> {
    let (sa, ca) = angles[0].sin_cos();
    let (sb, cb) = angles[1].sin_cos();
    Matrix3::new(0.0, -sa, ca * cb, 0.0, ca, sa * cb, 1.0, 0.0, -sb)
}

/// `E⁻¹`, or `None` at the representation singularity `cos b = 0`.
pub fn rate_matrix_inverse(angles: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let cb = angles[1].cos();
    if cb.abs() < 1e-9 {
        return None;
    }
    rate_matrix(angles).try_inverse()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        for angles in [Vector3::new(0.3, -0.4, 1.2), Vector3::new(-2.9, 1.1, -0.2), Vector3::new(0.0, 0.0, 0.0)] {
            let r = rotation_from_zyx(&angles);
            let back = zyx_from_rotation(&r);
            assert!((back - angles).norm() < 1e-12, "{angles:?} -> {back:?}");
        }
    }

    /// E against a numerical derivative of the rotation: for angle rates `d`,
    /// `R(angles + h d) R(angles)ᵀ ≈ exp(h [w]x)` with `w = E d`, in the reference frame.
    #[test]
    fn rate_matrix_matches_numerical_derivative() {
        let angles = Vector3::new(0.7, -0.5, 0.9);
        let rates = Vector3::new(0.3, -1.1, 0.6);
        let h = 1e-6;
        let r0 = rotation_from_zyx(&angles);
        let r1 = rotation_from_zyx(&(angles + rates * h));
        let r2 = rotation_from_zyx(&(angles - rates * h));
        let w_num = crate::pose::angular_velocity_fd(&r2, &r1, &r0, 2.0 * h);
        let w = rate_matrix(&angles) * rates;
        assert!((w - w_num).norm() < 1e-8, "E d = {w:?}, numerical {w_num:?}");
        let back = rate_matrix_inverse(&angles).unwrap() * w;
        assert!((back - rates).norm() < 1e-10);
    }

    #[test]
    fn singular_at_gimbal_lock() {
        assert!(rate_matrix_inverse(&Vector3::new(0.1, std::f64::consts::FRAC_PI_2, 0.2)).is_none());
    }
}
