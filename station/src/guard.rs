//! The arm-side contract for an arm that applies any command it is sent (a ros2_control
//! `JointGroupPositionController`): what `sim-arm` refuses on its side, a station driving such
//! an arm refuses before it sends. Pure: time is an input.
//! - no command computed from a measurement older than `max_age_s` (by the station's clock,
//!   from the measurement's arrival): it is not sent, and the controller keeps the last one
//!   (it holds where it was sent);
//! - no step from the last command sent beyond the joints' velocity limits over the time
//!   between the measurements the two commands answer, one to two periods;
//! - a command of the wrong length or with a non-finite entry is not sent.
//! Each refusal and each limited step is counted ([`GuardCounts`]), for the report.

use serde::{Deserialize, Serialize};

/// What the guard did over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GuardCounts {
    pub sent: u64,
    /// Not sent: computed from a measurement older than the bound.
    pub stale: u64,
    /// Not sent: wrong length or a non-finite entry.
    pub malformed: u64,
    /// Sent with their step limited to the joints' velocity limits.
    pub limited: u64,
}

/// Why a command was not sent.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Withheld {
    #[error("command not sent: computed from a measurement {age_ms:.1} ms old (arm.driver.max_age_ms = {max_ms})")]
    Stale { age_ms: f64, max_ms: f64 },
    #[error("command not sent: {n} entries (the arm has {dof}) or a non-finite entry")]
    Malformed { n: usize, dof: usize },
}

#[derive(Debug, Clone)]
pub struct CommandGuard {
    velocity: Vec<f64>,
    period_s: f64,
    max_age_s: f64,
    /// The last command sent (empty before the first) and the measurement time it answered:
    /// the next command is written over it (no allocation per command).
    last: Vec<f64>,
    last_t: Option<f64>,
    pub counts: GuardCounts,
}

impl CommandGuard {
    /// `velocity`: each joint's limit (rad/s; not finite or not positive: not limited).
    pub fn new(velocity: Vec<f64>, period_s: f64, max_age_s: f64) -> Self {
        let last = Vec::with_capacity(velocity.len());
        Self { velocity, period_s, max_age_s, last, last_t: None, counts: GuardCounts::default() }
    }

    /// The last command sent.
    pub fn last(&self) -> Option<&[f64]> {
        self.last_t.map(|_| self.last.as_slice())
    }

    /// The command to send at `now` for the setpoint `q` computed from the measurement of
    /// `t_meas` (both the station's clock), or why it is not sent.
    pub fn check(&mut self, now: f64, t_meas: f64, q: &[f64]) -> Result<&[f64], Withheld> {
        let dof = self.velocity.len();
        if q.len() != dof || q.iter().any(|v| !v.is_finite()) {
            self.counts.malformed += 1;
            return Err(Withheld::Malformed { n: q.len(), dof });
        }
        let age = now - t_meas;
        if age > self.max_age_s {
            self.counts.stale += 1;
            return Err(Withheld::Stale { age_ms: age * 1e3, max_ms: self.max_age_s * 1e3 });
        }
        match self.last_t {
            None => {
                self.last.clear();
                self.last.extend_from_slice(q);
            }
            Some(t_prev) => {
                let t = self.period_s;
                let span = (t_meas - t_prev).clamp(t, 2.0 * t);
                let mut limited = false;
                for (i, v) in self.velocity.iter().enumerate() {
                    let step = q[i] - self.last[i];
                    let max = v * span;
                    // a joint without a finite, positive limit is not limited
                    if v.is_finite() && *v > 0.0 && step.abs() > max * (1.0 + 1e-9) {
                        self.last[i] += max.copysign(step);
                        limited = true;
                    } else {
                        self.last[i] = q[i];
                    }
                }
                self.counts.limited += u64::from(limited);
            }
        }
        self.counts.sent += 1;
        self.last_t = Some(t_meas);
        Ok(&self.last)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_or_malformed_command_is_not_sent_and_a_fresh_one_is() {
        let mut g = CommandGuard::new(vec![1.0, 1.0], 0.01, 0.03);
        // the control: fresh
        assert_eq!(g.check(1.0, 0.99, &[0.0, 0.0]), Ok(&[0.0, 0.0][..]));
        assert!(matches!(g.check(1.05, 1.0, &[0.0, 0.0]), Err(Withheld::Stale { .. })));
        assert!(matches!(g.check(1.05, 1.04, &[0.0]), Err(Withheld::Malformed { n: 1, dof: 2 })));
        assert!(matches!(g.check(1.05, 1.04, &[f64::NAN, 0.0]), Err(Withheld::Malformed { .. })));
        assert_eq!(g.counts, GuardCounts { sent: 1, stale: 1, malformed: 2, limited: 0 });
        assert_eq!(g.last(), Some(&[0.0, 0.0][..]));
    }

    #[test]
    fn a_step_beyond_the_velocity_limit_is_limited_to_it() {
        let mut g = CommandGuard::new(vec![1.0, f64::INFINITY], 0.01, 0.03);
        g.check(0.0, 0.0, &[0.0, 0.0]).unwrap();
        // within the limit (the control): 1 rad/s over one period is 0.01
        assert_eq!(g.check(0.01, 0.01, &[0.01, 5.0]).unwrap(), &[0.01, 5.0]);
        assert_eq!(g.counts.limited, 0);
        // a jump: limited on the limited joint only, from the last command sent
        assert_eq!(g.check(0.02, 0.02, &[1.0, -5.0]).unwrap(), &[0.02, -5.0]);
        // after a gap of 10 periods: at most two periods' worth
        let q = g.check(0.12, 0.12, &[1.0, 0.0]).unwrap()[0];
        assert!((q - 0.04).abs() < 1e-12, "{q}");
        assert_eq!(g.counts.limited, 2);
    }
}
