//! The delay measured from the round trip, without trusting the peer's clock. Pure; time is an
//! input.
//!
//! Two hosts do not share a clock: a peer stamp read against this station's clock is the delay
//! plus the offset between the clocks, and tens of milliseconds of offset are ordinary. So every
//! pose echoes the newest peer pose this station had received (`PoseMsg::echo`: the peer's
//! stamp and how long it was held), and from one echo this side has NTP's four stamps:
//! - `t1`: this station's own stamp, echoed back (its clock);
//! - `t2 = t3 − held`: when the peer received it (the peer's clock);
//! - `t3`: the echoing pose's stamp (the peer's clock);
//! - `t4`: when that pose arrived here (this clock).
//!
//! The round trip `(t4 − t1) − (t3 − t2)` needs neither clock to agree with the other; the
//! offset `θ = ((t2 − t1) + (t3 − t4)) / 2` (the peer's clock less this one's) is exact when
//! the two ways take as long as each other, and otherwise off by half their difference (which no
//! measurement from the two ends can tell apart from an offset). Of the samples of the last
//! [`WINDOW_S`], the one with the shortest round trip gives the offset (NTP's clock filter: the
//! least queued sample is the least asymmetric). As the window slides the best sample changes,
//! and under jitter its offset hops by up to half the jitter: the offset in force therefore
//! follows it at most [`SLEW_S_PER_S`] (NTP slews likewise), and steps only when it is more than
//! [`STEP_S`] away (a clock that was set; counted in `steps`, with the first echo). A best
//! sample whose round trip is under half the one before it is taken as it is: the earlier one
//! was queued (a first sample queued behind the start-up, 100 ms off, slewed out over 10 s and
//! switched the delay's model on at 0 ms), and an offset is only known to half its round trip.
//! Under steady jitter the best's round trip changes little, and it slews (taken as it is over
//! a first window instead, the offset jumped under 40 ms of jitter and the force limit peaked at
//! 3.42 N against 3.07 N at 200 ms). The
//! peer's stamps are then read on this clock as
//! `t − θ`: the pose's age, the delay estimate that switches the local model in, the playout and
//! the carry-to-now all see the one-way delay, whatever the two clocks say.
//!
//! Stamps run a period ahead of their send (`t_send` is the time the pose is valid for), on
//! both sides alike, so the round trip read from the stamps is the true one less one period of
//! each station: [`RoundTrip::new`] takes that lead and adds it back (both stations at this
//! station's period). The offset is unaffected where the two periods are equal.

use protocol::{Echo, PoseMsg};
use std::collections::VecDeque;

/// How far back the offset's samples reach, s: long enough for a least-queued sample under
/// jitter, short against clock drift (50 ppm: 0.4 ms over it).
pub const WINDOW_S: f64 = 8.0;
/// The fastest the offset in force follows the best sample, s per s (10 ms/s; drift between
/// hosts is 1/200 of it).
pub const SLEW_S_PER_S: f64 = 0.01;
/// A best sample further than this from the offset in force is stepped to, s (NTP's 128 ms).
pub const STEP_S: f64 = 0.128;
/// The shortest round trip taken, s: a round trip cannot be negative, and one of -9.6 ms (a
/// start-up echo) won the least-queued filter and put the offset 5 ms off for 8 s; the margin
/// is for rounding.
pub const MIN_RTT_S: f64 = -0.001;

/// One echo's figures, s.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    at: f64,
    rtt: f64,
    offset: f64,
}

/// This station's side of the round trip: what it echoes and what it measured.
#[derive(Debug, Clone, Default)]
pub struct RoundTrip {
    /// How far each station's stamps run ahead of its sends, s (its period).
    lead: f64,
    /// The newest peer pose received: its stamp (peer clock) and its arrival (this clock).
    newest: Option<(f64, f64)>,
    samples: VecDeque<Sample>,
    /// The offset in force (the peer's clock less this one's), s; `None` before the first echo.
    pub offset_s: Option<f64>,
    /// The newest sample's round trip, s.
    pub rtt_s: Option<f64>,
    /// Echoes refused: a round trip below [`MIN_RTT_S`] (a corrupt or foreign echo, or one from
    /// a step whose stamp did not lead by a period, as a station's first can).
    pub refused: u64,
    /// Times the offset was stepped rather than slewed (the first echo is one).
    pub steps: u64,
    /// When the offset in force was last moved (this clock).
    moved_at: f64,
    /// The round trip of the best sample the offset in force follows, s.
    best_rtt: f64,
}

impl RoundTrip {
    /// A station whose stamps run `lead_s` (its period) ahead of its sends. The window's samples
    /// are allocated here (one a period), so that a step allocates nothing.
    pub fn new(lead_s: f64) -> Self {
        let n = if lead_s > 0.0 { (WINDOW_S / lead_s).ceil() as usize + 2 } else { 0 };
        Self { lead: lead_s, samples: VecDeque::with_capacity(n), ..Default::default() }
    }

    /// The echo for an outgoing pose stamped `t_send` (this clock).
    pub fn echo(&self, t_send: f64) -> Option<Echo> {
        self.newest.map(|(t, at)| Echo { t, held: (t_send - at).max(0.0) })
    }

    /// A peer pose arrived at `now` (this clock): the newest is kept for the echo, and its echo
    /// of this station's pose, if any, is a sample.
    pub fn received(&mut self, msg: &PoseMsg, now: f64) {
        if self.newest.is_none_or(|(t, _)| msg.t_send > t) {
            self.newest = Some((msg.t_send, now));
        }
        let Some(e) = msg.echo else { return };
        let (t1, t3, t4) = (e.t, msg.t_send, now);
        let t2 = t3 - e.held;
        let rtt = (t4 - t1) - e.held + 2.0 * self.lead;
        if !rtt.is_finite() || rtt < MIN_RTT_S {
            self.refused += 1;
            return;
        }
        let offset = 0.5 * ((t2 - t1) + (t3 - t4));
        self.samples.push_back(Sample { at: now, rtt, offset });
        while self.samples.front().is_some_and(|s| now - s.at > WINDOW_S) {
            self.samples.pop_front();
        }
        let b = *self.samples.iter().min_by(|a, b| a.rtt.total_cmp(&b.rtt)).expect("just pushed");
        let (best, better) = (b.offset, b.rtt < 0.5 * self.best_rtt);
        self.best_rtt = b.rtt;
        self.offset_s = Some(match self.offset_s {
            Some(_) if better => best,
            Some(o) if (best - o).abs() <= STEP_S => {
                let max = SLEW_S_PER_S * (now - self.moved_at).max(0.0);
                o + (best - o).clamp(-max, max)
            }
            _ => {
                self.steps += 1;
                best
            }
        });
        self.moved_at = now;
        self.rtt_s = Some(rtt);
    }

    /// Whether the peer's clock is known (an echo came back).
    pub fn synced(&self) -> bool {
        self.offset_s.is_some()
    }

    /// A peer stamp on this station's clock.
    pub fn to_own(&self, t_peer: f64) -> f64 {
        t_peer - self.offset_s.unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Role;

    /// Two stations at 100 Hz, the slave's clock `theta` ahead, one-way delays from `delay`
    /// (its argument: toward the slave): both sides' round trips after `n` exchanges.
    fn exchange(theta: f64, delay: &mut dyn FnMut(bool) -> f64, n: usize) -> (RoundTrip, RoundTrip) {
        let dt = 0.01;
        let (mut m, mut s) = (RoundTrip::new(dt), RoundTrip::new(dt));
        // in flight: (true arrival time, message, to the master?)
        let mut wire: Vec<(f64, PoseMsg, bool)> = Vec::new();
        for k in 0..n {
            let t = k as f64 * dt; // true time
            let ts = t + 0.004; // the slave ticks 4 ms into each period
            for (now_true, master_tick) in [(t, true), (ts, false)] {
                let mut i = 0;
                while i < wire.len() {
                    if wire[i].2 == master_tick && wire[i].0 <= now_true {
                        let (_, msg, _) = wire.remove(i);
                        if master_tick {
                            m.received(&msg, now_true);
                        } else {
                            s.received(&msg, now_true + theta);
                        }
                    } else {
                        i += 1;
                    }
                }
                let (side, own_now, role) =
                    if master_tick { (&m, now_true, Role::Master) } else { (&s, now_true + theta, Role::Slave) };
                let mut pose = PoseMsg::at_rest(role, k as u64, own_now + dt);
                pose.echo = side.echo(own_now + dt);
                wire.push((now_true + delay(master_tick), pose, !master_tick));
            }
        }
        (m, s)
    }

    #[test]
    fn the_offset_and_the_round_trip_do_not_depend_on_the_clocks() {
        for theta in [0.0, 0.15, -0.15, 1.0, -1.0] {
            let (m, s) = exchange(theta, &mut |_| 0.15, 300);
            let off = m.offset_s.expect("synced");
            // arrivals are seen at the next tick: up to a period of asymmetry, half of it in the offset
            assert!((off - theta).abs() <= 0.006, "theta {theta}: offset {off}");
            assert!((s.offset_s.unwrap() + theta).abs() <= 0.006, "theta {theta}: slave's {:?}", s.offset_s);
            // the round trip: 300 ms, plus the wait for each side's tick (6 and 4 ms here)
            let rtt = m.rtt_s.unwrap();
            assert!((0.309..=0.311).contains(&rtt), "theta {theta}: rtt {rtt}");
            // the control: the shared-epoch reading is off by the offset
            assert!(theta == 0.0 || (m.to_own(1.0) - 1.0).abs() > 0.1);
        }
    }

    #[test]
    fn jitter_is_filtered_by_the_least_queued_sample() {
        let mut rng = protocol::rng::SplitMix64::new(3);
        let (m, _) = exchange(0.15, &mut |_| 0.2 + 0.04 * (2.0 * rng.uniform() - 1.0), 500);
        let off = m.offset_s.unwrap();
        assert!((off - 0.15).abs() < 0.01, "offset {off}");
    }

    /// The offset in force under 100 ms of jitter: once settled it moves at most the slew per
    /// second and stays within 10 ms of the truth; the control, the best sample of each moment
    /// (no slew), hops by more.
    #[test]
    fn the_offset_slews_and_does_not_hop() {
        let dt = 0.01;
        let mut rng = protocol::rng::SplitMix64::new(5);
        let mut r = RoundTrip::new(dt);
        let (mut prev, mut worst_step, mut worst_err, mut raw_hop) = (None::<f64>, 0.0f64, 0.0f64, 0.0f64);
        let mut raw_prev = None::<f64>;
        let theta = 0.15;
        for k in 0..3000 {
            let t = k as f64 * dt;
            let (d1, d2) = (0.5 + 0.1 * (2.0 * rng.uniform() - 1.0), 0.5 + 0.1 * (2.0 * rng.uniform() - 1.0));
            // this side sent at t - d1 - d2 - held; the peer held it 5 ms
            let mut msg = PoseMsg::at_rest(Role::Slave, k, t - d2 + theta + dt);
            msg.echo = Some(Echo { t: t - d1 - d2 - 0.005 + dt, held: 0.005 + dt });
            r.received(&msg, t);
            let o = r.offset_s.unwrap();
            if t > 10.0 {
                worst_err = worst_err.max((o - theta).abs());
                worst_step = worst_step.max((o - prev.unwrap()).abs());
                let raw = 0.5 * (d2 - d1) + theta;
                raw_hop = raw_hop.max((raw - raw_prev.unwrap()).abs());
            }
            prev = Some(o);
            raw_prev = Some(0.5 * (d2 - d1) + theta);
        }
        assert!(worst_step <= SLEW_S_PER_S * dt + 1e-12, "step {worst_step}");
        assert!(worst_err <= 0.01, "error {worst_err}");
        assert!(raw_hop > 0.05, "control: one sample's offset hops {raw_hop}");
        assert_eq!(r.steps, 1);
    }

    #[test]
    fn an_asymmetric_path_shows_as_half_its_difference() {
        // 200 ms toward the slave, 100 ms back, same clocks: the offset reads +50 ms
        let (m, _) = exchange(0.0, &mut |toward_slave| if toward_slave { 0.2 } else { 0.1 }, 300);
        let off = m.offset_s.unwrap();
        assert!((off - 0.05).abs() < 0.006, "offset {off}");
    }

    /// A first echo queued 300 ms on the way back (the start-up) reads the offset 150 ms off;
    /// the next clean one, with a round trip under half of it, is taken as it is. The control:
    /// a clean sample whose round trip is not under half the one in force is slewed to.
    #[test]
    fn a_much_better_sample_is_taken_at_once_and_a_slightly_better_one_slewed_to() {
        let dt = 0.01;
        let at = |r: &mut RoundTrip, t: f64, back: f64| {
            // this side's stamp sent at t - 0.01 - back; the peer held it 0; same clocks
            let mut msg = PoseMsg::at_rest(Role::Slave, (t * 100.0) as u64, t - back + dt);
            msg.echo = Some(Echo { t: t - back - 0.01 + dt, held: dt });
            r.received(&msg, t);
            r.offset_s.unwrap()
        };
        let mut r = RoundTrip::new(dt);
        let first = at(&mut r, 1.0, 0.31);
        assert!((first + 0.15).abs() < 0.001, "queued: {first}");
        let clean = at(&mut r, 1.01, 0.01);
        assert!(clean.abs() < 0.001, "taken at once: {clean}");
        assert_eq!(r.steps, 1);
        // the control: 40 ms then 30 ms round trips, offsets 10 ms apart
        let mut c = RoundTrip::new(dt);
        at(&mut c, 1.0, 0.03);
        let o = at(&mut c, 1.01, 0.02);
        assert!((o - (-0.01 + SLEW_S_PER_S * 0.01)).abs() < 1e-9, "slewed: {o}");
    }

    #[test]
    fn before_the_first_echo_nothing_is_known_and_a_bad_echo_is_refused() {
        let mut r = RoundTrip::new(0.01);
        assert!(!r.synced() && r.echo(1.0).is_none());
        r.received(&PoseMsg::at_rest(Role::Slave, 1, 0.5), 0.6);
        assert!(!r.synced());
        assert_eq!(r.echo(0.7), Some(Echo { t: 0.5, held: 0.7 - 0.6 }));
        // an echo of a stamp from this station's future: a negative round trip
        let mut bad = PoseMsg::at_rest(Role::Slave, 2, 0.7);
        bad.echo = Some(Echo { t: 5.0, held: 0.0 });
        r.received(&bad, 0.8);
        assert_eq!((r.refused, r.synced()), (1, false));
    }
}
