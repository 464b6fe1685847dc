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
