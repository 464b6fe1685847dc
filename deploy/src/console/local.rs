//! `teleop console --in-process`: the four nodes in this process (the harness's
//! [`setup::harness::Pair`], the same nodes the processes run), paced by the wall clock, one
//! period per `1/rate_hz` of real time. The page's inputs go through the in-memory ports
//! (`Bus::clutch`, `Bus::channel`, `Bus::passivity`) and the master arm node's hand input; what
//! the page shows comes from the messages the processes would publish (the arms' measurements
//! and truth, the stations' setpoints, telemetry and statuses), through [`super::view::Seen`]'s
//! one path. Periods that start late are counted and said.

use super::{Command, Sink};
use anyhow::Result;
use protocol::JointInterface;
use report::run::RunOutput;
use setup::harness::{Pair, Recorder};
use setup::progress::Progress;
use setup::RunRequest;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// Feed what the page shows from the period just stepped.
fn feed(console: &super::Console, pair: &mut Pair) {
    let Ok(mut seen) = console.seen().lock() else { return };
    let v = &console.views;
    let rig = &mut pair.rig;
    if let Some((m, _)) = rig.m_arm.read() {
        seen.measurement(0, &v[0], &m);
    }
    seen.truth(0, &v[0], &rig.m_arm.truth());
    if let Some((_, s_arm)) = rig.slave.as_mut() {
        if let Some((m, _)) = s_arm.read() {
            seen.measurement(1, &v[1], &m);
        }
        seen.truth(1, &v[1], &s_arm.truth());
    }
    for (i, tick) in [pair.master_tick(), pair.slave_tick()].into_iter().enumerate() {
        if let Some(sp) = &tick.setpoint {
            seen.setpoint(i, &v[i], sp);
        }
        if let Some(t) = &tick.telemetry {
            seen.telemetry(i, &v[i], t);
        }
        if let Some(s) = &tick.status {
            seen.status(i, s);
        }
    }
}

/// Run `req`'s scenario in real time in this process with the console on `req.console`.
pub fn run(req: &RunRequest) -> Result<RunOutput> {
    let (cfg, duration_s, rig, dir) = report::run::prepare(req)?;
    let bind = req.console.as_deref().unwrap_or(super::DEFAULT_BIND);
    let (tx, rx) = std::sync::mpsc::channel();
    let console = super::serve(bind, req.scenario, &cfg, Sink::Local(tx))?;
    let open = if console.addr.ip().is_loopback() { "" } else { " (beyond loopback: the page has no authentication)" };
    eprintln!("[teleop] console (in-process, real time): open http://{}/{open}", console.addr);
    let stop = crate::watch::interrupt();
    let dt = 1.0 / cfg.rate_hz;
    let n = (duration_s * cfg.rate_hz).round() as u64;
    let mut pair = Pair::new(rig, cfg.scenario.slave_phase_s);
    let mut rec = Recorder::default();
    let mut progress = Progress::new("console", duration_s, "real time", req.progress);
    let (start, mut late, mut ran) = (Instant::now(), 0u64, 0u64);
    for k in 0..n {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let t = k as f64 * dt;
        let due = start + Duration::from_secs_f64(t);
        match due.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None if start.elapsed().as_secs_f64() - t > dt => late += 1,
            None => {}
        }
        // the page's inputs since the last period, as the processes get them on their keys
        let mut clutch = None;
        while let Ok(c) = rx.try_recv() {
            match c {
                Command::Hand(h) => {
                    pair.rig.m_arm.set_hand_target(&h);
                }
                Command::Clutch(c) => clutch = Some(c),
                Command::Channel(c) => pair.bus.channel(c),
                Command::Passivity(p) => pair.bus.passivity(p),
            }
        }
        pair.step(t, clutch, false, &mut rec.us);
        rec.row(&mut pair, t, false);
        feed(&console, &mut pair);
        progress.update(t);
        ran = k + 1;
    }
    progress.finish();
    let ran_s = ran as f64 * dt;
    if late > 0 {
        eprintln!("[teleop] console: {late} of {ran} periods started more than a period late");
    }
    let recordings = console.recordings(ran_s);
    drop(console);
    let (trace, stats) = rec.finish(&pair, start.elapsed().as_secs_f64(), ran < n);
    report::window::write_all(req, &cfg, &trace, &stats, &recordings, &dir);
    report::run::finish(req, &cfg, ran_s.max(dt), dir, trace, &stats, None)
}
