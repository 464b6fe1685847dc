//! The node's share of the host's state: the driver's verdict that the host cannot keep up
//! (`Overloaded`), and what the node does when it begins and ends.

use super::StationNode;

impl StationNode {
    /// The driver's verdict on the host this tick: every tick while overloaded (a clutch
    /// released meanwhile must not engage), and once when it is over. The host was away: the
    /// arm's watchdog may have held or yielded the arm meanwhile (a master's moves on in the
    /// operator's hand), so the simulated robot starts again from the arm, as at the start: else
    /// its joint controller pulls the arm back to where the simulated robot was (17 N at the
    /// master after a 1 s freeze of its station).
    pub(super) fn host(&mut self, overloaded: bool) {
        let Some(event) = self.supervisor.host(overloaded) else { return };
        if !overloaded {
            // over: what the station measured of the link meanwhile was its own absence
            self.peer.link.restart_age();
            self.delay.restart();
        }
        self.event(event);
    }
}
