//! The stability verdict: energy at the ports, bounds on the tools, oscillation and growth over
//! the whole run, and nothing non-finite anywhere. Each part is reported in summary.json.
//!
//! - **Energy** (a passivity observer on the run's own forces and velocities, as the arm
//!   simulator records them): the operator port (the hand's force on the master's tool times
//!   the tool's velocity), the environment port (the object's force on the slave's tool times
//!   its velocity) and the channel (the stations' `pc_*` columns, `station::passivity`). A
//!   passive teleoperator can hand back at most what it stores: `ports_returned_max_j`, the
//!   largest drop of the ports' summed energy less what the arms and loop a's spring hold,
//!   below its running maximum, must stay under [`Stability::MAX_RETURNED_J`].
//! - **Bounds**: every tool within [`Stability::MAX_EXCURSION_M`] of the teleoperation origin,
//!   each simulated tool within [`Stability::MAX_SEPARATION_M`] of its real tool and of its peer
//!   (while both loops a are on and the engagement ramp is over).
//! - **Oscillation**: the RMS of each tool's (real and simulated) distance from its own moving
//!   average over `hand.period_s / 8`, per 1 s window (the operator's circles leave ~2 mm). The
//!   real tool's is judged on the arm simulator's own record (`*_tool_*`, base frame) where the
//!   trace has it: it is live while a station is dead, whose own columns the merge holds at their
//!   last value and which a restarted station writes in a teleoperation frame taken anew (a
//!   32 mm step once, judged as a 6.2 mm oscillation). The RMS about a moving average does not
//!   depend on the frame.
//! - **Growth**, anywhere in the run: three windows rising in a row up to 3× the run's median
//!   (and over 2 m/s², 40 % of the limit, or 3 mm).
//! - **Finite**: every column of the trace but the fixture deviation (NaN without a fixture), and
//!   no cycle whose controller output was not finite (the simulated robot would hold it).

use crate::series::{percentile, v3};
pub use energy::{Energy, STALE_PERIODS};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use station::trace::Trace;

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Stability {
    /// Every traced value is finite (fixture deviation aside).
    pub finite: bool,
    /// Cycles whose controller output was not finite.
    pub nonfinite_cycles: usize,
    /// Rows of the trace with the master's real tool in them: a run with none proves nothing.
    pub traced_rows: usize,
    /// Largest |qr_dot_i| / URDF velocity limit over both real arms (must stay ≤ 1).
    pub max_joint_speed_ratio: f64,
    /// Largest RMS real-tool acceleration over 1 s windows, m/s².
    pub max_tool_accel_rms_mps2: f64,
    /// Largest windowed oscillation of a tool, m, and which tool.
    pub oscillation_max_m: f64,
    pub oscillation_tool: String,
    /// How many 1 s windows were judged for oscillation, summed over the tools: none in a trace
    /// long enough to hold one (every row in an engagement's transient) means nothing was
    /// judged, and the run is not stable. (A trace shorter than a window and the moving average's
    /// span, the 1 s `admittance` check, holds none: its oscillation is not judged.)
    #[serde(default)]
    pub oscillation_windows: usize,
    /// Whether the trace is long enough to hold a window.
    #[serde(default)]
    pub oscillation_judgeable: bool,
    /// Farthest any tool went from the teleoperation origin, m.
    pub excursion_max_m: f64,
    /// Largest distance of a simulated tool from its real tool or from its peer, m.
    pub separation_max_m: f64,
    /// Acceleration or oscillation windows rising three in a row to 3× the median, anywhere.
    pub growing_oscillation: bool,
    pub energy: Energy,
}

impl Stability {
    pub const MAX_ACCEL_RMS: f64 = 5.0;
    /// Room for what the model of the storage leaves out (the arms' motion, their joint springs,
    /// the two stations' springs seeing each other delayed): a stable fixture run hands back
    /// 0.03 J; the unstable runs of the delay map 2-20 J.
    pub const MAX_RETURNED_J: f64 = 0.1;
    pub const MAX_OSCILLATION_M: f64 = 0.005;
    pub const MAX_EXCURSION_M: f64 = 0.3;
    pub const MAX_SEPARATION_M: f64 = 0.05;

    pub fn stable(&self) -> bool {
        self.criteria().iter().all(|c| c.holds)
    }

    /// Every criterion of the verdict with its figure and its bound: the one definition
    /// [`Stability::stable`] and the run's short summary both read.
    pub fn criteria(&self) -> Vec<Criterion> {
        let c = |name, figure: f64, bound: String, holds| {
            // the numeric bound after the comparison, where there is one (for "how close")
            let limit = bound.split_whitespace().nth(1).and_then(|b| b.parse::<f64>().ok()).filter(|l| *l > 0.0);
            Criterion { name, figure, bound, limit, holds }
        };
        vec![
            c(
                "non-finite values",
                f64::from(u8::from(!self.finite)) + self.nonfinite_cycles as f64,
                "= 0".into(),
                self.finite && self.nonfinite_cycles == 0,
            ),
            c("traced rows", self.traced_rows as f64, "> 0".into(), self.traced_rows > 0),
            c("joint speed / limit", self.max_joint_speed_ratio, "<= 1".into(), self.max_joint_speed_ratio <= 1.0),
            c(
                "tool accel RMS m/s²",
                self.max_tool_accel_rms_mps2,
                format!("< {}", Self::MAX_ACCEL_RMS),
                self.max_tool_accel_rms_mps2 < Self::MAX_ACCEL_RMS,
            ),
            c(
                "oscillation windows judged",
                self.oscillation_windows as f64,
                "> 0 (a long enough trace)".into(),
                self.oscillation_windows > 0 || !self.oscillation_judgeable,
            ),
            c(
                "oscillation m",
                self.oscillation_max_m,
                format!("< {}", Self::MAX_OSCILLATION_M),
                self.oscillation_max_m < Self::MAX_OSCILLATION_M,
            ),
            c(
                "excursion m",
                self.excursion_max_m,
                format!("< {}", Self::MAX_EXCURSION_M),
                self.excursion_max_m < Self::MAX_EXCURSION_M,
            ),
            c(
                "separation m",
                self.separation_max_m,
                format!("< {}", Self::MAX_SEPARATION_M),
                self.separation_max_m < Self::MAX_SEPARATION_M,
            ),
            c(
                "growing oscillation",
                f64::from(u8::from(self.growing_oscillation)),
                "= 0".into(),
                !self.growing_oscillation,
            ),
            c(
                "energy handed back J",
                self.energy.ports_returned_max_j,
                format!("< {}", Self::MAX_RETURNED_J),
                self.energy.ports_returned_max_j < Self::MAX_RETURNED_J,
            ),
        ]
    }
}

/// One criterion of the stability verdict: its figure in this run, its bound, whether it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    pub name: &'static str,
    pub figure: f64,
    pub bound: String,
    /// The bound's number where it is an upper limit (`< 5`, `<= 1`): `figure / limit` says how
    /// close the run came.
    pub limit: Option<f64>,
    pub holds: bool,
}

fn rms(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        0.0
    } else {
        (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt()
    }
}

/// The rows within a scripted change of the operator's input: from the hand letting go of the
/// master (`m_grasp` 1 → 0) for [`crate::delay::REST_WITHIN_S`], and from its taking the arm
/// again for [`sim_arm::world::REGRASP_S`]. Like the ramp after a change of engagement, a step
/// of the input is a step response, not an oscillation (letting go in contact, the master
/// springs back out of the wall: 4.1 mm RMS about the moving average at 0 ms); the oscillation
/// figures leave these rows out, and `release` judges them by its own, stricter test: at rest
/// (under 5 mm/s) within 2 s (`crate::delay`). Every other bound holds there.
fn scripted_hand(tr: &Trace) -> Vec<bool> {
    if !tr.has("m_grasp") {
        return vec![false; tr.len()];
    }
    let (g, t) = (tr.col("m_grasp"), tr.col("t"));
    let mut until = f64::NEG_INFINITY;
    (0..tr.len())
        .map(|k| {
            if k > 0 && g[k] < g[k - 1] {
                until = t[k] + crate::delay::REST_WITHIN_S;
            }
            if k > 0 && g[k] > g[k - 1] {
                until = t[k] + sim_arm::world::REGRASP_S;
            }
            t[k] <= until
        })
        .collect()
}

/// Three windows rising in a row, the last over 3× the median and over `floor`.
fn grows(ws: &[f64], floor: f64) -> bool {
    let med = percentile(ws, 0.5);
    ws.windows(3).any(|w| w[0] < w[1] && w[1] < w[2] && w[2] > 3.0 * med && w[2] > floor)
}

/// Per row, whether station `p`'s columns are its own (its measurement time within
/// `STALE_PERIODS` periods of the row's): not a row it never wrote, which the merge holds at its
/// last value. All true without the station's `*_meas_t`.
fn fresh_rows(tr: &Trace, cfg: &TeleopConfig, p: &str) -> Vec<bool> {
    let Some(c) = tr.index(&format!("{p}_meas_t")) else { return vec![true; tr.len()] };
    tr.rows.iter().map(|r| r[0] - r[c] <= STALE_PERIODS / cfg.rate_hz).collect()
}

/// RMS of the distance from a centred moving average of `half` samples each side, per window,
/// over the rows whose whole average is `settled` (an average that spans a transient would
/// judge the transient).
fn oscillation(x: &[Vector3<f64>], settled: &[bool], half: usize, win: usize) -> Vec<f64> {
    if x.len() < 2 * half + 1 {
        return Vec::new();
    }
    // unsettled rows before each row, for the window's count
    let before: Vec<usize> = std::iter::once(0)
        .chain(settled.iter().scan(0, |n, s| {
            *n += usize::from(!s);
            Some(*n)
        }))
        .collect();
    let mut sum: Vector3<f64> = x[..2 * half + 1].iter().sum();
    let mut res = Vec::with_capacity(x.len());
    for k in half..x.len() - half {
        if k > half {
            sum += x[k + half] - x[k - half - 1];
        }
        if before[k + half + 1] == before[k - half] {
            res.push((x[k] - sum / (2 * half + 1) as f64).norm());
        }
    }
    res.chunks(win).filter(|c| c.len() * 2 >= win).map(rms).collect()
}

/// Acceleration of the real tool on the arm's own sample times, RMS per window.
fn accel_windows(pos: &[Vector3<f64>], t: &[f64], win: usize) -> Vec<f64> {
    let acc: Vec<f64> = (1..pos.len().saturating_sub(1))
        .filter(|k| t[k + 1] > t[*k] && t[*k] > t[k - 1])
        .map(|k| {
            let v1 = (pos[k] - pos[k - 1]) / (t[k] - t[k - 1]);
            let v2 = (pos[k + 1] - pos[k]) / (t[k + 1] - t[k]);
            ((v2 - v1) / (0.5 * (t[k + 1] - t[k - 1]))).norm()
        })
        .collect();
    acc.chunks(win).filter(|c| c.len() * 2 >= win).map(rms).collect()
}

/// Per row: both stations' loop a on (without `*_peer_active` columns: always), and settled: not
/// within `ramp_s` of a change of engagement, nor while either station's engagement cap is on
/// (`*_engage_capped`; it stays on until loop a's own pull is below the cap) up to `2 ramp_s`. A re-engagement
/// pulls the two simulated tools together at the capped speed, and a loss drops loop a's pull
/// at once (the master's simulated tool steps back onto its real one, the slave brakes into its
/// hold): transients, not oscillations.
fn engagement(tr: &Trace, ramp_s: f64) -> (Vec<bool>, Vec<bool>) {
    let on = |p: &str| {
        let c = format!("{p}_peer_active");
        if tr.has(&c) {
            tr.col(&c).iter().map(|v| *v > 0.0).collect()
        } else {
            vec![true; tr.len()]
        }
    };
    let (m, s, t) = (on("m"), on("s"), tr.col("t"));
    let capped = |p: &str| {
        let c = format!("{p}_engage_capped");
        tr.has(&c).then(|| tr.col(&c))
    };
    let (mc, sc) = (capped("m"), capped("s"));
    let cap_on = |k: usize| [&mc, &sc].iter().any(|c| c.as_ref().is_some_and(|c| c[k] > 0.0));
    let paired = tr.has("s_real_x");
    let engaged: Vec<bool> = (0..tr.len()).map(|k| m[k] && s[k]).collect();
    let (mut settled, mut since) = (Vec::with_capacity(tr.len()), f64::NEG_INFINITY);
    for k in 0..tr.len() {
        if paired && k > 0 && engaged[k] != engaged[k - 1] {
            since = t[k];
        }
        // an engagement cap that never lifts (a weak loop a in contact) is no transient: the
        // skip ends at twice the ramp whatever the cap does
        let since_s = t[k] - since;
        settled.push(!paired || (since_s >= ramp_s && !(cap_on(k) && since_s < 2.0 * ramp_s)));
    }
    (engaged, settled)
}

/// The verdict's parts for one run's trace.
pub fn assess(tr: &Trace, cfg: &TeleopConfig) -> Stability {
    let mut s =
        Stability { traced_rows: if tr.has("m_real_x") { tr.len() } else { 0 }, finite: true, ..Default::default() };
    if s.traced_rows == 0 {
        return s;
    }
    for (i, name) in tr.names.iter().enumerate() {
        if !name.ends_with("fixture_dev") {
            s.finite &= tr.rows.iter().all(|r| r[i].is_finite());
        }
        if name.ends_with("_nonfinite") {
            s.nonfinite_cycles += tr.rows.iter().filter(|r| r[i] != 0.0).count();
        }
    }
    let rate = cfg.rate_hz;
    let win = (rate.round() as usize).max(3);
    let half = ((cfg.hand.period_s / 16.0).min(0.5) * rate).round().max(1.0) as usize;
    let prefixes: Vec<&str> = ["m", "s"].into_iter().filter(|p| tr.has(&format!("{p}_real_x"))).collect();
    let speed = prefixes.iter().flat_map(|p| tr.col(&format!("{p}_speed_ratio")));
    s.max_joint_speed_ratio = speed.fold(0.0, |m: f64, v| if v.is_finite() { m.max(v) } else { f64::INFINITY });
    let (engaged, settled) = engagement(tr, cfg.supervision.ramp_s);
    // rows a dead station never wrote (held by the merge) are not judged, nor the rows a moving
    // average around them would span
    let fresh: Vec<Vec<bool>> = prefixes.iter().map(|p| fresh_rows(tr, cfg, p)).collect();
    let scripted = scripted_hand(tr);
    let settled_unscripted: Vec<bool> =
        (0..tr.len()).map(|k| !scripted[k] && settled[k] && fresh.iter().all(|f| f[k])).collect();
    s.oscillation_judgeable = tr.len() >= 2 * half + win;
    let mut growing = false;
    let sims: Vec<Vec<Vector3<f64>>> = prefixes.iter().map(|p| v3(tr, &format!("{p}_sim"))).collect();
    for (p, sim) in prefixes.iter().zip(&sims) {
        let real = v3(tr, &format!("{p}_real"));
        let acc = accel_windows(&real, &tr.col(&format!("{p}_meas_t")), win);
        s.max_tool_accel_rms_mps2 = acc.iter().copied().fold(s.max_tool_accel_rms_mps2, f64::max);
        // growth toward the limit: past 40 % of it (a plateau at 1 m/s² under load is not growth)
        growing |= grows(&acc, 0.4 * Stability::MAX_ACCEL_RMS);
        let arm = tr.has(&format!("{p}_tool_x")).then(|| v3(tr, &format!("{p}_tool")));
        for (tool, x) in [("real", arm.as_ref().unwrap_or(&real)), ("sim", sim)] {
            let osc = oscillation(x, &settled_unscripted, half, win);
            s.oscillation_windows += osc.len();
            // over 3 mm: the operator's circles (and their ramp at the start) leave 2-2.5 mm;
            // growth is not judged across the operator letting go or taking the arm again
            growing |= grows(&osc, 0.003);
            let m = osc.iter().copied().fold(0.0, f64::max);
            if m > s.oscillation_max_m {
                s.oscillation_max_m = m;
                s.oscillation_tool = format!("{p}_{tool}");
            }
        }
        // the excursion in the teleoperation frame: the station's columns
        for x in [&real, sim] {
            s.excursion_max_m = x.iter().map(|v| v.norm()).fold(s.excursion_max_m, f64::max);
        }
        s.separation_max_m = real.iter().zip(sim).map(|(a, b)| (a - b).norm()).fold(s.separation_max_m, f64::max);
    }
    if let [m, _] = sims.as_slice() {
        // the peers apart only counts while both loops a are on and past the engagement ramp
        // (after a partition the master has moved on; the cap brings them together at 5 cm/s);
        // the slave in the master's frame
        let sl = crate::frames::slave_in_master(tr, cfg, "s_sim");
        for k in (0..m.len()).filter(|k| engaged[*k] && settled[*k]) {
            s.separation_max_m = s.separation_max_m.max((m[k] - sl[k]).norm());
        }
    }
    s.growing_oscillation = growing;
    s.energy = energy::energy(tr, cfg, &fresh_rows(tr, cfg, "s"));
    if !s.finite {
        s.max_tool_accel_rms_mps2 = f64::INFINITY;
    }
    s
}

mod energy;
#[cfg(test)]
mod tests;
