//! A run's folder: summary.json, trace.csv, config.toml and the plots.

use crate::plot::{self, Series};
use analysis::summary::Summary;
use anyhow::{bail, Context, Result};
use setup::config::TeleopConfig;
use setup::rig::Scenario;
use station::trace::Trace;
use std::path::Path;

pub fn write_outputs(
    dir: &Path,
    scenario: Scenario,
    cfg: &TeleopConfig,
    trace: &Trace,
    summary: &Summary,
) -> Result<()> {
    let json = serde_json::to_string_pretty(summary)?;
    std::fs::write(dir.join("summary.json"), json + "\n").context("writing summary.json")?;
    trace.write_csv(&dir.join("trace.csv")).context("writing trace.csv")?;
    std::fs::write(dir.join("config.toml"), cfg.to_toml()).context("writing config.toml")?;
    // the slave drawn in the master's frame when the two differ (scale, registration, clutch)
    let mapped = !analysis::frames::identity(trace, cfg);
    let shown = if mapped { analysis::frames::for_plots(trace, cfg) } else { trace.clone() };
    let trace = &shown;
    let title = format!(
        "{} ({}), {} Hz, latency {} ms: stable = {}{}",
        scenario.name(),
        summary.driver,
        cfg.rate_hz,
        cfg.channel.to_slave.latency_ms,
        summary.stable,
        if mapped { format!(" (s.s., s.r. in the master's frame: / s = {})", cfg.teleop.scale) } else { String::new() }
    );
    let fixture = (scenario == Scenario::Fixture).then(|| {
        let c = &cfg.loops.c;
        c.line_xyz
    });
    plot::experiment(trace, &dir.join("positions_forces.png"), &title, fixture)?;
    crate::estimates_plot::plot(trace, cfg, &dir.join("forces_estimated.png"), &title)?;
    match scenario {
        Scenario::Admittance => plot_admittance(dir, cfg, trace, summary)?,
        Scenario::Stiffness => plot_stiffness(dir, cfg, trace, summary)?,
        Scenario::ForceLimit => plot_force_limit(dir, cfg, trace, summary)?,
        _ => {}
    }
    Ok(())
}

fn plot_admittance(dir: &Path, cfg: &TeleopConfig, tr: &Trace, s: &Summary) -> Result<()> {
    let a = &cfg.scenario.admittance_axis;
    let dt = 1.0 / cfg.rate_hz;
    let sim = tr.col(&format!("m_sim_{a}"));
    let real_v = tr.col(&format!("m_real_v_{a}"));
    let f = tr.col(&format!("m_force_{a}"));
    let pts: Vec<(f64, f64)> =
        (0..sim.len().saturating_sub(1)).map(|k| (-f[k], (sim[k + 1] - sim[k]) / dt - real_v[k])).collect();
    let fmax = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    let kp = cfg.loops.b.admittance_lin;
    let pred = vec![(-fmax, -fmax * kp), (fmax, fmax * kp)];
    let title = format!(
        "eq. 16 along {a}: measured {:.5} vs predicted {:.5} m/(s N)",
        s.metrics.measured_admittance_m_per_s_per_n.unwrap_or(f64::NAN),
        kp
    );
    let gap = vec![
        plot::series(tr, &format!("m_sim_{a}"), "m.s.", plot::MS, 1.0),
        plot::series(tr, &format!("m_real_{a}"), "m.r.", plot::MR, 1.0),
    ];
    let panels = vec![
        (
            "relative velocity vs balanced force".to_string(),
            "force the joint controller balances [N]",
            "v(m.s.) - v(m.r.) [m/s]".to_string(),
            vec![
                Series { label: "measured".into(), color: plot::MR, width: 3, points: pts },
                Series { label: "predicted: Kp".into(), color: plot::VF, width: 2, points: pred },
            ],
        ),
        ("gap closing".to_string(), "time [s]", format!("{a} [m]"), gap),
    ];
    Ok(plot::panels(&dir.join("admittance.png"), &title, 2, &panels)?)
}

/// The four tools' positions along axis `a`: m.r., m.s., s.s., s.r.
fn four_tools(tr: &Trace, a: &str) -> Vec<Series> {
    vec![
        plot::series(tr, &format!("m_real_{a}"), "m.r.", plot::MR, 1.0),
        plot::series(tr, &format!("m_sim_{a}"), "m.s.", plot::MS, 1.0),
        plot::series(tr, &format!("s_sim_{a}"), "s.s.", plot::SS, 1.0),
        plot::series(tr, &format!("s_real_{a}"), "s.r.", plot::SR, 1.0),
    ]
}

fn plot_stiffness(dir: &Path, cfg: &TeleopConfig, tr: &Trace, s: &Summary) -> Result<()> {
    let a = &cfg.scenario.stiffness_axis;
    let pos = four_tools(tr, a);
    let force = vec![
        plot::series(tr, &format!("m_force_{a}"), "master", plot::MR, -1.0),
        plot::series(tr, &format!("s_force_{a}"), "slave", plot::SR, 1.0),
    ];
    let title = format!(
        "eq. 20 along {a}: Ke measured {:.1} vs predicted {:.1} N/m",
        s.metrics.measured_stiffness_n_per_m.unwrap_or(f64::NAN),
        s.metrics.predicted_stiffness_n_per_m.unwrap_or(f64::NAN)
    );
    let panels = vec![
        ("series springs: positions".to_string(), "time [s]", format!("{a} [m]"), pos),
        ("balanced forces".to_string(), "time [s]", format!("f{a} [N]"), force),
    ];
    Ok(plot::panels(&dir.join("stiffness.png"), &title, 2, &panels)?)
}

/// force_limit.png: the object's force on the slave (the arm simulator's) against loop f's
/// threshold, loop f's estimate, and the operator's push on the master.
fn plot_force_limit(dir: &Path, cfg: &TeleopConfig, tr: &Trace, s: &Summary) -> Result<()> {
    let t = tr.col("t");
    let norm = |p: &str| -> Vec<(f64, f64)> {
        let v = analysis::series::v3(tr, p);
        t.iter().zip(&v).map(|(a, b)| (*a, b.norm())).collect()
    };
    let end = *t.last().unwrap_or(&0.0);
    let mut forces = vec![
        Series { label: "object on s.r. (simulator)".into(), color: plot::SR, width: 2, points: norm("s_contact") },
        Series { label: "hand on m.r. (simulator)".into(), color: plot::MR, width: 2, points: norm("m_hand") },
    ];
    if tr.has("s_flimit_force") {
        forces.push(plot::series(tr, "s_flimit_force", "loop f estimate", plot::SS, 1.0));
    }
    let limit = cfg.loops.f.threshold_n;
    if limit > 0.0 {
        forces.push(Series {
            label: "threshold".into(),
            color: plot::VF,
            width: 1,
            points: vec![(0.0, limit), (end, limit)],
        });
        forces.push(Series {
            label: "1.1 x threshold".into(),
            color: plot::VF,
            width: 1,
            points: vec![(0.0, 1.1 * limit), (end, 1.1 * limit)],
        });
    }
    let a = &cfg.scenario.stiffness_axis;
    let pos = four_tools(tr, a);
    let title = format!(
        "force limit {}: contact peak {:.2} N, push {:.1} N",
        if limit > 0.0 { format!("{limit} N") } else { "off".into() },
        s.metrics.slave_contact_force_peak_n.unwrap_or(f64::NAN),
        cfg.scenario.force_limit_push * cfg.scenario.force_limit_n
    );
    let panels = vec![
        ("forces [N]".to_string(), "time [s]", "|f| [N]".to_string(), forces),
        ("positions along the push".to_string(), "time [s]", format!("{a} [m]"), pos),
    ];
    Ok(plot::panels(&dir.join("force_limit.png"), &title, 2, &panels)?)
}

/// A trace written as CSV (trace.csv, a process's `<name>.csv`), read back. A process killed
/// while writing leaves at most one torn row per kill: up to three are skipped (and named).
pub fn read_csv(path: &Path) -> Result<Trace> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap_or_default().split(',').map(|s| s.to_string()).collect();
    let mut tr = Trace::new(names);
    let mut torn = Vec::new();
    for (i, l) in lines.enumerate() {
        let row: Result<Vec<f64>, _> = l.split(',').map(|v| v.parse::<f64>()).collect();
        match row {
            Ok(row) if row.len() == tr.names.len() => tr.push(row),
            // a process killed while writing leaves at most one torn row per kill
            _ => torn.push(i + 2),
        }
    }
    if torn.len() > 3 {
        bail!(
            "{}: {} lines are not rows of {} numbers (first: line {})",
            path.display(),
            torn.len(),
            tr.names.len(),
            torn[0]
        );
    }
    if !torn.is_empty() {
        eprintln!("[teleop] {}: skipped torn rows {torn:?} (a process killed while writing)", path.display());
    }
    Ok(tr)
}
