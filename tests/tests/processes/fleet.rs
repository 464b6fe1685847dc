//! `teleop fleet` on loopback: two pairs through one router, each its own session.

use deploy::fleet::{run, FleetArgs};
use deploy::Scenario;

/// Two pairs, 12 s: both stable, each pair's summary written, every process's CPU sampled (the
/// sum over the pairs and the router within what the host's processes used), the pairs' teleop
/// errors alike (independent sessions, the same scenario), and no process left running.
#[test]
fn two_pairs_on_loopback_run_apart_and_leave_nothing_behind() {
    let _serial = crate::serial();
    let out = std::env::temp_dir().join(format!("teleop-test-{}-fleet", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let args = FleetArgs {
        scenario: Scenario::Teleop,
        pairs: 2,
        driver: setup::Driver::Processes,
        duration: Some(12.0),
        rate_hz: None,
        link_delay_ms: 0.0,
        link_jitter_ms: 0.0,
        link_seed: 1,
        config: None,
        sets: Vec::new(),
        out: Some(out.clone()),
    };
    let (f, dir) = run(&args).expect("the fleet runs");
    eprintln!("{}", f.table());
    assert_eq!((f.pairs, f.pairs_stable), (2, 2));
    let sessions: std::collections::HashSet<_> = f.pair.iter().map(|p| p.session.clone()).collect();
    assert_eq!(sessions.len(), 2, "one session per pair");
    for p in &f.pair {
        assert!(dir.join(format!("processes/pair-{:02}/summary.json", p.pair)).exists());
        assert_eq!(p.cpu.len(), 4, "each of the pair's processes sampled: {:?}", p.cpu);
        assert!(p.cpu.iter().all(|c| c.cores > 0.0 && c.cores < 1.0), "{:?}", p.cpu);
        // a pose is used one 10 ms period after it is published, plus loopback's transport
        assert!(p.pose_age_us_p50 > 9_000.0 && p.pose_age_us_p99 < 30_000.0, "{p:?}");
    }
    let router = f.shared.infrastructure.iter().find(|c| c.name == "teleop-router").expect("router sampled");
    let ours = f.pair.iter().map(|p| p.cpu_cores).sum::<f64>() + router.cores;
    assert!(
        ours <= f.shared.host_busy_cores * 1.05,
        "{ours} cores of ours within the host's {}",
        f.shared.host_busy_cores
    );
    let (a, b) = (f.pair[0].teleop_error_rms_m.unwrap(), f.pair[1].teleop_error_rms_m.unwrap());
    assert!((a - b).abs() < 0.2 * a.max(b), "the same scenario, the same error: {a} vs {b}");
    for file in ["fleet.json", "fleet.md", "fleet.png"] {
        assert!(dir.join(file).exists(), "{file}");
    }
    // every process whose command line names the run's folder (/proc, not pgrep: no procps needed)
    let needle = out.display().to_string();
    let left: Vec<String> = std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| std::fs::read(e.path().join("cmdline")).ok())
        .map(|c| String::from_utf8_lossy(&c).replace('\0', " "))
        .filter(|c| c.contains(&needle))
        .collect();
    assert!(left.is_empty(), "left running: {left:?}");
    let _ = std::fs::remove_dir_all(&out);
}
