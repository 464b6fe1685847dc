//! A playout buffer for the peer's poses under delay: loop a follows the peer's trajectory at a
//! steady lag instead of its newest pose. Pure; time is an input.
//!
//! A jittery channel delivers the newest pose early or late, and with newest-wins a whole
//! stretch of the trajectory at once: loop a's target then steps by the motion of up to twice
//! the jitter (4 mm at 4 cm/s with 500 ± 100 ms) and the slave shakes (2.8 m/s² RMS with 10 %
//! loss on top). Played out at `now − lag`, the poses are interpolated between their stamps, so
//! the target moves as the peer did, `lag` late; past the newest pose it is carried with its
//! twist for at most `extrapolate_s`, then held. The node plays out only while the delay's local
//! model is on (`crate::delay`), with `lag` the poses' mean age plus two mean absolute
//! deviations ([`crate::supervise::PeerLink::playout_lag`]); below it the newest pose is followed
//! as before.

use nalgebra::{Quaternion, UnitQuaternion};
use protocol::PoseMsg;
use std::collections::VecDeque;

#[derive(Debug, Clone)]
pub struct Playout {
    buf: VecDeque<PoseMsg>,
    /// How much history to keep behind the newest pose, s.
    horizon_s: f64,
}

impl Playout {
    /// `rate_hz`: the peer's pose rate, so that the history fits without growing (a warm node
    /// allocates nothing).
    pub fn new(horizon_s: f64, rate_hz: f64) -> Self {
        let cap = (horizon_s * rate_hz).ceil().max(0.0) as usize + 16;
        Self { buf: VecDeque::with_capacity(cap), horizon_s }
    }

    /// A pose arrived (poses older than the newest are ignored: the channel delivers newest-wins).
    pub fn push(&mut self, msg: PoseMsg) {
        if self.buf.back().is_some_and(|b| msg.t_send <= b.t_send) {
            return;
        }
        self.buf.push_back(msg);
        while self.buf.front().is_some_and(|f| msg.t_send - f.t_send > self.horizon_s) {
            self.buf.pop_front();
        }
    }

    pub fn clear(&mut self) {
        self.buf.clear();
    }

    /// The peer's pose at its time `tp`: interpolated between the poses around it, the oldest
    /// before them, the newest carried with its twist past them (at most `extrapolate_s`, then
    /// held with zero twist).
    pub fn at(&self, tp: f64, extrapolate_s: f64) -> Option<PoseMsg> {
        let newest = *self.buf.back()?;
        if tp >= newest.t_send {
            let mut m = newest;
            let ahead = (tp - m.t_send).min(extrapolate_s);
            for i in 0..3 {
                m.p[i] += m.v[i] * ahead;
            }
            if tp - newest.t_send > extrapolate_s {
                m.v = [0.0; 3];
                m.w = [0.0; 3];
            }
            return Some(m);
        }
        let i = self.buf.partition_point(|m| m.t_send <= tp);
        if i == 0 {
            return self.buf.front().copied();
        }
        let (a, b) = (&self.buf[i - 1], &self.buf[i]);
        let s = (tp - a.t_send) / (b.t_send - a.t_send);
        let mut m = *b;
        let lerp = |x: &[f64; 3], y: &[f64; 3]| -> [f64; 3] { std::array::from_fn(|k| x[k] + (y[k] - x[k]) * s) };
        m.t_send = tp;
        m.p = lerp(&a.p, &b.p);
        m.v = lerp(&a.v, &b.v);
        m.w = lerp(&a.w, &b.w);
        let q = |x: &[f64; 4]| UnitQuaternion::from_quaternion(Quaternion::new(x[0], x[1], x[2], x[3]));
        let r = q(&a.quat).slerp(&q(&b.quat), s);
        m.quat = [r.w, r.i, r.j, r.k];
        Some(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Role;

    fn at(t: f64, x: f64, vx: f64) -> PoseMsg {
        let mut m = PoseMsg::at_rest(Role::Master, 0, t).with_p([x, 0.0, 0.0]).with_v([vx, 0.0, 0.0]);
        m.seq = (t * 100.0) as u64;
        m
    }

    #[test]
    fn interpolates_between_stamps_and_carries_past_the_newest() {
        let mut p = Playout::new(1.0, 20.0);
        assert!(p.at(0.0, 0.025).is_none());
        p.push(at(0.0, 0.0, 0.1));
        p.push(at(0.1, 0.01, 0.1));
        p.push(at(0.05, 0.5, 0.0)); // older than the newest: ignored
        let m = p.at(0.04, 0.025).unwrap();
        assert!((m.p[0] - 0.004).abs() < 1e-12 && (m.t_send - 0.04).abs() < 1e-12);
        assert_eq!(p.at(-1.0, 0.025).unwrap().p[0], 0.0, "before the oldest: the oldest");
        let ahead = p.at(0.11, 0.025).unwrap();
        assert!((ahead.p[0] - 0.011).abs() < 1e-12 && ahead.v[0] == 0.1);
        let held = p.at(0.5, 0.025).unwrap();
        assert!((held.p[0] - 0.0125).abs() < 1e-12 && held.v[0] == 0.0, "held after 25 ms");
        // the history behind the newest is bounded
        for k in 2..400 {
            p.push(at(k as f64 * 0.05, 0.0, 0.0));
        }
        assert!(p.buf.len() <= 21, "{}", p.buf.len());
    }
}
