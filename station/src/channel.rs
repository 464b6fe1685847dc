//! The injectable latency/jitter channel, the same code in virtual time (the in-process pose
//! delay line) and in real time (on a station's incoming pose stream).
//!
//! Each message sent at `t` arrives at `t + d` with `d` uniform on `[L - J, L + J]` clipped at
//! zero (`L` = latency, `J` = jitter), or is lost with probability `loss`. Jitter can reorder
//! messages. On receive the newest arrived sample wins: older ones that arrived in the same
//! window are counted as `superseded`, and any sample not newer than the last one delivered is
//! dropped and counted as `dropped_stale` — unless nothing was delivered for
//! [`RESTART_AFTER_S`]: then an old sequence number means the sender restarted, and its new
//! stream is taken (counted in `restarts`).
//!
//! A stall (`stall_from_s`, `stall_s`) is a link that freezes and then delivers its backlog at
//! once: every message that would arrive within `[from, from + s)` arrives at `from + s`, as a
//! reliable link's queue does when it unblocks (counted in `stalled`).

use crate::rng::SplitMix64;
use protocol::Sequenced;
use serde::{Deserialize, Serialize};

/// Silence after which a lower sequence number is a restarted sender, not a stale sample.
pub const RESTART_AFTER_S: f64 = 0.5;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    pub latency_ms: f64,
    pub jitter_ms: f64,
    /// Probability in [0, 1] that a message is lost.
    pub loss: f64,
    pub seed: u64,
    /// A stall: from this run time (s) for `stall_s` nothing arrives; then the backlog at once.
    pub stall_from_s: f64,
    /// The stall's length, s (0: none).
    pub stall_s: f64,
    /// The sender's clock reads this far ahead of the receiver's, ms: its stamps arrive shifted
    /// by it (a host without a common time source, in virtual time). Not a key of its own: the
    /// harness sets it from `channel.slave_clock_ms` (the master's channel that, the slave's its
    /// negative); processes run on their hosts' own clocks instead.
    #[serde(skip)]
    pub peer_clock_ms: f64,
}

impl Default for ChannelConfig {
    fn default() -> Self {
        Self {
            latency_ms: 0.0,
            jitter_ms: 0.0,
            loss: 0.0,
            seed: 1,
            stall_from_s: 0.0,
            stall_s: 0.0,
            peer_clock_ms: 0.0,
        }
    }
}

impl ChannelConfig {
    /// Keys are named without their table (`loss`); the caller adds it with `Invalid::within`.
    pub fn validate(&self) -> Result<(), itasc::Invalid> {
        itasc::invalid::non_negative("latency_ms", self.latency_ms)?;
        itasc::invalid::non_negative("jitter_ms", self.jitter_ms)?;
        itasc::invalid::non_negative("stall_from_s", self.stall_from_s)?;
        itasc::invalid::non_negative("stall_s", self.stall_s)?;
        if !self.peer_clock_ms.is_finite() {
            return Err(itasc::Invalid::new("peer_clock_ms", format!("must be finite, got {}", self.peer_clock_ms)));
        }
        if !(0.0..=1.0).contains(&self.loss) {
            return Err(itasc::Invalid::new("loss", format!("must be a probability in [0, 1], got {}", self.loss)));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChannelStats {
    pub sent: u64,
    pub received: u64,
    pub dropped_stale: u64,
    pub superseded: u64,
    pub lost_injected: u64,
    #[serde(default)]
    pub restarts: u64,
    /// Messages held by the stall until it ended.
    #[serde(default)]
    pub stalled: u64,
}

#[derive(Debug, Clone)]
pub struct Channel<T> {
    cfg: ChannelConfig,
    rng: SplitMix64,
    in_flight: Vec<(f64, T)>,
    last_seq: Option<u64>,
    last_delivery_t: f64,
    pub stats: ChannelStats,
}

impl<T: Sequenced> Channel<T> {
    pub fn new(cfg: ChannelConfig) -> Self {
        Self {
            rng: SplitMix64::new(cfg.seed),
            cfg,
            in_flight: Vec::new(),
            last_seq: None,
            last_delivery_t: f64::NEG_INFINITY,
            stats: ChannelStats::default(),
        }
    }

    pub fn config(&self) -> &ChannelConfig {
        &self.cfg
    }

    /// A new latency, jitter and loss from the next message on (those in flight keep theirs).
    pub fn set(&mut self, latency_ms: f64, jitter_ms: f64, loss: f64) {
        self.cfg.latency_ms = latency_ms;
        self.cfg.jitter_ms = jitter_ms;
        self.cfg.loss = loss;
    }

    /// Put a message on the channel at time `t` (seconds).
    pub fn send(&mut self, t: f64, msg: T) {
        self.stats.sent += 1;
        if self.cfg.loss > 0.0 && self.rng.uniform() < self.cfg.loss {
            self.stats.lost_injected += 1;
            return;
        }
        let jitter = if self.cfg.jitter_ms > 0.0 { self.cfg.jitter_ms * (2.0 * self.rng.uniform() - 1.0) } else { 0.0 };
        let delay = ((self.cfg.latency_ms + jitter) * 1e-3).max(0.0);
        let (from, to) = (self.cfg.stall_from_s, self.cfg.stall_from_s + self.cfg.stall_s);
        let arrive = if self.cfg.stall_s > 0.0 && (from..to).contains(&(t + delay)) {
            self.stats.stalled += 1;
            to
        } else {
            t + delay
        };
        self.in_flight.push((arrive, msg));
    }

    /// The newest message that has arrived by time `t`, if it is newer than the last delivered.
    pub fn recv(&mut self, t: f64) -> Option<T> {
        self.recv_at(t).map(|(m, _)| m)
    }

    /// The same, with the time it arrived (at most `t`): a round trip timed to the arrival,
    /// not to the tick that reads it, is not skewed by the wait for that tick.
    pub fn recv_at(&mut self, t: f64) -> Option<(T, f64)> {
        let mut best: Option<(T, f64)> = None;
        let mut arrived = 0u64;
        let mut i = 0;
        while i < self.in_flight.len() {
            if self.in_flight[i].0 <= t + 1e-12 {
                let (arrive, msg) = self.in_flight.swap_remove(i);
                arrived += 1;
                if self.last_seq.is_some_and(|s| msg.seq() <= s) && t - self.last_delivery_t > RESTART_AFTER_S {
                    self.last_seq = None;
                    self.stats.restarts += 1;
                }
                if self.last_seq.is_some_and(|s| msg.seq() <= s) {
                    self.stats.dropped_stale += 1;
                    arrived -= 1;
                    continue;
                }
                if best.as_ref().is_none_or(|(b, _)| msg.seq() > b.seq()) {
                    best = Some((msg, arrive.min(t)));
                }
            } else {
                i += 1;
            }
        }
        if let Some((b, _)) = &best {
            self.stats.received += 1;
            self.stats.superseded += arrived - 1;
            self.last_seq = Some(b.seq());
            self.last_delivery_t = t;
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, PartialEq)]
    struct M(u64);
    impl Sequenced for M {
        fn seq(&self) -> u64 {
            self.0
        }
    }

    #[test]
    fn zero_latency_passes_through() {
        let mut c = Channel::new(ChannelConfig::default());
        c.send(0.0, M(0));
        assert_eq!(c.recv(0.0), Some(M(0)));
        assert_eq!(c.recv(0.01), None);
    }

    /// A message read a tick after it arrived carries its arrival time, not the tick's.
    #[test]
    fn the_arrival_time_is_the_messages() {
        let mut c = Channel::new(ChannelConfig { latency_ms: 30.0, ..Default::default() });
        c.send(0.004, M(0));
        let (m, at) = c.recv_at(0.04).unwrap();
        assert_eq!(m, M(0));
        assert!((at - 0.034).abs() < 1e-12, "{at}");
    }

    #[test]
    fn latency_delays() {
        let mut c = Channel::new(ChannelConfig { latency_ms: 50.0, ..Default::default() });
        for k in 0..10 {
            c.send(k as f64 * 0.01, M(k));
        }
        assert_eq!(c.recv(0.049), None);
        assert_eq!(c.recv(0.05), Some(M(0)));
        assert_eq!(c.recv(0.08), Some(M(3)));
        assert_eq!(c.stats.superseded, 2);
    }

    #[test]
    fn jitter_reorders_and_stale_are_dropped() {
        let mut c = Channel::new(ChannelConfig { latency_ms: 20.0, jitter_ms: 20.0, seed: 3, ..Default::default() });
        let mut delivered = Vec::new();
        for k in 0..2000u64 {
            let t = k as f64 * 0.001;
            c.send(t, M(k));
            if let Some(m) = c.recv(t) {
                delivered.push(m.0);
            }
        }
        assert!(delivered.windows(2).all(|w| w[1] > w[0]), "delivered in increasing order");
        assert!(c.stats.dropped_stale > 0, "jitter of +-20 ms at 1 kHz reorders");
        let s = c.stats;
        assert!(s.received + s.dropped_stale + s.superseded <= s.sent);
    }

    #[test]
    fn a_stall_holds_then_delivers_the_newest_of_its_backlog_at_once() {
        let cfg = ChannelConfig { latency_ms: 10.0, stall_from_s: 1.005, stall_s: 0.5, ..Default::default() };
        let mut c = Channel::new(cfg);
        let mut got = Vec::new();
        for k in 0..200u64 {
            let t = k as f64 * 0.01;
            c.send(t, M(k));
            if let Some(m) = c.recv(t) {
                got.push((k, m.0));
            }
        }
        // each step takes the message of the step before; nothing arrives within [1.005, 1.505)
        let at = |k: u64| got.iter().find(|(j, _)| *j == k).map(|p| p.1);
        assert_eq!(at(100), Some(99));
        assert!((101..=150).all(|k| at(k).is_none()), "{got:?}");
        // then the backlog (sent at 1.00-1.49) at once with the message sent at 1.50: the newest wins
        assert_eq!(at(151), Some(150));
        assert_eq!((c.stats.stalled, c.stats.superseded), (50, 50));
        // control: no stall, every message delivered 10 ms later
        let mut c = Channel::new(ChannelConfig { latency_ms: 10.0, ..Default::default() });
        let n = (0..200u64).filter(|k| {
            c.send(*k as f64 * 0.01, M(*k));
            c.recv(*k as f64 * 0.01).is_some()
        });
        assert_eq!(n.count(), 199);
    }

    #[test]
    fn a_restarted_sender_is_taken_after_silence() {
        let mut c = Channel::new(ChannelConfig::default());
        c.send(0.0, M(500));
        assert_eq!(c.recv(0.0), Some(M(500)));
        c.send(0.1, M(3));
        assert_eq!(c.recv(0.1), None, "soon after: stale");
        c.send(1.0, M(1));
        assert_eq!(c.recv(1.0), Some(M(1)), "after silence: a new stream");
        assert_eq!((c.stats.dropped_stale, c.stats.restarts), (1, 1));
    }

    #[test]
    fn loss_is_seeded_and_near_probability() {
        let run = |seed| {
            let mut c = Channel::new(ChannelConfig { loss: 0.2, seed, ..Default::default() });
            for k in 0..10_000u64 {
                c.send(k as f64, M(k));
                c.recv(k as f64);
            }
            c.stats
        };
        let (a, b) = (run(5), run(5));
        assert_eq!(a, b);
        let frac = a.lost_injected as f64 / a.sent as f64;
        assert!((frac - 0.2).abs() < 0.02, "{frac}");
        assert_eq!(a.received + a.lost_injected, a.sent);
    }

    #[test]
    fn bad_config_named() {
        assert_eq!(ChannelConfig { loss: 1.5, ..Default::default() }.validate().unwrap_err().key, "loss");
        let e = ChannelConfig { latency_ms: -1.0, ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.within("channel.to_slave").key, "channel.to_slave.latency_ms");
    }
}
