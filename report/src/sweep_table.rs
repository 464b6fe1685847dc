//! A sweep's outputs: `sweep.csv` (one row per point), `sweep.md` (the same as a table) and
//! `sweep.png` (against latency; one line per `--vary` combination and seed, unstable points
//! marked). The metric columns are [`analysis::metrics::FIGURES`], each declared once.

use crate::plot::{PlotError, Series, PALETTE};
use analysis::metrics::FIGURES;
use analysis::sweep::Row;
use anyhow::{Context, Result};
use setup::grid::SweepRequest;
use std::fmt::Write as _;

fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

fn vary_label(r: &Row) -> String {
    r.vary.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ")
}

/// Every release of a `release` run at rest in time (`None`: no release in the run).
fn releases_at_rest(r: &Row) -> Option<bool> {
    (!r.delay.releases.is_empty()).then(|| r.delay.releases.iter().all(|x| x.at_rest_in_time))
}

fn release_rest_max(r: &Row) -> Option<f64> {
    r.delay.releases.iter().map(|x| x.rest_after_s).reduce(f64::max)
}

fn grid_label(req: &SweepRequest) -> String {
    let j = if req.jitter_frac.is_empty() {
        format!("jitter {:?} ms", req.jitter_ms)
    } else {
        format!("jitter {:?} × latency", req.jitter_frac)
    };
    format!("{j}, loss {:?}", req.losses)
}

pub fn csv(rows: &[Row]) -> String {
    let keys: Vec<String> = rows.first().map(|r| r.vary.iter().map(|(k, _)| k.clone()).collect()).unwrap_or_default();
    let mut s = String::from("latency_ms,jitter_ms,loss,seed");
    for k in &keys {
        let _ = write!(s, ",{k}");
    }
    s.push_str(",stable,ports_returned_max_j,channel_generated_j,oscillation_max_m");
    for f in FIGURES {
        let _ = write!(s, ",{}", f.key);
    }
    s.push_str(",free_hand_force_rms_n,free_aligned_error_rms_m,cap_share_after_two_ramps,delay_on_share,releases_at_rest,release_rest_max_s");
    s.push_str(",contact_rms_error_rel,contact_felt_over_applied,contact_aligned_rms_error_rel,contact_aligned_felt_over_applied,contact_first_peak_over_steady,contact_settle_s");
    s.push_str(",master_delay_estimate_ms,master_rtt_ms,m2s_received_hz,m2s_delivered,m2s_pose_age_p50_ms,m2s_pose_age_p99_ms,m2s_pose_age_max_ms,s2m_pose_age_p99_ms");
    s.push_str(",dir\n");
    for r in rows {
        let _ = write!(s, "{},{},{},{}", r.latency_ms, r.jitter_ms, r.loss, r.seed);
        for (_, v) in &r.vary {
            let _ = write!(s, ",{v}");
        }
        let _ = write!(
            s,
            ",{},{:.6},{:.6},{:.6}",
            r.stable, r.ports_returned_max_j, r.channel_generated_j, r.oscillation_max_m
        );
        for f in FIGURES {
            let v = (f.get)(&r.metrics).unwrap_or(f64::NAN);
            let _ = write!(s, ",{v:.0$}", f.digits);
        }
        let d = &r.delay;
        let opt = |v: Option<f64>| v.map_or("".to_string(), |v| format!("{v:.6}"));
        let _ = write!(
            s,
            ",{},{},{:.4},{:.4},{},{}",
            opt(d.free_hand_force_rms_n),
            opt(d.free_aligned_error_rms_m),
            d.cap_share_after_two_ramps,
            d.delay_on_share,
            releases_at_rest(r).map_or("".into(), |b| b.to_string()),
            opt(release_rest_max(r)),
        );
        let c = r.contact.clone().unwrap_or_default();
        let _ = write!(
            s,
            ",{},{},{},{},{},{}",
            opt(c.rms_error_rel),
            opt(c.felt_over_applied),
            opt(c.aligned_rms_error_rel),
            opt(c.aligned_felt_over_applied),
            opt(c.first_peak_over_steady),
            opt(c.settle_s)
        );
        let (m2s, s2m) = (&r.network.master_to_slave, &r.network.slave_to_master);
        let _ = write!(
            s,
            ",{},{},{:.2},{},{:.2},{:.2},{:.2},{:.2}",
            opt(d.master_delay_estimate_ms),
            opt(d.master_rtt_ms),
            m2s.received_hz,
            m2s.delivered,
            m2s.pose_age_ms_p50,
            m2s.pose_age_ms_p99,
            m2s.pose_age_ms_max,
            s2m.pose_age_ms_p99,
        );
        let _ = writeln!(s, ",{}", r.dir);
    }
    s
}

pub fn markdown(req: &SweepRequest, rows: &[Row]) -> String {
    let mut s = format!("# sweep: {} ({}), {}\n\n", req.base.scenario.name(), req.driver.name(), grid_label(req));
    s.push_str(
        "| latency ms | jitter ms | loss | seed | settings | stable | returned J | channel J | oscillation mm |",
    );
    for f in FIGURES {
        let _ = write!(s, " {} ({}) |", f.label, f.unit);
    }
    s.push_str(" free hand RMS (N) | free aligned error (mm) | cap after 2 ramps | released at rest |");
    s.push_str(
        " measured delay (ms) | m→s received (Hz) | m→s pose age p50 / p99 / max (ms) | s→m pose age p99 (ms) |",
    );
    s.push_str(" contact: error / felt÷applied / first peak÷steady / settled (s) |");
    s.push_str("\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    s.push_str(&"---|".repeat(FIGURES.len()));
    s.push('\n');
    for r in rows {
        let _ = write!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.latency_ms,
            r.jitter_ms,
            r.loss,
            r.seed,
            vary_label(r),
            if r.stable { "yes" } else { "**no**" },
            num(r.ports_returned_max_j, 3),
            num(r.channel_generated_j, 2),
            num(r.oscillation_max_m * 1e3, 2),
        );
        for f in FIGURES {
            let _ = write!(s, " {} |", num((f.get)(&r.metrics).unwrap_or(f64::NAN) * f.scale, 3));
        }
        let d = &r.delay;
        let _ = write!(
            s,
            " {} | {} | {} | {} |",
            num(d.free_hand_force_rms_n.unwrap_or(f64::NAN), 2),
            num(d.free_aligned_error_rms_m.unwrap_or(f64::NAN) * 1e3, 1),
            num(d.cap_share_after_two_ramps, 3),
            releases_at_rest(r).map_or("-", |b| if b { "yes" } else { "**no**" }),
        );
        let (m2s, s2m) = (&r.network.master_to_slave, &r.network.slave_to_master);
        let _ = write!(
            s,
            " {} | {} | {} / {} / {} | {} |",
            num(d.master_delay_estimate_ms.unwrap_or(f64::NAN), 0),
            num(m2s.received_hz, 1),
            num(m2s.pose_age_ms_p50, 0),
            num(m2s.pose_age_ms_p99, 0),
            num(m2s.pose_age_ms_max, 0),
            num(s2m.pose_age_ms_p99, 0),
        );
        let c = r.contact.clone().unwrap_or_default();
        let f = |v: Option<f64>, d: usize| num(v.unwrap_or(f64::NAN), d);
        let _ = write!(
            s,
            " {} / {} / {} / {} |",
            f(c.rms_error_rel, 2),
            f(c.felt_over_applied, 2),
            f(c.first_peak_over_steady, 2),
            f(c.settle_s, 1)
        );
        s.push('\n');
    }
    s
}

pub fn plot(req: &SweepRequest, rows: &[Row], path: &std::path::Path) -> Result<(), PlotError> {
    let mut groups: Vec<(String, Vec<&Row>)> = Vec::new();
    for r in rows {
        let label = format!("{} seed {}", vary_label(r), r.seed).trim().to_string();
        match groups.iter_mut().find(|(l, _)| *l == label) {
            Some((_, g)) => g.push(r),
            None => groups.push((label, vec![r])),
        }
    }
    let metric = |f: &dyn Fn(&Row) -> f64| -> Vec<Series> {
        let mut out = Vec::new();
        for (i, (label, g)) in groups.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            out.push(Series {
                label: label.clone(),
                color,
                width: 2,
                points: g.iter().map(|r| (r.latency_ms, f(r))).collect(),
            });
            let bad: Vec<(f64, f64)> = g.iter().filter(|r| !r.stable).map(|r| (r.latency_ms, f(r))).collect();
            if !bad.is_empty() {
                out.push(Series { label: format!("{label}: unstable"), color, width: 0, points: bad });
            }
        }
        out
    };
    let x = "one-way latency [ms]";
    let mut panels = vec![
        (
            "energy handed back at the ports (log10)".to_string(),
            x,
            "log10 J".to_string(),
            metric(&|r| r.ports_returned_max_j.max(1e-6).log10()),
        ),
        ("largest oscillation of a tool".to_string(), x, "mm".to_string(), metric(&|r| r.oscillation_max_m * 1e3)),
    ];
    for f in FIGURES.iter().filter(|f| f.plot) {
        let get = |r: &Row| (f.get)(&r.metrics).unwrap_or(f64::NAN) * f.scale;
        panels.push((f.label.to_string(), x, f.unit.to_string(), metric(&get)));
    }
    if rows.iter().any(|r| r.contact.as_ref().is_some_and(|c| c.samples > 0)) {
        let c = |r: &Row| r.contact.clone().unwrap_or_default();
        panels.push((
            "in contact: mean felt / mean applied (1: transparent)".to_string(),
            x,
            "ratio".to_string(),
            metric(&|r| c(r).felt_over_applied.unwrap_or(f64::NAN)),
        ));
        panels.push((
            "in contact: RMS(felt − applied) / RMS applied".to_string(),
            x,
            "ratio".to_string(),
            metric(&|r| c(r).rms_error_rel.unwrap_or(f64::NAN)),
        ));
    }
    let title =
        format!("sweep: {} ({}), {}; crosses: unstable", req.base.scenario.name(), req.driver.name(), grid_label(req));
    crate::plot::panels(path, &title, 2, &panels)
}

pub fn write(req: &SweepRequest, rows: &[Row]) -> Result<()> {
    let d = &req.out;
    std::fs::write(d.join("sweep.csv"), csv(rows)).with_context(|| format!("writing {}/sweep.csv", d.display()))?;
    let md = markdown(req, rows);
    std::fs::write(d.join("sweep.md"), &md).with_context(|| format!("writing {}/sweep.md", d.display()))?;
    plot(req, rows, &d.join("sweep.png"))?;
    println!("{md}");
    Ok(())
}
