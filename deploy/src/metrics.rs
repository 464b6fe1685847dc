//! Figures computed from a run's trace: the summary.json metrics, the stability verdict, and the
//! measured admittance (eq. 16) and stiffness (eq. 20) next to their predictions.

use crate::config::TeleopConfig;
use crate::scenario::Scenario;
use crate::settings::axis;
use crate::trace::Trace;
use nalgebra::Vector3;
use serde::Serialize;

#[derive(Debug, Clone, Serialize, Default)]
pub struct Metrics {
    pub master_sim_lag_rms_m: f64,
    pub teleop_error_rms_m: Option<f64>,
    pub slave_real_error_rms_m: Option<f64>,
    pub fixture_deviation_max_m: Option<f64>,
    pub master_force_peak_n: f64,
    pub slave_force_peak_n: Option<f64>,
    pub measured_admittance_m_per_s_per_n: Option<f64>,
    pub predicted_admittance_m_per_s_per_n: Option<f64>,
    pub measured_stiffness_n_per_m: Option<f64>,
    pub predicted_stiffness_n_per_m: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Default)]
pub struct Stability {
    /// Every traced position, force and speed is finite.
    pub finite: bool,
    /// Largest |qr_dot_i| / URDF velocity limit over both real arms (must stay ≤ 1).
    pub max_joint_speed_ratio: f64,
    /// Largest RMS real-tool acceleration over 1 s windows, m/s² (limit 5).
    pub max_tool_accel_rms_mps2: f64,
    /// The last three windows' RMS accelerations rise, the last over 3× the median window's
    /// (and over 0.5 m/s²).
    pub growing_oscillation: bool,
    /// Rows of the trace with the master's real tool in them: a run with none proves nothing.
    pub traced_rows: usize,
}

impl Stability {
    pub const MAX_ACCEL_RMS: f64 = 5.0;

    pub fn stable(&self) -> bool {
        self.finite
            && self.traced_rows > 0
            && self.max_joint_speed_ratio <= 1.0
            && self.max_tool_accel_rms_mps2 < Self::MAX_ACCEL_RMS
            && !self.growing_oscillation
    }
}

/// Details behind the admittance and stiffness figures.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Checks {
    /// Fixture scenario: the largest deviation before the contact phase starts.
    pub fixture_deviation_free_space_max_m: Option<f64>,
    pub admittance_samples: Option<usize>,
    pub admittance_rel_error: Option<f64>,
    /// Samples left out because the simulated robot's joint velocity or position limit acted.
    pub admittance_samples_velocity_limited: Option<usize>,
    pub stiffness_master_force_n: Option<f64>,
    pub stiffness_applied_force_n: Option<f64>,
    pub stiffness_sim_gap_m: Option<f64>,
    pub stiffness_rel_error: Option<f64>,
    /// RMS difference between loop b's two wrench estimates (torque vs pose), master, N.
    pub master_wrench_pose_vs_torque_rms_n: f64,
}

pub(crate) fn v3(tr: &Trace, prefix: &str) -> Vec<Vector3<f64>> {
    let (x, y, z) = (tr.col(&format!("{prefix}_x")), tr.col(&format!("{prefix}_y")), tr.col(&format!("{prefix}_z")));
    (0..x.len()).map(|i| Vector3::new(x[i], y[i], z[i])).collect()
}

fn rms(xs: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in xs {
        s += x * x;
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

fn rms_diff(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    rms(a.iter().zip(b).map(|(p, q)| (p - q).norm()))
}

fn peak(a: &[Vector3<f64>]) -> f64 {
    a.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

pub fn percentile(xs: &[f64], p: f64) -> f64 {
    station::percentile(&mut xs.to_vec(), p)
}

pub fn stability(tr: &Trace, rate_hz: f64) -> Stability {
    let prefixes: Vec<&str> = ["m", "s"].into_iter().filter(|p| tr.has(&format!("{p}_real_x"))).collect();
    let mut finite = true;
    for p in &prefixes {
        for c in ["real", "sim", "force"] {
            for a in ["x", "y", "z"] {
                finite &= tr.col(&format!("{p}_{c}_{a}")).iter().all(|v| v.is_finite());
            }
        }
    }
    let speed = prefixes.iter().flat_map(|p| tr.col(&format!("{p}_speed_ratio"))).fold(0.0, |m: f64, v| {
        if v.is_finite() {
            m.max(v)
        } else {
            f64::INFINITY
        }
    });
    let win = (rate_hz.round() as usize).max(3);
    let mut windows: Vec<f64> = Vec::new();
    for p in &prefixes {
        let pos = v3(tr, &format!("{p}_real"));
        // second difference on the arm's own sample times (a process's cycles are not evenly
        // spaced, and the real tool's position belongs to the sample, not to the cycle)
        let t = tr.col(&format!("{p}_meas_t"));
        let acc: Vec<f64> = (1..pos.len().saturating_sub(1))
            .filter(|k| t[k + 1] > t[*k] && t[*k] > t[k - 1])
            .map(|k| {
                let v1 = (pos[k] - pos[k - 1]) / (t[k] - t[k - 1]);
                let v2 = (pos[k + 1] - pos[k]) / (t[k + 1] - t[k]);
                ((v2 - v1) / (0.5 * (t[k + 1] - t[k - 1]))).norm()
            })
            .collect();
        let ws: Vec<f64> = acc.chunks(win).filter(|c| c.len() * 2 >= win).map(|c| rms(c.iter().copied())).collect();
        // growing: the last three windows rise, and the last is well above the run's median
        // (one late cycle of a process under load is a spike, not a growing oscillation)
        if ws.len() >= 4 {
            let n = ws.len();
            let rising = ws[n - 3] < ws[n - 2] && ws[n - 2] < ws[n - 1];
            let med = percentile(&ws, 0.5);
            if rising && ws[n - 1] > 3.0 * med && ws[n - 1] > 0.5 {
                windows.push(f64::INFINITY);
            }
        }
        windows.extend(ws);
    }
    let growing = windows.iter().any(|w| w.is_infinite());
    let max_acc = windows.iter().copied().filter(|w| w.is_finite()).fold(0.0, f64::max);
    Stability {
        finite,
        max_joint_speed_ratio: speed,
        max_tool_accel_rms_mps2: if finite { max_acc } else { f64::INFINITY },
        growing_oscillation: growing,
        traced_rows: if tr.has("m_real_x") { tr.len() } else { 0 },
    }
}

/// Everything summary.json reports about a run's behaviour.
pub fn compute(scenario: Scenario, cfg: &TeleopConfig, tr: &Trace) -> (Metrics, Checks) {
    let mut m = Metrics::default();
    let mut c = Checks::default();
    let m_real = v3(tr, "m_real");
    let m_sim = v3(tr, "m_sim");
    let m_force = v3(tr, "m_force");
    m.master_sim_lag_rms_m = rms_diff(&m_sim, &m_real);
    m.master_force_peak_n = peak(&m_force);
    c.master_wrench_pose_vs_torque_rms_n = rms_diff(&v3(tr, "m_west_torque"), &v3(tr, "m_west_pose"));
    if tr.has("s_real_x") {
        let s_real = v3(tr, "s_real");
        let s_sim = v3(tr, "s_sim");
        m.teleop_error_rms_m = Some(rms_diff(&s_sim, &m_sim));
        m.slave_real_error_rms_m = Some(rms_diff(&s_real, &m_real));
        m.slave_force_peak_n = Some(peak(&v3(tr, "s_force")));
        if scenario == Scenario::Fixture {
            let dev = tr.col("s_fixture_dev");
            m.fixture_deviation_max_m = Some(dev.iter().copied().fold(0.0, f64::max));
            let t = tr.col("t");
            let contact = cfg.scenario.fixture_contact_s;
            c.fixture_deviation_free_space_max_m =
                Some(dev.iter().zip(&t).filter(|(_, t)| **t < contact).map(|(d, _)| *d).fold(0.0, f64::max));
        }
    }
    let sc = &cfg.scenario;
    let dt = 1.0 / cfg.rate_hz;
    if scenario == Scenario::Admittance {
        let g = axis("scenario.admittance_axis", &sc.admittance_axis).expect("validated");
        let m_real_v = v3(tr, "m_real_v");
        // relative velocity of the simulated tool w.r.t. the real one, against the wrench the
        // joint controller balances (minus the controller's own force on the arm), along the gap
        let f: Vec<f64> = m_force.iter().map(|v| -v.dot(&g)).collect();
        let fmax = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let limited = tr.col("m_sim_limited");
        let (mut sxy, mut sxx, mut n, mut skipped) = (0.0, 0.0, 0, 0);
        for k in 0..m_sim.len().saturating_sub(1) {
            // eq. 16 is the law while no joint limit of the simulated robot acts; below 1 % of
            // the peak force the gap is closed and only noise is left
            if f[k].abs() < 0.01 * fmax {
                continue;
            }
            if limited[k] > 0.0 {
                skipped += 1;
                continue;
            }
            let v_rel = (m_sim[k + 1] - m_sim[k]).dot(&g) / dt - m_real_v[k].dot(&g);
            sxy += v_rel * f[k];
            sxx += f[k] * f[k];
            n += 1;
        }
        let measured = if sxx > 0.0 { sxy / sxx } else { f64::NAN };
        let predicted = cfg.loops.b.admittance_lin;
        m.measured_admittance_m_per_s_per_n = Some(measured);
        m.predicted_admittance_m_per_s_per_n = Some(predicted);
        c.admittance_samples = Some(n);
        c.admittance_samples_velocity_limited = Some(skipped);
        c.admittance_rel_error = Some((measured - predicted).abs() / predicted);
    }
    if scenario == Scenario::Stiffness {
        let a = axis("scenario.stiffness_axis", &sc.stiffness_axis).expect("validated");
        let ai = ["x", "y", "z"].iter().position(|n| *n == sc.stiffness_axis).expect("validated");
        let w = ((sc.settle_window_s * cfg.rate_hz).round() as usize).clamp(1, tr.len());
        let s_sim = v3(tr, "s_sim");
        let range = tr.len() - w..tr.len();
        let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
        let f_m = mean(&range.clone().map(|k| -m_force[k].dot(&a)).collect::<Vec<_>>());
        let gap = mean(&range.map(|k| (m_sim[k] - s_sim[k]).dot(&a)).collect::<Vec<_>>());
        let measured = f_m / gap;
        let l = &cfg.loops;
        let predicted = l.a.kp.axes()[ai] * l.a.weight.powi(2) / (l.b.admittance_lin * l.b.weight.powi(2));
        m.measured_stiffness_n_per_m = Some(measured);
        m.predicted_stiffness_n_per_m = Some(predicted);
        c.stiffness_master_force_n = Some(f_m);
        c.stiffness_applied_force_n = Some(sc.stiffness_force_n);
        c.stiffness_sim_gap_m = Some(gap);
        c.stiffness_rel_error = Some((measured - predicted).abs() / predicted);
    }
    (m, c)
}

#[cfg(test)]
mod verdict_tests {
    use super::*;

    fn calm(rows: usize) -> Trace {
        let names = ["t", "m_meas_t", "m_real_x", "m_real_y", "m_real_z", "m_sim_x", "m_sim_y", "m_sim_z"];
        let mut names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        names.extend(["m_force_x", "m_force_y", "m_force_z", "m_speed_ratio"].iter().map(|s| s.to_string()));
        let mut tr = Trace::new(names);
        for k in 0..rows {
            let t = k as f64 * 0.01;
            let x = 0.01 * (t * 0.5).sin();
            tr.push(vec![t, t, x, 0.0, 0.0, x, 0.0, 0.0, 0.1, 0.0, 0.0, 0.01]);
        }
        tr
    }

    #[test]
    fn a_calm_run_is_stable_an_empty_one_and_a_nan_are_not() {
        assert!(stability(&calm(500), 100.0).stable(), "the control: a slow 1 cm sine");
        assert!(!stability(&calm(0), 100.0).stable(), "an empty trace proves nothing");
        assert!(!stability(&Trace::new(vec!["t".into()]), 100.0).stable(), "no master columns");
        let mut nan = calm(500);
        nan.rows[250][5] = f64::NAN; // the simulated tool
        assert!(!stability(&nan, 100.0).stable(), "a NaN anywhere in the tools or forces");
    }
}
