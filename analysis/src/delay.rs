//! What a delay does to the operator, from a run's trace: the issue-20 figures. Pure.
//!
//! Everything here is measured on the arm simulators' ground truth (the hand's force on the
//! master, the real tools' positions and velocities), not on what the stations estimate. The
//! model quantities (the master's delay estimate, its local model's blend, plane work and drag)
//! are reported beside them as what they are.

use crate::series::{rms, v3};
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use station::trace::Trace;

/// Free motion, as the issue measures it: t in [5, 30] s, before the slave meets the object.
pub const FREE_MOTION_S: [f64; 2] = [5.0, 30.0];
/// The master is at rest below this tool speed, m/s.
pub const REST_SPEED_MPS: f64 = 0.005;
/// ... within this long after the operator lets go, s.
pub const REST_WITHIN_S: f64 = 2.0;

#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct DelayFigures {
    /// Free motion (`FREE_MOTION_S`): the RMS of the hand's force on the master (the
    /// simulator's), N, and the RMS distance of the slave's real tool from the master's real
    /// tool `L` earlier (`L` the one-way delay to the slave that the run configured: the
    /// channel's latency, plus the compose link's; the slave in the master's frame), m. `None` without a hand script that moves, or without a slave.
    pub free_hand_force_rms_n: Option<f64>,
    pub free_aligned_error_rms_m: Option<f64>,
    /// After the first `2 ramp_s`: the share of rows with either station's engagement cap on.
    pub cap_share_after_two_ramps: f64,
    /// The master's local model of the slave (models, not truth): the share of rows it was on,
    /// its own measurement of the one-way delay at the end (ms), the work its planes' motion did
    /// on the operator (J), and its drag model at the end (N·s/m).
    pub delay_on_share: f64,
    pub master_delay_estimate_ms: Option<f64>,
    pub model_work_j: f64,
    pub model_damping_n_s_per_m: Option<f64>,
    /// The range guard (`teleop.delay.guard`): the share of rows it had handed `direct` or
    /// `predicted` to the mediated model, and when it first did (s).
    #[serde(default)]
    pub guard_share: f64,
    #[serde(default)]
    pub guard_first_s: Option<f64>,
    /// The master's round trip to the slave and the slave's clock offset as the master measured
    /// them from the echoes at the end (ms; `station::round_trip`): the round trip is the
    /// stamps' plus a period each side, the offset the slave's clock less the master's.
    #[serde(default)]
    pub master_rtt_ms: Option<f64>,
    #[serde(default)]
    pub master_clock_offset_ms: Option<f64>,
    /// `scenario.release_windows` (the `release` scenario): what the master did each time the
    /// operator let go.
    #[serde(default)]
    pub releases: Vec<Release>,
}

#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct Release {
    pub from_s: f64,
    pub to_s: f64,
    /// The master's real tool speed when the hand let go, m/s.
    pub speed_at_release_mps: f64,
    /// From the release to the last row of the window above `REST_SPEED_MPS`, s (0: at rest
    /// from the start; the window's length if it never came to rest).
    pub rest_after_s: f64,
    /// The largest speed from `REST_WITHIN_S` after the release to the window's end, m/s.
    pub max_speed_after_mps: f64,
    /// `rest_after_s <= REST_WITHIN_S`.
    pub at_rest_in_time: bool,
}

/// The one-way delay to the slave that a run configured, s: the in-process (or per-process)
/// channel's latency plus `link_ms`, a network link's configured delay (compose; 0 elsewhere).
pub fn configured_lag_s(cfg: &TeleopConfig, link_ms: f64) -> f64 {
    (cfg.channel.to_slave.latency_ms + link_ms) / 1e3
}

fn last(tr: &Trace, name: &str) -> Option<f64> {
    tr.has(name).then(|| tr.col(name).last().copied()).flatten()
}

/// `lag_s`: the configured one-way delay to the slave (`configured_lag_s`), by which the
/// aligned error shifts the master.
pub fn figures(tr: &Trace, cfg: &TeleopConfig, lag_s: f64, releases: &[[f64; 2]]) -> DelayFigures {
    let mut f = DelayFigures::default();
    if tr.is_empty() {
        return f;
    }
    let t = tr.col("t");
    let free = |k: &usize| t[*k] >= FREE_MOTION_S[0] && t[*k] <= FREE_MOTION_S[1];
    if tr.has("m_hand_x") {
        let hand = v3(tr, "m_hand");
        if (0..t.len()).any(|k| free(&k)) {
            f.free_hand_force_rms_n = Some(rms((0..t.len()).filter(free).map(|k| hand[k].norm())));
        }
    }
    if tr.has("s_real_x") {
        let lag = lag_s;
        let m_real = v3(tr, "m_real");
        let s_real = crate::frames::slave_in_master(tr, cfg, "s_real");
        let at = |tq: f64| {
            // the master's real tool at time tq, linearly between rows
            let i = t.partition_point(|x| *x < tq);
            match i {
                0 => m_real[0],
                i if i >= t.len() => m_real[t.len() - 1],
                i => {
                    let a = (tq - t[i - 1]) / (t[i] - t[i - 1]).max(1e-12);
                    m_real[i - 1] * (1.0 - a) + m_real[i] * a
                }
            }
        };
        let rows: Vec<usize> = (0..t.len()).filter(free).collect();
        if !rows.is_empty() {
            f.free_aligned_error_rms_m = Some(rms(rows.iter().map(|k| (s_real[*k] - at(t[*k] - lag)).norm())));
        }
    }
    let after = 2.0 * cfg.supervision.ramp_s;
    let capped = |p: &str| tr.has(&format!("{p}_engage_capped")).then(|| tr.col(&format!("{p}_engage_capped")));
    let (mc, sc) = (capped("m"), capped("s"));
    let late: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= after).collect();
    if !late.is_empty() {
        let on = |c: &Option<Vec<f64>>, k: usize| c.as_ref().is_some_and(|c| c[k] > 0.5);
        f.cap_share_after_two_ramps =
            late.iter().filter(|k| on(&mc, **k) || on(&sc, **k)).count() as f64 / late.len() as f64;
    }
    if tr.has("m_delay_on") {
        let on = tr.col("m_delay_on");
        f.delay_on_share = on.iter().filter(|x| **x > 0.5).count() as f64 / on.len() as f64;
        f.master_delay_estimate_ms = last(tr, "m_delay_ms").filter(|d| *d >= 0.0);
        f.model_work_j = last(tr, "m_model_work").unwrap_or(0.0);
        f.model_damping_n_s_per_m = last(tr, "m_model_damping");
    }
    if tr.has("m_rtt_ms") {
        f.master_rtt_ms = last(tr, "m_rtt_ms").filter(|d| *d > -0.5); // -1: no echo yet
        f.master_clock_offset_ms = f.master_rtt_ms.and(last(tr, "m_clock_offset_ms"));
    }
    if tr.has("m_delay_guard") {
        let g = tr.col("m_delay_guard");
        f.guard_share = g.iter().filter(|x| **x > 0.5).count() as f64 / g.len().max(1) as f64;
        f.guard_first_s = g.iter().position(|x| *x > 0.5).map(|k| t[k]);
    }
    if tr.has("m_real_v_x") {
        let v = v3(tr, "m_real_v");
        for [from, to] in releases {
            let rows: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= *from && t[*k] < *to).collect();
            let Some(first) = rows.first() else { continue };
            let moving = rows.iter().rev().find(|k| v[**k].norm() > REST_SPEED_MPS);
            let rest_after_s = moving.map_or(0.0, |k| t[*k] - from);
            let max_after =
                rows.iter().filter(|k| t[**k] >= from + REST_WITHIN_S).map(|k| v[*k].norm()).fold(0.0, f64::max);
            f.releases.push(Release {
                from_s: *from,
                to_s: *to,
                speed_at_release_mps: v[*first].norm(),
                rest_after_s,
                max_speed_after_mps: max_after,
                at_rest_in_time: rest_after_s <= REST_WITHIN_S,
            });
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic trace: the master moving on x at `v(t)`, the slave at the master's position
    /// `lag` earlier plus `err`, a constant hand force, and the master's cap column.
    fn trace(v: impl Fn(f64) -> f64, lag: f64, err: f64, cap_until: f64) -> Trace {
        let names = ["t", "m_real_x", "m_real_y", "m_real_z", "m_real_v_x", "m_real_v_y", "m_real_v_z"]
            .iter()
            .chain(&["m_hand_x", "m_hand_y", "m_hand_z", "s_real_x", "s_real_y", "s_real_z", "m_engage_capped"])
            .map(|s| s.to_string())
            .collect();
        let mut tr = Trace::new(names);
        let (mut x, dt) = (0.0, 0.01);
        let mut hist = vec![];
        for k in 0..6000 {
            let t = k as f64 * dt;
            hist.push(x);
            let back = ((lag / dt).round() as usize).min(k);
            let xs = hist[k - back] + err;
            tr.push(vec![
                t,
                x,
                0.0,
                0.0,
                v(t),
                0.0,
                0.0,
                3.0,
                4.0,
                0.0,
                xs,
                0.0,
                0.0,
                f64::from(u8::from(t < cap_until)),
            ]);
            x += v(t) * dt;
        }
        tr
    }

    #[test]
    fn free_motion_hand_and_aligned_error_on_the_truth() {
        let mut cfg = TeleopConfig::default();
        // 150 ms in the channel and 50 ms on a compose link: 200 ms in all
        cfg.channel.to_slave.latency_ms = 150.0;
        let tr = trace(|t| 0.1 * (t * 0.5).sin(), 0.2, 0.003, 4.5);
        let f = figures(&tr, &cfg, configured_lag_s(&cfg, 50.0), &[]);
        assert!((f.free_hand_force_rms_n.unwrap() - 5.0).abs() < 1e-12);
        // the slave is the master 200 ms late plus 3 mm: aligned, only the 3 mm is left
        assert!((f.free_aligned_error_rms_m.unwrap() - 0.003).abs() < 1e-4, "{:?}", f.free_aligned_error_rms_m);
        // the channel's 150 ms alone (the link's delay forgotten) leaves 50 ms of the motion in it:
        // 0.1 m/s · 0.05 s / √2 = 3.5 mm RMS besides the 3 mm
        let short = figures(&tr, &cfg, configured_lag_s(&cfg, 0.0), &[]).free_aligned_error_rms_m.unwrap();
        assert!(short > 0.0042, "{short}");
        // cap on to 4.5 s, the ramp 2 s: 0.5 s of the 56 s after 4 s
        assert!((f.cap_share_after_two_ramps - 50.0 / 5600.0).abs() < 1e-9, "{}", f.cap_share_after_two_ramps);
    }

    #[test]
    fn a_release_is_at_rest_when_the_speed_stays_low() {
        let cfg = TeleopConfig::default();
        // let go at 15 s: the speed decays to under 5 mm/s 1.2 s later; at 45 s it never does
        let v = |t: f64| {
            if (15.0..20.0).contains(&t) {
                0.04 * (-(t - 15.0) / 0.58).exp()
            } else if (45.0..50.0).contains(&t) {
                0.01
            } else {
                0.04
            }
        };
        let f = figures(&trace(v, 0.0, 0.0, 0.0), &cfg, 0.0, &[[15.0, 20.0], [45.0, 50.0]]);
        let [a, b] = [&f.releases[0], &f.releases[1]];
        assert!(a.at_rest_in_time && (a.rest_after_s - 1.2).abs() < 0.02, "{a:?}");
        assert!((a.speed_at_release_mps - 0.04).abs() < 1e-9 && a.max_speed_after_mps < REST_SPEED_MPS);
        assert!(!b.at_rest_in_time && b.rest_after_s > 4.9 && (b.max_speed_after_mps - 0.01).abs() < 1e-12, "{b:?}");
    }
}
