//! The transition table: every event in every mode, for both roles.

use super::*;

const CFG_M: ModeConfig = ModeConfig {
    role: Role::Master,
    ramp_s: 2.0,
    ramp_max_speed: 0.05,
    ramp_max_turn: 0.5,
    align_tolerance: 0.05,
    reindex_on_rejoin: true,
};
const CFG_S: ModeConfig = ModeConfig {
    role: Role::Slave,
    ramp_s: 2.0,
    ramp_max_speed: 0.05,
    ramp_max_turn: 0.5,
    align_tolerance: 0.05,
    reindex_on_rejoin: true,
};

const ALONE: Mode = Mode::Alone { reindex: None };
/// Alone, the master to re-index on engaging: after its own clutch (kept) or after a loss or an
/// overload (washed out).
const ALONE_C: Mode = Mode::Alone { reindex: Some(Reindex::Clutch) };
const ALONE_R: Mode = Mode::Alone { reindex: Some(Reindex::Rejoin) };
const ALIGNING: Mode = Mode::Aligning { since: 10.0 };
const ENGAGING: Mode = Mode::Engaging { since: 10.0 };
const ENGAGED: Mode = Mode::Engaged { since: 10.0 };
const CL_OWN: Mode = Mode::Clutched { own: true, peer: false };
const CL_PEER: Mode = Mode::Clutched { own: false, peer: true };
const CL_BOTH: Mode = Mode::Clutched { own: true, peer: true };
const OVER: Mode = Mode::Overloaded;

const PRESS: Event = Event::Clutch { pressed: true };
const RELEASE: Event = Event::Clutch { pressed: false };
/// The link at t = 11 (1 s into an engagement begun at 10; the ramp is 2 s).
const PRESENT: Event = Event::Link { t: 11.0, present: true, peer_clutched: false };
const GONE: Event = Event::Link { t: 11.0, present: false, peer_clutched: false };
const PRESENT_CL: Event = Event::Link { t: 11.0, present: true, peer_clutched: true };
const GONE_CL: Event = Event::Link { t: 11.0, present: false, peer_clutched: true };
/// Loop a's pull during the ramp and after it, below and above the 0.05 m/s cap, and inactive.
const PULL_EARLY_LOW: Event = Event::Pulled { t: 11.0, pull: Some(0.01), misalign: Some(0.2) };
const PULL_LATE_LOW: Event = Event::Pulled { t: 12.0, pull: Some(0.01), misalign: Some(0.2) };
/// 0.2 s past the ramp the cap has doubled to 0.1 m/s: a 0.2 m/s pull keeps it; 0.5 s past, at
/// 0.28 m/s, it lifts; two ramps in it lifts whatever the pull.
const PULL_LATE_HIGH: Event = Event::Pulled { t: 12.2, pull: Some(0.2), misalign: Some(0.2) };
const PULL_RISEN: Event = Event::Pulled { t: 12.5, pull: Some(0.2), misalign: Some(0.2) };
const PULL_TWO_RAMPS: Event = Event::Pulled { t: 14.0, pull: Some(5.0), misalign: Some(0.2) };
const PULL_NONE: Event = Event::Pulled { t: 12.5, pull: None, misalign: None };
/// The master's alignment done: its offset within the 0.05 rad tolerance (the others: 0.2 rad).
const PULL_ALIGNED: Event = Event::Pulled { t: 11.0, pull: Some(0.01), misalign: Some(0.01) };
/// The driver's word on the host.
const HOST_BAD: Event = Event::Host { overloaded: true };
const HOST_OK: Event = Event::Host { overloaded: false };

const MODES: [Mode; 10] = [ALONE, ALONE_C, ALONE_R, ALIGNING, ENGAGING, ENGAGED, CL_OWN, CL_PEER, CL_BOTH, OVER];
const EVENTS: [Event; 15] = [
    PRESS,
    RELEASE,
    PRESENT,
    GONE,
    PRESENT_CL,
    GONE_CL,
    PULL_EARLY_LOW,
    PULL_LATE_LOW,
    PULL_LATE_HIGH,
    PULL_RISEN,
    PULL_TWO_RAMPS,
    PULL_NONE,
    PULL_ALIGNED,
    HOST_BAD,
    HOST_OK,
];

const NONE: Actions = Actions { take_offset: None, lost: false };
const OFFSET_C: Actions = Actions { take_offset: Some(Reindex::Clutch), lost: false };
const OFFSET_R: Actions = Actions { take_offset: Some(Reindex::Rejoin), lost: false };
const OFFSET_A: Actions = Actions { take_offset: Some(Reindex::Align), lost: false };
const LOST: Actions = Actions { take_offset: None, lost: true };

/// The expected row for `(mode, event)` at the master and at the slave, written out by hand.
fn expected(mode: Mode, event: Event) -> [(Mode, Actions); 2] {
    let new_at = |t: f64| Mode::Engaging { since: t };
    let both = |x: (Mode, Actions)| [x, x];
    match (mode, event) {
        // the host: the clutch wins; otherwise out at once, and back through `Alone` (the master
        // re-indexing), the link and loop a's pull ignored meanwhile; no loss counted
        (Mode::Clutched { .. }, HOST_BAD | HOST_OK) => both((mode, NONE)),
        (OVER, HOST_OK) => [(ALONE_R, NONE), (ALONE, NONE)],
        (_, HOST_BAD) => both((OVER, NONE)),
        (m, HOST_OK) => both((m, NONE)),
        (OVER, PRESS) => both((CL_OWN, NONE)),
        (OVER, _) => both((OVER, NONE)),
        (_, PRESS) if matches!(mode, Mode::Clutched { peer: true, .. }) => both((CL_BOTH, NONE)),
        (_, PRESS) => both((CL_OWN, NONE)),
        (CL_OWN, RELEASE) => [(ALONE_C, NONE), (ALONE, NONE)],
        (CL_BOTH, RELEASE) => both((CL_PEER, NONE)),
        (m, RELEASE) => both((m, NONE)),
        // the master ignores its peer's clutch flag; the slave is clutched by it in any mode
        // the master's first engagement aligns first (the slave never has anything to align)
        (ALONE, PRESENT) => [(Mode::Aligning { since: 11.0 }, OFFSET_A), (new_at(11.0), NONE)],
        (ALONE_C, PRESENT) => [(new_at(11.0), OFFSET_C), (new_at(11.0), NONE)],
        (ALONE_R, PRESENT) => [(new_at(11.0), OFFSET_R), (new_at(11.0), NONE)],
        (ALONE, PRESENT_CL) => [(Mode::Aligning { since: 11.0 }, OFFSET_A), (CL_PEER, NONE)],
        (ALONE_C, PRESENT_CL) => [(new_at(11.0), OFFSET_C), (CL_PEER, NONE)],
        (ALONE_R, PRESENT_CL) => [(new_at(11.0), OFFSET_R), (CL_PEER, NONE)],
        (ALONE | ALONE_C | ALONE_R, GONE) => both((mode, NONE)),
        (ALONE | ALONE_C | ALONE_R, GONE_CL) => [(mode, NONE), (CL_PEER, NONE)],
        (ALIGNING | ENGAGING | ENGAGED, PRESENT) => both((mode, NONE)),
        (ALIGNING | ENGAGING | ENGAGED, PRESENT_CL) => [(mode, NONE), (CL_PEER, NONE)],
        // a loss: the master re-indexes when the peer is back
        (ALIGNING | ENGAGING | ENGAGED, GONE) => [(ALONE_R, LOST), (ALONE, LOST)],
        (ALIGNING | ENGAGING | ENGAGED, GONE_CL) => [(ALONE_R, LOST), (CL_PEER, NONE)],
        (CL_OWN | CL_BOTH, PRESENT | GONE) => both((CL_OWN, NONE)),
        (CL_OWN | CL_BOTH, PRESENT_CL | GONE_CL) => [(CL_OWN, NONE), (CL_BOTH, NONE)],
        // the peer let go: engage at once if it is there (no loss counted either way)
        (CL_PEER, PRESENT) => [(new_at(11.0), OFFSET_C), (new_at(11.0), NONE)],
        (CL_PEER, GONE) => [(ALONE_C, NONE), (ALONE, NONE)],
        (CL_PEER, PRESENT_CL) => [(new_at(11.0), OFFSET_C), (CL_PEER, NONE)],
        (CL_PEER, GONE_CL) => [(ALONE_C, NONE), (CL_PEER, NONE)],
        // the cap lifts after the ramp once loop a's pull is below the rising cap, and at two
        // ramps whatever the pull: a transient, never a lasting limit
        (ENGAGING, PULL_LATE_LOW | PULL_RISEN | PULL_TWO_RAMPS) => both((ENGAGED, NONE)),
        // aligned: on into the ramp begun with the alignment
        (ALIGNING, PULL_ALIGNED) => both((ENGAGING, NONE)),
        (m, Event::Pulled { .. }) => both((m, NONE)),
        _ => unreachable!("{mode:?} {event:?}"),
    }
}

#[test]
fn every_event_in_every_mode() {
    let mut rows = 0;
    for mode in MODES {
        for event in EVENTS {
            let [m, s] = expected(mode, event);
            assert_eq!(next(mode, event, &CFG_M), m, "master: {mode:?} on {event:?}");
            assert_eq!(next(mode, event, &CFG_S), s, "slave: {mode:?} on {event:?}");
            rows += 2;
        }
    }
    assert_eq!(rows, 300);
}

#[test]
fn without_reindexing_a_loss_rejoins_on_the_slave() {
    let cfg = ModeConfig { reindex_on_rejoin: false, ..CFG_M };
    assert_eq!(next(ENGAGED, GONE, &cfg), (ALONE, LOST));
}

#[test]
fn the_cap_rises_after_the_ramp() {
    assert_eq!(ENGAGING.speed_cap(11.0, &CFG_M), Some(0.05));
    assert_eq!(ENGAGING.speed_cap(12.0, &CFG_M), Some(0.05));
    assert!((ENGAGING.speed_cap(12.4, &CFG_M).unwrap() - 0.2).abs() < 1e-12);
    assert_eq!(ENGAGED.speed_cap(12.0, &CFG_M), None);
    assert_eq!(ALONE.speed_cap(12.0, &CFG_M), None);
    // the angular cap rises with it (0.5 rad/s at 0.05 m/s), aligning as engaging
    assert_eq!(ENGAGING.turn_cap(11.0, &CFG_M), Some(0.5));
    assert!((ENGAGING.turn_cap(12.4, &CFG_M).unwrap() - 2.0).abs() < 1e-12);
    assert_eq!(ALIGNING.speed_cap(11.0, &CFG_M), Some(0.05));
    assert_eq!(ALIGNING.turn_cap(11.0, &CFG_M), Some(0.5));
    assert_eq!(ENGAGED.turn_cap(12.0, &CFG_M), None);
}

#[test]
fn no_ramp_engages_uncapped_and_the_ramp_reports_progress() {
    let cfg = ModeConfig { ramp_s: 0.0, ..CFG_S };
    assert_eq!(next(ALONE, PRESENT, &cfg).0, Mode::Engaged { since: 11.0 });
    assert_eq!(ENGAGING.ramp_progress(11.0, 2.0), 0.5);
    assert_eq!(ENGAGED.ramp_progress(13.0, 2.0), 1.0);
    assert_eq!(ENGAGED.ramp_progress(13.0, 0.0), 1.0);
    assert_eq!(CL_OWN.ramp_progress(13.0, 2.0), 0.0);
    assert_eq!(ALONE.ramp_progress(13.0, 2.0), 0.0);
}

#[test]
fn the_wire_names_and_the_flags() {
    use protocol::StationMode as W;
    let wire: Vec<W> = MODES.iter().map(|m| m.wire()).collect();
    assert_eq!(
        wire,
        [
            W::Alone,
            W::Alone,
            W::Alone,
            W::Aligning,
            W::Engaging,
            W::Engaged,
            W::Clutched,
            W::Clutched,
            W::Clutched,
            W::Overloaded
        ]
    );
    let follows: Vec<bool> = MODES.iter().map(|m| m.follows()).collect();
    assert_eq!(follows, [false, false, false, true, true, true, false, false, false, false]);
    let own: Vec<bool> = MODES.iter().map(|m| m.own_clutch()).collect();
    assert_eq!(own, [false, false, false, false, false, false, true, false, true, false]);
}
