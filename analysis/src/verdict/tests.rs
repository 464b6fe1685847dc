//! Each test feeds the verdict a synthetic trace that one of its parts must catch.

use super::*;
use std::f64::consts::TAU;

type Path = Box<dyn Fn(f64) -> Vector3<f64>>;

/// The operator's 5 cm, 8 s circles (the calm motion every trace starts from).
fn circle(t: f64) -> Vector3<f64> {
    Vector3::new(0.05 * (TAU * t / 8.0).cos() - 0.05, 0.05 * (TAU * t / 8.0).sin(), 0.0)
}

/// A two-station trace at 100 Hz: the master's and slave's real and simulated tools, the real
/// tools' velocities (the station's and the arm's), the hand's force `hand(t, x, v)` on the master.
fn trace(secs: f64, tools: [Path; 4], hand: impl Fn(f64, Vector3<f64>, Vector3<f64>) -> Vector3<f64>) -> Trace {
    let mut names = vec!["t".to_string()];
    for p in ["m", "s"] {
        names.push(format!("{p}_meas_t"));
        for c in ["real", "sim", "real_v", if p == "m" { "hand" } else { "contact" }] {
            names.extend(["x", "y", "z"].iter().map(|a| format!("{p}_{c}_{a}")));
        }
        names.extend(["vx", "vy", "vz"].iter().map(|a| format!("{p}_tool_{a}")));
        names.extend([format!("{p}_speed_ratio"), format!("{p}_nonfinite"), format!("{p}_fixture_dev")]);
    }
    let mut tr = Trace::new(names);
    let dt = 0.01;
    for k in 0..(secs / dt).round() as usize {
        let t = k as f64 * dt;
        let mut row = vec![t];
        for (i, p) in [0, 2].iter().enumerate() {
            let (real, sim) = (&tools[*p], &tools[p + 1]);
            let v = (real(t + dt) - real(t)) / dt;
            let f = if i == 0 { hand(t, real(t), v) } else { Vector3::zeros() };
            row.push(t);
            for x in [real(t), sim(t), v, f, v] {
                row.extend(x.iter());
            }
            row.extend([0.01, 0.0, f64::NAN]);
        }
        tr.push(row);
    }
    tr
}

/// The operator pushes the master along its motion: a damper it drives, P = f·v ≥ 0.
fn pushing(_: f64, _: Vector3<f64>, v: Vector3<f64>) -> Vector3<f64> {
    v * 20.0
}

fn calm() -> [Path; 4] {
    [Box::new(circle), Box::new(circle), Box::new(circle), Box::new(circle)]
}

fn verdict(tr: &Trace) -> Stability {
    assess(tr, &TeleopConfig::default())
}

#[test]
fn the_control_a_calm_run_is_stable() {
    let s = verdict(&trace(30.0, calm(), pushing));
    assert!(s.stable(), "{s:#?}");
    assert!(s.oscillation_max_m < 0.003 && s.energy.ports_returned_max_j < 1e-9, "{s:#?}");
}

#[test]
fn an_empty_trace_and_one_without_the_master_are_not_stable() {
    let empty = trace(0.0, calm(), pushing);
    assert!(!verdict(&empty).stable());
    assert!(!verdict(&Trace::new(vec!["t".into()])).stable(), "no master columns");
}

#[test]
fn a_diverging_oscillation_is_not_stable() {
    let grow = |t: f64| circle(t) + Vector3::x() * 1e-4 * (0.3 * t).exp() * (TAU * 5.0 * t).sin();
    let tr = trace(30.0, [Box::new(grow), Box::new(grow), Box::new(circle), Box::new(circle)], pushing);
    let s = verdict(&tr);
    assert!(!s.stable() && s.growing_oscillation, "{s:#?}");
}

#[test]
fn a_small_limit_cycle_is_not_stable_though_its_acceleration_is_below_the_limit() {
    // 2 cm at 1.5 Hz on both master tools: 1.3 m/s² RMS, under the 5 m/s² limit
    let lc = |t: f64| circle(t) + Vector3::y() * 0.02 * (TAU * 1.5 * t).sin();
    let tr = trace(30.0, [Box::new(lc), Box::new(lc), Box::new(circle), Box::new(circle)], pushing);
    let s = verdict(&tr);
    assert!(s.max_tool_accel_rms_mps2 < Stability::MAX_ACCEL_RMS, "{s:#?}");
    assert!(!s.stable() && s.oscillation_max_m > Stability::MAX_OSCILLATION_M, "{s:#?}");
}

#[test]
fn a_slow_drift_is_not_stable() {
    // the slave's tools creep away from the master at 1 mm/s: calm, smooth, and wrong
    let drift = |t: f64| circle(t) + Vector3::z() * 0.001 * t;
    let tr = trace(60.0, [Box::new(circle), Box::new(circle), Box::new(drift), Box::new(drift)], pushing);
    let s = verdict(&tr);
    assert!(s.oscillation_max_m < Stability::MAX_OSCILLATION_M && s.max_tool_accel_rms_mps2 < 0.1, "{s:#?}");
    assert!(!s.stable() && s.separation_max_m > Stability::MAX_SEPARATION_M, "{s:#?}");
}

#[test]
fn a_simulated_robot_oscillating_under_a_calm_real_tool_is_not_stable() {
    let sim = |t: f64| circle(t) + Vector3::x() * 0.01 * (TAU * 4.0 * t).sin();
    let tr = trace(20.0, [Box::new(circle), Box::new(circle), Box::new(circle), Box::new(sim)], pushing);
    let s = verdict(&tr);
    assert!(s.max_tool_accel_rms_mps2 < 0.1, "the real tools are calm: {s:#?}");
    assert!(!s.stable() && s.oscillation_tool == "s_sim", "{s:#?}");
}

#[test]
fn a_run_that_pushes_energy_into_the_operator_is_not_stable() {
    // a 1 mm, 3 Hz tremor that the hand's damping absorbs: too small for the bounds, but the
    // teleoperator keeps handing energy to the operator
    let tremor = |t: f64| circle(t) + Vector3::x() * 0.001 * (TAU * 3.0 * t).sin();
    let hand = |t: f64, x: Vector3<f64>, v: Vector3<f64>| (circle(t) - x) * 600.0 - v * 20.0;
    let tr = trace(60.0, [Box::new(tremor), Box::new(tremor), Box::new(circle), Box::new(circle)], hand);
    let s = verdict(&tr);
    assert!(s.oscillation_max_m < Stability::MAX_OSCILLATION_M, "{s:#?}");
    assert!(!s.stable() && s.energy.ports_returned_max_j > Stability::MAX_RETURNED_J, "{s:#?}");
}

/// `tr` with a column `name` of `f(t)` appended.
fn with_column(tr: &Trace, name: &str, f: impl Fn(f64) -> f64) -> Trace {
    let mut names = tr.names.clone();
    names.push(name.to_string());
    let mut out = Trace::new(names);
    for r in &tr.rows {
        let mut r = r.clone();
        r.push(f(r[0]));
        out.push(r);
    }
    out
}

#[test]
fn energy_handed_back_through_the_hands_moment_is_not_stable() {
    // the translation calm and passive; the simulator's port work (force and moment) shows the
    // hand's wrist spring getting 0.2 J back over a second at 20 s, which translation alone misses
    let tr = trace(30.0, calm(), |_, _, _| Vector3::zeros());
    assert!(verdict(&tr).stable(), "the control: {:#?}", verdict(&tr));
    let tr = with_column(&tr, "m_hand_work", |t| -0.2 * (t - 20.0).clamp(0.0, 1.0));
    let s = verdict(&tr);
    assert!((s.energy.operator_in_j + 0.2).abs() < 1e-9, "{s:#?}");
    assert!(!s.stable() && (s.energy.ports_returned_max_j - 0.2).abs() < 1e-9, "{s:#?}");
}

#[test]
fn a_nan_in_the_controller_or_the_trace_is_not_stable() {
    let mut tr = trace(10.0, calm(), pushing);
    let i = tr.index("s_nonfinite").unwrap();
    tr.rows[500][i] = 1.0; // the simulated robot held a NaN as "joint at limit"; the rest is calm
    let s = verdict(&tr);
    assert!(!s.stable() && s.nonfinite_cycles == 1 && s.finite, "{s:#?}");
    let mut tr = trace(10.0, calm(), pushing);
    let i = tr.index("m_hand_y").unwrap();
    tr.rows[300][i] = f64::NAN;
    assert!(!verdict(&tr).stable(), "a NaN in any column");
}

#[test]
fn a_partition_and_its_capped_rejoin_are_not_instability() {
    // the slave holds from 10 s to 12 s while the master moves on 7 cm; both loops a are off
    // meanwhile; then the slave closes the gap at the 5 cm/s cap: a transient of the design
    let hold = |t: f64| -> Vector3<f64> {
        let (stop, back) = (circle(10.0), (t - 12.0).max(0.0) * 0.05);
        if t < 10.0 {
            circle(t)
        } else {
            let gap = circle(t) - stop;
            let d = gap.norm();
            if d <= back {
                circle(t)
            } else {
                stop + gap * (back / d)
            }
        }
    };
    let mut tr = trace(30.0, [Box::new(circle), Box::new(circle), Box::new(hold), Box::new(hold)], pushing);
    for p in ["m", "s"] {
        tr.names.push(format!("{p}_peer_active"));
    }
    for row in tr.rows.iter_mut() {
        let on = if (10.0..12.0).contains(&row[0]) { 0.0 } else { 1.0 };
        row.extend([on, on]);
    }
    let s = verdict(&tr);
    assert!(s.stable(), "{s:#?}");
}

/// `peer_active` and `engage_capped` columns on both stations, from `active(t)`, `capped(t)`.
fn with_engagement(tr: &mut Trace, active: impl Fn(f64) -> bool, capped: impl Fn(f64) -> bool) {
    for p in ["m", "s"] {
        tr.names.push(format!("{p}_peer_active"));
        tr.names.push(format!("{p}_engage_capped"));
    }
    for row in tr.rows.iter_mut() {
        let (a, c) = (f64::from(u8::from(active(row[0]))), f64::from(u8::from(capped(row[0]))));
        row.extend([a, c, a, c]);
    }
}

/// 1 cm at 2 Hz on both slave tools, the master calm.
fn slave_oscillating() -> Trace {
    let osc = |t: f64| circle(t) + Vector3::y() * 0.01 * (TAU * 2.0 * t).sin();
    trace(30.0, [Box::new(circle), Box::new(circle), Box::new(osc), Box::new(osc)], pushing)
}

/// The blind spot issue 20 found: a link that flaps faster than the engagement ramp leaves no row
/// settled, so no window was judged for oscillation; that run is not stable, however calm.
#[test]
fn a_run_with_no_row_judged_is_not_stable() {
    let mut tr = trace(30.0, calm(), pushing);
    // loop a drops for 0.1 s every 0.8 s: each change restarts the 1 s ramp window
    with_engagement(&mut tr, |t| t % 0.8 > 0.1, |_| true);
    let s = verdict(&tr);
    assert_eq!(s.oscillation_windows, 0, "{s:#?}");
    assert!(!s.stable(), "nothing judged, not stable: {s:#?}");
    // the same calm run with the link steady is judged, and stable
    let mut tr = trace(30.0, calm(), pushing);
    with_engagement(&mut tr, |_| true, |_| false);
    let s = verdict(&tr);
    assert!(s.oscillation_windows > 50 && s.stable(), "{s:#?}");
}

/// An engagement cap that never lifts while the slave oscillates: the cap is no reason to skip
/// the rows past twice the ramp, and the run is not stable.
#[test]
fn an_oscillation_under_a_cap_that_never_lifts_is_not_stable() {
    let mut tr = slave_oscillating();
    with_engagement(&mut tr, |_| true, |_| true);
    let s = verdict(&tr);
    assert!(s.oscillation_windows > 50, "judged past 2 ramp_s: {s:#?}");
    assert!(!s.stable() && s.oscillation_max_m > Stability::MAX_OSCILLATION_M, "{s:#?}");
    assert!(s.oscillation_tool.starts_with("s_"), "{s:#?}");
}

/// A 2 cm step of the master (the spring-back when the operator lets go in contact) is a step
/// response inside the scripted window after `m_grasp` falls; the same step anywhere else is
/// judged an oscillation over the 5 mm bound.
#[test]
fn a_step_right_after_the_hand_lets_go_is_not_an_oscillation() {
    let step = |t: f64| circle(t) + Vector3::new(if t >= 20.2 { 0.02 } else { 0.0 }, 0.0, 0.0);
    let tools: [Path; 4] = [Box::new(step), Box::new(step), Box::new(circle), Box::new(circle)];
    let base = trace(30.0, tools, pushing);
    let with_grasp = |release_at: f64| {
        let mut names = base.names.clone();
        names.push("m_grasp".into());
        let mut tr = Trace::new(names);
        for r in &base.rows {
            let mut r = r.clone();
            r.push(if r[0] >= release_at && r[0] < release_at + 5.0 { 0.0 } else { 1.0 });
            tr.push(r);
        }
        tr
    };
    let s = verdict(&with_grasp(20.0));
    assert!(s.oscillation_max_m < 0.005, "released at 20 s: {s:#?}");
    let s = verdict(&with_grasp(10.0));
    assert!(s.oscillation_max_m > 0.005 && !s.stable(), "released at 10 s, the step at 20 s: {s:#?}");
}

/// `tr` with the slave station's columns (`s_meas_t`, `s_real_*`, `s_sim_*`) held at their value
/// at `from` up to `to`: rows a killed station never wrote, as the merge fills them; with
/// `advance_clock` its measurement time keeps up (a slave that wrote them and held still).
fn slave_held(tr: &Trace, from: f64, to: f64, advance_clock: bool) -> Trace {
    rebased(&slave_held_only(tr, from, to, advance_clock), to, Vector3::zeros())
}

/// `tr` with the slave station's positions from `from` on shifted by `by`: a restarted station
/// that took its teleoperation frame anew.
fn rebased(tr: &Trace, from: f64, by: Vector3<f64>) -> Trace {
    let mut out = Trace::new(tr.names.clone());
    for r in &tr.rows {
        let mut r = r.clone();
        for (i, n) in tr.names.iter().enumerate() {
            if r[0] >= from && (n.starts_with("s_real_") || n.starts_with("s_sim_")) && !n.contains("_v_") {
                r[i] += by[["x", "y", "z"].iter().position(|a| n.ends_with(a)).unwrap()];
            }
        }
        out.push(r);
    }
    out
}

fn slave_held_only(tr: &Trace, from: f64, to: f64, advance_clock: bool) -> Trace {
    let cols: Vec<usize> = (0..tr.names.len())
        .filter(|i| {
            let n = &tr.names[*i];
            (n == "s_meas_t" && !advance_clock) || n.starts_with("s_real_") || n.starts_with("s_sim_")
        })
        .collect();
    let mut out = Trace::new(tr.names.clone());
    let mut held: Option<Vec<f64>> = None;
    for r in &tr.rows {
        let mut r = r.clone();
        if r[0] >= from && r[0] < to {
            let h = held.get_or_insert_with(|| r.clone());
            cols.iter().for_each(|c| r[*c] = h[*c]);
        }
        out.push(r);
    }
    out
}

#[test]
fn rows_a_killed_slave_never_wrote_are_not_energy_handed_back() {
    // loop a on but for 10.5-12.8 s (the watchdog's verdict on the killed slave and its restart);
    // the slave's station rows lost from 10.0 s, held by the merge until it writes again at 12.8 s
    let active = |t: f64| f64::from(u8::from(!(10.5..12.8).contains(&t)));
    let tr = with_column(&trace(30.0, calm(), pushing), "m_peer_active", active);
    // (the held rows jump when the slave writes again: the oscillation check sees that jump, the
    // energy must not see a spring)
    let s = verdict(&slave_held(&tr, 10.0, 12.8, false));
    assert!(s.energy.ports_returned_max_j < 1e-9, "{s:#?}");
    // 10.0-10.5 s with loop a on, less the first 3 periods (10.00-10.03 s) that still count as fresh
    assert_eq!(s.energy.spring_unobserved_rows, 46, "{s:#?}");
    // the control: the slave's station writing its rows but its tool held still while the master
    // moves on is loop a's spring stretched with no port's work: 20 mm, about 0.08 J at Ke = 400
    let s = verdict(&slave_held(&tr, 10.0, 12.8, true));
    assert!(s.energy.ports_returned_max_j > 0.05, "{s:#?}");
    assert_eq!(s.energy.spring_unobserved_rows, 0);
}

#[test]
fn a_restarted_slave_in_a_frame_taken_anew_is_not_an_oscillation() {
    // the kill of the test above, and the restarted slave's columns 32 mm off (its frame anew);
    // loop a's spring: the master re-indexes on the rejoin, so the pair agrees again
    let active = |t: f64| f64::from(u8::from(!(10.5..12.8).contains(&t)));
    let tr = with_column(&trace(30.0, calm(), pushing), "m_peer_active", active);
    let by = Vector3::new(-0.032, -0.005, 0.0);
    let s = verdict(&rebased(&slave_held_only(&tr, 10.0, 12.8, false), 12.8, by));
    assert!(s.oscillation_max_m < 0.003 && s.oscillation_windows > 0, "{s:#?}");
    // the control: the same step in rows the slave did write, away from the rejoin's ramp, is
    // judged, and it is no calm run
    let s = verdict(&rebased(&tr, 20.0, by));
    assert!(s.oscillation_max_m > Stability::MAX_OSCILLATION_M, "{s:#?}");
}

#[test]
fn the_energy_starts_where_the_arms_are_driven() {
    // as processes: the arms' first rows come before their stations' first setpoint; then the
    // set-up's first setpoint stretches the master's joint springs by 1 J at 0.5 s, which the
    // springs give back to the arm as it follows (no port did work on either side)
    let tr = trace(30.0, calm(), |_, _, _| Vector3::zeros());
    let stored = |t: f64| if t < 0.5 { 0.0 } else { 1.0 * (-(t - 0.5)).exp() };
    let tr = with_column(&tr, "m_stored", stored);
    // the control: without the columns, the stretch counts as energy handed back
    let s = verdict(&tr);
    assert!(!s.stable() && s.energy.ports_returned_max_j > 0.99, "{s:#?}");
    let driven = with_column(&with_column(&tr, "m_driven", |t| f64::from(u8::from(t >= 0.5))), "s_driven", |_| 1.0);
    let s = verdict(&driven);
    assert!(s.stable() && s.energy.ports_returned_max_j < 1e-9, "{s:#?}");
    // an arm never driven: the reference stays at the first row
    let never = with_column(&tr, "m_driven", |_| 0.0);
    assert!(verdict(&never).energy.ports_returned_max_j > 0.99);
}
