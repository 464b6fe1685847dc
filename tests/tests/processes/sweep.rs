//! Latency sweeps: in virtual time, an unstable point of the delay map caught by the verdict
//! and recovered by the passivity layer; and a short sweep of the real processes.

use deploy::sweep::run;
use deploy::Scenario;
use setup::grid::{SweepRequest, Vary};
use setup::Driver;

fn request(driver: Driver, latencies: &[f64], name: &str) -> SweepRequest {
    let out = std::env::temp_dir().join(format!("teleop-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    SweepRequest {
        base: deploy::RunRequest::new(Scenario::Teleop),
        driver,
        latencies_ms: latencies.to_vec(),
        jitter_ms: vec![0.0],
        jitter_frac: Vec::new(),
        losses: vec![0.0],
        seeds: 1,
        vary: Vec::new(),
        out,
        jobs: 2,
    }
}

/// 50 ms one way: plain position-position grows an oscillation that hands energy back to the
/// operator; the same point with the passivity layer (`teleop.passivity=tdpa`) is stable.
#[test]
fn virtual_time_sweep_catches_the_unstable_point_and_tdpa_recovers_it() {
    let _serial = crate::serial();
    let mut req = request(Driver::InProcess, &[0.0, 50.0], "sweep-vt");
    req.base.duration_s = Some(40.0);
    // plain position-position under delay, not the default's local model
    req.base.sets = vec!["teleop.delay.strategy=direct".into(), "teleop.delay.guard=false".into()];
    req.vary = vec!["teleop.passivity=off,tdpa".parse::<Vary>().unwrap()];
    let rows = run(&req).expect("sweep runs");
    assert_eq!(rows.len(), 4);
    let at =
        |lat: f64, pc: &str| rows.iter().find(|r| r.latency_ms == lat && r.vary[0].1 == pc).expect("point ran").clone();
    let (free, plain, tdpa) = (at(0.0, "off"), at(50.0, "off"), at(50.0, "tdpa"));
    eprintln!("{plain:?}\n{tdpa:?}");
    assert!(free.stable && !plain.stable && tdpa.stable);
    assert!(plain.ports_returned_max_j > 1.0, "the plain pair hands energy back: {plain:?}");
    assert!(plain.oscillation_max_m > 0.005 && tdpa.oscillation_max_m < 0.005);
    // at 0 ms the layer observes and does nothing
    let free_tdpa = at(0.0, "tdpa");
    assert_eq!(free_tdpa.metrics.teleop_error_rms_m, free.metrics.teleop_error_rms_m);
    for f in ["sweep.csv", "sweep.md", "sweep.png"] {
        assert!(req.out.join(f).exists(), "{f} written");
    }
    let csv = std::fs::read_to_string(req.out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "a header and one row per point");
    assert!(csv.lines().next().unwrap().contains("teleop.passivity"));
}

/// The real processes over Zenoh on loopback. Plain position-position at 50 ms goes unstable as
/// processes too (measured: joints at 5.7 times their speed limit within 30 s). The default (the
/// master's local model under delay) at 0 ms and at 200 ms + 40 ms jitter + 5 % loss for 60 s:
/// stable, at most 0.05 J handed back, and at 200 ms the operator's free-motion push and the
/// slave's time-aligned error within 20 % of the same point in virtual time.
#[test]
fn processes_sweep_at_0_50_and_200_ms() {
    let _serial = crate::serial();
    let mut plain = request(Driver::Processes, &[50.0], "sweep-proc-plain");
    plain.base.duration_s = Some(30.0);
    plain.base.sets = vec!["teleop.delay.strategy=direct".into(), "teleop.delay.guard=false".into()];
    let rows = run(&plain).expect("sweep runs");
    eprintln!("plain 50 ms: {:?}", rows[0]);
    assert!(!rows[0].stable, "{:?}", rows[0]);
    let mut req = request(Driver::Processes, &[0.0, 200.0], "sweep-proc");
    req.base.duration_s = Some(60.0);
    req.jitter_frac = vec![0.2];
    req.losses = vec![0.05];
    let rows = run(&req).expect("sweep runs");
    assert_eq!(rows.len(), 2);
    for r in &rows {
        let s = test_support::read_summary(&req.out.join(&r.dir).join("summary.json"));
        assert_eq!(s.driver, Driver::Processes);
        assert_eq!(s.latency_ms, r.latency_ms);
        let net = &s.network.master_to_slave;
        // what crossed the link (`received`); with 40 ms of jitter the channel reorders and the
        // receiver keeps the newest, so `delivered` is 40 % of it (measured 2376 of 5999)
        let (sent, delivered) = (net.sent as f64, net.received as f64);
        eprintln!(
            "{} ms: stable {}, teleop error {:.2} mm, {delivered}/{sent} delivered, {:?}",
            r.latency_ms,
            r.stable,
            r.metrics.teleop_error_rms_m.unwrap() * 1e3,
            r.delay
        );
        assert!(delivered >= 0.85 * sent, "{net:?}");
        assert!(r.stable && r.ports_returned_max_j <= 0.05, "{r:?}");
    }
    // latency costs tracking
    assert!(rows[1].metrics.teleop_error_rms_m > rows[0].metrics.teleop_error_rms_m);
    // the same 200 ms point in virtual time
    let (_, vt) = test_support::run(Scenario::Teleop, "sweep-proc-vt", &[], |r| {
        r.latency_ms = Some(200.0);
        r.jitter_ms = Some(40.0);
        r.loss = Some(0.05);
        r.seed = Some(1);
        r.duration_s = Some(60.0);
    });
    let p = &rows[1].delay;
    for (what, a, b) in [
        ("free hand force", p.free_hand_force_rms_n, vt.delay.free_hand_force_rms_n),
        ("aligned error", p.free_aligned_error_rms_m, vt.delay.free_aligned_error_rms_m),
    ] {
        let (a, b) = (a.expect("processes figure"), b.expect("virtual-time figure"));
        eprintln!("{what}: processes {a:.4}, virtual time {b:.4} ({:+.1} %)", 100.0 * (a / b - 1.0));
        assert!((a - b).abs() <= 0.2 * b, "{what}: processes {a} vs virtual time {b}");
    }
}
