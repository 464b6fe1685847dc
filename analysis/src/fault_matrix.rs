//! The fault matrix (`teleop faults`): each fault's figures against issue 36's bounds, and the
//! tables. The slave's motion comes from the slave arm simulator's own record (ground truth: it
//! goes on whether its station is frozen or not); the re-engagement speed and the master's force
//! from the stations' traces ([`crate::faults::figures`]).

use crate::faults::FaultFigures;
use serde::{Deserialize, Serialize};
use station::trace::Trace;

/// What a fault may do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// The slave's real tool from where it was when the fault began, while it lasts, m: 5 mm at
    /// 100 Hz, 2 mm at 1 kHz.
    pub frozen_m: f64,
    /// The same once stopped (from the peer timeout + 0.5 s on), m.
    pub stopped_m: f64,
    /// The master's force from the fault on, above its peak over the 10 s before, N.
    pub force_rise_n: f64,
}

impl Bounds {
    pub fn at(rate_hz: f64) -> Self {
        Self { frozen_m: if rate_hz >= 500.0 { 0.002 } else { 0.005 }, stopped_m: 0.001, force_rise_n: 2.0 }
    }
}

/// One fault of one run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// `motion` (the circle) or `contact` (the stiffness push).
    pub situation: String,
    pub rate_hz: f64,
    pub run: String,
    pub fault: String,
    pub start_s: f64,
    pub end_s: f64,
    /// The slave's real tool, largest distance from where it was at the start, to the end (a
    /// load: from where each of its station's holds began, to its end), m.
    pub slave_moved_m: Option<f64>,
    /// The same from the peer timeout + 0.5 s after the start (faults longer than that), m.
    pub slave_moved_stopped_m: Option<f64>,
    /// How long the slave station was `Overloaded` (held) in the holds that overlap the fault or
    /// the second after it, s (whole holds: a station's trace has no rows while it is frozen).
    pub slave_held_s: f64,
    /// The slave's simulated tool, fastest over the re-engagement ramp after the fault, m/s
    /// (reported: the slave may move as fast as the master does, and close the gap at the cap).
    pub rejoin_speed_mps: Option<f64>,
    /// How fast the gap between the two simulated tools (the slave in the master's frame) closed
    /// at most over the ramp, m/s: what the cap bounds ([`closing_speed`]).
    pub rejoin_closing_mps: Option<f64>,
    pub speed_cap_mps: f64,
    /// The master's force (its station's estimate at the tool): its peak over [`BEFORE_S`] before
    /// the fault, and from the fault's start to `after_s` after its end, N.
    pub master_force_before_n: Option<f64>,
    pub master_force_after_n: Option<f64>,
    /// The bounds this row missed (empty: met).
    pub misses: Vec<String>,
}

/// A run's own figures: the verdict and the arm's and the trace's counters.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRow {
    pub situation: String,
    pub rate_hz: f64,
    pub run: String,
    pub stable: bool,
    pub energy_returned_j: f64,
    /// Setpoints the slave arm refused as stale, and limited in their step.
    pub slave_arm_stale: u64,
    pub slave_arm_limited: u64,
    /// The slave arm's watchdog holds (no fresh setpoint within its timeout).
    pub slave_arm_holds: u64,
    pub overloaded_cycles: u64,
    pub trace_rows_dropped: u64,
    /// Processes that exited with a failure (not the launcher's stop).
    pub failed: Vec<String>,
}

/// Largest distance of an arm's tool (`tool_x..z` of its own trace) from where it was at `from`
/// (its last row then), over its rows in `[from, to]` and the first row after: a frozen arm
/// simulator has no rows while frozen, and its first row after shows where it went.
pub fn arm_motion(arm: &Trace, from: f64, to: f64) -> Option<f64> {
    let d = distance(arm, from, from, to);
    (!d.is_empty()).then(|| d.iter().map(|p| p.1).fold(0.0, f64::max))
}

/// An arm's tool distance (m) from where it was at `origin` (its last row at or before it), at
/// each of its rows in `[a, b]` and at the first row after `b`.
pub fn distance(arm: &Trace, origin: f64, a: f64, b: f64) -> Vec<(f64, f64)> {
    if !(arm.has("t") && arm.has("tool_x")) {
        return Vec::new();
    }
    let t = arm.col("t");
    let p = crate::series::v3(arm, "tool");
    let Some(k0) = t.iter().rposition(|v| *v <= origin).or_else(|| t.iter().position(|v| *v >= origin)) else {
        return Vec::new();
    };
    let after = t.iter().position(|v| *v > b);
    (0..t.len())
        .filter(|k| (t[*k] >= a && t[*k] <= b) || Some(*k) == after)
        .map(|k| (t[k], (p[k] - p[k0]).norm()))
        .collect()
}

/// What a fault is, for its bounds: the pair cut apart (a process or the link frozen: the
/// slave holds within `frozen_m` of where it was), or the host loaded (the pair may go on; while
/// the slave station is `Overloaded` it holds within `frozen_m` of where it began to hold).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    Cut,
    Load,
}

/// Where a run's rows come from: the merged trace (the master's force, `m_force`), the slave
/// station's own rows (its mode), the slave arm's own record (its tool).
pub struct Traces<'a> {
    pub merged: &'a Trace,
    pub slave: &'a Trace,
    pub arm: &'a Trace,
}

/// The slave station's `Overloaded` windows (`s_mode` = 4) that overlap `[a, b]`.
pub fn holds(slave: &Trace, a: f64, b: f64) -> Vec<(f64, f64)> {
    if !(slave.has("t") && slave.has("s_mode")) {
        return Vec::new();
    }
    let (t, m) = (slave.col("t"), slave.col("s_mode"));
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<f64> = None;
    for k in 0..t.len() {
        let held = (m[k] - 4.0).abs() < 0.5;
        match (held, open) {
            (true, None) => open = Some(t[k]),
            (false, Some(s)) => {
                out.push((s, t[k]));
                open = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(e)) = (open, t.last()) {
        out.push((s, *e));
    }
    out.retain(|(s, e)| *e >= a && *s <= b);
    out
}

fn force_peak(tr: &Trace, a: f64, b: f64) -> Option<f64> {
    let f = crate::series::v3_if(tr, "m_force")?;
    let t = tr.col("t");
    (0..t.len()).filter(|k| t[*k] >= a && t[*k] <= b).map(|k| f[k].norm()).reduce(f64::max)
}

/// A change of the master's offset by more than this from one row to the next is a re-index (a
/// washout moves it by half the master's tool speed: 0.2 mm a row at 0.04 m/s and 100 Hz), m.
pub const OFFSET_TAKE_M: f64 = 0.001;

/// The fastest change of the gap between the simulated tools (`s_sim` in the master's frame less
/// `m_sim`) over `[a, b]` of the merged trace, as 0.1 s differences (10 rows at 100 Hz, 100 at
/// 1 kHz: `rows`), m/s.
pub fn closing_speed(tr: &Trace, cfg: &setup::config::TeleopConfig, a: f64, b: f64, rows: usize) -> Option<f64> {
    if !(tr.has("s_sim_x") && tr.has("m_sim_x")) {
        return None;
    }
    let (t, s, m) = (tr.col("t"), crate::frames::slave_in_master(tr, cfg, "s_sim"), crate::series::v3(tr, "m_sim"));
    // the master's re-index moves the frame at once: a window over it is no closing
    let offset = crate::series::v3_if(tr, "m_offset");
    let take = |k: usize| offset.as_ref().is_some_and(|o| k > 0 && (o[k] - o[k - 1]).norm() > OFFSET_TAKE_M);
    (rows..t.len())
        .filter(|k| t[*k] > a && t[*k] <= b && t[*k] > t[k - rows])
        .filter(|k| !(k - rows + 1..=*k).any(take))
        .map(|k| ((s[k] - m[k]) - (s[k - rows] - m[k - rows])).norm() / (t[k] - t[k - rows]))
        .reduce(f64::max)
}

/// The rejoin's speed is a 0.1 s difference of the slave station's traced positions: at the cap
/// it reads the cap to within rounding, so the bound is the cap plus this share (1 %).
pub const SPEED_TOLERANCE: f64 = 1.01;

/// The window before a fault in which the master's force is its reference, s.
pub const BEFORE_S: f64 = 5.0;

/// A fault's row from its figures (the rejoin's speed), the run's traces, the bounds at
/// `rate_hz`; `after_s`: how long after the fault the master's force is watched.
#[allow(clippy::too_many_arguments)]
pub fn row(
    situation: &str,
    rate_hz: f64,
    run: &str,
    class: Class,
    f: &FaultFigures,
    closing_mps: Option<f64>,
    tr: &Traces,
    stop_after_s: f64,
    after_s: f64,
) -> Row {
    let b = Bounds::at(rate_hz);
    let (start, end) = (f.fault.start_s, f.fault.end_s);
    let windows = holds(tr.slave, start, end + 1.0);
    let held_s = windows.iter().map(|(a, e)| e - a).sum::<f64>().max(0.0); // (an empty sum is -0)
    let (moved, stopped) = match class {
        Class::Cut => {
            let stopped_from = start + stop_after_s;
            // once stopped: only where the arm ran then, rows of its own less than 0.1 s apart (a
            // frozen arm simulator has none, and its first row after holds the whole of its motion)
            let rows_then = tr.arm.has("t") && {
                let t = tr.arm.col("t");
                (1..t.len()).any(|k| t[k] >= stopped_from && t[k] <= end && t[k] - t[k - 1] < 0.1)
            };
            let stopped = (stopped_from < end && rows_then).then(|| arm_motion(tr.arm, stopped_from, end)).flatten();
            (arm_motion(tr.arm, start, end), stopped)
        }
        // from each hold's start: the pair teleoperates while the station keeps up
        Class::Load => (windows.iter().filter_map(|(a, e)| arm_motion(tr.arm, *a, *e)).reduce(f64::max), None),
    };
    let mut misses = Vec::new();
    match moved {
        Some(m) if m > b.frozen_m => misses.push(format!("slave moved {:.1} mm > {:.0}", m * 1e3, b.frozen_m * 1e3)),
        None if class == Class::Cut => misses.push("no arm record over the fault".into()),
        _ => {}
    }
    if let Some(s) = stopped.filter(|s| *s > b.stopped_m) {
        misses.push(format!("{:.1} mm once stopped > {:.0}", s * 1e3, b.stopped_m * 1e3));
    }
    if let Some(v) = closing_mps.filter(|v| *v > f.speed_cap_mps * SPEED_TOLERANCE) {
        misses.push(format!("rejoin closes at {v:.3} m/s > cap {:.3}", f.speed_cap_mps));
    }
    let (before, after) = (force_peak(tr.merged, start - BEFORE_S, start), force_peak(tr.merged, start, end + after_s));
    if let (Some(a), Some(p)) = (before, after) {
        if p > a + b.force_rise_n {
            misses.push(format!("master force {p:.1} N > {a:.1} + {:.0}", b.force_rise_n));
        }
    }
    Row {
        situation: situation.into(),
        rate_hz,
        run: run.into(),
        fault: f.fault.kind.clone(),
        start_s: start,
        end_s: end,
        slave_moved_m: moved,
        slave_moved_stopped_m: stopped,
        slave_held_s: held_s,
        rejoin_speed_mps: f.rejoin_sim_speed_max_mps,
        rejoin_closing_mps: closing_mps,
        speed_cap_mps: f.speed_cap_mps,
        master_force_before_n: before,
        master_force_after_n: after,
        misses,
    }
}

fn mm(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:.2}", v * 1e3))
}

fn num(v: Option<f64>, d: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.d$}"))
}

/// faults.md: every fault, then every run.
pub fn table(rows: &[Row], runs: &[RunRow]) -> String {
    let mut s = String::from(
        "| situation | rate | fault | slave moved (mm) | once stopped (mm) | held (s) | rejoin: slave speed, closing (m/s) | master force before / after (N) | met |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} Hz | {} | {} | {} | {:.2} | {}, {} (cap {:.2}) | {} / {} | {} |\n",
            r.situation,
            r.rate_hz,
            r.fault,
            mm(r.slave_moved_m),
            mm(r.slave_moved_stopped_m),
            r.slave_held_s,
            num(r.rejoin_speed_mps, 3),
            num(r.rejoin_closing_mps, 3),
            r.speed_cap_mps,
            num(r.master_force_before_n, 2),
            num(r.master_force_after_n, 2),
            if r.misses.is_empty() { "yes".to_string() } else { format!("**no**: {}", r.misses.join("; ")) }
        );
    }
    s += "\n| situation | rate | run | stable | energy back (J) | stale refused | limited | watchdog holds | overloaded cycles | trace rows dropped | failed |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in runs {
        s += &format!(
            "| {} | {} Hz | {} | {} | {:.3} | {} | {} | {} | {} | {} | {} |\n",
            r.situation,
            r.rate_hz,
            r.run,
            if r.stable { "yes" } else { "**no**" },
            r.energy_returned_j,
            r.slave_arm_stale,
            r.slave_arm_limited,
            r.slave_arm_holds,
            r.overloaded_cycles,
            r.trace_rows_dropped,
            if r.failed.is_empty() { "–".to_string() } else { r.failed.join(", ") }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::Fault;

    /// Rows every 10 ms: the tool moves along x at `step_m` a row from t = 5 s on; the master's
    /// force is `before` N to 5 s and `after` N after; the slave station holds
    /// (`Overloaded`) from 5.2 to 5.5 s.
    fn run(step_m: f64, before: f64, after: f64) -> Trace {
        let names = ["t", "tool_x", "tool_y", "tool_z", "m_force_x", "m_force_y", "m_force_z", "s_mode"];
        let mut tr = Trace::new(names.map(String::from).to_vec());
        for k in 0..1000 {
            let t = k as f64 * 0.01;
            let x = if t > 5.0 { (t - 5.0) * 100.0 * step_m } else { 0.0 };
            let mode = if (5.195..5.495).contains(&t) { 4.0 } else { 2.0 };
            tr.push(vec![t, x, 0.0, 0.0, if t < 5.005 { before } else { after }, 0.0, 0.0, mode]);
        }
        tr
    }

    fn figures(speed: f64) -> FaultFigures {
        FaultFigures {
            fault: Fault::new("freeze", 5.0, 6.0),
            slave_real_motion_max_m: 0.0,
            slave_real_motion_stopped_m: None,
            rejoin_s: Some(6.1),
            rejoin_sim_speed_max_mps: Some(speed),
            speed_cap_mps: 0.05,
            teleop_error_after_rms_m: None,
            teleop_error_after_2s_rms_m: None,
            teleop_error_before_rms_m: None,
            master_force_peak_before_n: None,
            master_force_peak_after_n: None,
        }
    }

    fn traces(tr: &Trace) -> Traces<'_> {
        Traces { merged: tr, slave: tr, arm: tr }
    }

    #[test]
    fn a_row_meets_its_bounds_or_names_each_miss() {
        // 0.01 mm a row: 1 mm over the 1 s fault (and the first row after), 0.45 mm from 5.55 s
        // on; force 1.5 N, then 2 N
        let tr = run(1e-5, 1.5, 2.0);
        let r = row("motion", 100.0, "r", Class::Cut, &figures(0.04), Some(0.04), &traces(&tr), 0.55, 3.0);
        assert!((r.slave_moved_m.unwrap() - 1.01e-3).abs() < 1e-9, "{:?}", r.slave_moved_m);
        assert!((r.slave_moved_stopped_m.unwrap() - 0.46e-3).abs() < 1e-9);
        assert!((r.slave_held_s - 0.3).abs() < 0.011, "{}", r.slave_held_s);
        assert!(r.misses.is_empty(), "{:?}", r.misses);
        // control: 10 mm over the fault (5 at 100 Hz, 2 at 1 kHz), too fast a rejoin, a force rise of 3.1 N
        let tr = run(1e-4, 1.5, 4.6);
        let r = row("motion", 1000.0, "r", Class::Cut, &figures(0.06), Some(0.06), &traces(&tr), 0.55, 3.0);
        assert_eq!(r.misses.len(), 4, "{:?}", r.misses);
        assert!(r.misses[0].starts_with("slave moved 10.1 mm > 2"), "{:?}", r.misses);
        assert!(table(&[r], &[]).contains("**no**: slave moved 10.1 mm"));
    }

    #[test]
    fn under_load_only_the_holds_count() {
        // 0.1 mm a row: 10 mm over the fault, but 3 mm within the hold (5.2-5.5 s): met at 100 Hz
        let tr = run(1e-4, 1.5, 1.5);
        let r = row("motion", 100.0, "r", Class::Load, &figures(0.04), Some(0.04), &traces(&tr), 0.55, 3.0);
        assert!((r.slave_moved_m.unwrap() - 3e-3).abs() < 1.1e-4, "{:?}", r.slave_moved_m);
        assert!(r.misses.is_empty(), "{:?}", r.misses);
        // control: the same as a cut, 10 mm
        let r = row("motion", 100.0, "r", Class::Cut, &figures(0.04), Some(0.04), &traces(&tr), 0.55, 3.0);
        assert!(r.misses[0].starts_with("slave moved 10.1 mm > 5"), "{:?}", r.misses);
    }
}
