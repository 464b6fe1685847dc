//! The station's state machine on the running pair: a status goes out on every change of the
//! mode and at 1 Hz, and carries the mode. Counted across a clutch press and a peer loss (the
//! master stops ticking), in virtual time on the in-memory ports.

use protocol::{ClutchCmd, StationMode as M, StationStatus};
use setup::harness::Pair;
use setup::{RunRequest, Scenario};

#[derive(Default)]
struct Seen {
    statuses: Vec<StationStatus>,
    /// Ticks whose mode differed from the previous tick's.
    changed_ticks: usize,
}

#[test]
fn a_status_on_every_transition_and_at_1_hz() {
    let cfg = RunRequest::new(Scenario::Teleop).config().unwrap();
    let rig = setup::rig::build(Scenario::Teleop, &cfg).unwrap();
    let mut pair = Pair::new(rig, cfg.scenario.slave_phase_s);
    let (mut m, mut s) = (Seen::default(), Seen::default());
    let (mut m_prev, mut s_prev) = (pair.rig.master.mode(), pair.rig.slave.as_ref().unwrap().0.mode());
    let mut us = Vec::new();
    let (press, release, dies, end) = (10.0, 11.0, 20.0, 25.0);
    for k in 0..(end * cfg.rate_hz) as u64 {
        let t = k as f64 / cfg.rate_hz;
        let clutch = if (t - press).abs() < 1e-9 {
            Some(ClutchCmd { seq: 1, clutched: true })
        } else if (t - release).abs() < 1e-9 {
            Some(ClutchCmd { seq: 2, clutched: false })
        } else {
            None
        };
        pair.step(t, clutch, t >= dies, &mut us);
        let (mm, sm) = (pair.rig.master.mode(), pair.rig.slave.as_ref().unwrap().0.mode());
        for (seen, tick, prev, now, alive) in [
            (&mut m, pair.master_tick(), &mut m_prev, mm, t < dies),
            (&mut s, pair.slave_tick(), &mut s_prev, sm, true),
        ] {
            if !alive {
                continue;
            }
            if now != *prev {
                seen.changed_ticks += 1;
                let st = tick.status.as_ref().unwrap_or_else(|| panic!("t = {t}: {prev:?} -> {now:?} sent no status"));
                assert!(st.changed && st.mode == now.wire(), "t = {t}: {st:?} for {now:?}");
            }
            *prev = now;
            seen.statuses.extend(tick.status.clone());
        }
    }
    let modes = |seen: &Seen| {
        let mut v: Vec<M> = seen.statuses.iter().filter(|s| s.changed).map(|s| s.mode).collect();
        v.dedup();
        v
    };
    for (who, seen, want, seconds) in [
        ("master", &m, vec![M::Engaging, M::Engaged, M::Clutched, M::Engaging, M::Engaged], dies),
        ("slave", &s, vec![M::Engaging, M::Engaged, M::Clutched, M::Engaging, M::Engaged, M::Alone], end),
    ] {
        let changed = seen.statuses.iter().filter(|s| s.changed).count();
        let periodic = seen.statuses.len() - changed;
        eprintln!(
            "{who}: {} statuses, {changed} on a change ({} ticks changed the mode), {periodic} periodic; modes {:?}",
            seen.statuses.len(),
            seen.changed_ticks,
            modes(seen)
        );
        assert_eq!(modes(seen), want, "{who}: the modes the changes reported");
        assert_eq!(changed, seen.changed_ticks, "{who}: one status per tick that changed the mode");
        // 1 Hz besides: never more than a second (and a period) without one; a change that
        // falls on a due second is that second's status (changed = true), so at most one a
        // second is periodic
        let gap = seen.statuses.windows(2).map(|w| w[1].t - w[0].t).fold(0.0, f64::max);
        assert!(gap <= 1.0 + 1.5 / cfg.rate_hz, "{who}: {gap} s without a status");
        assert!(periodic as f64 <= seconds.ceil() && seen.statuses.len() as f64 >= seconds.ceil(), "{who}: 1 Hz");
        assert!(seen.statuses.windows(2).all(|w| w[1].seq == w[0].seq + 1), "{who}: sequence numbers");
    }
    // the status says when the station holds still: the slave alone or clutched
    let last = s.statuses.last().unwrap();
    assert!(last.holding && last.mode == M::Alone, "the slave alone holds: {last:?}");
    assert!(s.statuses.iter().any(|st| st.mode == M::Clutched && st.holding), "the slave holds while clutched");
    // the master holds only before its first engagement (`Station::hold_until_paired`)
    let paired = m.statuses.iter().position(|st| st.mode != M::Alone).expect("the master engaged");
    assert!(m.statuses[paired..].iter().all(|st| !st.holding), "the master never holds once paired");
    assert!(m.statuses[..paired].iter().all(|st| st.holding), "the master holds until it is paired");
    let s_report = pair.rig.slave.as_ref().unwrap().0.report();
    assert_eq!(s_report.statuses_sent as usize, s.statuses.len());
    // every status went out through the ports (the in-memory adapter counted them)
    assert_eq!(pair.bus.statuses[protocol::Role::Slave as usize] as usize, s.statuses.len());
    assert!(s_report.mode_changes as usize >= s.changed_ticks, "a tick may change the mode twice");
    assert_eq!(s_report.peer_losses, 1, "the master's death is one loss; the clutch is none");
}
