//! One station's trace columns for one cycle: the same columns in virtual time and in the
//! station processes, so that one set of metrics and plots reads both.

use crate::mode::Mode;
use crate::station::{Station, StationStep};
use crate::trace::RowBuilder;
use itasc::loops::Source;
use itasc::pose::Pose;
use nalgebra::{DVector, Vector3};

/// What the arm reported this cycle. (The world's forces at the tool, known only to a simulated
/// arm, are the arm node's columns, not the station's.)
pub struct Measured<'a> {
    /// When the arm sampled `qr` (the trace's time base).
    pub t: f64,
    pub qr: &'a DVector<f64>,
    pub qr_dot: &'a DVector<f64>,
    pub tau: &'a DVector<f64>,
    /// The joint controller's force at the tool from `tau` (the force rows of [`controller_wrench`]), arm base frame.
    pub force: Vector3<f64>,
}

/// The joint controller's wrench at the tool (force N, moment N·m), arm base frame, from the
/// measured torques (with the step's Jacobian at the measured joints).
pub fn controller_wrench(
    out: &itasc::ControllerOutput,
    tau: &DVector<f64>,
    kq: &DVector<f64>,
) -> nalgebra::Vector6<f64> {
    itasc::wrench::tool_wrench(&out.jacobian_real, kq, tau)
}

/// Distance of a point from the fixture of a station's loop c (its constrained translations).
pub fn fixture_deviation(st: &Station, p: &Vector3<f64>) -> Option<f64> {
    st.controller.loops.iter().find_map(|l| match &l.source {
        Source::Fixture { line, .. } => {
            let d = line.r.inverse() * (p - line.p);
            Some(l.selection.rows().filter(|r| *r < 3).map(|r| d[r] * d[r]).sum::<f64>().sqrt())
        }
        _ => None,
    })
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// The passivity observer's columns (`{p}_pc_*`, J and m; `station::passivity`).
pub fn record_passivity(
    row: &mut RowBuilder,
    prefix: &str,
    pc: &crate::passivity::Tdpa,
    port: &crate::passivity::StationPort,
) {
    row.put(prefix, "pc_scheme", f64::from(pc.scheme().index()));
    row.put(prefix, "pc_sent", pc.sent);
    row.put(prefix, "pc_received", pc.received);
    row.put(prefix, "pc_peer_sent", pc.peer_sent);
    row.put(prefix, "pc_dissipated", pc.dissipated);
    row.put(prefix, "pc_engagement", pc.engagement);
    row.put(prefix, "pc_observed", pc.observed());
    row.put(prefix, "pc_alpha", pc.alpha);
    row.put(prefix, "pc_drift", pc.drift());
    row.put(prefix, "pc_station_margin", port.margin);
    row.put(prefix, "pc_ffb_scale", port.scale);
}

/// The clutch: pressed, and the master's offset (teleoperation frame; zero at the slave).
pub fn record_clutch(row: &mut RowBuilder, prefix: &str, clutched: bool, offset: &crate::mapping::MasterOffset) {
    row.put(prefix, "clutched", flag(clutched));
    row.put3(prefix, "offset", &offset.now.dp);
    row.put(prefix, "offset_washing", flag(offset.washing));
}

/// Loop f: the estimated force it acts on and its row's weight (0 when off or below the band).
pub fn record_force_limit(row: &mut RowBuilder, prefix: &str, out: &itasc::ControllerOutput) {
    let f = out.force_limit.unwrap_or_default();
    row.put(prefix, "flimit_force", f.force);
    row.put(prefix, "flimit_weight", f.weight);
}

/// Append this station's columns (prefix `m` or `s`) to `row`.
pub fn record(row: &mut RowBuilder, prefix: &str, st: &Station, step: &StationStep, m: &Measured, mode: Mode) {
    let reg_inv = st.registration.inverse();
    let to_tele = |p: &Pose| reg_inv.compose(p).p;
    let out = &step.out;
    let rot =
        |w: Option<nalgebra::Vector6<f64>>| w.map_or(Vector3::zeros(), |w| reg_inv.r * Vector3::new(w[0], w[1], w[2]));
    let b = st.loop_b.map(|b| b.report(out));
    row.put(prefix, "meas_t", m.t);
    row.put3(prefix, "real", &to_tele(&out.o1b));
    row.put3(prefix, "sim", &to_tele(&out.o2));
    row.put3(prefix, "real_v", &(reg_inv.r * out.o1b_twist.v));
    row.put3(prefix, "force", &(reg_inv.r * m.force));
    row.put3(prefix, "west_torque", &rot(b.and_then(|l| l.wrench_torque)));
    row.put3(prefix, "west_pose", &rot(b.and_then(|l| l.wrench_pose)));
    // the momentum observer's external wrench at the real tool (force, teleoperation frame)
    row.put3(prefix, "west_obs", &rot(out.wrench_observer));
    row.put(prefix, "clip", flag(out.loops.iter().any(|l| l.clipped)));
    row.put(prefix, "kb_max_rate", b.map_or(0.0, |l| l.max_rate));
    // the peer's pose drove loop a
    row.put(prefix, "peer_active", flag(crate::station::peer_active(&st.controller, out)));
    row.put(prefix, "holding", flag(st.holding()));
    row.put(prefix, "engage_capped", flag(matches!(mode, Mode::Engaging { .. })));
    // the state machine's mode after the step: 0 alone, 1 engaging, 2 engaged, 3 clutched
    row.put(prefix, "mode", mode.wire() as u8 as f64);
    let joints = &st.controller.model.joints;
    let ratio = m.qr_dot.iter().zip(joints).map(|(v, j)| v.abs() / j.velocity).fold(0.0, f64::max);
    row.put(prefix, "speed_ratio", ratio);
    row.put(prefix, "sigma_min", out.sigma_min);
    // a non-finite controller output, which the simulated robot turns into a hold at its limit
    row.put(prefix, "nonfinite", flag(out.qdot.iter().any(|v| !v.is_finite()) || !out.sigma_min.is_finite()));
    row.put(prefix, "sim_limited", flag(step.limits.velocity_scale < 1.0 || step.limits.joints_at_limit > 0));
    row.put(prefix, "fixture_dev", fixture_deviation(st, &out.o1b.p).unwrap_or(f64::NAN));
    // the tools' orientations (teleoperation frame) and the joints: measured, setpoint, torque
    row.put_quat(prefix, "real", &(reg_inv.r * out.o1b.r));
    row.put_quat(prefix, "sim", &(reg_inv.r * out.o2.r));
    row.put_joints(prefix, "qr", m.qr.as_slice());
    row.put_joints(prefix, "qr_dot", m.qr_dot.as_slice());
    row.put_joints(prefix, "tau", m.tau.as_slice());
    row.put_joints(prefix, "q", step.setpoint.as_slice());
}

/// The round trip to the peer (`crate::round_trip`) and the peer clock's offset, ms (-1 and 0
/// before the first echo).
pub fn record_round_trip(row: &mut RowBuilder, prefix: &str, r: &crate::round_trip::RoundTrip) {
    row.put(prefix, "rtt_ms", r.rtt_s.map_or(-1.0, |s| 1e3 * s));
    row.put(prefix, "clock_offset_ms", 1e3 * r.offset_s.unwrap_or(0.0));
}
