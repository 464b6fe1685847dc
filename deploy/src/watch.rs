//! The one watch loop of every real-time experiment (a run's processes, a soak, the compose
//! stack): poll until the run's clock passes the end, Ctrl-C, or the experiment says it is
//! done or failed; show progress meanwhile.

use crate::group::ProcessGroup;
use anyhow::Result;
use setup::progress::Progress;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use teleop_zenoh::RunClock;

/// The Ctrl-C flag (one handler per launcher process), armed again for a new experiment: every
/// experiment's watch, and any loop of its own, reads this one.
pub(crate) fn interrupt() -> Arc<AtomicBool> {
    let f = flag();
    f.store(false, Ordering::Relaxed);
    f
}

/// Whether Ctrl-C was pressed since the experiment armed the flag.
pub(crate) fn interrupted() -> bool {
    flag().load(Ordering::Relaxed)
}

fn flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let f = Arc::new(AtomicBool::new(false));
        let g = f.clone();
        let _ = ctrlc::set_handler(move || g.store(true, Ordering::Relaxed));
        f
    })
    .clone()
}

/// What one poll of the experiment found.
pub enum Poll {
    Go,
    /// Nothing left to watch (every process exited).
    Done,
    Failed(String),
}

/// How a watch ended.
#[derive(Debug, PartialEq, Eq)]
pub enum Ended {
    /// The clock passed the end, or the experiment was done.
    Finished,
    /// Ctrl-C.
    Interrupted,
    Failed(String),
}

pub struct Watch<'a> {
    pub clock: RunClock,
    /// The run's duration (progress), and how long past it to watch on, s.
    pub duration_s: f64,
    pub grace_s: f64,
    pub every: Duration,
    pub progress: &'a mut Progress,
}

impl Watch<'_> {
    /// Poll `each(now)` every `every` until the end; `Err` from `each` ends the watch with it.
    pub fn run(self, stop: &AtomicBool, mut each: impl FnMut(f64) -> Result<Poll>) -> Result<Ended> {
        let ended = loop {
            if stop.load(Ordering::Relaxed) {
                break Ended::Interrupted;
            }
            if self.clock.now() >= self.duration_s + self.grace_s {
                break Ended::Finished;
            }
            std::thread::sleep(self.every);
            match each(self.clock.now())? {
                Poll::Go => {}
                Poll::Done => break Ended::Finished,
                Poll::Failed(why) => break Ended::Failed(why),
            }
            self.progress.update(self.clock.now().clamp(0.0, self.duration_s));
        };
        self.progress.finish();
        Ok(if stop.load(Ordering::Relaxed) { Ended::Interrupted } else { ended })
    }
}

/// A process group's poll at `now`: a process other than `stopped` (one stopped on purpose)
/// that exits before `duration_s - 0.5` fails the run; every process gone ends the watch.
pub fn group_poll(group: &mut ProcessGroup, now: f64, duration_s: f64, stopped: Option<&str>) -> Poll {
    match group.exited_except(stopped) {
        Some((name, status)) if now < duration_s - 0.5 => Poll::Failed(format!(
            "{name} exited early ({status}); see {}",
            group.dir.join(format!("{name}.log")).display()
        )),
        _ if group.all_exited() => Poll::Done,
        _ => Poll::Go,
    }
}
