//! When the node publishes: its poses' sequence numbers, a held pose at most once per period
//! while the arm is silent, and a status once a second (and on every change of the mode, which
//! the node asks for itself).

#[derive(Debug, Clone)]
pub(super) struct Cadence {
    pub pose_seq: u64,
    pub status_seq: u64,
    last_hold_t: f64,
    last_status_t: f64,
}

impl Default for Cadence {
    fn default() -> Self {
        Self { pose_seq: 0, status_seq: 0, last_hold_t: f64::NEG_INFINITY, last_status_t: f64::NEG_INFINITY }
    }
}

impl Cadence {
    /// A held pose is due at `now` (0.9 of the period `dt` since the last: a tick's jitter does
    /// not skip one); taken when due.
    pub fn hold_due(&mut self, now: f64, dt: f64) -> bool {
        let due = now - self.last_hold_t >= 0.9 * dt;
        if due {
            self.last_hold_t = now;
        }
        due
    }

    /// The once-a-second status is due at `now`; taken when due.
    pub fn status_due(&mut self, now: f64) -> bool {
        let due = now - self.last_status_t >= 1.0;
        if due {
            self.last_status_t = now;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_pose_per_period_a_status_per_second() {
        let mut c = Cadence::default();
        let ticks: Vec<f64> = (0..300).map(|k| k as f64 * 0.005).collect(); // 200 Hz ticks, 1.5 s
        let held = ticks.iter().filter(|t| c.hold_due(**t, 0.01)).count();
        assert_eq!(held, 150, "every other 5 ms tick at a 10 ms period");
        let statuses: Vec<f64> = ticks.iter().copied().filter(|t| c.status_due(*t)).collect();
        assert_eq!(statuses.len(), 2, "{statuses:?}");
        assert!(statuses[0] == 0.0 && (statuses[1] - 1.0).abs() < 1e-9, "{statuses:?}");
    }
}
