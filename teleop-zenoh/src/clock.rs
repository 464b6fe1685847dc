//! The run's clock: seconds since one epoch that every process of a run agrees on.
//!
//! A plan either carries the epoch (`run.epoch_unix`, as the launcher writes it) or leaves it 0,
//! and then the processes agree on one when they come up (hand-started, on separate hosts):
//! - each process declares a liveliness token `teleop/<s>/clock/<name>/<start_ms>`;
//! - once the tokens of every process named in `run.processes` are seen, each computes the same
//!   epoch from the same tokens, the latest start plus [`MARGIN_MS`], and declares
//!   `teleop/<s>/epoch/<epoch_ms>/<name>`;
//! - a process that comes up after that (a restarted station) adopts the epoch it finds.
//!
//! Across hosts this needs their clocks synchronised (NTP), as the poses' stamps already do.

use crate::net::NetError;
use crate::time::{unix_now, RunClock};
use protocol::{keys, RunTiming};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// From the moment every process is known to the run's t = 0, ms.
pub const MARGIN_MS: u64 = 1500;

/// The epoch the tokens agree on: an existing epoch token's (the smallest, should there be
/// two), else the latest start plus [`MARGIN_MS`] once every expected process has a clock token.
pub fn decide(clocks: &[(String, u64)], epochs: &[u64], expected: &[String], margin_ms: u64) -> Option<u64> {
    if let Some(e) = epochs.iter().min() {
        return Some(*e);
    }
    let mut latest: HashMap<&str, u64> = HashMap::new();
    for (name, ms) in clocks {
        let e = latest.entry(name.as_str()).or_insert(*ms);
        *e = (*e).max(*ms);
    }
    let all = expected.iter().all(|n| latest.contains_key(n.as_str()));
    all.then(|| expected.iter().map(|n| latest[n.as_str()]).max().unwrap_or(0) + margin_ms)
}

/// The clock of a run, and the tokens that tell the others about it (keep it alive).
pub struct Agreed {
    pub clock: RunClock,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
}

/// The keys of the tokens alive now.
type Seen = Arc<Mutex<Vec<String>>>;

/// Tokens seen under one key expression, kept by a liveliness subscriber with history.
fn watch(session: &zenoh::Session, key: String) -> Result<(zenoh::pubsub::Subscriber<()>, Seen), NetError> {
    let seen = Arc::new(Mutex::new(Vec::<String>::new()));
    let s = seen.clone();
    let sub = session
        .liveliness()
        .declare_subscriber(key.clone())
        .history(true)
        .callback(move |sample| {
            let k = sample.key_expr().as_str().to_string();
            if let Ok(mut g) = s.lock() {
                g.retain(|x| *x != k);
                if sample.kind() == SampleKind::Put {
                    g.push(k);
                }
            }
        })
        .wait()
        .map_err(|e| NetError::Declare { what: "liveliness subscriber", key, message: e.to_string() })?;
    Ok((sub, seen))
}

fn token(session: &zenoh::Session, key: String) -> Result<zenoh::liveliness::LivelinessToken, NetError> {
    crate::net::alive(session, key)
}

/// The run's clock for process `me`: the plan's epoch, or the one agreed with the others.
/// Waits (printing who is missing every 5 s) until it is known, or until `shutdown`.
pub fn agree(
    session: &zenoh::Session,
    name: &str,
    me: &str,
    timing: &RunTiming,
    shutdown: &Arc<AtomicBool>,
) -> Result<Option<Agreed>, NetError> {
    if timing.epoch_unix > 0.0 {
        let ms = (timing.epoch_unix * 1000.0).round() as u64;
        let t = token(session, keys::epoch(name, ms, me))?;
        return Ok(Some(Agreed { clock: RunClock { epoch_unix: timing.epoch_unix }, _tokens: vec![t] }));
    }
    let start_ms = (unix_now() * 1000.0) as u64;
    let (_c, clocks) = watch(session, keys::clock_all(name))?;
    let (_e, epochs) = watch(session, keys::epoch_all(name))?;
    let mine = token(session, keys::clock(name, me, start_ms))?;
    let mut last_note = Instant::now();
    loop {
        if shutdown.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let c: Vec<(String, u64)> =
            clocks.lock().map(|g| g.iter().filter_map(|k| keys::parse_clock(name, k)).collect()).unwrap_or_default();
        let e: Vec<u64> = epochs
            .lock()
            .map(|g| g.iter().filter_map(|k| keys::parse_epoch(name, k)).map(|p| p.0).collect())
            .unwrap_or_default();
        if let Some(ms) = decide(&c, &e, &timing.processes, MARGIN_MS) {
            let t = token(session, keys::epoch(name, ms, me))?;
            let epoch_unix = ms as f64 / 1000.0;
            tracing::info!(epoch_unix, "run epoch agreed");
            eprintln!("[{me}] run epoch {epoch_unix:.3} (t = 0 in {:.1} s)", epoch_unix - unix_now());
            return Ok(Some(Agreed { clock: RunClock { epoch_unix }, _tokens: vec![mine, t] }));
        }
        if last_note.elapsed() > Duration::from_secs(5) {
            last_note = Instant::now();
            let missing: Vec<&String> = timing.processes.iter().filter(|p| !c.iter().any(|(n, _)| n == *p)).collect();
            eprintln!("[{me}] waiting for {missing:?} to agree on the run's epoch (session '{name}')");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn every_process_computes_the_same_epoch() {
        let want = names(&["a", "b", "c"]);
        let c = vec![("a".to_string(), 1000), ("b".to_string(), 5000)];
        assert_eq!(decide(&c, &[], &want, 1500), None, "c is missing");
        let mut c2 = c.clone();
        c2.push(("c".into(), 3000));
        assert_eq!(decide(&c2, &[], &want, 1500), Some(6500));
        // the order tokens were seen in does not matter
        c2.reverse();
        assert_eq!(decide(&c2, &[], &want, 1500), Some(6500));
        // a process that comes later adopts the published epoch
        c2.push(("b".into(), 90_000));
        assert_eq!(decide(&c2, &[6500], &want, 1500), Some(6500));
        // an extra process not in the plan is ignored
        c2.push(("z".into(), 99_000));
        assert_eq!(decide(&c2[..3], &[], &want, 1500), Some(6500));
    }
}
