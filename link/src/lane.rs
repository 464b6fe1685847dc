//! One direction of the link, pure (time is an input): when does a chunk of bytes that arrived
//! at `t` leave the relay?
//!
//! The link carries a TCP byte stream, so it must keep the bytes in order. A chunk of `n` bytes
//! arriving at `t`:
//! - is serialised at the bandwidth limit after the chunks before it: it is on the wire from
//!   `max(t, busy_until)` for `8 n / rate`;
//! - then takes the one-way delay `L + U(-J, J)`, clipped at 0;
//! - with probability `loss` it is "lost" and retransmitted: TCP over a lossy path does not lose
//!   bytes, it delivers them one retransmission timeout later (Linux's minimum RTO, 200 ms) and
//!   holds every byte behind them (head-of-line blocking). That is what loss means on this link;
//! - never leaves before the chunk ahead of it (so jitter delays, it never reorders).
//!
//! While the link is cut nothing leaves; what arrived waits and leaves, in order, when the link is
//! healed (a partition that TCP outlives; a longer one than zenoh's lease closes the session).
//!
//! Over UDP ([`Lane::datagram`], for zenoh's QUIC links) loss is real: the datagram is dropped
//! (QUIC retransmits), jitter may reorder, and a cut drops what arrives or is due during it.
//!
//! A frozen link (a stalled path: a queue somewhere that stops and then drains) drops nothing:
//! what arrives or is due meanwhile waits, and leaves at once, in order, when it thaws.

use protocol::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// Linux's minimum TCP retransmission timeout: what one lost segment costs, s.
pub const RTO_MIN_S: f64 = 0.2;

/// The link's settings; every one can be changed while it runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkSettings {
    /// One-way delay, ms.
    pub delay_ms: f64,
    /// Half-width of the uniform jitter on the delay, ms.
    pub jitter_ms: f64,
    /// Probability that a chunk is lost once (and retransmitted after [`RTO_MIN_S`]).
    pub loss: f64,
    /// Bandwidth limit, kbit/s each way (0: none).
    pub rate_kbps: f64,
    /// The link is cut: nothing leaves until it is healed.
    pub cut: bool,
    /// The link is frozen: nothing leaves and nothing is dropped until it thaws.
    #[serde(default)]
    pub frozen: bool,
}

impl Default for LinkSettings {
    fn default() -> Self {
        Self { delay_ms: 0.0, jitter_ms: 0.0, loss: 0.0, rate_kbps: 0.0, cut: false, frozen: false }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("link setting {key}: {problem}")]
pub struct BadSetting {
    pub key: String,
    pub problem: String,
}

impl LinkSettings {
    pub fn validate(&self) -> Result<(), BadSetting> {
        let bad = |key: &str, problem: String| Err(BadSetting { key: key.into(), problem });
        for (key, v) in [("delay_ms", self.delay_ms), ("jitter_ms", self.jitter_ms), ("rate_kbps", self.rate_kbps)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, format!("must be a finite number >= 0, got {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return bad("loss", format!("must be a probability in [0, 1], got {}", self.loss));
        }
        Ok(())
    }

    /// Set one key from text (`delay_ms=50`), checked.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), BadSetting> {
        let mut next = *self;
        let num = || {
            value
                .parse::<f64>()
                .map_err(|_| BadSetting { key: key.into(), problem: format!("expected a number, got '{value}'") })
        };
        match key {
            "delay_ms" => next.delay_ms = num()?,
            "jitter_ms" => next.jitter_ms = num()?,
            "loss" => next.loss = num()?,
            "rate_kbps" => next.rate_kbps = num()?,
            "cut" | "frozen" => {
                let on = value.parse().map_err(|_| BadSetting {
                    key: key.into(),
                    problem: format!("expected true or false, got '{value}'"),
                })?;
                if key == "cut" {
                    next.cut = on;
                } else {
                    next.frozen = on;
                }
            }
            _ => {
                return Err(BadSetting {
                    key: key.into(),
                    problem: "unknown (delay_ms, jitter_ms, loss, rate_kbps, cut, frozen)".into(),
                })
            }
        }
        next.validate()?;
        *self = next;
        Ok(())
    }
}

/// Counters of one direction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LaneStats {
    pub chunks: u64,
    pub bytes: u64,
    /// Chunks that paid a retransmission timeout.
    pub retransmitted: u64,
    /// Longest time a chunk spent in the relay, s (cuts included).
    pub max_hold_s: f64,
    /// UDP: datagrams dropped by the loss setting, and by a cut.
    #[serde(default)]
    pub lost: u64,
    #[serde(default)]
    pub cut_dropped: u64,
    /// UDP: datagrams a freeze held (due while frozen; they left at the thaw).
    #[serde(default)]
    pub frozen_held: u64,
}

#[derive(Debug, Clone)]
pub struct Lane {
    rng: SplitMix64,
    busy_until: f64,
    last_leave: f64,
    pub stats: LaneStats,
}

impl Lane {
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64::new(seed),
            busy_until: f64::NEG_INFINITY,
            last_leave: f64::NEG_INFINITY,
            stats: LaneStats::default(),
        }
    }

    /// Serialisation at the bandwidth limit after what is ahead, then the delay with its jitter:
    /// when a chunk of `bytes` arriving at `t` would leave, and whether it is lost once.
    fn transit(&mut self, s: &LinkSettings, t: f64, bytes: usize) -> (f64, bool) {
        let start = t.max(self.busy_until);
        let wire = if s.rate_kbps > 0.0 { bytes as f64 * 8.0 / (s.rate_kbps * 1000.0) } else { 0.0 };
        self.busy_until = start + wire;
        self.stats.chunks += 1;
        self.stats.bytes += bytes as u64;
        let jitter = (2.0 * self.rng.uniform() - 1.0) * s.jitter_ms;
        let leave = self.busy_until + ((s.delay_ms + jitter) / 1000.0).max(0.0);
        (leave, s.loss > 0.0 && self.rng.uniform() < s.loss)
    }

    /// TCP: when a chunk of `bytes` arriving at `t` may leave (before any cut is applied).
    pub fn schedule(&mut self, s: &LinkSettings, t: f64, bytes: usize) -> f64 {
        let (mut leave, lost) = self.transit(s, t, bytes);
        if lost {
            leave += RTO_MIN_S;
            self.stats.retransmitted += 1;
        }
        leave = leave.max(self.last_leave);
        self.last_leave = leave;
        leave
    }

    /// UDP: when a datagram of `bytes` arriving at `t` leaves, or `None` when it is lost (with
    /// probability `loss`, really dropped: no retransmission here). Jitter may reorder datagrams,
    /// as on a real path.
    pub fn datagram(&mut self, s: &LinkSettings, t: f64, bytes: usize) -> Option<f64> {
        let (leave, lost) = self.transit(s, t, bytes);
        if lost {
            self.stats.lost += 1;
            return None;
        }
        Some(leave)
    }

    /// A chunk that arrived at `arrived` left at `left` (cuts included).
    pub fn left(&mut self, arrived: f64, left: f64) {
        self.stats.max_hold_s = self.stats.max_hold_s.max(left - arrived);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_jitter_in_order() {
        let s = LinkSettings { delay_ms: 20.0, jitter_ms: 10.0, ..Default::default() };
        let mut lane = Lane::new(3);
        let leaves: Vec<f64> = (0..2000).map(|i| lane.schedule(&s, i as f64 * 0.01, 100)).collect();
        assert!(leaves.windows(2).all(|w| w[1] >= w[0]), "order kept");
        let d: Vec<f64> = leaves.iter().enumerate().map(|(i, l)| l - i as f64 * 0.01).collect();
        assert!(d.iter().all(|d| (0.010 - 1e-12..=0.030 + 1e-12).contains(d)), "within L +- J");
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        assert!((mean - 0.020).abs() < 0.001, "mean delay {mean}");
    }

    #[test]
    fn bandwidth_serialises_a_burst() {
        // 100 chunks of 1250 bytes at once through 1000 kbit/s: 10 ms each, 1 s in all
        let s = LinkSettings { rate_kbps: 1000.0, ..Default::default() };
        let mut lane = Lane::new(1);
        let last = (0..100).map(|_| lane.schedule(&s, 0.0, 1250)).last().unwrap();
        assert!((last - 1.0).abs() < 1e-9, "{last}");
    }

    #[test]
    fn loss_is_a_retransmission_that_blocks_the_stream() {
        let s = LinkSettings { loss: 0.1, ..Default::default() };
        let mut lane = Lane::new(9);
        let leaves: Vec<f64> = (0..10_000).map(|i| lane.schedule(&s, i as f64 * 0.001, 10)).collect();
        let frac = lane.stats.retransmitted as f64 / 10_000.0;
        assert!((frac - 0.1).abs() < 0.01, "{frac}");
        // a chunk right after a retransmitted one waits for it
        let late = leaves.iter().enumerate().filter(|(i, l)| **l - *i as f64 * 0.001 > 0.1).count();
        assert!(late as f64 > 2.0 * lane.stats.retransmitted as f64, "head-of-line blocking: {late}");
    }

    #[test]
    fn datagrams_are_really_lost() {
        let s = LinkSettings { loss: 0.2, delay_ms: 5.0, ..Default::default() };
        let mut lane = Lane::new(4);
        let n = (0..10_000).filter(|i| lane.datagram(&s, *i as f64 * 0.001, 100).is_some()).count();
        assert!((n as f64 / 10_000.0 - 0.8).abs() < 0.015, "{n}");
        assert_eq!(lane.stats.lost as usize, 10_000 - n);
    }

    #[test]
    fn settings_are_checked_by_name() {
        let mut s = LinkSettings::default();
        s.set("delay_ms", "50").unwrap();
        assert_eq!(s.delay_ms, 50.0);
        let e = s.set("loss", "1.5").unwrap_err();
        assert_eq!(e.key, "loss");
        assert_eq!(s.loss, 0.0, "a bad value changes nothing");
        assert!(s.set("delay_ms", "abc").unwrap_err().problem.contains("'abc'"));
        assert!(s.set("latency", "1").unwrap_err().problem.contains("unknown"));
        s.set("cut", "true").unwrap();
        assert!(s.cut);
    }
}
