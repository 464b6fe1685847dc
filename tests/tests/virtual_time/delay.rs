//! Issue 20 in virtual time: the default under delay (the master's local model of the slave,
//! `teleop.delay.strategy = mediated`) against plain position-position and the passivity layer of
//! before, on the arm simulators' ground truth (the hand's force on the master, the real tools,
//! the object's force on the slave). The figures are docs/delay-and-passivity.md's; the whole
//! grid is `deploy/delay-grid.sh`'s.

use setup::Scenario;
use test_support::*;

/// Plain position-position under any delay: `direct` without its range guard.
const PLAIN: &[&str] = &["teleop.delay.strategy=direct", "teleop.delay.guard=false"];

fn at(latency_ms: f64, jitter_ms: f64, loss: f64) -> impl FnOnce(&mut setup::RunRequest) {
    move |r| {
        r.latency_ms = Some(latency_ms);
        r.jitter_ms = Some(jitter_ms);
        r.loss = Some(loss);
        r.seed = Some(1);
    }
}

fn free(j: &analysis::Summary) -> (f64, f64) {
    (fig!(j.delay.free_hand_force_rms_n), fig!(j.delay.free_aligned_error_rms_m))
}

/// Where plain position-position is stable in every scenario of the grid (0 ms; at 20 ms it is
/// unstable in `stiffness` and `release`), with and without loss, the default is plain
/// position-position, bit for bit: its local model never switches in. The one column apart is
/// the slave's contact flag (`s_model_contact`): the default's slave models its environment
/// for a master that may switch its model in, plain position-position builds no model at all
/// (its flag is 0 throughout, the default's is not: the contact is there).
#[test]
fn the_default_costs_nothing_where_plain_is_stable() {
    for (lat, jit, loss) in [(0.0, 0.0, 0.0), (0.0, 0.0, 0.1)] {
        let name = format!("{lat}-{jit}-{loss}");
        let (a, ja) = run(Scenario::Teleop, &format!("delay-default-{name}"), &[], at(lat, jit, loss));
        let (b, jb) = run(Scenario::Teleop, &format!("delay-plain-{name}"), PLAIN, at(lat, jit, loss));
        assert!(ja.stable && jb.stable);
        assert_eq!(ja.delay.delay_on_share, 0.0, "{lat} ms: the model stayed out");
        let read = |d: &std::path::Path| std::fs::read_to_string(d.join("trace.csv")).unwrap();
        let (ta, tb) = (read(&a.dir), read(&b.dir));
        let header: Vec<&str> = ta.lines().next().unwrap().split(',').collect();
        assert_eq!(header, tb.lines().next().unwrap().split(',').collect::<Vec<_>>(), "the same columns");
        let flag = header.iter().position(|c| *c == "s_model_contact").expect("the slave's contact flag");
        let cells = |t: &str, want_flag: bool| -> Vec<Vec<String>> {
            t.lines()
                .skip(1)
                .map(|l| {
                    l.split(',').enumerate().filter(|(i, _)| (*i == flag) == want_flag).map(|(_, c)| c.into()).collect()
                })
                .collect()
        };
        assert!(cells(&ta, false) == cells(&tb, false), "{lat} ms: the traces differ");
        let contact = |t: &str| cells(t, true).iter().filter(|c| c[0].parse::<f64>().unwrap() > 0.5).count();
        assert_eq!(contact(&tb), 0, "plain position-position models no environment");
        assert!(contact(&ta) > 100, "the default's slave models its contact: {} rows", contact(&ta));
    }
}

/// 200 ms one way with 40 ms jitter and 10 % loss, and 500 ms with 100 ms and 10 %: stable, with
/// at most 0.05 J handed back, the cap a transient, and the operator's free-motion push and the
/// slave's time-aligned error within the bounds of the 0 ms figures (1.5× and 2× at
/// 200 ms, 2× the push at 500 ms). Plain position-position at 200 ms is the control: unstable.
#[test]
fn the_default_is_stable_and_transparent_at_200_and_500_ms() {
    let (_, j0) = run(Scenario::Teleop, "delay-0", &[], at(0.0, 0.0, 0.0));
    let (h0, e0) = free(&j0);
    for (lat, hand_bound) in [(200.0, 1.5), (500.0, 2.0)] {
        let (_, j) = run(Scenario::Teleop, &format!("delay-{lat}"), &[], at(lat, 0.2 * lat, 0.1));
        let (h, e) = free(&j);
        eprintln!(
            "{lat} ms: hand {h:.2} N ({:.2}×), aligned {:.1} mm ({:.2}×), {:?}",
            h / h0,
            e * 1e3,
            e / e0,
            j.delay
        );
        assert!(j.stable, "{lat} ms: {:?}", j.stability);
        assert!(j.stability.energy.ports_returned_max_j <= 0.05, "{lat} ms: {:?}", j.stability.energy);
        assert!(j.delay.cap_share_after_two_ramps <= 0.05, "{lat} ms: {:?}", j.delay);
        assert!(j.delay.delay_on_share > 0.95, "the model is on: {:?}", j.delay);
        assert!(h <= hand_bound * h0, "{lat} ms: hand {h} vs {h0} at 0 ms");
        if lat == 200.0 {
            assert!(e <= 2.0 * e0, "{lat} ms: aligned error {e} vs {e0} at 0 ms");
        }
    }
    let (_, plain) = run(Scenario::Teleop, "delay-plain-200", PLAIN, at(200.0, 0.0, 0.0));
    assert!(!plain.stable, "plain position-position at 200 ms is the control: {:?}", plain.stability);
}

/// Contact at 200 ms (the `stiffness` set-up: the master pushed with 2 N, the slave on the
/// object): the slave's steady contact force within 10 % of the operator's push (the grid:
/// 2.000 N at every 200 and 500 ms point). Where the
/// master stops (22 mm past where the slave met the object) is eq. 20's series of springs, as at
/// 0 ms; the 5 mm is missed there at any delay.
#[test]
fn contact_at_200_ms_passes_the_operators_force() {
    let (_, j) = run(Scenario::Stiffness, "delay-stiffness-200", &[], |r| {
        at(200.0, 40.0, 0.05)(r);
        r.duration_s = Some(30.0);
    });
    assert!(j.stable, "{:?}", j.stability);
    let (f_s, f_h) = (fig!(j.checks.stiffness_slave_contact_force_n), fig!(j.checks.stiffness_applied_force_n));
    eprintln!("slave {f_s:.3} N, operator {f_h:.3} N");
    assert!((f_s - f_h).abs() <= 0.1 * f_h, "slave {f_s} N vs operator {f_h} N");
}

/// The operator lets go mid-circle and again while the slave is in contact: with the default the
/// master comes to rest within 2 s at 200 and 500 ms; with the passivity layer of before at
/// 200 ms it does not (an unmanned master under delay, the classic unstable case).
#[test]
fn a_released_master_comes_to_rest() {
    for lat in [200.0, 500.0] {
        let (_, j) = run(Scenario::Release, &format!("delay-release-{lat}"), &[], at(lat, 0.2 * lat, 0.05));
        eprintln!("{lat} ms: {:?}", j.delay.releases);
        assert!(j.stable, "{lat} ms: {:?}", j.stability);
        assert_eq!(j.delay.releases.len(), 2);
        assert!(j.delay.releases.iter().all(|r| r.at_rest_in_time), "{lat} ms: {:?}", j.delay.releases);
    }
    let tdpa = &["teleop.delay.strategy=direct", "teleop.delay.guard=false", "teleop.passivity=tdpa"];
    let (_, j) = run(Scenario::Release, "delay-release-tdpa", tdpa, at(200.0, 0.0, 0.0));
    assert!(j.delay.releases.iter().any(|r| !r.at_rest_in_time), "{:?}", j.delay.releases);
}

/// With no engagement cap at all (`supervision.ramp_s = 0`), and in the fixture, the default is
/// still stable at 500 ms with jitter and loss.
#[test]
fn no_cap_and_the_fixture_at_500_ms() {
    let (_, j) = run(Scenario::Teleop, "delay-ramp0-500", &["supervision.ramp_s=0"], at(500.0, 100.0, 0.1));
    assert!(j.stable && j.stability.energy.ports_returned_max_j <= 0.05, "{:?}", j.stability);
    let (_, j) = run(Scenario::Fixture, "delay-fixture-500", &[], |r| {
        at(500.0, 100.0, 0.1)(r);
        r.duration_s = Some(60.0);
    });
    assert!(j.stable && j.stability.energy.ports_returned_max_j <= 0.05, "{:?}", j.stability);
    assert!(fig!(j.metrics.fixture_deviation_max_m) < 0.005, "{:?}", j.metrics);
}

/// A 2 s partition of the link at 15 s (virtual time, `scenario.partition`): with the rejoin
/// re-indexed (the default) the master's force from the fault on stays within 2 N of its peak
/// before the fault (measured 1.66 N against 1.46 N); pulled back to the slave that held still
/// (`supervision.rejoin_reindex = false`) it peaks at 6.3 N, the jolt.
#[test]
fn a_partition_rejoins_without_a_jolt() {
    let part = "scenario.partition=[[15, 17]]";
    let figures = |name: &str, sets: &[&str]| {
        let (_, j) = run(Scenario::Teleop, name, sets, |r| r.duration_s = Some(30.0));
        assert!(j.stable, "{name}: {:?}", j.stability);
        let f = j.faults.expect("the partition's figures")[0].clone();
        eprintln!("{name}: {f:?}");
        (fig!(f.master_force_peak_before_n), fig!(f.master_force_peak_after_n), f)
    };
    let (before, after, f) = figures("delay-partition", &[part]);
    assert!(after <= before + 2.0, "re-indexed: {after} N after against {before} N before");
    assert!(fig!(f.slave_real_motion_stopped_m) < 0.001 && fig!(f.teleop_error_after_rms_m) < 0.01, "{f:?}");
    let (before, after, _) = figures("delay-partition-pull", &[part, "supervision.rejoin_reindex=false"]);
    assert!(after > before + 2.0, "pulled back: {after} N after against {before} N before");
}

/// A long partition early in `teleop` (the compose failure's shape: the link came up late and
/// the master drew on alone): with the rejoin's offset washed out (the default,
/// `supervision.reindex_washout = 0.5`) the slave never reaches a joint limit, the run is
/// stable and the offset is gone by the end. The control keeps the offset
/// (`reindex_washout = 0`): the slave's shifted circles run into its elbow's limit.
#[test]
fn a_rejoin_offset_washes_out() {
    for end in [6.6, 8.5] {
        let part = format!("scenario.partition=[[0.5, {end}]]");
        let go = |name: &str, sets: &[&str]| {
            let (out, j) = run(Scenario::Teleop, name, sets, |r| r.duration_s = Some(30.0));
            let tr = report::outputs::read_csv(&out.dir.join("trace.csv")).unwrap();
            let limited = tr.col("s_sim_limited").iter().filter(|v| **v > 0.5).count();
            let offset = |i: usize| {
                ["x", "y", "z"].iter().map(|a| tr.col(&format!("m_offset_{a}"))[i].powi(2)).sum::<f64>().sqrt()
            };
            let peak = (0..tr.len()).map(offset).fold(0.0, f64::max);
            let washing = tr.col("m_offset_washing");
            eprintln!(
                "{name}: stable {}, {limited} rows at the slave's limits, offset peak {:.1} mm, at the end {:.2} mm, washing at the end {}",
                j.stable,
                peak * 1e3,
                offset(tr.len() - 1) * 1e3,
                washing[tr.len() - 1]
            );
            (j.stable, limited, peak, offset(tr.len() - 1))
        };
        let (stable, limited, peak, last) = go(&format!("rejoin-washout-{end}"), &[&part]);
        assert!(stable && limited == 0, "washed out, partition to {end} s: stable {stable}, {limited} rows limited");
        assert!(peak > 0.02 && last < 1e-4, "the offset was taken ({peak} m) and is gone ({last} m)");
        let (stable, limited, _, last) = go(&format!("rejoin-kept-{end}"), &[&part, "supervision.reindex_washout=0"]);
        assert!(!stable || limited > 0, "kept, partition to {end} s: the control reaches the limit");
        assert!(last > 0.02, "kept: the offset stays ({last} m)");
    }
}

/// Two hosts whose clocks disagree (issue 37): the slave's clock 150 ms and 1 s ahead and behind
/// (`channel.slave_clock_ms`: the injected channels shift each other's stamps), at 0 and 150
/// ms of real one-way delay. The master measures the delay from the round trip
/// (`station::round_trip`): within 10 ms of the true one, the delay's local model on exactly as
/// often as with agreeing clocks (±2 % of the rows), and stable. The control: the offset the
/// master estimates is the one injected, so the stamps really were that far apart.
#[test]
fn the_delay_is_measured_whatever_the_clocks_say() {
    for lat in [0.0, 150.0] {
        let run_at = |theta: f64| {
            let set = format!("channel.slave_clock_ms={theta}");
            let sets = [set.as_str()];
            let (_, j) = run(Scenario::Teleop, &format!("clocks-{lat}-{theta}"), &sets, |r| {
                at(lat, 0.0, 0.0)(r);
                r.duration_s = Some(20.0);
            });
            j
        };
        let agree = run_at(0.0);
        for theta in [150.0, -150.0, 1000.0, -1000.0] {
            let j = run_at(theta);
            let est = fig!(j.delay.master_delay_estimate_ms);
            let off = fig!(j.delay.master_clock_offset_ms);
            eprintln!(
                "{lat} ms, slave clock {theta:+} ms: delay {est:.1} ms, offset {off:.1} ms, rtt {:?} ms, model on {:.3} (agreeing {:.3})",
                j.delay.master_rtt_ms, j.delay.delay_on_share, agree.delay.delay_on_share
            );
            assert!(j.stable, "{lat} ms, {theta} ms: {:?}", j.stability);
            assert!((est - lat).abs() <= 10.0, "{lat} ms, {theta} ms: measured {est} ms");
            assert!((off - theta).abs() <= 10.0, "{lat} ms, {theta} ms: offset {off} ms");
            assert!(
                (j.delay.delay_on_share - agree.delay.delay_on_share).abs() <= 0.02,
                "{lat} ms, {theta} ms: model on {} vs {} with agreeing clocks",
                j.delay.delay_on_share,
                agree.delay.delay_on_share
            );
        }
    }
}
