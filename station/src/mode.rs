//! The station's supervision as one state machine: its modes ([`Mode`]), the events that move
//! it ([`Event`]) and the one function that decides ([`next`]). Pure; time is an input.
//!
//! ```text
//!            peer present        ramp over and loop a's pull < the rising cap, or 2 ramps over
//!   Alone ───────────────▶ Engaging ─────────────────────────────────────▶ Engaged
//!     ▲ │ ◀─── peer gone (a loss) ─────┘ ◀──────────── peer gone (a loss) ───┘
//!     │ │ (master, no offset to take)        ▲
//!     │ └──────────▶ Aligning ── the alignment's offset is within align_tolerance_rad
//!     │
//!     └── release ── Clutched ◀── press (here), or the slave's peer says it is clutched (any mode)
//! ```
//!
//! - **Alone**: no peer pose within `peer_timeout_s`. Loop a is out; the master is backdrivable
//!   alone, a station that holds on loss (the slave) holds still at its arm's joints, and so does
//!   a master of a pair before its first engagement (`Station::hold_until_paired`: a push
//!   before the peer came carried it 375 mm at 500 ms of delay, and the slave then as deep).
//! - **Engaging { since }**: the peer is present and loop a pulls, the simulated tool's speed
//!   capped at `ramp_max_speed` for `ramp_s` since `since`. Then the cap rises, doubling every
//!   tenth of the ramp ([`Mode::speed_cap`]), and lifts as soon as loop a's own pull
//!   (`Kp,a |p_error|`) is below it, so that lifting it is not a jump either; at `2 ramp_s` it
//!   lifts whatever the pull. The cap is a transient: under delay loop a's pull never falls to
//!   the ramp's speed, and a cap that waited for it held the master at 0.05 m/s for whole runs.
//! - **Aligning { since }** (the master only): an engagement that takes no offset (the first of a
//!   run; a rejoin without `supervision.rejoin_reindex`) takes the orientation between the two
//!   tools as an offset (`Reindex::Align`: no wrist turns at engagement), then turns that offset
//!   back to the registration's at `supervision.align_max_turn` rad/s
//!   ([`crate::mapping::MasterOffset::align`]): the slave's tool turns to the registered
//!   orientation at that speed, the operator's hand holding the master where it is. The ramp's
//!   speed cap runs as while engaging. Once the offset is within `align_tolerance_rad` of the
//!   registration's the master is `Engaging` (same `since`). Until the master has engaged its
//!   poses say `holding`, so the slave never follows a pose sent before the offset was taken.
//!   A turned registration (a camera frame 90° about z) yanked both wrists toward each other at
//!   engagement before (2.8 J handed back at 0 ms).
//! - **Engaged { since }**: loop a pulls uncapped (`since`: when the engagement began).
//! - A loss (the watchdog) leaves the master `Alone { reindex: Some(Reindex::Rejoin) }` with
//!   `supervision.rejoin_reindex`: on the rejoin it re-indexes as after the clutch, so that the
//!   master is not pulled back to the slave that held still meanwhile (the jolt the operator felt
//!   after a partition, a kill or a router restart). The offset the master moved meanwhile is not
//!   the operator's choice, so the node washes it out while engaged
//!   (`supervision.reindex_washout`, [`crate::mapping::Offset::wash_toward`]): left, it shifted
//!   the slave's workspace for good, and a shifted PR2 slave ran into its elbow's limit.
//! - **Clutched { own, peer }**: the clutch is pressed here (`own`) or, at the slave, at the
//!   master (`peer`, from its pose's flag). Loop a is out and no loss is counted. The master
//!   takes its clutch offset anew at the next engagement
//!   (`Alone { reindex: Some(Reindex::Clutch) }`), so that neither arm jumps; that offset is the
//!   operator's, and stays.
//!
//! - **Overloaded**: the host cannot keep up (the driver measured more than
//!   `supervision.overload_share` of its periods overrun over `overload_window_s`,
//!   [`crate::overload::OverloadMeter`]). Loop a is out, as when alone: the slave holds still, the
//!   master is backdrivable on its own. No loss is counted. When the host has kept up again for
//!   `overload_recover_s` the station is `Alone` (the master re-indexing as after a loss) and
//!   engages through the ramp. A pressed clutch wins over it.
//!
//! Every decision about engagement, hold, clutch and the watchdog is made in [`next`]; the node
//! only feeds it events and does what the mode says. The node sends a status on every change.

use protocol::Role;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Mode {
    /// `reindex`: the master takes the offset between the stations at the next engagement, and why.
    Alone {
        reindex: Option<Reindex>,
    },
    Aligning {
        since: f64,
    },
    Engaging {
        since: f64,
    },
    Engaged {
        since: f64,
    },
    Clutched {
        own: bool,
        peer: bool,
    },
    Overloaded,
}

/// Why the master takes an offset between the two stations on engaging.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reindex {
    /// After the operator's own clutch: the offset is the operator's, and stays.
    Clutch,
    /// After a loss or an overload: the offset is however far the master moved meanwhile, and
    /// washes out while engaged.
    Rejoin,
    /// An engagement with no offset of the operator's to take (the first): the orientation
    /// between the two tools alone, turned back to the registration's while `Aligning`.
    Align,
}

/// What the machine reacts to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// This station's clutch command arrived (`pressed` or released).
    Clutch { pressed: bool },
    /// A step's view of the link at time `t`, before the controller runs: is the peer's newest
    /// pose fresh, and does it say the peer is clutched.
    Link { t: f64, present: bool, peer_clutched: bool },
    /// After the controller ran at time `t`: loop a's pull on the simulated tool (m/s), if it
    /// was active, and the angle between this station's tool and loop a's target (rad).
    Pulled { t: f64, pull: Option<f64>, misalign: Option<f64> },
    /// The driver's verdict on the host: it cannot keep up (`overloaded`), or it can again.
    Host { overloaded: bool },
}

/// What the node has to do because of a transition, besides following the new mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Actions {
    /// Take the offset between the two stations now, and why (the master only, after a release
    /// or a rejoin).
    pub take_offset: Option<Reindex>,
    /// An engagement was lost to the watchdog (the peer went silent).
    pub lost: bool,
}

/// The constants the transitions use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeConfig {
    pub role: Role,
    /// The engagement ramp: duration (s) and the tool-speed cap during it (m/s).
    pub ramp_s: f64,
    pub ramp_max_speed: f64,
    /// The ramp's angular-speed cap (rad/s), rising with the speed cap.
    pub ramp_max_turn: f64,
    /// When the master's alignment is done: its offset within this of the registration's (rad).
    pub align_tolerance: f64,
    /// After a loss the master takes the offset between the two stations anew when the peer is
    /// back (as after the clutch): the rejoin pulls neither arm (`supervision.rejoin_reindex`).
    pub reindex_on_rejoin: bool,
}

impl Mode {
    /// The mode a station starts in.
    pub const START: Mode = Mode::Alone { reindex: None };

    /// Loop a follows the peer.
    pub fn follows(self) -> bool {
        matches!(self, Mode::Aligning { .. } | Mode::Engaging { .. } | Mode::Engaged { .. })
    }

    /// The clutch is pressed at this station.
    pub fn own_clutch(self) -> bool {
        matches!(self, Mode::Clutched { own: true, .. })
    }

    /// The wire's name for the mode.
    pub fn wire(self) -> protocol::StationMode {
        match self {
            Mode::Alone { .. } => protocol::StationMode::Alone,
            Mode::Aligning { .. } => protocol::StationMode::Aligning,
            Mode::Engaging { .. } => protocol::StationMode::Engaging,
            Mode::Engaged { .. } => protocol::StationMode::Engaged,
            Mode::Clutched { .. } => protocol::StationMode::Clutched,
            Mode::Overloaded => protocol::StationMode::Overloaded,
        }
    }

    /// The simulated tool's speed cap at `t` (m/s), while engaging.
    pub fn speed_cap(self, t: f64, cfg: &ModeConfig) -> Option<f64> {
        match self {
            Mode::Aligning { since } | Mode::Engaging { since } => Some(rising_cap(t - since, cfg)),
            _ => None,
        }
    }

    /// The simulated tool's angular-speed cap at `t` (rad/s), while engaging: the speed cap's
    /// share of `ramp_max_speed` times `ramp_max_turn`.
    pub fn turn_cap(self, t: f64, cfg: &ModeConfig) -> Option<f64> {
        self.speed_cap(t, cfg).map(|v| v / cfg.ramp_max_speed * cfg.ramp_max_turn)
    }

    /// Progress of the engagement's ramp at `t`, in [0, 1] (0 while not following).
    pub fn ramp_progress(self, t: f64, ramp_s: f64) -> f64 {
        match self {
            Mode::Engaging { since } | Mode::Engaged { since } if ramp_s > 0.0 => {
                ((t - since) / ramp_s).clamp(0.0, 1.0)
            }
            Mode::Engaging { .. } | Mode::Engaged { .. } => 1.0,
            _ => 0.0,
        }
    }
}

/// An engagement begun at `t`: through the ramp, unless there is none.
fn engaging(t: f64, cfg: &ModeConfig) -> Mode {
    if cfg.ramp_s > 0.0 {
        Mode::Engaging { since: t }
    } else {
        Mode::Engaged { since: t }
    }
}

/// The engagement cap `elapsed` into an engagement: `ramp_max_speed` over the ramp, then
/// doubling every tenth of it.
fn rising_cap(elapsed: f64, cfg: &ModeConfig) -> f64 {
    let over = (elapsed - cfg.ramp_s).max(0.0);
    cfg.ramp_max_speed * 2f64.powf(over / (0.1 * cfg.ramp_s).max(1e-9))
}

/// The one transition function: the mode after `event` in `mode`, and what to do.
pub fn next(mode: Mode, event: Event, cfg: &ModeConfig) -> (Mode, Actions) {
    let none = Actions::default();
    let master = cfg.role == Role::Master;
    let clutch = master.then_some(Reindex::Clutch);
    let rejoin = (master && cfg.reindex_on_rejoin).then_some(Reindex::Rejoin);
    match (mode, event) {
        // the host: out of any mode but the clutch's, back through `Alone`
        (Mode::Clutched { .. }, Event::Host { .. }) => (mode, none),
        (Mode::Overloaded, Event::Host { overloaded: false }) => (Mode::Alone { reindex: rejoin }, none),
        (_, Event::Host { overloaded: true }) => (Mode::Overloaded, none),
        (m, Event::Host { overloaded: false }) => (m, none),
        (Mode::Overloaded, Event::Link { .. } | Event::Pulled { .. } | Event::Clutch { pressed: false }) => {
            (mode, none)
        }
        // the clutch here
        (Mode::Clutched { peer, .. }, Event::Clutch { pressed: true }) => (Mode::Clutched { own: true, peer }, none),
        (_, Event::Clutch { pressed: true }) => (Mode::Clutched { own: true, peer: false }, none),
        (Mode::Clutched { own: true, peer: true }, Event::Clutch { pressed: false }) => {
            (Mode::Clutched { own: false, peer: true }, none)
        }
        (Mode::Clutched { own: true, peer: false }, Event::Clutch { pressed: false }) => {
            (Mode::Alone { reindex: clutch }, none)
        }
        (m, Event::Clutch { pressed: false }) => (m, none),
        // the slave follows the master's clutch (the master ignores the slave's flag)
        (Mode::Clutched { own, .. }, Event::Link { peer_clutched: true, .. }) if !master => {
            (Mode::Clutched { own, peer: true }, none)
        }
        (_, Event::Link { peer_clutched: true, .. }) if !master => (Mode::Clutched { own: false, peer: true }, none),
        (Mode::Clutched { own: true, .. }, Event::Link { .. }) => (Mode::Clutched { own: true, peer: false }, none),
        (Mode::Clutched { own: false, .. }, Event::Link { t, present, .. }) => {
            next(Mode::Alone { reindex: clutch }, Event::Link { t, present, peer_clutched: false }, cfg)
        }
        // the watchdog
        (Mode::Aligning { .. } | Mode::Engaging { .. } | Mode::Engaged { .. }, Event::Link { present: false, .. }) => {
            (Mode::Alone { reindex: rejoin }, Actions { lost: true, ..none })
        }
        (Mode::Alone { .. }, Event::Link { present: false, .. }) => (mode, none),
        // engagement
        // a master with no offset to take aligns first
        (Mode::Alone { reindex: None }, Event::Link { t, present: true, .. }) if master => {
            (Mode::Aligning { since: t }, Actions { take_offset: Some(Reindex::Align), ..none })
        }
        (Mode::Alone { reindex }, Event::Link { t, present: true, .. }) => {
            (engaging(t, cfg), Actions { take_offset: reindex.filter(|_| master), ..none })
        }
        (Mode::Aligning { .. } | Mode::Engaging { .. } | Mode::Engaged { .. }, Event::Link { present: true, .. }) => {
            (mode, none)
        }
        (Mode::Aligning { since }, Event::Pulled { misalign: Some(a), .. }) if a <= cfg.align_tolerance => {
            (engaging(since, cfg), none)
        }
        (Mode::Engaging { since }, Event::Pulled { t, pull, .. })
            if t - since >= 2.0 * cfg.ramp_s
                || (t - since >= cfg.ramp_s && pull.is_some_and(|p| p < rising_cap(t - since, cfg))) =>
        {
            (Mode::Engaged { since }, none)
        }
        (m, Event::Pulled { .. }) => (m, none),
    }
}

#[cfg(test)]
mod tests;
