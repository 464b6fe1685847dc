//! The run's time: seconds since the run's epoch (Unix time), the clock every driver and every
//! stamp on the wire uses. Two hosts' clocks need not agree: the stations read a peer's stamps
//! through the offset their round trip measures (`station::round_trip`, NTP's four stamps), so
//! a host whose clock is off shifts only when its run starts and ends.

use std::time::Duration;

pub fn unix_now() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// Seconds since the run's epoch (negative before it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunClock {
    pub epoch_unix: f64,
}

impl RunClock {
    pub fn now(&self) -> f64 {
        unix_now() - self.epoch_unix
    }

    /// Sleep until the run's time `t` (returns at once if it has passed).
    pub fn sleep_until(&self, t: f64) {
        let wait = t - self.now();
        if wait > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wait.min(3600.0)));
        }
    }
}
