//! Contact transparency: what the operator feels against what the slave applies, along the
//! object's normal, from the arm simulators' record (ground truth on both sides). Pure.
//!
//! - **felt**: the operator's hand force on the master's tool, into the object (`−m_hand · n`),
//!   in the master's teleoperation frame;
//! - **applied**: the object's force on the slave's tool, out of the object (`s_contact · n`),
//!   put in the master's coordinates: rotated by the registration and divided by the motion scale
//!   `s` (position-position with a scale renders `f_s = s f_m`, docs/summary-and-trace.md).
//!
//! Over the rows in contact (applied over [`CONTACT_N`]): the RMS of `felt − applied` over the
//! RMS of `applied`, and mean felt over mean applied; the same with the felt force taken the
//! one-way delay `L` earlier (*aligned*: the slave acts on the operator's push `L` late by
//! physics, whatever the controller; as the free-motion aligned error shifts the master). The first contact: from the first row in
//! contact (the touch) until the object lets go for [`GAP_S`]; its peak, its steady force (the
//! mean over its last [`STEADY_S`], or its second half if shorter), and how long after the touch
//! the applied force is within [`SETTLE_FRAC`] of the steady force and stays there.

use crate::series::v3;
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use setup::rig::Scenario;
use station::mapping::Mapping;
use station::trace::Trace;

/// A row is in contact above this applied force, N.
pub const CONTACT_N: f64 = 0.5;
/// The first contact ends once the applied force stays below `CONTACT_N` this long, s.
pub const GAP_S: f64 = 0.5;
/// The steady force: the mean over the first contact's last this many seconds.
pub const STEADY_S: f64 = 3.0;
/// Settled: within this share of the steady force.
pub const SETTLE_FRAC: f64 = 0.05;

#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct ContactFigures {
    /// Rows in contact.
    pub samples: usize,
    /// RMS(felt − applied) / RMS(applied), along the normal, over the rows in contact.
    pub rms_error_rel: Option<f64>,
    /// mean felt / mean applied over the rows in contact.
    pub felt_over_applied: Option<f64>,
    /// The same two with the felt force `lag_s` earlier (the configured one-way delay, s).
    #[serde(default)]
    pub lag_s: f64,
    #[serde(default)]
    pub aligned_rms_error_rel: Option<f64>,
    #[serde(default)]
    pub aligned_felt_over_applied: Option<f64>,
    /// The first contact: when it began (s), its peak and steady applied force (N), their
    /// ratio, and the time from the touch until the applied force stays within `SETTLE_FRAC` of
    /// the steady (s; `None`: it never did within the contact).
    pub touch_s: Option<f64>,
    pub first_peak_n: Option<f64>,
    pub steady_n: Option<f64>,
    pub first_peak_over_steady: Option<f64>,
    pub settle_s: Option<f64>,
}

/// RMS(felt − applied) / RMS(applied) and mean felt / mean applied over `rows`, with the felt
/// force of row `k` from `felt_of(k)`.
fn compare(rows: &[usize], applied: &[f64], felt_of: impl Fn(usize) -> f64) -> (Option<f64>, Option<f64>) {
    if rows.is_empty() {
        return (None, None);
    }
    let m = rows.len() as f64;
    let rms_app = (rows.iter().map(|&k| applied[k].powi(2)).sum::<f64>() / m).sqrt();
    let rms_err = (rows.iter().map(|&k| (felt_of(k) - applied[k]).powi(2)).sum::<f64>() / m).sqrt();
    let mean_felt = rows.iter().map(|&k| felt_of(k)).sum::<f64>() / m;
    let mean_app = rows.iter().map(|&k| applied[k]).sum::<f64>() / m;
    (Some(rms_err / rms_app), Some(mean_felt / mean_app))
}

/// The figures from the time, felt and applied normal forces, row by row, and the one-way delay
/// `lag_s` for the aligned pair.
pub fn figures(t: &[f64], felt: &[f64], applied: &[f64], lag_s: f64) -> ContactFigures {
    let mut f = ContactFigures { lag_s, ..Default::default() };
    let rows: Vec<usize> = (0..t.len()).filter(|&k| applied[k] > CONTACT_N).collect();
    f.samples = rows.len();
    if rows.is_empty() {
        return f;
    }
    (f.rms_error_rel, f.felt_over_applied) = compare(&rows, applied, |k| felt[k]);
    // the felt force lag_s earlier, linearly between rows (rows before the trace's start left out)
    let earlier = |k: usize| {
        let tq = t[k] - lag_s;
        let i = t.partition_point(|x| *x < tq).clamp(1, t.len() - 1);
        let a = ((tq - t[i - 1]) / (t[i] - t[i - 1]).max(1e-12)).clamp(0.0, 1.0);
        felt[i - 1] * (1.0 - a) + felt[i] * a
    };
    let aligned: Vec<usize> = rows.iter().copied().filter(|&k| t[k] - lag_s >= t[0]).collect();
    (f.aligned_rms_error_rel, f.aligned_felt_over_applied) = compare(&aligned, applied, earlier);
    let mean = |xs: &[f64], ks: &[usize]| ks.iter().map(|&k| xs[k]).sum::<f64>() / ks.len() as f64;
    // the first contact: from the touch until the force has been below CONTACT_N for GAP_S
    let start = rows[0];
    let mut end = t.len() - 1;
    let mut below_since: Option<usize> = None;
    for k in start..t.len() {
        if applied[k] > CONTACT_N {
            below_since = None;
        } else {
            let b = *below_since.get_or_insert(k);
            if t[k] - t[b] >= GAP_S {
                end = b.saturating_sub(1).max(start);
                break;
            }
        }
    }
    let span = t[end] - t[start];
    let from = t[end] - STEADY_S.min(span / 2.0);
    let steady_rows: Vec<usize> = (start..=end).filter(|&k| t[k] >= from).collect();
    let steady = mean(applied, &steady_rows);
    let peak = (start..=end).map(|k| applied[k]).fold(f64::MIN, f64::max);
    f.touch_s = Some(t[start]);
    f.first_peak_n = Some(peak);
    f.steady_n = Some(steady);
    f.first_peak_over_steady = (steady > 0.0).then(|| peak / steady);
    // the last row outside the band; settled from the row after it
    let outside = (start..=end).rev().find(|&k| (applied[k] - steady).abs() > SETTLE_FRAC * steady);
    f.settle_s = match outside {
        None => Some(0.0),
        Some(k) if k < end => Some(t[k + 1] - t[start]),
        Some(_) => None,
    };
    f
}

/// The figures of a run with a slave and its object: `None` without the arm simulators' hand
/// and contact columns.
/// `lag_s`: the configured one-way delay to the slave (`crate::delay::configured_lag_s`).
pub fn from_trace(tr: &Trace, scenario: Scenario, cfg: &TeleopConfig, lag_s: f64) -> Option<ContactFigures> {
    if tr.is_empty() || !tr.has("m_hand_x") || !tr.has("s_contact_x") {
        return None;
    }
    let map = Mapping::of(&cfg.teleop);
    // the object's normal and force, from the slave's base frame into the master's teleoperation frame
    let slave_base = cfg.slave.registration.pose().r.inverse();
    let to_master = map.registration.r.inverse();
    let n_base = setup::rig::slave_object_normal(scenario, cfg).ok()?;
    let n = (to_master * (slave_base * n_base)).try_normalize(1e-12)?;
    let master_base = cfg.master.registration.pose().r.inverse();
    let felt: Vec<f64> = v3(tr, "m_hand").iter().map(|h| -(master_base * h).dot(&n)).collect();
    let applied: Vec<f64> =
        v3(tr, "s_contact").iter().map(|c| (to_master * (slave_base * c)).dot(&n) / map.scale).collect();
    Some(figures(&tr.col("t"), &felt, &applied, lag_s))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn times(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn a_felt_force_equal_to_the_applied_one_is_transparent() {
        let t = times(1000, 0.01);
        let applied: Vec<f64> = t.iter().map(|t| if *t > 2.0 { 2.0 } else { 0.0 }).collect();
        let f = figures(&t, &applied, &applied, 0.0);
        assert_eq!(f.samples, 799);
        assert!(f.rms_error_rel.unwrap().abs() < 1e-12);
        assert!((f.felt_over_applied.unwrap() - 1.0).abs() < 1e-12);
        assert!((f.touch_s.unwrap() - 2.01).abs() < 1e-9);
        assert_eq!(f.first_peak_over_steady, Some(1.0));
        assert_eq!(f.settle_s, Some(0.0));
    }

    #[test]
    fn a_quarter_felt_gives_the_ratio_and_the_error() {
        let t = times(500, 0.01);
        let applied = vec![4.0; 500];
        let felt = vec![1.0; 500];
        let f = figures(&t, &felt, &applied, 0.0);
        assert!((f.felt_over_applied.unwrap() - 0.25).abs() < 1e-12);
        assert!((f.rms_error_rel.unwrap() - 0.75).abs() < 1e-12);
    }

    #[test]
    fn a_first_contact_spike_gives_its_peak_and_settling_time() {
        // touch at 1 s, a spike to 6 N decaying to 2 N with a 1 s time constant, held to 20 s
        let t = times(2000, 0.01);
        let applied: Vec<f64> = t.iter().map(|t| if *t < 1.0 { 0.0 } else { 2.0 + 4.0 * (-(t - 1.0)).exp() }).collect();
        let f = figures(&t, &applied, &applied, 0.0);
        let steady = f.steady_n.unwrap();
        assert!((steady - 2.0).abs() < 1e-6, "{steady}");
        assert!((f.first_peak_over_steady.unwrap() - 3.0).abs() < 1e-6);
        // 4 e^{-τ} = 0.1 (5 % of 2 N): τ = ln 40 = 3.69 s
        assert!((f.settle_s.unwrap() - 40f64.ln()).abs() < 0.011, "{:?}", f.settle_s);
    }

    #[test]
    fn the_first_contact_ends_where_the_object_lets_go() {
        // 3 N from 1 to 5 s, nothing for 1 s, then 10 N: the first contact's peak is 3 N
        let t = times(1000, 0.01);
        let applied: Vec<f64> = t
            .iter()
            .map(|t| match *t {
                t if (1.0..5.0).contains(&t) => 3.0,
                t if t >= 6.0 => 10.0,
                _ => 0.0,
            })
            .collect();
        let f = figures(&t, &applied, &applied, 0.0);
        assert_eq!(f.first_peak_n, Some(3.0));
        assert_eq!(f.steady_n, Some(3.0));
    }

    #[test]
    fn a_felt_force_a_delay_early_is_transparent_aligned_and_not_at_the_same_time() {
        // the slave applies what the operator pushed 0.5 s before: a 1 Hz sine over 1 N
        let t = times(2000, 0.01);
        let felt: Vec<f64> = t.iter().map(|t| 2.0 + (std::f64::consts::TAU * t).sin()).collect();
        let applied: Vec<f64> = t.iter().map(|t| 2.0 + (std::f64::consts::TAU * (t - 0.5)).sin()).collect();
        let f = figures(&t, &felt, &applied, 0.5);
        assert!(f.aligned_rms_error_rel.unwrap() < 1e-3, "{:?}", f.aligned_rms_error_rel);
        assert!((f.aligned_felt_over_applied.unwrap() - 1.0).abs() < 1e-3);
        // at the same time the two are in antiphase: RMS 2·(1/√2) over √(4 + 1/2)
        let same = f.rms_error_rel.unwrap();
        assert!((same - 2f64.sqrt() / 4.5f64.sqrt()).abs() < 0.01, "{same}");
    }

    #[test]
    fn no_contact_has_no_figures() {
        let t = times(100, 0.01);
        let f = figures(&t, &[1.0; 100], &[0.0; 100], 0.2);
        assert_eq!(f, ContactFigures { lag_s: 0.2, ..Default::default() });
    }

    #[test]
    fn a_spike_that_never_settles_has_no_settling_time() {
        let t = times(300, 0.01);
        let applied: Vec<f64> = (0..300).map(|k| if k % 2 == 0 { 1.0 } else { 3.0 }).collect();
        assert_eq!(figures(&t, &applied, &applied, 0.0).settle_s, None);
    }
}
