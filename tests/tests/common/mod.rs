#![allow(dead_code)]
use deploy::{RunOutput, RunRequest, Scenario};
use std::path::PathBuf;

pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("teleop-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Run a scenario in virtual time with `--set` overrides; returns outputs and summary.json.
pub fn run(
    scenario: Scenario,
    name: &str,
    sets: &[&str],
    tweak: impl FnOnce(&mut RunRequest),
) -> (RunOutput, serde_json::Value) {
    let mut req = RunRequest::new(scenario);
    req.sets = sets.iter().map(|s| s.to_string()).collect();
    req.out = Some(out_dir(name));
    tweak(&mut req);
    let out = deploy::run(&req).unwrap_or_else(|e| panic!("{name}: {e:#}"));
    let text = std::fs::read_to_string(out.dir.join("summary.json")).expect("summary.json written");
    let json: serde_json::Value = serde_json::from_str(&text).expect("summary.json is JSON");
    (out, json)
}

pub fn metric(j: &serde_json::Value, key: &str) -> f64 {
    j["metrics"][key].as_f64().unwrap_or_else(|| panic!("metrics.{key} missing or null in {j}"))
}

pub fn within(measured: f64, predicted: f64, tol: f64, what: &str) {
    let err = (measured - predicted).abs() / predicted.abs();
    assert!(
        err <= tol,
        "{what}: measured {measured}, predicted {predicted}, error {:.2} % > {:.1} %",
        err * 100.0,
        tol * 100.0
    );
    eprintln!("{what}: measured {measured:.6}, predicted {predicted:.6}, error {:.3} %", err * 100.0);
}

/// The slave's start with its tool turned by `yaw` about the base's z (so that a registration
/// turned by `yaw` starts aligned instead of swinging the slave's wrist round at engagement).
pub fn slave_q0_turned(yaw: f64) -> Vec<f64> {
    let m = itasc::pr2::arm(itasc::pr2::Side::Right);
    let q0 = nalgebra::DVector::from_column_slice(&station::config::RIGHT_Q0);
    let tool = m.fk(&q0);
    let target = itasc::Pose::new(tool.p, nalgebra::Rotation3::from_euler_angles(0.0, 0.0, yaw) * tool.r);
    let (q, err) = m.inverse_kinematics(&q0, &target, 200);
    assert!(err < 1e-9, "IK to the turned tool: error {err}");
    q.as_slice().to_vec()
}

/// Clutch pressed for 1 s mid-circle: the slave's real tool moves < 1 mm while clutched; on
/// release the master takes the offset anew, so the slave's simulated tool re-engages under the
/// cap, and 2 s later the teleop error is back to its level before the clutch.
/// `cap_slack`: 1 in virtual time; as processes the speed is taken over 0.1 s windows of tick
/// times that jitter by a few ms on two shared cores (the compose and kill tests allow 1.3 too).
pub fn check_clutch(j: &serde_json::Value, what: &str, cap_slack: f64) {
    assert_eq!(j["stable"], true, "{what}: {}", j["stability"]);
    let c = &j["clutch"][0];
    let f = |k: &str| c[k].as_f64().unwrap_or_else(|| panic!("{what}: clutch.{k} in {c}"));
    eprintln!(
        "{what}: clutched {:.3}-{:.3} s; slave real tool moved {:.3} mm; re-engaged at {:.3} m/s (cap {}); teleop error {:.2} mm before, {:.2} mm from 2 s after",
        f("start_s"),
        f("end_s"),
        f("slave_real_motion_max_m") * 1e3,
        f("rejoin_sim_speed_max_mps"),
        f("speed_cap_mps"),
        f("teleop_error_before_rms_m") * 1e3,
        f("teleop_error_after_2s_rms_m") * 1e3
    );
    assert!(f("slave_real_motion_max_m") < 1e-3, "{what}: < 1 mm while clutched");
    assert!(f("rejoin_sim_speed_max_mps") <= cap_slack * f("speed_cap_mps"), "{what}: re-engagement under the cap");
    assert!(
        f("teleop_error_after_2s_rms_m") <= 1.2 * f("teleop_error_before_rms_m"),
        "{what}: the teleop error settles back within 2 s"
    );
}
