//! Is the host keeping up? Pure; wall time is an input. The driver counts, per cycle, the
//! periods that overran (for a station, the arm's measurements it never stepped on); the meter
//! keeps the share of overrun periods over the last `overload_window_s` and says
//! overloaded above `overload_share`, and recovered after `overload_recover_s` at or below half
//! of it. What the station does about it is the state machine's (`Mode::Overloaded`,
//! [`crate::mode`]).

use crate::supervise::Supervision;
use std::collections::VecDeque;

#[derive(Debug, Clone)]
pub struct OverloadMeter {
    share: f64,
    window_s: f64,
    /// The loop's period, s: a cycle that skipped `n` periods covers `n + 1` of them.
    period_s: f64,
    recover_s: f64,
    /// (wall time, periods, overruns) per cycle over the window.
    cycles: VecDeque<(f64, u64, u64)>,
    periods: u64,
    overruns: u64,
    overloaded: bool,
    /// Since when the share has been at or below half the threshold, while overloaded.
    calm_since: Option<f64>,
}

impl OverloadMeter {
    pub fn new(s: &Supervision, rate_hz: f64) -> Self {
        // a window's cycles, allocated once
        let n = (s.overload_window_s * rate_hz).ceil() as usize + 2;
        Self {
            share: s.overload_share,
            window_s: s.overload_window_s,
            period_s: 1.0 / rate_hz,
            recover_s: s.overload_recover_s,
            cycles: VecDeque::with_capacity(n),
            periods: 0,
            overruns: 0,
            overloaded: false,
            calm_since: None,
        }
    }

    /// One cycle at wall time `t` that came `skipped` periods after the one before; returns
    /// whether the host is overloaded now.
    pub fn cycle(&mut self, t: f64, skipped: u64) -> bool {
        if self.share <= 0.0 {
            return false;
        }
        self.cycles.push_back((t, 1 + skipped, skipped));
        self.periods += 1 + skipped;
        self.overruns += skipped;
        while self.cycles.front().is_some_and(|c| c.0 < t - self.window_s) {
            let (_, p, o) = self.cycles.pop_front().unwrap_or_default();
            self.periods -= p;
            self.overruns -= o;
        }
        let share = self.overruns as f64 / self.periods.max(1) as f64;
        if !self.overloaded {
            // only over a full window: a start-up's first missed period is not a share. A cycle
            // covers the periods it skipped: one that came after a freeze longer than the window
            // fills it alone (it was judged only once the window had refilled: 0.46 s after a
            // 1.1 s SIGSTOP of the slave station, which had meanwhile pulled its arm engaged)
            let full =
                self.cycles.front().is_some_and(|c| t - (c.0 - c.1 as f64 * self.period_s) >= 0.9 * self.window_s);
            if full && share > self.share {
                self.overloaded = true;
                self.calm_since = None;
            }
        } else if share <= 0.5 * self.share {
            let since = *self.calm_since.get_or_insert(t);
            if t - since >= self.recover_s {
                self.overloaded = false;
                self.calm_since = None;
            }
        } else {
            self.calm_since = None;
        }
        self.overloaded
    }

    /// The share of overrun periods over the window.
    pub fn share(&self) -> f64 {
        self.overruns as f64 / self.periods.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meter() -> OverloadMeter {
        OverloadMeter::new(&Supervision::default(), 1000.0)
    }

    /// `n` cycles on time at 1 kHz from `t`, none overloaded; the time after.
    fn on_time(m: &mut OverloadMeter, mut t: f64, n: usize) -> f64 {
        for _ in 0..n {
            t += 1e-3;
            assert!(!m.cycle(t, 0), "at {t}");
        }
        t
    }

    #[test]
    fn a_host_that_keeps_up_is_never_overloaded_and_one_that_does_not_is_within_a_window() {
        let mut m = meter();
        // 2 s on time, with an overrun every 50 periods (2 %): not overloaded
        for k in 0..2000 {
            assert!(!m.cycle(k as f64 * 1e-3, u64::from(k % 50 == 0)), "at {k}");
        }
        // then every other cycle skips a period (a third of the periods overrun)
        let mut t = 2.0;
        let mut at = None;
        for k in 0..1000 {
            let skip = u64::from(k % 2 == 0);
            t += 1e-3 * (1 + skip) as f64;
            if m.cycle(t, skip) && at.is_none() {
                at = Some(t);
            }
        }
        // over 5 % within the window's half second, not at its first overrun
        let at = at.expect("overloaded");
        assert!(at > 2.0 && at < 2.0 + 0.5, "{at}");
        assert!((m.share() - 1.0 / 3.0).abs() < 0.01, "{}", m.share());
    }

    #[test]
    fn it_recovers_after_two_calm_seconds_not_before() {
        let mut m = meter();
        let mut t = 0.0;
        for _ in 0..1000 {
            t += 2e-3;
            m.cycle(t, 1);
        }
        assert!(m.cycle(t, 1));
        // calm: the window empties of overruns in 0.5 s, then 2 s more at or below half of 5 %
        let calm_from = t;
        let mut back = None;
        while t < calm_from + 4.0 {
            t += 1e-3;
            if !m.cycle(t, 0) && back.is_none() {
                back = Some(t - calm_from);
            }
        }
        let back = back.expect("recovered");
        assert!(back > 2.0 && back < 2.6, "{back}");
    }

    /// A station frozen (SIGSTOP) and continued: its first cycle after skipped the periods of the
    /// freeze, longer than the window, and says overloaded at once; the control, a cycle late by
    /// 20 periods (20 of the window's 520), does not.
    #[test]
    fn a_freeze_longer_than_the_window_is_overloaded_on_the_first_cycle_after() {
        let mut m = meter();
        let mut t = on_time(&mut m, 0.0, 2000);
        // the control first: 20 periods late, 20 of the window's 520 periods (3.8 % < 5 %)
        t += 21e-3;
        assert!(!m.cycle(t, 20), "{}", m.share());
        let mut t = on_time(&mut m, t, 1000);
        // frozen for 1.1 s
        t += 1.101;
        assert!(m.cycle(t, 1100), "overloaded on the first cycle after the freeze: {}", m.share());
    }

    #[test]
    fn off_at_a_zero_share() {
        let s = Supervision { overload_share: 0.0, ..Default::default() };
        let mut m = OverloadMeter::new(&s, 1000.0);
        assert!((0..3000).all(|k| !m.cycle(k as f64 * 2e-3, 1)));
    }
}
