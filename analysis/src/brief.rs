//! A run's summary as a person reads it at a glance: stable or not and why, the headline
//! figures, and the plot to open first. At most [`MAX_LINES`] lines; the full figures stay in
//! summary.json.

use crate::summary::Summary;
use crate::verdict::Criterion;
use std::fmt::Write;

pub const MAX_LINES: usize = 15;

fn mm(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{:.2} mm", v * 1e3))
}

fn n(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.2} N"))
}

fn pct(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{:.1} %", v * 1e2))
}

/// Three significant digits (an integer as it is).
fn sig3(x: f64) -> String {
    if x == 0.0 || x.fract() == 0.0 && x.abs() < 1e9 {
        return format!("{x:.0}");
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

fn criterion(c: &Criterion) -> String {
    format!("{} {} ({})", c.name, sig3(c.figure), c.bound)
}

/// The verdict's line: every failed criterion with its figure and bound, or, for a stable run,
/// the two that came closest to theirs.
fn why(s: &Summary) -> String {
    let all = s.stability.criteria();
    let failed: Vec<String> = all.iter().filter(|c| !c.holds).map(criterion).collect();
    if !failed.is_empty() {
        return format!("  fails: {}", failed.join("; "));
    }
    if s.physics_faults > 0 {
        return format!("  fails: {} physics faults in the arm simulators", s.physics_faults);
    }
    let mut close: Vec<&Criterion> = all.iter().filter(|c| c.limit.is_some()).collect();
    close.sort_by(|a, b| (b.figure / b.limit.unwrap()).total_cmp(&(a.figure / a.limit.unwrap())));
    let names: Vec<String> = close.iter().take(2).map(|c| criterion(c)).collect();
    format!("  all {} criteria hold; closest to their bounds: {}", all.len(), names.join(", "))
}

/// The short summary, ending with the folder and the plot to open first (`plots`: the files
/// the run wrote, the first of which is the one to open).
pub fn brief(s: &Summary, folder: &str, plots: &[&str]) -> String {
    let mut o = String::new();
    let verdict = match (s.stable, s.interrupted) {
        (true, false) => "STABLE",
        (false, false) => "NOT STABLE",
        (true, true) => "STABLE so far (interrupted)",
        (false, true) => "NOT STABLE (interrupted)",
    };
    let _ = writeln!(
        o,
        "{} ({}), {:.1} s at {:.0} Hz, channel {} ms ± {} ms, loss {}: {verdict}",
        s.scenario, s.driver, s.duration_s, s.rate_hz, s.latency_ms, s.jitter_ms, s.loss
    );
    let _ = writeln!(o, "{}", why(s));
    let m = &s.metrics;
    let _ = writeln!(
        o,
        "teleop error (s.s. − m.s.) RMS {}; slave real less master real RMS {}",
        mm(m.teleop_error_rms_m),
        mm(m.slave_real_error_rms_m)
    );
    let k = match (m.slave_contact_stiffness_n_per_m, m.slave_contact_stiffness_r2) {
        (Some(k), Some(r2)) => format!(" (force over depth: {k:.0} N/m, R² {r2:.2})"),
        _ => String::new(),
    };
    let _ = writeln!(
        o,
        "forces: master peak {}, slave peak {}, slave's contact peak {}{k}",
        n(Some(m.master_force_peak_n)),
        n(m.slave_force_peak_n),
        n(m.slave_contact_force_peak_n)
    );
    let d = |x: &crate::summary::NetDirection| {
        let old = if x.too_old > 0 { format!(", {} too old (absent)", x.too_old) } else { String::new() };
        format!(
            "{} delivered of {} sent ({:.0} Hz), age p50 {:.0} / p99 {:.0} / max {:.0} ms{old}",
            x.delivered, x.sent, x.received_hz, x.pose_age_ms_p50, x.pose_age_ms_p99, x.pose_age_ms_max
        )
    };
    let net = &s.network;
    if net.master_to_slave.sent + net.slave_to_master.sent > 0 {
        let _ = writeln!(
            o,
            "poses: master → slave {}, slave → master {}",
            d(&net.master_to_slave),
            d(&net.slave_to_master)
        );
    }
    let guarded: Vec<String> = s
        .arms
        .iter()
        .filter(|a| {
            a.setpoints_stale + a.setpoints_limited + a.setpoints_refused + a.watchdog_holds + a.setpoints_withheld > 0
        })
        .map(|a| {
            format!(
                "{}: {} stale refused, {} limited, {} malformed, {} watchdog holds, {} withheld while overloaded",
                a.arm,
                a.setpoints_stale,
                a.setpoints_limited,
                a.setpoints_refused,
                a.watchdog_holds,
                a.setpoints_withheld
            )
        })
        .collect();
    if !guarded.is_empty() {
        let _ = writeln!(
            o,
            "arm setpoints of {} received: {}",
            s.arms.iter().map(|a| a.setpoints_received).sum::<u64>(),
            guarded.join("; ")
        );
    }
    if let Some(f) = s.forces.iter().find(|f| f.station == "master" && f.phase == "free") {
        let _ = writeln!(
            o,
            "master's hand-force estimate, relative error: observer {}, quasi-static {}",
            pct(f.observer_rel_error),
            pct(f.torque_rel_error)
        );
    }
    if let (Some(k), Some(p)) = (m.measured_stiffness_n_per_m, m.predicted_stiffness_n_per_m) {
        let _ = writeln!(o, "stiffness (eq. 20): measured {k:.1} N/m, predicted {p:.1} N/m");
    }
    if let (Some(a), Some(p)) = (m.measured_admittance_m_per_s_per_n, m.predicted_admittance_m_per_s_per_n) {
        let _ = writeln!(o, "admittance (eq. 16): measured {a:.4} m/s/N, predicted {p:.4} m/s/N");
    }
    let c = &s.checks;
    if let (Some(t), Some(e)) = (c.force_limit_threshold_n, c.force_limit_slave_contact_end_n) {
        let _ = writeln!(o, "force limit {t:.2} N: the slave's contact force at the end {e:.2} N");
    }
    if let Some(f) = m.fixture_deviation_max_m {
        let _ = writeln!(o, "fixture: largest deviation {}", mm(Some(f)));
    }
    let first = plots.first().map_or(String::new(), |p| format!(": open {p} first"));
    let _ = writeln!(o, "wrote {folder}{first} (every figure in summary.json; --json prints it)");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stable teleop run's figures (those of the main job, in virtual time).
    fn summary() -> Summary {
        let mut m = crate::metrics::Metrics {
            teleop_error_rms_m: Some(0.00342),
            master_force_peak_n: 4.1,
            ..Default::default()
        };
        m.slave_force_peak_n = Some(3.8);
        let mut st = crate::verdict::Stability {
            finite: true,
            traced_rows: 6000,
            max_joint_speed_ratio: 0.41,
            oscillation_windows: 240,
            oscillation_judgeable: true,
            oscillation_max_m: 0.0012,
            separation_max_m: 0.021,
            excursion_max_m: 0.12,
            ..Default::default()
        };
        st.energy.ports_returned_max_j = 0.012;
        let dir = crate::summary::NetDirection {
            sent: 5999,
            received: 5999,
            delivered: 5994,
            received_hz: 99.98,
            pose_age_ms_p50: 12.1,
            pose_age_ms_p99: 25.0,
            pose_age_ms_max: 31.0,
            ..Default::default()
        };
        Summary {
            scenario: "teleop".into(),
            driver: setup::Driver::Processes,
            duration_s: 60.0,
            rate_hz: 100.0,
            latency_ms: 0.0,
            jitter_ms: 0.0,
            loss: 0.0,
            seed: 1,
            stable: st.stable(),
            interrupted: false,
            metrics: m,
            timing: Default::default(),
            stability: st,
            checks: Default::default(),
            loop_b: Default::default(),
            forces: vec![],
            delay: Default::default(),
            contact: None,
            network: crate::summary::Network { master_to_slave: dir, slave_to_master: dir },
            arms: vec![],
            physics_faults: 0,
            link: None,
            faults: None,
            clutch: None,
        }
    }

    #[test]
    fn a_stable_run_in_at_most_fifteen_lines_with_its_folder_last() {
        let s = summary();
        let b = brief(&s, "runs/x", &["positions_forces.png", "forces_estimated.png"]);
        let lines: Vec<&str> = b.lines().collect();
        assert!(lines.len() <= MAX_LINES, "{b}");
        assert!(lines[0].ends_with(": STABLE"), "{b}");
        assert!(lines[1].starts_with("  all 10 criteria hold; closest to their bounds: "), "{b}");
        assert!(lines.last().unwrap().starts_with("wrote runs/x: open positions_forces.png first"), "{b}");
        assert!(b.contains("teleop error (s.s. − m.s.) RMS 3.42 mm"), "{b}");
        assert!(
            b.contains("poses: master → slave 5994 delivered of 5999 sent (100 Hz), age p50 12 / p99 25 / max 31 ms"),
            "{b}"
        );
        // the closest: the separation (0.021 of 0.05) and the joint speed (0.41 of 1)
        assert_eq!(lines[1], "  all 10 criteria hold; closest to their bounds: separation m 0.0210 (< 0.05), joint speed / limit 0.410 (<= 1)");
    }

    #[test]
    fn an_unstable_run_names_each_failed_criterion_with_its_figure_and_bound() {
        let mut s = summary();
        s.stability.energy.ports_returned_max_j = 2.8;
        s.stability.oscillation_max_m = 0.0071;
        s.stable = s.stability.stable();
        assert!(!s.stable);
        let b = brief(&s, "runs/x", &[]);
        assert!(b.lines().next().unwrap().ends_with(": NOT STABLE"), "{b}");
        let why = b.lines().nth(1).unwrap();
        assert_eq!(why, "  fails: oscillation m 0.00710 (< 0.005); energy handed back J 2.80 (< 0.1)");
    }
}
