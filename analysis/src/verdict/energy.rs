//! The verdict's energy: a passivity observer on the run's own ports, the arm simulators' ground
//! truth (the hand's and the object's work on the tools), less what the teleoperator stores.

use crate::series::v3;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use setup::config::TeleopConfig;
use station::trace::Trace;

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Energy {
    /// Work the operator's hand did on the master's real tool, J: force and moment, summed by the
    /// simulator at its physics rate (the arm trace's `hand_work`).
    pub operator_in_j: f64,
    /// Work the object did on the slave's real tool (negative: the slave pushed into it), J
    /// (`contact_work`).
    pub environment_in_j: f64,
    /// The largest drop of what the ports put in, less what the teleoperator stores (both arms'
    /// kinetic and joint-spring energy, loop a's spring `½ Ke |Δx|²` between the simulated tools),
    /// below its running maximum, J.
    pub ports_returned_max_j: f64,
    /// Energy the channel delivered minus what the stations put in, both stations (J; > 0: the
    /// delayed channel generated it). A diagnostic: passivity of the channel is sufficient for
    /// stability, not necessary.
    pub channel_generated_j: f64,
    /// Energy the passivity controllers burnt, J.
    pub channel_dissipated_j: f64,
    /// Rows with the master's loop a on but no fresh row of the slave's station (its
    /// measurement time `s_meas_t` more than `STALE_PERIODS` periods behind the row's): rows a
    /// killed station never wrote, which the merge holds at their last value. Loop a's spring is
    /// not observed there; it counts as a boundary term, as while the peer is gone.
    #[serde(default)]
    pub spring_unobserved_rows: usize,
}

/// How many periods behind the row's time a station's measurement may be and still count as
/// its own row (the processes' rows are merged on time, a period or so apart).
pub const STALE_PERIODS: f64 = 3.0;

/// The ports' energy of a run (see [`Energy`]); `slave_fresh`: per row, whether the slave
/// station's columns are its own (`super::fresh_rows`).
pub(super) fn energy(tr: &Trace, cfg: &TeleopConfig, slave_fresh: &[bool]) -> Energy {
    let t = tr.col("t");
    let mut e = Energy::default();
    // the arm's own record: the world's force on the tool and the tool's velocity, both in the
    // arm's base frame, live even while its station is dead
    // The work each port did since the first row, J: the simulator's own sum at the physics rate,
    // force and moment (`*_hand_work`, `*_contact_work`), or else force times the tool point's
    // velocity on the rows (translation only: a trace from before those columns)
    let port = |p: &str, force: &str| -> Vec<f64> {
        let work = format!("{p}_{force}_work");
        if tr.has(&work) {
            let w = tr.col(&work);
            let w0 = w.first().copied().unwrap_or(0.0);
            return w.iter().map(|w| w - w0).collect();
        }
        if !tr.has(&format!("{p}_{force}_x")) || !tr.has(&format!("{p}_tool_vx")) {
            return vec![0.0; t.len()];
        }
        let f = v3(tr, &format!("{p}_{force}"));
        let (vx, vy, vz) =
            (tr.col(&format!("{p}_tool_vx")), tr.col(&format!("{p}_tool_vy")), tr.col(&format!("{p}_tool_vz")));
        let mut sum = 0.0;
        (0..t.len())
            .map(|k| {
                if k > 0 {
                    sum += f[k].dot(&Vector3::new(vx[k], vy[k], vz[k])) * (t[k] - t[k - 1]);
                }
                sum
            })
            .collect()
    };
    let w_op = port("m", "hand");
    let w_env = port("s", "contact");
    // what the teleoperator stores and may hand back without generating it: both arms' motion
    // and joint springs, and loop a's spring between the simulated tools (the fixture holds the
    // slave while the master moves across it)
    let mut stored = vec![0.0; t.len()];
    for p in ["m", "s"] {
        if tr.has(&format!("{p}_stored")) {
            stored.iter_mut().zip(tr.col(&format!("{p}_stored"))).for_each(|(s, a)| *s += a);
        }
    }
    // loop a's spring exists while the master's loop a is on; what it holds when the peer
    // appears (after a partition, say) no port put in, and what it holds when the peer goes no
    // port gets back: both are boundary terms, not energy handed back
    let mut boundary = vec![0.0; t.len()];
    if tr.has("s_sim_x") && tr.has("m_peer_active") {
        let spring = station::passivity::Coupling::of(&cfg.loops);
        // the master's spring is between its tool and the slave's in its frame (over s, rotated
        // back, less the clutch offset)
        let (m, s, active) =
            (v3(tr, "m_sim"), crate::frames::slave_in_master(tr, cfg, "s_sim"), tr.col("m_peer_active"));
        // loop a's spring is observed where the slave's station wrote its row
        e.spring_unobserved_rows = (0..t.len()).filter(|k| active[*k] > 0.0 && !slave_fresh[*k]).count();
        let on: Vec<f64> = (0..t.len()).map(|k| f64::from(u8::from(active[k] > 0.0 && slave_fresh[k]))).collect();
        let (mut charged, mut h_prev) = (0.0, 0.0);
        for k in 0..t.len() {
            let h = spring.energy(&(m[k] - s[k]));
            let (now, was) = (on[k] > 0.0, k > 0 && on[k - 1] > 0.0);
            if now && !was && k > 0 {
                charged += h;
            } else if !now && was {
                charged -= h_prev;
            }
            stored[k] += h * on[k];
            boundary[k] = charged;
            h_prev = h;
        }
    }
    // the reference: the first row where every arm is driven by its station (as processes the
    // first rows come before the first setpoint, and the set-up's first stretch of the joint
    // springs is no port's work); the energy stored there (a set-up that starts stretched) is
    // the first reference
    let k0 = driven_from(tr);
    let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(0.0);
    let mut sum = at(&w_op, k0) + at(&w_env, k0) + at(&boundary, k0) - at(&stored, k0);
    let mut top = sum;
    for k in k0 + 1..t.len() {
        e.operator_in_j = w_op[k];
        e.environment_in_j = w_env[k];
        sum = e.operator_in_j + e.environment_in_j + boundary[k] - stored[k];
        top = top.max(sum);
        e.ports_returned_max_j = e.ports_returned_max_j.max(top - sum);
    }
    if !sum.is_finite() {
        e.ports_returned_max_j = f64::INFINITY;
    }
    for p in ["m", "s"] {
        let last = |c: &str| tr.rows.last().and_then(|r| tr.index(&format!("{p}_pc_{c}")).map(|i| r[i]));
        if let (Some(sent), Some(recv), Some(burnt)) = (last("sent"), last("received"), last("dissipated")) {
            e.channel_generated_j += recv - sent;
            e.channel_dissipated_j += burnt;
        }
    }
    e
}

/// The first row where every arm of the trace has taken a setpoint from its station (`*_driven`);
/// 0 for a trace without the columns.
pub(super) fn driven_from(tr: &Trace) -> usize {
    let cols: Vec<Vec<f64>> = ["m_driven", "s_driven"].iter().filter(|c| tr.has(c)).map(|c| tr.col(c)).collect();
    (0..tr.len()).find(|k| cols.iter().all(|c| c[*k] > 0.0)).unwrap_or(0)
}
