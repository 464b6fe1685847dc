//! The stations' force estimates against the arm simulators' ground truth: at the master the
//! operator's hand (`m_hand`), at the slave the object (`s_contact`), both the external force
//! on the real tool. Each station's two estimates are compared: the paper's quasi-static one
//! (`{p}_west_torque`, `Ko J(qr) (q - qr)`, the wrench loop b's torque mode acts on) and the
//! momentum observer's (`{p}_west_obs`). A real robot has no such truth: these figures check
//! the estimates in simulation, where the truth is known.
//!
//! Rows are split by the slave's contact (object force over [`CONTACT_N`]): `free` and
//! `contact`. The first second is left out (the observer's start).

use crate::series::{rms, v3_if};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use station::trace::Trace;

/// The object force above which the slave is in contact, N (as the force fidelity's).
pub const CONTACT_N: f64 = 0.5;

/// One station's estimates over one phase.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ForceEstimate {
    /// `master` (truth: the hand) or `slave` (truth: the object).
    pub station: String,
    /// `free` (the slave not in contact) or `contact`.
    pub phase: String,
    pub samples: usize,
    /// RMS of the true force, N.
    pub truth_rms_n: f64,
    /// RMS of |estimate − truth|, N, for the quasi-static and the observer estimate.
    pub torque_error_rms_n: f64,
    pub observer_error_rms_n: f64,
    /// The errors over the RMS true force (`None` where the truth is below 0.1 N RMS: a slave
    /// in free motion, whose error is then read in N).
    pub torque_rel_error: Option<f64>,
    pub observer_rel_error: Option<f64>,
}

/// Both stations' estimates in each phase that has rows (none when the columns are absent).
pub fn compare(tr: &Trace, cfg: &TeleopConfig) -> Vec<ForceEstimate> {
    let t = if tr.has("t") { tr.col("t") } else { return Vec::new() };
    let to_tele = |reg: &station::config::Frame, xs: Vec<Vector3<f64>>| {
        let r = reg.pose().r.inverse();
        xs.into_iter().map(|f| r * f).collect::<Vec<_>>()
    };
    let contact = v3_if(tr, "s_contact").map(|c| to_tele(&cfg.slave.registration, c));
    let in_contact = |k: usize| contact.as_ref().is_some_and(|c| c[k].norm() > CONTACT_N);
    let mut out = Vec::new();
    let stations = [
        ("master", "m", v3_if(tr, "m_hand").map(|h| to_tele(&cfg.master.registration, h))),
        ("slave", "s", contact.clone()),
    ];
    for (name, p, truth) in stations {
        let (Some(truth), Some(qs), Some(obs)) =
            (truth, v3_if(tr, &format!("{p}_west_torque")), v3_if(tr, &format!("{p}_west_obs")))
        else {
            continue;
        };
        for (phase, want) in [("free", false), ("contact", true)] {
            let rows: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= t[0] + 1.0 && in_contact(*k) == want).collect();
            if rows.is_empty() {
                continue;
            }
            let truth_rms = rms(rows.iter().map(|k| truth[*k].norm()));
            let err = |e: &[Vector3<f64>]| rms(rows.iter().map(|k| (e[*k] - truth[*k]).norm()));
            let (e_qs, e_obs) = (err(&qs), err(&obs));
            let rel = |e: f64| (truth_rms > 0.1).then(|| e / truth_rms);
            out.push(ForceEstimate {
                station: name.into(),
                phase: phase.into(),
                samples: rows.len(),
                truth_rms_n: truth_rms,
                torque_error_rms_n: e_qs,
                observer_error_rms_n: e_obs,
                torque_rel_error: rel(e_qs),
                observer_rel_error: rel(e_obs),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trace whose hand force is known: the observer column equals it, the torque column is
    /// off by 1 N along x; the slave touches the object in the second half.
    #[test]
    fn errors_against_the_truth_per_phase() {
        let mut names = vec!["t".to_string()];
        for c in ["m_hand", "m_west_torque", "m_west_obs", "s_contact", "s_west_torque", "s_west_obs"] {
            names.extend(["x", "y", "z"].map(|a| format!("{c}_{a}")));
        }
        let mut tr = Trace::new(names);
        for k in 0..400 {
            let t = k as f64 * 0.01;
            let hand = [2.0, 0.0, 0.0];
            let touch = if t >= 2.5 { 3.0 } else { 0.0 };
            let mut row = vec![t];
            row.extend(hand);
            row.extend([3.0, 0.0, 0.0]);
            row.extend(hand);
            row.extend([touch, 0.0, 0.0]);
            row.extend([touch * 0.5, 0.0, 0.0]);
            row.extend([touch * 1.1, 0.0, 0.0]);
            tr.push(row);
        }
        let cfg = TeleopConfig::default();
        let f = compare(&tr, &cfg);
        let get = |s: &str, p: &str| f.iter().find(|e| e.station == s && e.phase == p).unwrap();
        let m = get("master", "free");
        assert_eq!(m.samples, 150, "t in [1, 2.5)");
        assert!((m.truth_rms_n - 2.0).abs() < 1e-12 && (m.torque_error_rms_n - 1.0).abs() < 1e-12);
        assert_eq!(m.observer_error_rms_n, 0.0);
        assert_eq!(m.torque_rel_error, Some(0.5));
        let s = get("slave", "contact");
        assert!(
            (s.torque_rel_error.unwrap() - 0.5).abs() < 1e-12 && (s.observer_rel_error.unwrap() - 0.1).abs() < 1e-12
        );
        assert_eq!(get("slave", "free").torque_rel_error, None, "no force in free motion: no relative error");
    }
}
