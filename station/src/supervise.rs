//! Link supervision, pure (time is an input): is the peer (or the arm) still there, what target
//! does loop a get between samples, and how fast does it re-engage after an absence.
//!
//! - A pose older than `peer_timeout_s` (plus an allowance for the channel's measured jitter,
//!   [`PeerLink::timeout`]) means the peer is gone: loop a drops out and the station is
//!   backdrivable only (the operator can still move the master; the slave holds its pose).
//! - The peer's pose is stamped with the time it is valid for (`t_send`, the sender's clock);
//!   loop a's target is that pose carried to *now* with its own twist, `p + v (now - t_send)`,
//!   over at most `extrapolate_s` either way. Without this a pose that arrives "early" (the
//!   sender stepped just before the receiver) would be fed forward twice, and the pair
//!   oscillates (measured: growing 1.5 Hz oscillation at 100 Hz with unsynchronised stations).
//!   A pose not refreshed for `extrapolate_s` becomes a fixed target with zero twist, so a peer
//!   that stops mid-motion does not drag this station on with its last velocity.
//! - Whenever the peer appears, at the first engagement of a run as after an absence, the
//!   simulated tool's speed is capped at `ramp_max_speed` for `ramp_s` (the state machine's
//!   `Engaging`, [`crate::mode`]): loop a pulls the two simulated robots together at a bounded
//!   speed, never with a jump. (A station started while
//!   its peer's arm is elsewhere jumped to it at 0.28-0.49 m/s before the first engagement was
//!   capped too.) Ramping loop a's *weight* instead was tried and rejected: a weak loop a,
//!   w_a < w_b, oscillates in contact, see the README.

use protocol::PoseMsg;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Supervision {
    /// The peer is gone when its newest pose is older than this, s.
    pub peer_timeout_s: f64,
    /// A peer pose older than this when it arrives (from its stamp, on this station's clock
    /// through the round trip's offset) is treated as absent, s: a queue that delivers poses
    /// seconds late makes the station hold, not render a model seconds old. Above the longest
    /// delay the delay strategy is meant for (docs/delay-and-passivity.md).
    pub pose_max_age_s: f64,
    /// The arm is gone when its newest measurement is older than this, s.
    pub arm_timeout_s: f64,
    /// Longest extrapolation of the peer's last pose with its twist, s.
    pub extrapolate_s: f64,
    /// Re-engagement ramp duration, s, and the tool speed cap during it, m/s.
    pub ramp_s: f64,
    pub ramp_max_speed: f64,
    /// The engagement's cap on the simulated tool's angular speed, rad/s, rising and lifted
    /// with the speed cap (an orientation the peer reached meanwhile is taken up this fast).
    pub ramp_max_turn: f64,
    /// The alignment at an engagement that takes no offset (the first;
    /// [`crate::mode::Mode::Aligning`]): the orientation offset taken then turns back to the
    /// registration's at most this fast (rad/s); within `align_tolerance_rad` it is done.
    pub align_max_turn: f64,
    pub align_tolerance_rad: f64,
    /// The hold's Cartesian damping through the setpoint (`Station::hold_damping_n_s_per_m`), N·s/m.
    pub hold_damping_n_s_per_m: f64,
    /// After a loss, the master re-indexes on the rejoin (`crate::mode`).
    pub rejoin_reindex: bool,
    /// While engaged, a rejoin's offset moves back toward the clutch's at this share of the
    /// master's own tool speed (and angular speed); 0 keeps it ([`crate::mapping::MasterOffset`]).
    pub reindex_washout: f64,
    /// The host is overloaded when more than this share of the periods over the last
    /// `overload_window_s` overran, and has recovered after `overload_recover_s` at or below
    /// half of it ([`crate::overload::OverloadMeter`]; 0: never). Real time only.
    pub overload_share: f64,
    pub overload_window_s: f64,
    pub overload_recover_s: f64,
}

impl Default for Supervision {
    fn default() -> Self {
        Self {
            peer_timeout_s: 0.05,
            pose_max_age_s: 2.0,
            arm_timeout_s: 0.1,
            extrapolate_s: 0.025,
            ramp_s: 2.0,
            ramp_max_speed: 0.05,
            ramp_max_turn: 0.5,
            align_max_turn: 0.2,
            align_tolerance_rad: 0.05,
            hold_damping_n_s_per_m: 80.0,
            rejoin_reindex: true,
            reindex_washout: 0.5,
            overload_share: 0.05,
            overload_window_s: 0.5,
            overload_recover_s: 2.0,
        }
    }
}

impl Supervision {
    /// Keys are named as `supervision.<key>`.
    pub fn validate(&self) -> Result<(), itasc::Invalid> {
        use itasc::invalid::{non_negative, positive};
        positive("supervision.peer_timeout_s", self.peer_timeout_s)?;
        positive("supervision.pose_max_age_s", self.pose_max_age_s)?;
        positive("supervision.arm_timeout_s", self.arm_timeout_s)?;
        positive("supervision.ramp_max_speed", self.ramp_max_speed)?;
        positive("supervision.align_max_turn", self.align_max_turn)?;
        positive("supervision.ramp_max_turn", self.ramp_max_turn)?;
        positive("supervision.align_tolerance_rad", self.align_tolerance_rad)?;
        non_negative("supervision.extrapolate_s", self.extrapolate_s)?;
        non_negative("supervision.hold_damping_n_s_per_m", self.hold_damping_n_s_per_m)?;
        non_negative("supervision.reindex_washout", self.reindex_washout)?;
        if self.reindex_washout >= 1.0 {
            return Err(itasc::Invalid::new(
                "supervision.reindex_washout",
                format!(
                    "is a share of the master's speed below 1 (the slave would stop or reverse), got {}",
                    self.reindex_washout
                ),
            ));
        }
        non_negative("supervision.overload_share", self.overload_share)?;
        if self.overload_share > 1.0 {
            return Err(itasc::Invalid::new(
                "supervision.overload_share",
                format!("is a share of the periods, at most 1, got {}", self.overload_share),
            ));
        }
        positive("supervision.overload_window_s", self.overload_window_s)?;
        non_negative("supervision.overload_recover_s", self.overload_recover_s)?;
        non_negative("supervision.ramp_s", self.ramp_s)
    }
}

/// What loop a gets this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerTarget {
    pub msg: PoseMsg,
    /// Cap on the simulated tool's speed while engaging (m/s), if any ([`crate::mode::Mode::Engaging`]).
    pub speed_cap: Option<f64>,
    /// And on its angular speed (rad/s), with it.
    pub turn_cap: Option<f64>,
}

/// The peer's newest pose and when it arrived: presence and carry-to-now. The engagement
/// itself (cap, losses, clutch) is the state machine's ([`crate::mode`]).
#[derive(Debug, Clone)]
pub struct PeerLink {
    cfg: Supervision,
    last: Option<(PoseMsg, f64)>,
    /// The poses' age at arrival (`t − t_send`): its running mean and mean absolute deviation, s.
    age_mean: Option<f64>,
    age_dev: f64,
    /// Poses in the statistics since they (re)started.
    age_n: u64,
}

/// The time constant of the arrival-age statistics, s.
const AGE_TAU_S: f64 = 1.0;

impl PeerLink {
    pub fn new(cfg: Supervision) -> Self {
        Self { cfg, last: None, age_mean: None, age_dev: 0.0, age_n: 0 }
    }

    /// How long the newest pose may be old before the peer is gone: `peer_timeout_s`, plus six
    /// mean absolute deviations of the poses' arrival age (three times a uniform jitter's
    /// half-width: a jittery channel that delivers the newest pose late is not a dead peer; a
    /// 200 ms ± 40 ms channel with 10 % loss went alone and re-engaged every few seconds).
    pub fn timeout(&self) -> f64 {
        self.cfg.peer_timeout_s + 6.0 * self.age_dev
    }

    /// Forget the arrival-age statistics (after this station's own overload: the backlog it
    /// read after a freeze aged by the freeze, not by the network; left, it stretched the peer
    /// timeout and the playout's lag by seconds).
    pub fn restart_age(&mut self) {
        (self.age_mean, self.age_dev, self.age_n) = (None, 0.0, 0);
    }

    /// How long since the newest pose arrived at `t` (infinite before the first), s.
    pub fn age(&self, t: f64) -> f64 {
        self.last.map_or(f64::INFINITY, |(_, tr)| t - tr)
    }

    /// How late a playout of the peer's poses runs behind their stamps (`crate::delay::playout`): the
    /// poses' mean age plus two mean absolute deviations (a uniform jitter's half-width), s.
    pub fn playout_lag(&self) -> f64 {
        self.age_mean.unwrap_or(0.0) + 2.0 * self.age_dev
    }

    /// A pose arrived at time `t` (the run's clock, the one `t_send` is on).
    pub fn observe(&mut self, msg: PoseMsg, t: f64) {
        let dt = self.last.map_or(0.0, |(_, tr)| (t - tr).max(0.0));
        let age = t - msg.t_send;
        // over the first poses a plain mean (weight 1/n), then the time constant: started
        // from 0 the deviation read a jittery channel as steady for its first second, and the
        // peer flapped absent at its first engagement (500 ms ± 100 ms, 10 % loss)
        self.age_n += 1;
        let a = (dt / AGE_TAU_S).max(1.0 / self.age_n as f64).min(1.0);
        match self.age_mean {
            None => self.age_mean = Some(age),
            Some(m) => {
                self.age_dev += ((age - m).abs() - self.age_dev) * a;
                self.age_mean = Some(m + (age - m) * a);
            }
        }
        self.last = Some((msg, t));
    }

    /// The peer's newest pose says it is clutched (however old it is).
    pub fn peer_clutched(&self) -> bool {
        self.last.is_some_and(|(m, _)| m.clutched)
    }

    /// The peer's newest pose is fresh, and the peer does not say it holds (a holding peer is
    /// absent: loop a does not pull toward it).
    pub fn present(&self, t: f64) -> bool {
        self.last.is_some_and(|(m, tr)| t - tr <= self.timeout() && !m.holding)
    }

    /// The peer's pose carried to `t` with its twist (over at most `extrapolate_s` either way;
    /// a pose not refreshed for `extrapolate_s` is a fixed target with zero twist), or `None`
    /// while the peer is gone.
    pub fn carried(&self, t: f64) -> Option<PoseMsg> {
        if !self.present(t) {
            return None;
        }
        let (mut msg, tr) = self.last?;
        let e = self.cfg.extrapolate_s;
        let ahead = (t - msg.t_send).clamp(-e, e);
        for i in 0..3 {
            msg.p[i] += msg.v[i] * ahead;
        }
        if t - tr > e {
            msg.v = [0.0; 3];
            msg.w = [0.0; 3];
        }
        Some(msg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Role;

    #[test]
    fn the_watchdog_allows_for_the_channels_jitter() {
        let mut l = PeerLink::new(Supervision::default());
        // a steady channel: the timeout is the configured one
        for k in 0..200 {
            let t = k as f64 * 0.01;
            l.observe(msg(k, 0.0, 0.0).tap_t(t - 0.2), t);
        }
        assert!((l.timeout() - 0.05).abs() < 1e-12, "{}", l.timeout());
        // ages 200 ± 40 ms (uniform): a mean absolute deviation of 20 ms, 120 ms allowed
        let mut rng = protocol::rng::SplitMix64::new(7);
        for k in 200..2000 {
            let t = k as f64 * 0.01;
            l.observe(msg(k, 0.0, 0.0).tap_t(t - 0.2 - 0.04 * (2.0 * rng.uniform() - 1.0)), t);
        }
        assert!((l.timeout() - 0.17).abs() < 0.02, "{}", l.timeout());
    }

    /// From the first poses of a jittery channel (500 ms ± 100 ms, one in four delivered) the
    /// allowance is already near its settled value; the control, the time constant alone from
    /// a deviation of 0, allows less than half of it after the same 0.4 s.
    #[test]
    fn the_jitter_allowance_is_there_from_the_first_poses() {
        let mut rng = protocol::rng::SplitMix64::new(11);
        let ages: Vec<f64> = (0..10).map(|_| 0.5 + 0.1 * (2.0 * rng.uniform() - 1.0)).collect();
        let mut l = PeerLink::new(Supervision::default());
        let (mut mean, mut dev) = (ages[0], 0.0f64);
        for (k, age) in ages.iter().enumerate() {
            let t = 1.0 + 0.04 * k as f64;
            l.observe(msg(k as u64, 0.0, 0.0).tap_t(t - age), t);
            if k > 0 {
                dev += ((age - mean).abs() - dev) * 0.04 / AGE_TAU_S;
                mean += (age - mean) * 0.04 / AGE_TAU_S;
            }
        }
        // settled: a uniform jitter of ±100 ms has a mean absolute deviation of 50 ms
        let allowance = l.timeout() - 0.05;
        assert!(allowance > 0.15, "allowance {allowance}");
        assert!(6.0 * dev < 0.5 * allowance, "control: {} against {allowance}", 6.0 * dev);
    }

    trait Stamp {
        fn tap_t(self, t: f64) -> Self;
    }
    impl Stamp for PoseMsg {
        fn tap_t(mut self, t: f64) -> Self {
            self.t_send = t;
            self
        }
    }

    fn msg(seq: u64, x: f64, vx: f64) -> PoseMsg {
        PoseMsg::at_rest(Role::Master, seq, 0.0).with_p([x, 0.0, 0.0]).with_v([vx, 0.0, 0.0])
    }

    #[test]
    fn carries_the_pose_to_now_then_holds() {
        let mut l = PeerLink::new(Supervision { peer_timeout_s: 0.2, ..Default::default() });
        assert!(l.carried(0.0).is_none() && l.age(0.0).is_infinite());
        l.observe(msg(1, 0.0, 0.1), 0.0);
        let a = l.carried(0.01).unwrap();
        assert!((a.p[0] - 0.001).abs() < 1e-12 && a.v[0] == 0.1);
        let b = l.carried(0.1).unwrap();
        assert!((b.p[0] - 0.0025).abs() < 1e-12 && b.v[0] == 0.0, "frozen after 25 ms");
        // a pose valid 10 ms in the future (the sender just stepped) is carried back to now
        let mut early = msg(2, 0.01, 0.1);
        early.t_send = 0.21;
        early.clutched = true;
        l.observe(early, 0.2);
        let c = l.carried(0.2).unwrap();
        assert!((c.p[0] - 0.009).abs() < 1e-12, "{}", c.p[0]);
        assert!(l.carried(0.45).is_none() && !l.present(0.45), "gone after 200 ms");
        assert!(l.peer_clutched(), "the newest pose's flag, however old");
        assert!(l.timeout() > 0.2, "the early pose's age counts as jitter: {}", l.timeout());
        assert!((l.age(0.45) - 0.25).abs() < 1e-12);
    }
}
