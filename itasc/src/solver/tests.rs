use super::*;

/// Task-space rows (`a = cᵀ J`) give [`solve`]'s answer on the stacked `A = C J`, on both
/// paths: the Cholesky one (exact answer, `sigma_min` a lower bound) and the eigen one.
#[test]
fn task_rows_match_the_svd_solve() {
    let j = DMatrix::from_fn(6, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
    let cs =
        |m: usize| {
            (0..m)
                .map(|r| {
                    Vector6::from_fn(|k, _| {
                        if k == r % 6 {
                            1.0 + 0.1 * (r / 6) as f64
                        } else {
                            0.05 * ((r + k) as f64).sin()
                        }
                    })
                })
                .collect::<Vec<_>>()
        };
    for (m, thr, eigen) in [(12, 0.01, false), (17, 0.01, false), (17, 10.0, true), (5, 0.01, true), (18, 0.01, false)]
    {
        let c = cs(m);
        let a = DMatrix::from_fn(m, 7, |r, k| (c[r].transpose() * j.column(k))[0]);
        let rhs = DVector::from_fn(m, |r, _| ((r as f64) * 0.618).fract() - 0.3);
        let w = DVector::from_fn(m, |r, _| if r >= 12 { 35.0 } else { 1.0 });
        let cfg = SolverConfig { sigma_threshold: thr, max_damping: 0.05 };
        let want = solve(&a, &rhs, &w, &cfg, 6);
        let mut rows = TaskRows::new();
        for r in 0..m {
            rows.push(&c[r], rhs[r], w[r]);
        }
        let mut q = DVector::zeros(7);
        let s = rows.solve(&j, &cfg, 6, &mut q);
        // half rows: the same as full ones with zeros
        let (mut full, mut half) = (TaskRows::new(), TaskRows::new());
        for (r, c3) in [Vector3::new(1.0, 2.0, 0.5), Vector3::new(-0.3, 0.1, 0.9)].iter().enumerate() {
            let c6 = if r == 0 {
                Vector6::new(c3.x, c3.y, c3.z, 0.0, 0.0, 0.0)
            } else {
                Vector6::new(0.0, 0.0, 0.0, c3.x, c3.y, c3.z)
            };
            full.push(&c6, 0.7, 3.0);
            half.push_half(r, c3, 0.7, 3.0);
        }
        assert_eq!((full.g, full.gv, full.count), (half.g, half.gv, half.count));
        assert_eq!(s.exact_sigma, eigen, "{m} rows, threshold {thr}: which path");
        assert!((&q - &want.qdot).norm() < 1e-9 * want.qdot.norm().max(1.0), "{m} rows: {q} vs {}", want.qdot);
        assert!((s.damping - want.damping).abs() < 1e-9, "{} vs {}", s.damping, want.damping);
        if eigen {
            assert!((s.sigma_min - want.sigma_min).abs() < 1e-9 * want.sigma_min.max(1.0));
        } else {
            // a certified lower bound, within sqrt(6) of the value
            assert!(s.sigma_min <= want.sigma_min * (1.0 + 1e-12) && s.sigma_min * 6f64.sqrt() >= want.sigma_min);
        }
    }
    let mut rows = TaskRows::new();
    rows.push(&Vector6::new(1.0, f64::NAN, 0.0, 0.0, 0.0, 0.0), 1.0, 1.0);
    let mut q = DVector::zeros(7);
    assert!(rows.solve(&j, &SolverConfig::default(), 6, &mut q).sigma_min.is_nan() && q[0].is_nan());
    // another joint count: 6 x 8, the eigen path allocates but answers the same
    let j8 = DMatrix::from_fn(6, 8, |r, c| ((r * 8 + c) as f64 * 0.7).sin());
    let c = cs(5);
    let a = DMatrix::from_fn(5, 8, |r, k| (c[r].transpose() * j8.column(k))[0]);
    let want = solve(&a, &DVector::repeat(5, 0.1), &DVector::repeat(5, 1.0), &SolverConfig::default(), 6);
    let mut rows = TaskRows::new();
    c.iter().for_each(|c| rows.push(c, 0.1, 1.0));
    let mut q = DVector::zeros(8);
    rows.solve(&j8, &SolverConfig::default(), 6, &mut q);
    assert!((&q - &want.qdot).norm() < 1e-9 * want.qdot.norm().max(1.0), "{q} vs {}", want.qdot);
}

/// A non-finite entry is a NaN answer, at once (nalgebra's SVD would loop for ever on it).
#[test]
fn a_nan_in_is_a_nan_out_not_a_hang() {
    let mut a = DMatrix::from_element(12, 7, 0.5);
    a[(3, 2)] = f64::NAN;
    let s = solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 6);
    assert!(s.qdot.iter().all(|v| v.is_nan()) && s.sigma_min.is_nan());
    let a = DMatrix::from_element(12, 7, 0.5);
    let mut rhs = DVector::from_element(12, 1.0);
    rhs[0] = f64::INFINITY;
    assert!(solve(&a, &rhs, &DVector::from_element(12, 1.0), &SolverConfig::default(), 6).qdot[0].is_nan());
}

/// Two rows on one unknown: the weighted mean, with weights squared.
#[test]
fn weighted_mean_with_squared_weights() {
    let a = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
    let rhs = DVector::from_row_slice(&[1.0, 4.0]);
    let w = DVector::from_row_slice(&[1.0, 2.0]);
    let s = solve(&a, &rhs, &w, &SolverConfig::default(), 6);
    // argmin (x-1)² + 4 (x-4)²  =>  x = (1 + 16) / 5
    assert!((s.qdot[0] - 17.0 / 5.0).abs() < 1e-12, "{}", s.qdot[0]);
}

/// Underdetermined: the minimum-norm solution.
#[test]
fn minimum_norm_when_redundant() {
    let a = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    let s = solve(&a, &DVector::from_row_slice(&[2.0]), &DVector::from_row_slice(&[1.0]), &SolverConfig::default(), 6);
    assert!((s.qdot - DVector::from_row_slice(&[1.0, 1.0])).norm() < 1e-12);
}

/// Against the normal equations on a random well-conditioned problem.
#[test]
fn matches_normal_equations() {
    let a = DMatrix::from_fn(12, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
    let rhs = DVector::from_fn(12, |r, _| (r as f64 * 0.3819660113).fract());
    let w = DVector::from_fn(12, |r, _| if r < 6 { 1.0 } else { 3.0 });
    let s = solve(&a, &rhs, &w, &SolverConfig { sigma_threshold: 1e-6, max_damping: 0.0 }, 6);
    let w2 = DMatrix::from_diagonal(&w.component_mul(&w));
    let want = (a.transpose() * &w2 * &a).try_inverse().unwrap() * a.transpose() * w2 * rhs;
    assert!((&s.qdot - &want).norm() < 1e-9 * want.norm(), "{} vs {}, sigma_min {}", s.qdot, want, s.sigma_min);
    assert_eq!(s.damping, 0.0);
}

/// At an exact singularity the damped answer stays bounded.
#[test]
fn singular_stays_bounded() {
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0 + 1e-12]);
    let s =
        solve(&a, &DVector::from_row_slice(&[1.0, -1.0]), &DVector::from_element(2, 1.0), &SolverConfig::default(), 6);
    assert!(s.qdot.norm() < 100.0 && s.damping > 0.0, "{:?}", s.qdot);
}

/// Two loops on one tool (rows [J; J], rank 6 on 7 joints): the structural 7th singular
/// value (zero) is not a singularity, so no damping comes in.
#[test]
fn stacked_loops_are_not_singular() {
    let j = DMatrix::from_fn(6, 7, |r, c| (((r * 13 + c * 7) as f64 * 12.9898).sin() * 43758.5453).fract() - 0.5);
    let a = DMatrix::from_fn(12, 7, |r, c| j[(r % 6, c)]);
    let s = solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 6);
    assert!(s.sigma_min > 0.01, "sigma_min {}", s.sigma_min);
    assert_eq!(s.damping, 0.0);
    let all = solve(&a, &DVector::from_element(12, 1.0), &DVector::from_element(12, 1.0), &SolverConfig::default(), 7);
    assert!(all.sigma_min < 1e-9 && all.damping > 0.0, "with rank 7 the zero is counted");
}
