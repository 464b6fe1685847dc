//! The node's supervision: the state machine's mode and its constants ([`crate::mode`]), whether
//! it changed since the last status, and the host's state (the driver's overload verdict, and
//! whether the simulated robot starts again from the arm). The decisions are the machine's; this
//! holds what the node needs between ticks.

use crate::mode::{self, Actions, Event, Mode, ModeConfig};
use crate::supervise::Supervision;
use protocol::Role;

#[derive(Debug, Clone)]
pub(super) struct Supervisor {
    pub mode: Mode,
    pub cfg: ModeConfig,
    /// The mode (or the passivity layer's) changed since the last status: one is sent at once.
    pub changed: bool,
    /// The driver's newest word on the host (an `Event::Host` on each change): the setpoints
    /// are withheld while it is, whatever the mode (a clutch wins over `Overloaded`).
    pub overloaded: bool,
    /// The simulated robot starts again from the arm at the next fresh measurement (after an
    /// overload).
    pub resync: bool,
}

impl Supervisor {
    pub fn new(role: Role, s: &Supervision) -> Self {
        Self {
            mode: Mode::START,
            cfg: ModeConfig {
                role,
                ramp_s: s.ramp_s,
                ramp_max_speed: s.ramp_max_speed,
                ramp_max_turn: s.ramp_max_turn,
                align_tolerance: s.align_tolerance_rad,
                reindex_on_rejoin: s.rejoin_reindex,
            },
            changed: false,
            overloaded: false,
            resync: false,
        }
    }

    /// Feed the machine one event: whether the mode changed, and what to do.
    pub fn event(&mut self, e: Event) -> (bool, Actions) {
        let (m, actions) = mode::next(self.mode, e, &self.cfg);
        let changed = m != self.mode;
        if changed {
            self.changed = true;
            self.mode = m;
        }
        (changed, actions)
    }

    /// The driver's verdict this tick: `Some(event)` to feed when there is anything to do (every
    /// tick while overloaded, once when it is over), after noting a resync at its start.
    pub fn host(&mut self, overloaded: bool) -> Option<Event> {
        if !(overloaded || self.overloaded) {
            return None;
        }
        self.resync |= overloaded && !self.overloaded;
        self.overloaded = overloaded;
        Some(Event::Host { overloaded })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_change_is_flagged_once_and_the_same_mode_is_not_a_change() {
        let mut s = Supervisor::new(Role::Slave, &Supervision::default());
        let link = |present| Event::Link { t: 1.0, present, peer_clutched: false };
        assert!(!s.event(link(false)).0, "alone and still alone");
        assert!(!s.changed);
        assert!(s.event(link(true)).0, "the peer arrived: engaging");
        assert!(s.changed && matches!(s.mode, Mode::Engaging { .. }));
    }

    #[test]
    fn an_overload_resyncs_once_and_its_end_is_one_event() {
        let mut s = Supervisor::new(Role::Master, &Supervision::default());
        assert_eq!(s.host(false), None, "nothing while the host keeps up");
        assert_eq!(s.host(true), Some(Event::Host { overloaded: true }));
        assert!(s.resync && s.overloaded);
        s.resync = false; // the node took a fresh measurement
        assert_eq!(s.host(true), Some(Event::Host { overloaded: true }), "every tick while it lasts");
        assert!(!s.resync, "a resync at its start only");
        assert_eq!(s.host(false), Some(Event::Host { overloaded: false }), "once when it is over");
        assert_eq!(s.host(false), None);
    }
}
