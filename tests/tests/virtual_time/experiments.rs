//! The paper's three experiments (Figs. 4-6) in virtual time: stable, the behaviours of
//! equations.md §6, and the outputs a user expects in DIR.

use setup::Scenario;
use test_support::*;

fn assert_outputs(dir: &std::path::Path, pngs: &[&str]) {
    for f in ["summary.json", "trace.csv", "config.toml"].iter().chain(pngs) {
        let p = dir.join(f);
        let len = std::fs::metadata(&p).unwrap_or_else(|_| panic!("{} missing", p.display())).len();
        assert!(len > 100, "{} is nearly empty", p.display());
    }
}

/// summary.json's keys as a user's script reads them (the raw JSON, not the typed reader).
fn assert_contract(dir: &std::path::Path, scenario: &str) {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(j["scenario"], scenario);
    assert_eq!(j["driver"], "in-process");
    for k in ["duration_s", "rate_hz", "latency_ms", "jitter_ms", "loss", "seed"] {
        assert!(j[k].is_number(), "{k}");
    }
    for k in [
        "master_sim_lag_rms_m",
        "teleop_error_rms_m",
        "slave_real_error_rms_m",
        "fixture_deviation_max_m",
        "master_force_peak_n",
        "slave_force_peak_n",
        "measured_admittance_m_per_s_per_n",
        "predicted_admittance_m_per_s_per_n",
        "measured_stiffness_n_per_m",
        "predicted_stiffness_n_per_m",
    ] {
        assert!(j["metrics"].get(k).is_some(), "metrics.{k} absent");
    }
    for k in ["wall_s", "controller_step_us_p50", "controller_step_us_p99"] {
        assert!(j["timing"][k].is_number(), "timing.{k}");
    }
}

/// Fig. 4: the simulated robot follows the real one while the operator draws circles.
#[test]
fn backdrive_follows_the_operator() {
    let (out, j) = run(Scenario::Backdrive, "backdrive", &[], |_| {});
    assert_contract(&out.dir, "backdrive");
    assert_outputs(&out.dir, &["positions_forces.png"]);
    assert!(j.stable, "{:?}", j.stability);
    let tr = &out.trace;
    let x = tr.col("m_real_x");
    let amp = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(amp > 0.04, "the operator moved the real arm ({amp} m)");
    assert!(fig!(j.metrics.master_sim_lag_rms_m) < 0.05 * amp, "m.s. tracks m.r.");
    assert!(j.metrics.teleop_error_rms_m.is_none());
}

/// Fig. 5: master real → master sim → slave sim → slave real; contact after 30 s stops the slave
/// at the object while the master goes further, and both feel the contact force.
#[test]
fn teleop_free_space_then_contact() {
    let (out, j) = run(Scenario::Teleop, "teleop", &[], |_| {});
    assert_contract(&out.dir, "teleop");
    assert!(j.stable, "{:?}", j.stability);
    let tr = &out.trace;
    let t = tr.col("t");
    let (mr, sr, sf) = (tr.col("m_real_x"), tr.col("s_real_x"), tr.col("s_contact_x"));
    let free: Vec<usize> = (0..t.len()).filter(|k| t[*k] > 5.0 && t[*k] < 30.0).collect();
    let err_free = free.iter().map(|k| (mr[*k] - sr[*k]).abs()).fold(0.0, f64::max);
    assert!(err_free < 0.01, "free space: slave follows the master within 1 cm ({err_free})");
    assert!(free.iter().all(|k| sf[*k] == 0.0), "no contact before 30 s");
    // object face 0.08 m ahead of the slave's rest pose (teleoperation frame)
    let contact: Vec<usize> = (0..t.len()).filter(|k| t[*k] > 35.0).collect();
    let s_max = contact.iter().map(|k| sr[*k]).fold(f64::MIN, f64::max);
    let m_max = contact.iter().map(|k| mr[*k]).fold(f64::MIN, f64::max);
    assert!(s_max < 0.082 && s_max > 0.079, "slave stopped at the object: {s_max}");
    assert!(m_max > s_max + 0.005, "master goes further than the slave: {m_max} vs {s_max}");
    let f_contact = contact.iter().map(|k| -sf[*k]).fold(0.0, f64::max);
    let f_master = contact.iter().map(|k| tr.col("m_force_x")[*k]).fold(0.0, f64::min).abs();
    assert!(f_contact > 1.0, "the object pushes back ({f_contact} N)");
    assert!(
        (f_master - f_contact).abs() < 0.3 * f_contact,
        "the operator feels the contact: {f_master} vs {f_contact} N"
    );
}

/// Fig. 6: the slave stays on the fixture (all but x) while the master's y motion is resisted.
#[test]
fn fixture_keeps_the_slave_on_the_line() {
    let (out, j) = run(Scenario::Fixture, "fixture", &[], |_| {});
    assert_contract(&out.dir, "fixture");
    assert!(j.stable, "{:?}", j.stability);
    let dev = fig!(j.metrics.fixture_deviation_max_m);
    let radius = 0.05;
    assert!(dev * 10.0 <= radius, "fixture deviation {dev} m vs operator amplitude {radius} m");
    let tr = &out.trace;
    let (my, sy) = (tr.col("m_real_y"), tr.col("s_real_y"));
    let m_amp = my.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let s_amp = sy.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(s_amp < 0.1 * m_amp, "slave y {s_amp} stays put while master y moves {m_amp}");
    let fy = tr.col("m_force_y").iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fy > 1.0, "the master's y motion is resisted ({fy} N)");
    // x stays free: the slave follows the master along the line
    let (mx, sx) = (tr.col("m_real_x"), tr.col("s_real_x"));
    let t = tr.col("t");
    let e = (0..t.len()).filter(|k| t[*k] > 5.0 && t[*k] < 50.0).map(|k| (mx[k] - sx[k]).abs()).fold(0.0, f64::max);
    assert!(e < 0.012, "x free: slave follows master x within 12 mm ({e})");
}

/// A planar fixture (one translation constrained) works too.
#[test]
fn plane_fixture() {
    let (out, j) = run(Scenario::Fixture, "plane", &["loops.c.translations=[\"z\"]"], |r| r.duration_s = Some(30.0));
    assert!(j.stable);
    let tr = &out.trace;
    let (sz, sy, my) = (tr.col("s_real_z"), tr.col("s_real_y"), tr.col("m_real_y"));
    let z = sz.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let y = sy.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let m = my.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fig!(j.metrics.fixture_deviation_max_m) < 0.004, "stays in the plane: {z}");
    assert!(y > 0.8 * m, "y is free in the plane: slave y {y} vs master y {m}");
}

/// The in-process pose delay line: latency makes tracking worse but the pair stays stable.
#[test]
fn latency_sweep_in_virtual_time() {
    let mut last = 0.0;
    for ms in [0.0, 20.0, 40.0] {
        let (_, j) = run(Scenario::Teleop, &format!("lat-{ms}"), &[], |r| {
            r.latency_ms = Some(ms);
            r.jitter_ms = Some(ms / 4.0);
            r.duration_s = Some(25.0);
        });
        assert!(j.stable, "latency {ms} ms: {:?}", j.stability);
        assert_eq!(j.latency_ms, ms);
        let e = fig!(j.metrics.teleop_error_rms_m);
        eprintln!("latency {ms} ms: teleop_error_rms_m = {e:.5}");
        assert!(e >= last, "error grows with latency");
        last = e;
        assert!(j.network.master_to_slave.received > 0);
    }
}

/// Bad input is a named error, and nothing is written.
#[test]
fn bad_input_is_a_named_error() {
    let mut req = setup::RunRequest::new(Scenario::Teleop);
    req.sets = vec!["loops.a.kpp=3".into()];
    req.out = Some(out_dir("bad"));
    let e = format!("{:#}", report::run::in_process(&req).err().expect("unknown key rejected"));
    assert!(e.contains("loops.a.kpp"), "{e}");
    assert!(!req.out.as_ref().unwrap().exists(), "no half-written output");
    req.sets = vec![];
    req.duration_s = Some(-1.0);
    let e = format!("{:#}", report::run::in_process(&req).err().expect("bad duration rejected"));
    assert!(e.contains("--duration"), "{e}");
}

/// The master dies mid-motion at 10 s; the slave is alone for 60 s: it holds still (its joint
/// speeds far below the limits, its real tool within 2 mm of where it comes to rest, stopping
/// included, and within 0.5 mm once stopped).
#[test]
fn a_slave_left_alone_holds_still_for_60_s() {
    let (out, j) = run(Scenario::Teleop, "alone", &["scenario.master_dies_s=10"], |r| r.duration_s = Some(71.0));
    assert!(j.stable, "{:?}", j.stability);
    let tr = &out.trace;
    let (t, hold) = (tr.col("t"), tr.col("s_holding"));
    let k_lost = (0..t.len()).find(|k| t[*k] > 10.0 && hold[*k] == 1.0).expect("the slave noticed");
    assert!(t[k_lost] - 10.0 < 0.25, "noticed after {} s", t[k_lost] - 10.0);
    assert!(hold[k_lost..].iter().all(|h| *h == 1.0), "holding for the rest of the run");
    assert!(t[t.len() - 1] - t[k_lost] >= 60.0, "alone for 60 s");
    let p: Vec<[f64; 3]> =
        (0..t.len()).map(|k| [tr.col("s_real_x")[k], tr.col("s_real_y")[k], tr.col("s_real_z")[k]]).collect();
    let d = |a: &[f64; 3], b: &[f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let rest = p[p.len() - 1];
    let from_rest = p[k_lost..].iter().map(|x| d(x, &rest)).fold(0.0, f64::max);
    let k_still = (k_lost..t.len()).find(|k| t[*k] >= t[k_lost] + 1.0).unwrap();
    let drift = p[k_still..].iter().map(|x| d(x, &rest)).fold(0.0, f64::max);
    let speed = tr.col("s_speed_ratio")[k_lost..].iter().copied().fold(0.0, f64::max);
    eprintln!(
        "alone 60 s: real tool within {:.2} mm of its rest point ({:.3} mm from 1 s after the loss on), joint speed ratio <= {speed:.3}",
        from_rest * 1e3,
        drift * 1e3
    );
    assert!(drift < 0.5e-3, "once stopped it stays ({drift} m)");
    assert!(from_rest < 2e-3, "stopping included ({from_rest} m)");
    assert!(speed < 1.0, "{speed}");
}
