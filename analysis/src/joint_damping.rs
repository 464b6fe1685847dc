//! The D term of a PD joint controller in the force a station reads from its arm's torques.
//!
//! A station's `force` column is the tool force that the arm's measured joint torques balance
//! (`tau = Kq (q_set − q) − Kd q̇`). Eq. 16 is the law of the spring part alone, `Kq (q_set − q)`:
//! the D term's share is the force the torques `Kd q̇` make at the tool, at the measured joints,
//! through the same map. An arm without a D term (the PR2) has none, and nothing changes.
//!
//! With `loops.b.d_compensation = s` the station leads the setpoint by `s Kq⁻¹ Kd q̇r`, so the
//! spring part is `Kq (q − q_r) + s Kd q̇r` (`q` the simulated robot's joints) and eq. 16's law,
//! on `Kq (q − q_r)`, reads the measured torque plus `Kd q̇r` less the lead the arm was given:
//! `s Kd` times the velocity measured one row before (the station's setpoint for the previous
//! measurement, which the arm held until this one). Taking out `(1 − s) Kd q̇r` at the row
//! instead left the velocity's change over a period in it: eq. 16 on a Panda 24 % off.

use nalgebra::{DVector, Vector3};
use setup::TeleopConfig;
use station::trace::Trace;

/// Per row, the force (teleoperation frame) that the D term and the setpoint's lead took off the
/// station's `force` column: add it to get the force eq. 16 acts on. `None` when the arm has no D term (or no joint columns).
pub fn d_term_force(tr: &Trace, cfg: &TeleopConfig, prefix: &str) -> Option<Vec<Vector3<f64>>> {
    let (arm, station) = match prefix {
        "m" => (cfg.arms().ok()?.0, &cfg.master),
        _ => (cfg.arms().ok()?.1, &cfg.slave),
    };
    if arm.sim.kd.iter().all(|d| *d == 0.0) {
        return None;
    }
    let n = arm.profile.model.dof();
    let col =
        |name: &str, i: usize| tr.has(&format!("{prefix}_{name}_{i}")).then(|| tr.col(&format!("{prefix}_{name}_{i}")));
    let q: Vec<Vec<f64>> = (0..n).map(|i| col("qr", i)).collect::<Option<_>>()?;
    let qd: Vec<Vec<f64>> = (0..n).map(|i| col("qr_dot", i)).collect::<Option<_>>()?;
    let kq = DVector::from_column_slice(&arm.sim.kq);
    let share = cfg.loops.b.d_compensation;
    let kd = DVector::from_column_slice(&arm.sim.kd);
    let r = station.registration.pose().r.inverse();
    let model = &arm.profile.model;
    Some(
        (0..tr.len())
            .map(|k| {
                let qk = DVector::from_iterator(n, q.iter().map(|c| c[k]));
                let before = k.saturating_sub(1);
                let tau_d = DVector::from_iterator(n, (0..n).map(|i| kd[i] * (qd[i][k] - share * qd[i][before])));
                let (_, j) = model.fk_jacobian(&qk);
                let w = itasc::wrench::tool_wrench(&j, &kq, &tau_d);
                r * Vector3::new(w[0], w[1], w[2])
            })
            .collect(),
    )
}
