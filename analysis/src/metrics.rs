//! Figures computed from a run's trace: the summary.json metrics, the stability verdict, and the
//! measured admittance (eq. 16) and stiffness (eq. 20) next to their predictions.

pub use crate::series::percentile;
use crate::series::{rms, v3};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use setup::rig::Scenario;
use setup::settings::axis;
use station::trace::Trace;

/// A figure a sweep tabulates and plots: its summary.json key (and CSV column), its heading and
/// unit, the scale from SI to that unit, its CSV digits, whether sweep.png draws it, and how
/// to read it. A new metric is a field of [`Metrics`], its computation in [`compute`] and, to
/// reach the sweep, a line here: one file.
pub struct Figure {
    pub key: &'static str,
    pub label: &'static str,
    pub unit: &'static str,
    pub scale: f64,
    pub digits: usize,
    pub plot: bool,
    pub get: fn(&Metrics) -> Option<f64>,
}

/// The figures of [`Metrics`] that reach sweep.csv, sweep.md and sweep.png, in that order.
pub const FIGURES: &[Figure] = &[
    Figure {
        key: "teleop_error_rms_m",
        label: "teleop error (s.s. − m.s.), RMS",
        unit: "mm",
        scale: 1e3,
        digits: 6,
        plot: true,
        get: |m| m.teleop_error_rms_m,
    },
    Figure {
        key: "slave_real_error_rms_m",
        label: "slave-real error (s.r. − m.r.), RMS",
        unit: "mm",
        scale: 1e3,
        digits: 6,
        plot: false,
        get: |m| m.slave_real_error_rms_m,
    },
    Figure {
        key: "master_force_peak_n",
        label: "master force peak",
        unit: "N",
        scale: 1.0,
        digits: 4,
        plot: false,
        get: |m| Some(m.master_force_peak_n),
    },
    Figure {
        key: "master_force_rms_n",
        label: "master force, RMS",
        unit: "N",
        scale: 1.0,
        digits: 4,
        plot: false,
        get: |m| Some(m.master_force_rms_n),
    },
    Figure {
        key: "slave_force_peak_n",
        label: "slave force peak",
        unit: "N",
        scale: 1.0,
        digits: 4,
        plot: false,
        get: |m| m.slave_force_peak_n,
    },
    Figure {
        key: "force_fidelity_rel_error",
        label: "force fidelity in contact (0: exact)",
        unit: "relative error",
        scale: 1.0,
        digits: 4,
        plot: true,
        get: |m| m.force_fidelity_rel_error,
    },
    Figure {
        key: "force_fidelity_hand_rel_error",
        label: "force fidelity, hand vs object (0: exact)",
        unit: "relative error",
        scale: 1.0,
        digits: 4,
        plot: false,
        get: |m| m.force_fidelity_hand_rel_error,
    },
];

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Metrics {
    pub master_sim_lag_rms_m: f64,
    pub teleop_error_rms_m: Option<f64>,
    pub slave_real_error_rms_m: Option<f64>,
    pub fixture_deviation_max_m: Option<f64>,
    pub master_force_peak_n: f64,
    /// RMS of the master's controller force at its tool over the run, N (what the operator
    /// holds against on average; the peak says only the worst instant).
    pub master_force_rms_n: f64,
    pub slave_force_peak_n: Option<f64>,
    pub measured_admittance_m_per_s_per_n: Option<f64>,
    pub predicted_admittance_m_per_s_per_n: Option<f64>,
    pub measured_stiffness_n_per_m: Option<f64>,
    pub predicted_stiffness_n_per_m: Option<f64>,
    /// In contact (object force over 0.5 N): RMS of |master force − object force on the slave|
    /// over the RMS object force, with the master's force as its loop b estimates it (the joint
    /// controller's quasi-static force, or minus the observer's external force): 0, the master
    /// station knows exactly the contact.
    pub force_fidelity_rel_error: Option<f64>,
    /// The same with the master's force from the arm simulator (minus the hand's force on the
    /// tool): what the operator physically feels against the contact, no estimate in it.
    pub force_fidelity_hand_rel_error: Option<f64>,
    pub contact_samples: Option<usize>,
    /// Eq. 16 against the physical input: the simulated tool's approach to the real one over the
    /// hand's impulse (the arm simulator's, integrated at its physics rate), along the gap, from
    /// the first cycle the law holds (no joint limit on the simulated robot) to the end.
    pub measured_admittance_hand_m_per_s_per_n: Option<f64>,
    /// `backdrive`: the operator's force against the real tool's velocity (the arm's own), a
    /// least-squares `f = b v + c` per axis in the circles' plane: the apparent damping `b` and
    /// the RMS hand force, what the operator feels.
    pub backdrive_damping_n_s_per_m: Option<f64>,
    pub backdrive_hand_force_rms_n: Option<f64>,
    /// The largest contact force on the slave's tool (the arm simulator's object force, not
    /// the estimate loop f acts on), N.
    pub slave_contact_force_peak_n: Option<f64>,
    /// The contact stiffness the slave met, from the arm's own record ([`crate::contact`]):
    /// the object's (`sim-arm`) or MuJoCo's, measured, not configured.
    #[serde(default)]
    pub slave_contact_stiffness_n_per_m: Option<f64>,
    /// That fit's R² (near 1: the contact is a spring; MuJoCo's soft contact is not one).
    #[serde(default)]
    pub slave_contact_stiffness_r2: Option<f64>,
}

/// Details behind the admittance and stiffness figures.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Checks {
    /// Fixture scenario: the largest deviation before the contact phase starts.
    pub fixture_deviation_free_space_max_m: Option<f64>,
    pub admittance_samples: Option<usize>,
    pub admittance_rel_error: Option<f64>,
    /// On a PD joint controller: eq. 16's fit against the whole PD torque's force (the D term
    /// left in), beside the measured figure's spring-only one. m/s/N.
    pub admittance_pd_torque: Option<f64>,
    /// Samples left out because the simulated robot's joint velocity or position limit acted.
    pub admittance_samples_velocity_limited: Option<usize>,
    pub stiffness_master_force_n: Option<f64>,
    pub stiffness_applied_force_n: Option<f64>,
    pub stiffness_sim_gap_m: Option<f64>,
    /// The object's force on the slave along the push (N): `s` times the master's with scaling.
    pub stiffness_slave_contact_force_n: Option<f64>,
    pub stiffness_rel_error: Option<f64>,
    /// The physical eq. 16 window: the real tool's speed where it starts and at the end (the arm's
    /// momentum there is what the impulse does not account for), m/s.
    pub admittance_hand_start_speed_mps: Option<f64>,
    pub admittance_hand_end_speed_mps: Option<f64>,
    /// Force limit: loop f's threshold (N; none when off), and over the last `settle_window_s`
    /// the object's force on the slave and the hand's on the master (both from the arm
    /// simulators), N.
    pub force_limit_threshold_n: Option<f64>,
    pub force_limit_slave_contact_end_n: Option<f64>,
    pub force_limit_master_hand_end_n: Option<f64>,
    /// RMS difference between loop b's two wrench estimates (torque vs pose), master, N.
    pub master_wrench_pose_vs_torque_rms_n: f64,
}

fn rms_diff(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    rms(a.iter().zip(b).map(|(p, q)| (p - q).norm()))
}

fn peak(a: &[Vector3<f64>]) -> f64 {
    a.iter().map(|v| v.norm()).fold(0.0, f64::max)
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
    m.master_force_rms_n = rms(m_force.iter().map(|f| f.norm()));
    c.master_wrench_pose_vs_torque_rms_n = rms_diff(&v3(tr, "m_west_torque"), &v3(tr, "m_west_pose"));
    if tr.has("s_real_x") {
        // the slave in the master's frame (registration, scale, clutch offset)
        let s_real = crate::frames::slave_in_master(tr, cfg, "s_real");
        let s_sim = crate::frames::slave_in_master(tr, cfg, "s_sim");
        // while clutched the master moves on its own: not a teleoperation error
        let clutched = |p: &str| tr.has(&format!("{p}_clutched")).then(|| tr.col(&format!("{p}_clutched")));
        let (mc, sc) = (clutched("m"), clutched("s"));
        let on = |k: &usize| mc.as_ref().is_none_or(|c| c[*k] == 0.0) && sc.as_ref().is_none_or(|c| c[*k] == 0.0);
        let engaged =
            |a: &[Vector3<f64>], b: &[Vector3<f64>]| rms((0..a.len()).filter(on).map(|k| (a[k] - b[k]).norm()));
        m.teleop_error_rms_m = Some(engaged(&s_sim, &m_sim));
        m.slave_real_error_rms_m = Some(engaged(&s_real, &m_real));
        m.slave_force_peak_n = Some(peak(&v3(tr, "s_force")));
        if tr.has("s_contact_x") {
            // the object's force on the slave, in the teleoperation frame, against the force
            // the master's joint controller resists the operator with (the same sign in the paper's
            // figures once the slave's controller force is inverted)
            let r = cfg.slave.registration.pose().r.inverse();
            let contact: Vec<Vector3<f64>> = v3(tr, "s_contact").iter().map(|f| r * f).collect();
            // the master's force as loop b estimates it (the quasi-static controller force, or
            // minus the observer's external force) and, from the arm simulator, minus the hand's
            let shown = match (cfg.loops.b.wrench, crate::series::v3_if(tr, "m_west_obs")) {
                (station::config::WrenchEstimate::Observer, Some(w)) => w.iter().map(|w| -w).collect(),
                _ => m_force.clone(),
            };
            let fidelity = |f: &[Vector3<f64>]| {
                let pairs: Vec<(Vector3<f64>, Vector3<f64>)> =
                    contact.iter().zip(f).filter(|(c, _)| c.norm() > 0.5).map(|(c, f)| (*c, *f)).collect();
                let err = rms(pairs.iter().map(|(c, f)| (f - c).norm()));
                (pairs.len(), (!pairs.is_empty()).then(|| err / rms(pairs.iter().map(|(c, _)| c.norm()))))
            };
            m.slave_contact_force_peak_n = Some(peak(&contact));
            if tr.has("s_tool_vx") {
                let (vx, vy, vz) = (tr.col("s_tool_vx"), tr.col("s_tool_vy"), tr.col("s_tool_vz"));
                let v: Vec<Vector3<f64>> = (0..vx.len()).map(|k| Vector3::new(vx[k], vy[k], vz[k])).collect();
                // the object's normal in the slave's base frame, as the rig placed it (a zero normal, which
                // a validated configuration cannot give, fits nothing)
                let normal = setup::rig::slave_object_normal(scenario, cfg).unwrap_or_else(|_| Vector3::zeros());
                let fit = crate::contact::stiffness(&v3(tr, "s_contact"), &v3(tr, "s_tool"), &v, &normal);
                m.slave_contact_stiffness_n_per_m = fit.map(|f| f.stiffness_n_per_m);
                m.slave_contact_stiffness_r2 = fit.map(|f| f.r2);
            }
            let (n, rel) = fidelity(&shown);
            m.contact_samples = Some(n);
            m.force_fidelity_rel_error = rel;
            if let Some(hand) = crate::series::v3_if(tr, "m_hand") {
                let r = cfg.master.registration.pose().r.inverse();
                m.force_fidelity_hand_rel_error = fidelity(&hand.iter().map(|h| -(r * h)).collect::<Vec<_>>()).1;
            }
        }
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
        // joint controller balances (minus the controller's own force on the arm), along the gap;
        // on a PD joint controller, against its spring's part (the D term's share taken out)
        let d_term = crate::joint_damping::d_term_force(tr, cfg, "m");
        let spring: Vec<Vector3<f64>> = match &d_term {
            Some(d) => m_force.iter().zip(d).map(|(f, d)| f + d).collect(),
            None => m_force.clone(),
        };
        let limited = tr.col("m_sim_limited");
        let fit = |force: &[Vector3<f64>]| {
            let f: Vec<f64> = force.iter().map(|v| -v.dot(&g)).collect();
            let fmax = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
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
            (if sxx > 0.0 { sxy / sxx } else { f64::NAN }, n, skipped)
        };
        let (measured, n, skipped) = fit(&spring);
        if d_term.is_some() {
            c.admittance_pd_torque = Some(fit(&m_force).0);
        }
        let predicted = cfg.loops.b.admittance_lin;
        m.measured_admittance_m_per_s_per_n = Some(measured);
        m.predicted_admittance_m_per_s_per_n = Some(predicted);
        c.admittance_samples = Some(n);
        c.admittance_samples_velocity_limited = Some(skipped);
        c.admittance_rel_error = Some((measured - predicted).abs() / predicted);
        if tr.has("m_hand_impulse_x") && tr.len() > 2 {
            let gb = cfg.master.registration.pose().r * g;
            let imp = v3(tr, "m_hand_impulse");
            let (vx, vy, vz) = (tr.col("m_tool_vx"), tr.col("m_tool_vy"), tr.col("m_tool_vz"));
            let tool_v = |k: usize| Vector3::new(vx[k], vy[k], vz[k]).dot(&gb);
            let k0 = limited.iter().rposition(|l| *l > 0.0).map_or(0, |k| k + 1).min(tr.len() - 1);
            let n = tr.len() - 1;
            let gap = |k: usize| (m_sim[k] - m_real[k]).dot(&g);
            let impulse = (imp[n] - imp[k0]).dot(&gb);
            m.measured_admittance_hand_m_per_s_per_n = Some((gap(n) - gap(k0)) / impulse);
            c.admittance_hand_start_speed_mps = Some(tool_v(k0).abs());
            c.admittance_hand_end_speed_mps = Some(tool_v(n).abs());
        }
    }
    if scenario == Scenario::Backdrive && tr.has("m_hand_x") && tr.has("m_tool_vx") {
        let (mut b, mut f2, mut axes) = (0.0, 0.0, 0);
        for a in ["x", "y"] {
            let (f, v) = (tr.col(&format!("m_hand_{a}")), tr.col(&format!("m_tool_v{a}")));
            let n = f.len() as f64;
            let (mf, mv) = (f.iter().sum::<f64>() / n, v.iter().sum::<f64>() / n);
            let sxy: f64 = f.iter().zip(&v).map(|(f, v)| (f - mf) * (v - mv)).sum();
            let sxx: f64 = v.iter().map(|v| (v - mv).powi(2)).sum();
            if sxx > 0.0 {
                b += sxy / sxx;
                axes += 1;
            }
            f2 += f.iter().map(|f| f * f).sum::<f64>() / n;
        }
        m.backdrive_damping_n_s_per_m = (axes > 0).then(|| b / axes as f64);
        m.backdrive_hand_force_rms_n = Some(f2.sqrt());
    }
    if scenario == Scenario::ForceLimit && tr.has("s_contact_x") {
        let w = ((sc.settle_window_s * cfg.rate_hz).round() as usize).clamp(1, tr.len());
        let end = |xs: &[Vector3<f64>]| xs[xs.len() - w..].iter().map(|v| v.norm()).sum::<f64>() / w as f64;
        c.force_limit_threshold_n = (cfg.loops.f.threshold_n > 0.0).then_some(cfg.loops.f.threshold_n);
        c.force_limit_slave_contact_end_n = Some(end(&v3(tr, "s_contact")));
        c.force_limit_master_hand_end_n = Some(end(&v3(tr, "m_hand")));
    }
    if scenario == Scenario::Stiffness {
        let a = axis("scenario.stiffness_axis", &sc.stiffness_axis).expect("validated");
        let ai = ["x", "y", "z"].iter().position(|n| *n == sc.stiffness_axis).expect("validated");
        let w = ((sc.settle_window_s * cfg.rate_hz).round() as usize).clamp(1, tr.len());
        let s_sim = crate::frames::slave_in_master(tr, cfg, "s_sim");
        let range = tr.len() - w..tr.len();
        let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
        let f_m = mean(&range.clone().map(|k| -m_force[k].dot(&a)).collect::<Vec<_>>());
        // with motion scaling s the master's spring pulls toward the slave's pose over s
        let gap = mean(&range.clone().map(|k| (m_sim[k] - s_sim[k]).dot(&a)).collect::<Vec<_>>());
        if tr.has("s_contact_x") {
            // the object's force on the slave against the master's: with motion scale s and
            // both stations' springs Ke, position-position renders f_s = s f_m
            let r = cfg.slave.registration.pose().r.inverse();
            let contact = v3(tr, "s_contact");
            let f_s = mean(&range.map(|k| -(r * contact[k]).dot(&a)).collect::<Vec<_>>());
            c.stiffness_slave_contact_force_n = Some(f_s);
        }
        let measured = f_m / gap;
        // eq. 20: Kp,a w_a² / (𝒦p w_b²) on this axis
        let predicted = cfg.loops.coupling_stiffness()[ai];
        m.measured_stiffness_n_per_m = Some(measured);
        m.predicted_stiffness_n_per_m = Some(predicted);
        c.stiffness_master_force_n = Some(f_m);
        c.stiffness_applied_force_n = Some(sc.stiffness_force_n);
        c.stiffness_sim_gap_m = Some(gap);
        c.stiffness_rel_error = Some((measured - predicted).abs() / predicted);
    }
    (m, c)
}
