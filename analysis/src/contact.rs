//! The contact stiffness an arm met, from its own record (the arm simulator's ground truth, or
//! MuJoCo's): the slope of the object's force along its normal over the tool's depth along it,
//! least squares over the quasi-static samples in contact (normal force above 0.5 N, tool speed
//! along the normal below 2 mm/s, so that the contact's damping is out of it), with the fit's
//! R². The plane's position is not needed: the fit's intercept is where the contact begins. A
//! spring contact (`sim-arm`'s) fits with R² near 1; MuJoCo's soft contact, whose force is not
//! a function of the depth alone, fits poorly, and its R² says so.

use nalgebra::Vector3;

/// Force (N) and tool speed along the normal (m/s) that a sample must pass to be fitted.
pub const MIN_FORCE_N: f64 = 0.5;
pub const MAX_SPEED_MPS: f64 = 2e-3;
/// Samples below which there is no figure.
pub const MIN_SAMPLES: usize = 20;

/// A fit of the contact's normal force over the depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub stiffness_n_per_m: f64,
    pub r2: f64,
    pub samples: usize,
}

/// The fit from the contact force, the tool's position and velocity and the object's outward
/// normal (one frame, any), or `None` with too few quasi-static samples in contact.
pub fn stiffness(
    force: &[Vector3<f64>],
    tool: &[Vector3<f64>],
    tool_v: &[Vector3<f64>],
    normal: &Vector3<f64>,
) -> Option<Fit> {
    let n = normal.try_normalize(1e-12)?;
    // depth into the object grows against its normal force
    let pairs: Vec<(f64, f64)> = (0..force.len())
        .filter(|&k| force[k].dot(&n) > MIN_FORCE_N && tool_v[k].dot(&n).abs() < MAX_SPEED_MPS)
        .map(|k| (-tool[k].dot(&n), force[k].dot(&n)))
        .collect();
    if pairs.len() < MIN_SAMPLES {
        return None;
    }
    let m = pairs.len() as f64;
    let (xm, ym) = (pairs.iter().map(|p| p.0).sum::<f64>() / m, pairs.iter().map(|p| p.1).sum::<f64>() / m);
    let sxx: f64 = pairs.iter().map(|p| (p.0 - xm).powi(2)).sum();
    let sxy: f64 = pairs.iter().map(|p| (p.0 - xm) * (p.1 - ym)).sum();
    let syy: f64 = pairs.iter().map(|p| (p.1 - ym).powi(2)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| Fit {
        stiffness_n_per_m: sxy / sxx,
        r2: sxy * sxy / (sxx * syy),
        samples: pairs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_contact_gives_its_stiffness_and_a_moving_one_is_left_out() {
        // a plane at x = 0.7 with outward normal -x, 5000 N/m, damping 20 N·s/m
        let (k, c) = (5000.0, 20.0);
        let mut f = vec![];
        let mut p = vec![];
        let mut v = vec![];
        for i in 0..400 {
            let t = i as f64 * 0.01;
            // slow press (quasi-static), then fast taps (damping in the force)
            let (x, vx) = if i < 200 { (0.7 + 1e-3 * t, 1e-3) } else { (0.7 + 2e-3 * (10.0 * t).sin().abs(), 0.02) };
            let depth = x - 0.7;
            let fx = if depth > 0.0 { -(k * depth + c * vx) } else { 0.0 };
            f.push(Vector3::new(fx, 0.0, 0.0));
            p.push(Vector3::new(x, 0.1, 0.0));
            v.push(Vector3::new(vx, 0.0, 0.0));
        }
        let normal = Vector3::new(-1.0, 0.0, 0.0);
        let fit = stiffness(&f, &p, &v, &normal).expect("in contact");
        assert!((fit.stiffness_n_per_m - k).abs() < 1e-6 * k, "{fit:?}");
        assert!((fit.r2 - 1.0).abs() < 1e-9, "{fit:?}");
        assert!(fit.samples > MIN_SAMPLES && fit.samples < 200, "{fit:?}");
        // no contact: no figure
        assert_eq!(stiffness(&vec![Vector3::zeros(); 50], &p[..50], &v[..50], &normal), None);
    }
}
