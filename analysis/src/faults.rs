//! What a fault did, from the merged trace: how far the slave's real tool moved while its
//! station was cut off (from the slave arm's own record, which goes on whether or not its
//! station is alive), how fast the slave's simulated tool went when loop a engaged again
//! (against the re-engagement cap), and how well the pair followed afterwards.

use crate::series::v3_if;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use station::trace::Trace;

/// A fault's window in run time: from when it started to when it was over (the link healed, the
/// service started again, the router restarted).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Fault {
    pub kind: String,
    pub start_s: f64,
    pub end_s: f64,
}

impl Fault {
    pub fn new(kind: &str, start_s: f64, end_s: f64) -> Self {
        Self { kind: kind.into(), start_s, end_s }
    }
}

/// When the slave arm's last setpoint came, from `from` on: its watchdog's first hold (the
/// merged trace's `s_held`) less the watchdog's timeout. (The station's own trace is no clock for
/// this: a killed station loses its last second of rows.)
pub fn arm_left_alone(tr: &Trace, from: f64, timeout_s: f64) -> Option<f64> {
    if !tr.has("s_held") {
        return None;
    }
    let (t, held) = (tr.col("t"), tr.col("s_held"));
    (0..t.len()).find(|k| t[*k] >= from && held[*k] > 0.5).map(|k| t[k] - timeout_s)
}

/// The longest gap of more than 0.1 s in a trace's rows starting within 5 s of `from`:
/// (last row before, first row after).
pub fn gap(tr: &Trace, from: f64) -> Option<(f64, f64)> {
    if !tr.has("t") {
        return None;
    }
    let t = tr.col("t");
    (1..t.len())
        .filter(|k| t[*k - 1] >= from - 0.05 && t[*k - 1] <= from + 5.0 && t[*k] - t[*k - 1] > 0.1)
        .max_by(|a, b| (t[*a] - t[*a - 1]).total_cmp(&(t[*b] - t[*b - 1])))
        .map(|k| (t[k - 1], t[k]))
}

/// Time allowed for the slave to stop after its peer goes quiet: the peer timeout plus 0.5 s.
pub const STOP_ALLOWANCE_S: f64 = 0.5;

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FaultFigures {
    #[serde(flatten)]
    pub fault: Fault,
    /// Largest distance of the slave's real tool from where it was at the fault's start, over
    /// the fault (its stopping included), m.
    pub slave_real_motion_max_m: f64,
    /// The same from `peer_timeout_s + 0.5 s` after the start (once stopped), m; `None` when the
    /// fault was shorter.
    pub slave_real_motion_stopped_m: Option<f64>,
    /// When loop a was active again on the slave after the fault, s.
    pub rejoin_s: Option<f64>,
    /// Largest speed of the slave's simulated tool over the re-engagement ramp, m/s: from the
    /// slave station's own trace, over 10 cycles, 0.1 s (the merged trace samples it on the master's
    /// cycles, and a difference across two slave steps there reads as twice the speed).
    pub rejoin_sim_speed_max_mps: Option<f64>,
    pub speed_cap_mps: f64,
    /// RMS distance between the two simulated tools from the ramp's end, for up to 10 s, m.
    pub teleop_error_after_rms_m: Option<f64>,
    /// The same from 2 s after the rejoin, for up to 10 s, and over the 10 s before the fault
    /// (the pair's usual level), m (the slave in the master's frame: registration, scale and
    /// clutch offset).
    pub teleop_error_after_2s_rms_m: Option<f64>,
    pub teleop_error_before_rms_m: Option<f64>,
    /// The master's force (its joint controller's at the tool, what the operator feels) at its
    /// peak over the 10 s before the fault, and from the fault on for up to 10 s after it, N.
    #[serde(default)]
    pub master_force_peak_before_n: Option<f64>,
    #[serde(default)]
    pub master_force_peak_after_n: Option<f64>,
}

fn max_from(t: &[f64], p: &[Vector3<f64>], from: f64, to: f64) -> Option<f64> {
    let k0 = t.iter().position(|v| *v >= from)?;
    let p0 = p[k0];
    Some((k0..t.len()).take_while(|k| t[*k] <= to).map(|k| (p[k] - p0).norm()).fold(0.0, f64::max))
}

/// Speed over `w` rows of a trace's `prefix` position, at each row's time.
pub fn speeds(tr: &Trace, prefix: &str, w: usize) -> Vec<(f64, f64)> {
    let (Some(p), true) = (v3_if(tr, prefix), tr.has("t")) else { return Vec::new() };
    let t = tr.col("t");
    (w..t.len()).filter(|k| t[*k] > t[k - w]).map(|k| (t[k], (p[k] - p[k - w]).norm() / (t[k] - t[k - w]))).collect()
}

/// Each fault's figures from the merged trace `tr` and the slave station's own trace `slave`.
pub fn figures(
    faults: &[Fault],
    tr: &Trace,
    slave: &Trace,
    cfg: &setup::config::TeleopConfig,
    duration_s: f64,
) -> Vec<FaultFigures> {
    let sup = &cfg.supervision;
    let t = tr.col("t");
    let sim_speed = speeds(slave, "s_sim", 10);
    let tool = v3_if(tr, "s_tool");
    let s_sim = tr.has("s_sim_x").then(|| crate::frames::slave_in_master(tr, cfg, "s_sim"));
    let m_sim = v3_if(tr, "m_sim");
    let m_force = v3_if(tr, "m_force");
    let force_peak = |a: f64, b: f64| {
        let f = m_force.as_ref()?;
        let ks: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= a && t[*k] <= b).collect();
        (!ks.is_empty()).then(|| ks.iter().map(|k| f[*k].norm()).fold(0.0, f64::max))
    };
    let rms_between = |a: f64, b: f64| {
        let (s, m) = (s_sim.as_ref()?, m_sim.as_ref()?);
        let e: Vec<f64> = (0..t.len()).filter(|k| t[*k] >= a && t[*k] <= b).map(|k| (s[k] - m[k]).norm()).collect();
        (!e.is_empty()).then(|| (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt())
    };
    // the slave station's own rows: the merged trace keeps a dead station's last row
    let (st, active) = (slave.col("t"), slave.has("s_peer_active").then(|| slave.col("s_peer_active")));
    faults
        .iter()
        .map(|f| {
            let motion = |from: f64| tool.as_ref().and_then(|p| max_from(&t, p, from, f.end_s));
            let stopped_from = f.start_s + sup.peer_timeout_s + STOP_ALLOWANCE_S;
            let rejoin_s =
                active.as_ref().and_then(|a| (0..st.len()).find(|k| st[*k] >= f.end_s && a[*k] > 0.5).map(|k| st[k]));
            let speed = rejoin_s.map(|r| {
                sim_speed.iter().filter(|(ts, _)| *ts > r && *ts <= r + sup.ramp_s).map(|p| p.1).fold(0.0, f64::max)
            });
            let after = rejoin_s.and_then(|r| rms_between(r + sup.ramp_s, (r + sup.ramp_s + 10.0).min(duration_s)));
            let after_2s = rejoin_s.and_then(|r| rms_between(r + 2.0, (r + 12.0).min(duration_s)));
            FaultFigures {
                fault: f.clone(),
                slave_real_motion_max_m: motion(f.start_s).unwrap_or(f64::NAN),
                slave_real_motion_stopped_m: (stopped_from < f.end_s).then(|| motion(stopped_from)).flatten(),
                rejoin_s,
                rejoin_sim_speed_max_mps: speed,
                speed_cap_mps: sup.ramp_max_speed,
                teleop_error_after_rms_m: after,
                teleop_error_after_2s_rms_m: after_2s,
                teleop_error_before_rms_m: rms_between(f.start_s - 10.0, f.start_s),
                master_force_peak_before_n: force_peak(f.start_s - 10.0, f.start_s),
                master_force_peak_after_n: force_peak(f.start_s, (f.end_s + 10.0).min(duration_s)),
            }
        })
        .collect()
}

/// How long a slave station held (`Overloaded`: its host could not keep up), and how far its
/// real tool moved meanwhile, from where it was as each hold began (the slave arm's own record,
/// the merged trace's `s_tool`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Held {
    pub seconds: f64,
    pub windows: usize,
    /// The largest such motion over the holds, m (`None`: it never held, or no arm record).
    pub slave_motion_max_m: Option<f64>,
}

/// [`Held`] from the slave station's own rows (`slave`, its mode) and the merged trace `tr`.
pub fn held(slave: &Trace, tr: &Trace) -> Held {
    let w = crate::fault_matrix::holds(slave, f64::NEG_INFINITY, f64::INFINITY);
    let tool = v3_if(tr, "s_tool");
    let t = if tr.has("t") { tr.col("t") } else { Vec::new() };
    let motion = tool.and_then(|p| w.iter().filter_map(|(a, b)| max_from(&t, &p, *a, *b)).reduce(f64::max));
    Held { seconds: w.iter().map(|(a, b)| b - a).sum(), windows: w.len(), slave_motion_max_m: motion }
}

/// The scripted clutch windows as the slave station lived them: from its first clutched row
/// (the command's arrival) to its first row released again.
pub fn clutch_windows(script: &[[f64; 2]], slave: &Trace) -> Vec<Fault> {
    let (t, c) = (slave.col("t"), slave.col("s_clutched"));
    script
        .iter()
        .map(|[on, off]| {
            let start = (0..t.len()).find(|k| t[*k] >= *on && c[*k] > 0.5).map_or(*on, |k| t[k]);
            let end = (0..t.len()).find(|k| t[*k] >= off.max(start) && c[*k] < 0.5).map_or(*off, |k| t[k]);
            Fault::new("clutch", start, end)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_gap_after_a_fault_is_when_it_acted() {
        // rows every 10 ms, a 0.15 s hiccup at 20.0, the process dead from 20.6 to 22.5
        let mut tr = Trace::new(vec!["t".into()]);
        let mut t = 19.0;
        while t < 25.0 {
            tr.push(vec![t]);
            t += if (19.995..20.005).contains(&t) {
                0.15
            } else if (20.595..20.605).contains(&t) {
                1.9
            } else {
                0.01
            };
        }
        let (a, b) = gap(&tr, 20.0).unwrap();
        assert!((a - 20.6).abs() < 0.01 && (b - 22.5).abs() < 0.01, "{a} {b}");
        assert_eq!(gap(&tr, 23.0), None);
    }

    /// Two holds (1.0-1.5 s, 3.0-3.2 s); the slave's tool drifts 2 mm in the first and 7 mm in
    /// the second, and 50 mm outside them (moving freely, which does not count).
    #[test]
    fn held_sums_the_holds_and_measures_the_tool_within_them() {
        let mut slave = Trace::new(vec!["t".into(), "s_mode".into()]);
        let mut tr = Trace::new(["t", "s_tool_x", "s_tool_y", "s_tool_z"].map(String::from).to_vec());
        let mut x = 0.0;
        for k in 0..400 {
            let t = k as f64 * 0.01;
            let (first, second) = ((1.0..1.5).contains(&t), (3.0..3.2).contains(&t));
            slave.push(vec![t, if first || second { 4.0 } else { 1.0 }]);
            x += if first {
                0.002 / 50.0
            } else if second {
                0.007 / 20.0
            } else {
                0.05 / 330.0
            };
            tr.push(vec![t, x, 0.0, 0.0]);
        }
        let h = held(&slave, &tr);
        assert_eq!(h.windows, 2);
        assert!((h.seconds - 0.7).abs() < 0.011, "{h:?}");
        let m = h.slave_motion_max_m.unwrap();
        assert!((m - 0.007).abs() < 0.0005, "the second hold's 7 mm: {h:?}");
        // the control: a run that never held
        let mut calm = Trace::new(vec!["t".into(), "s_mode".into()]);
        calm.push(vec![0.0, 1.0]);
        assert_eq!(held(&calm, &tr), Held::default());
    }
}
