//! `teleop console` driven by a real headless browser (`deploy/tests/console_browser.py`:
//! Debian's chromium and chromium-driver, PyPI selenium; skipped, naming what is
//! missing, `.ci/run` installs them). The page's inputs are checked against the run's trace,
//! the arms' ground truth: the master's real tool follows the dragged hand target, the slave's
//! follows the master, the clutch holds the slave while the target moves on, the release
//! re-engages through the speed cap, and the latency slider's 200 ms shows in the delay the
//! master measures, and the passivity list switches both stations (their traces' `pc_scheme`).

use std::process::Command;

fn col(tr: &station::trace::Trace, name: &str) -> Vec<f64> {
    tr.col(name)
}

#[test]
fn a_browser_drives_the_master_clutches_and_sets_the_delay_and_passivity() {
    test_needs::need!(
        test_needs::file("/usr/bin/chromium".as_ref(), "apt-get install chromium"),
        test_needs::file("/usr/bin/chromedriver".as_ref(), "apt-get install chromium-driver"),
        test_needs::python(&["selenium"]),
    );
    let _serial = crate::serial();
    let bind = format!("127.0.0.1:{}", deploy::group::free_port().unwrap());
    let url = format!("http://{bind}/");
    let runner = std::thread::spawn(move || {
        crate::run(setup::Scenario::Teleop, "console", &["hand.live=true"], |r| {
            r.driver = setup::Driver::Processes;
            r.duration_s = Some(40.0);
            r.console = Some(bind);
        })
    });
    let dir = std::env::temp_dir().join(format!("teleop-test-{}-console", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (out_json, shot) = (dir.join("browser.json"), dir.join("console.png"));
    let o = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/tests/console_browser.py"))
        .arg(&url)
        .arg(&out_json)
        .arg(&shot)
        .output()
        .expect("python3 runs");
    eprintln!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "the browser script failed");
    let (run, summary) = runner.join().expect("the run's thread");
    let b: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out_json).unwrap()).unwrap();
    let step = |k: &str| b["steps"][k].as_f64().unwrap_or_else(|| panic!("step {k}: {b}"));
    let tr = &run.trace;
    let (t, mx, sx) = (col(tr, "t"), col(tr, "m_real_x"), col(tr, "s_real_x"));
    let at = |xs: &[f64], when: f64| {
        let i = t.iter().position(|&x| x >= when).unwrap_or(t.len() - 1);
        xs[i]
    };
    eprintln!("steps (run time, s): {}", b["steps"]);
    assert!(summary.stable, "{:?}", summary.stability);

    // 5 cm of hand target along x: the master's real tool moved at least 4 cm, the slave's followed within 2 s
    let (t0, t1) = (step("arrows") - 0.2, step("clutch_on"));
    let m_moved = at(&mx, t1) - at(&mx, t0);
    let s_moved = at(&sx, t1) - at(&sx, t0);
    eprintln!("target 5 cm: master real tool {:.1} mm, slave real tool {:.1} mm", m_moved * 1e3, s_moved * 1e3);
    assert!(
        (b["target_after_drag"][0].as_f64().unwrap() - 0.05).abs() < 0.006,
        "the page's target: {}",
        b["target_after_drag"]
    );
    assert!(m_moved >= 0.04, "master moved {m_moved} m");
    let lag = t
        .iter()
        .zip(&mx)
        .zip(&sx)
        .filter(|((&x, _), _)| x > step("drag") + 2.0 && x < t1)
        .map(|((_, m), s)| (m - s).abs());
    let worst = lag.fold(0.0, f64::max);
    assert!(
        s_moved >= 0.035 && worst < 0.01,
        "the slave follows within 2 s: moved {s_moved} m, {worst} m behind after"
    );

    // clutched: the slave's real tool still while the master's target moves 3 cm on
    let (c0, c1) = (step("clutch_on") + 0.2, step("clutch_off"));
    let s_span = t.iter().zip(&sx).filter(|(&x, _)| x >= c0 && x <= c1).map(|(_, s)| *s);
    let (lo, hi) = s_span.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| (a.min(s), b.max(s)));
    let m_on = at(&mx, c1) - at(&mx, c0);
    eprintln!("clutched: slave real tool within {:.2} mm while the master moved {:.1} mm", (hi - lo) * 1e3, m_on * 1e3);
    assert!(hi - lo < 0.001, "the slave moved {} m while clutched", hi - lo);
    assert!(m_on > 0.015, "the master went on with the target: {m_on} m");
    // released: re-engaged through the speed cap
    let capped = col(tr, "s_engage_capped");
    let after: Vec<f64> = t.iter().zip(&capped).filter(|(&x, _)| x > c1 && x < c1 + 3.0).map(|(_, c)| *c).collect();
    assert!(after.contains(&1.0), "the slave re-engaged capped after the release");

    // 200 ms on the slider: the master measures the delay of the slave's poses (its local model's input)
    let delay = col(tr, "m_delay_ms");
    let d0 = step("delay");
    let late: Vec<f64> = t.iter().zip(&delay).filter(|(&x, &d)| x > d0 + 3.0 && d >= 0.0).map(|(_, d)| *d).collect();
    let mean = late.iter().sum::<f64>() / late.len().max(1) as f64;
    eprintln!("200 ms on the slider: the master measured {mean:.0} ms (pose age shown {})", b["pose_age_ms"]);
    assert!(!late.is_empty() && (mean - 210.0).abs() < 40.0, "measured delay {mean} ms");
    let age = b["pose_age_ms"]["master"].as_f64().unwrap();
    assert!((age - 210.0).abs() < 60.0, "the page showed a pose age of {age} ms");

    // tdpa from the passivity list: both stations run it (their traces' `pc_scheme`, 0 off,
    // 1 tdpa) within 1 s, and the page shows what their statuses say
    let p0 = step("passivity");
    for side in ["m", "s"] {
        let mode = col(tr, &format!("{side}_pc_scheme"));
        let before = t.iter().zip(&mode).filter(|(&x, _)| x < p0).all(|(_, m)| *m == 0.0);
        let after: Vec<f64> = t.iter().zip(&mode).filter(|(&x, _)| x > p0 + 1.0).map(|(_, m)| *m).collect();
        let since = t.iter().zip(&mode).find(|(&x, &m)| x >= p0 && m == 1.0).map(|(x, _)| x - p0);
        eprintln!("passivity list to tdpa: {side}_pc_scheme 1 from {since:?} s after the pick");
        assert!(before && !after.is_empty() && after.iter().all(|m| *m == 1.0), "{side}: pc_scheme {before} {after:?}");
    }
    assert_eq!(b["passivity"], serde_json::json!({"master": "tdpa", "slave": "tdpa"}), "the page shows the statuses'");

    // the record button, pressed before and after the passivity pick: one window, written when
    // the run ended as a run folder holding exactly the run's rows in it (the writer against
    // its source: plumbing)
    let rec = &b["recording"];
    eprintln!("recording: {rec}");
    let w = rec["windows"].as_array().filter(|w| w.len() == 1).unwrap_or_else(|| panic!("one window: {rec}"));
    let (from, to) = (w[0][0].as_f64().unwrap(), w[0][1].as_f64().unwrap());
    assert!(from >= step("record_on") - 0.1 && to <= step("record_off") + 0.1 && to - from > 2.0, "{from}..{to}");
    let folders: Vec<_> = std::fs::read_dir(run.dir.join("recordings")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(folders.len(), 1, "{folders:?}");
    for f in ["summary.json", "trace.csv", "config.toml", "run.mcap", "recording.json"] {
        assert!(folders[0].join(f).exists(), "{} in {}", f, folders[0].display());
    }
    let wtr = report::outputs::read_csv(&folders[0].join("trace.csv")).unwrap();
    let inside: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= from && t[k] < to).collect();
    let wx = col(&wtr, "s_real_x");
    eprintln!("recording {from:.2}..{to:.2} s: {} rows, the run has {} in it", wtr.len(), inside.len());
    assert!(
        wtr.len() == inside.len() && inside.iter().zip(&wx).all(|(&k, x)| (x - sx[k]).abs() <= 1e-9),
        "the window's rows (9 decimals)"
    );
    assert!((col(&wtr, "t")[0] - (t[inside[0]] - from)).abs() < 1e-9, "t from the window's start");

    // the page: its frame rate, its refusals, a screenshot
    let stats = &b["stats"];
    let fps = stats["fps"].as_f64().unwrap();
    let errors: Vec<&str> = stats["errors"].as_array().unwrap().iter().filter_map(|e| e.as_str()).collect();
    // figures to report, not verdicts (timing on this machine varies): the frame rate, and the
    // display latency of the five arrow steps taken at rest
    let lat: Vec<f64> = stats["latencies"].as_array().unwrap().iter().filter_map(|v| v.as_f64()).take(5).collect();
    eprintln!("page: {fps:.0} fps; display latency of the arrow steps {lat:.0?} ms; errors {errors:?}");
    assert!(fps > 0.0 && !lat.is_empty(), "the page drew and measured");
    assert!(errors.iter().any(|e| e.starts_with("not JSON")) && errors.iter().any(|e| e.contains("'latency_ms' -5")));
    // a second tab watches: it gets the state, is not the operator, and its target is refused
    let second = &b["second_tab"];
    eprintln!("second tab: {second}");
    assert!(second["states"].as_u64().unwrap() > 10 && second["operator"] == false, "{second}");
    assert!(second["errors"]
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e.as_str().unwrap().contains("another tab is the operator")));
    let end = step("end");
    let still = t.iter().zip(&mx).filter(|(&x, _)| x > end - 1.5 && x <= end).map(|(_, m)| *m);
    let (lo, hi) = still.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| (a.min(m), b.max(m)));
    assert!(hi - lo < 0.002, "the refused target did not move the master: {} m", hi - lo);
    assert!(std::fs::metadata(&shot).unwrap().len() > 20_000, "a screenshot");
    let keep = run.dir.join("console.png");
    std::fs::copy(&shot, &keep).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
