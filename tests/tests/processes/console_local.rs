//! `teleop console --in-process`: the four nodes in the launcher's process, paced by the wall
//! clock, the page's inputs through the in-memory ports. A WebSocket client (the page's own
//! protocol) steps the hand target 5 mm every 0.1 s to 5 cm, picks `tdpa_channel` (refused, with
//! the reason: the pair runs the delay's local model) and then `tdpa`, records a window; the
//! run's trace (the arms' ground truth) says what happened.

use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::Message;

fn col(tr: &station::trace::Trace, name: &str) -> Vec<f64> {
    assert!(tr.has(name), "the trace has {name}");
    tr.col(name)
}

/// The page's side: connect (the run starts the server first), then the inputs; returns the
/// run time (the newest measurement's, from the state) at each named step.
fn operate(addr: &str) -> Vec<(&'static str, f64)> {
    let deadline = Instant::now() + Duration::from_secs(30);
    let stream = loop {
        match TcpStream::connect(addr) {
            Ok(s) => break s,
            Err(e) if Instant::now() < deadline => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(100));
            }
            Err(e) => panic!("the console at {addr} never came up: {e}"),
        }
    };
    let (mut ws, _) = tungstenite::client(format!("ws://{addr}/ws"), stream).expect("the WebSocket handshake");
    let mut t = 0.0;
    let mut refused: Vec<String> = vec![];
    let mut read_for = |ws: &mut tungstenite::WebSocket<TcpStream>, secs: f64, t: &mut f64| {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            if let Ok(Message::Text(m)) = ws.read() {
                let v: serde_json::Value = serde_json::from_str(&m).unwrap();
                if v["op"] == "state" {
                    *t = v["t"].as_f64().unwrap_or(*t);
                }
                if v["op"] == "error" {
                    refused.push(v["message"].as_str().unwrap_or_default().to_string());
                }
            }
        }
    };
    let mut steps = vec![];
    read_for(&mut ws, 3.0, &mut t);
    steps.push(("target", t));
    for k in 1..=10 {
        let p = serde_json::json!({"op": "target", "p": [0.005 * k as f64, 0.0, 0.0]});
        ws.send(Message::text(p.to_string())).unwrap();
        read_for(&mut ws, 0.1, &mut t);
    }
    read_for(&mut ws, 3.0, &mut t);
    steps.push(("passivity", t));
    ws.send(Message::text(r#"{"op":"passivity","scheme":"tdpa_channel"}"#)).unwrap();
    read_for(&mut ws, 0.3, &mut t);
    ws.send(Message::text(r#"{"op":"passivity","scheme":"tdpa"}"#)).unwrap();
    ws.send(Message::text(r#"{"op":"record","on":true}"#)).unwrap();
    read_for(&mut ws, 3.0, &mut t);
    ws.send(Message::text(r#"{"op":"record","on":false}"#)).unwrap();
    read_for(&mut ws, 0.5, &mut t);
    steps.push(("end", t));
    let _ = ws.close(None);
    drop(read_for);
    // one refusal, the channel layer's, naming why
    assert!(
        refused.len() == 1 && refused[0].contains("tdpa_channel cannot run with teleop.delay.strategy=mediated"),
        "the console refused: {refused:?}"
    );
    steps
}

#[test]
fn the_console_runs_in_process_in_real_time() {
    let _serial = crate::serial();
    let addr = format!("127.0.0.1:{}", deploy::group::free_port().unwrap());
    let a = addr.clone();
    let page = std::thread::spawn(move || operate(&a));
    let duration = 14.0;
    let (run, summary) = crate::run(setup::Scenario::Teleop, "console-local", &["hand.live=true"], |r| {
        r.driver = setup::Driver::RealTime;
        r.duration_s = Some(duration);
        r.console = Some(addr);
    });
    let steps = page.join().expect("the page's client");
    let step = |k: &str| steps.iter().find(|(n, _)| *n == k).unwrap().1;
    eprintln!("steps (run time, s): {steps:?}");
    assert!(summary.stable, "{:?}", summary.stability);
    assert_eq!(summary.driver, setup::Driver::RealTime);
    // paced by the wall clock: not faster than real time (the loop's own wall time)
    let f = summary.timing.realtime_factor;
    eprintln!("{duration} s of run in {:.2} s of wall time (factor {f:.3})", summary.timing.wall_s);
    assert!(f <= 1.02, "the run went faster than real time: {f}");
    let tr = &run.trace;
    let (t, mx, sx) = (col(tr, "t"), col(tr, "m_real_x"), col(tr, "s_real_x"));
    let at = |xs: &[f64], when: f64| xs[t.iter().position(|&x| x >= when).unwrap_or(t.len() - 1)];
    let (t0, t1) = (step("target") - 0.1, step("passivity"));
    let (m, s) = (at(&mx, t1) - at(&mx, t0), at(&sx, t1) - at(&sx, t0));
    eprintln!("target 5 cm in 1 s: master real tool {:.1} mm, slave real tool {:.1} mm", m * 1e3, s * 1e3);
    assert!(m >= 0.04 && s >= 0.035, "the master followed the hand and the slave the master: {m} m, {s} m");
    // the passivity pick reached both stations through the bus
    for side in ["m", "s"] {
        let mode = col(tr, &format!("{side}_pc_scheme"));
        let after: Vec<f64> = t.iter().zip(&mode).filter(|(&x, _)| x > t1 + 0.5).map(|(_, m)| *m).collect();
        assert!(!after.is_empty() && after.iter().all(|m| *m == 1.0), "{side}_pc_scheme after the pick (tdpa)");
        assert!(t.iter().zip(&mode).all(|(&x, m)| x >= t1 || *m == 0.0), "{side}_pc_scheme 0 before it");
    }
    // the recording: exactly the run's rows in its window
    let dirs: Vec<_> = std::fs::read_dir(run.dir.join("recordings")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    let note: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dirs[0].join("recording.json")).unwrap()).unwrap();
    let (from, to) = (note["from_s"].as_f64().unwrap(), note["to_s"].as_f64().unwrap());
    let w = report::outputs::read_csv(&dirs[0].join("trace.csv")).unwrap();
    let inside: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= from && t[k] < to).collect();
    eprintln!("recording {from:.2}..{to:.2} s: {} rows, the run has {} in it", w.len(), inside.len());
    assert!(to - from > 2.5 && w.len() == inside.len());
    // trace.csv holds 9 decimals
    let wx = col(&w, "m_real_x");
    assert!(inside.iter().zip(&wx).all(|(&k, x)| (x - mx[k]).abs() <= 1e-9), "the window's rows are the run's");
}
