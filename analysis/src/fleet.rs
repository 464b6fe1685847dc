//! `teleop fleet`: N independent teleoperation pairs (sessions) on one routed network. Each
//! pair's figures come from its own summary; the fleet's from the pairs and from the CPU and
//! link counters the launcher sampled over one window (pure: numbers in, numbers out).

use crate::summary::{LoopFigures, Summary};
use serde::{Deserialize, Serialize};

/// A process's (or a router's, or the link's) CPU over the sampling window.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ProcessCpu {
    pub name: String,
    /// CPU time over wall time in the window (1.0: one core all the time).
    pub cores: f64,
    /// Its busiest thread's share of one core (a router's thread that runs out shows here).
    pub busiest_thread_cores: f64,
    /// The lowest and the highest `SCHED_FIFO` priority over its threads, as the kernel has them
    /// at the window's end (/proc; 0: the normal scheduler).
    #[serde(default)]
    pub rt_priority: [u8; 2],
}

/// One pair's figures.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PairFigures {
    pub pair: usize,
    pub session: String,
    pub stable: bool,
    pub interrupted: bool,
    /// The simulated tools' teleop error, RMS (m; the paper's figure, delay lag included).
    pub teleop_error_rms_m: Option<f64>,
    /// The slave's real tool against the master's real tool one configured delay earlier,
    /// RMS over free motion (m; the simulators' ground truth).
    pub aligned_error_rms_m: Option<f64>,
    /// The older of the two stations' peer pose ages (µs).
    pub pose_age_us_p50: f64,
    pub pose_age_us_p99: f64,
    pub pose_age_us_max: f64,
    /// The worst of its four processes' period jitter p99 (µs), and their overruns.
    pub jitter_us_p99: f64,
    pub overruns: u64,
    pub overloaded_cycles: u64,
    pub trace_rows_dropped: u64,
    /// How long its slave station held (`Overloaded`), and how far its real tool moved meanwhile.
    #[serde(default)]
    pub held: crate::faults::Held,
    /// Not stable only because it held so long that the verdict had nothing to judge (no
    /// window with the pair engaged): every other criterion holds. Not counted as stable.
    #[serde(default)]
    pub held_unjudged: bool,
    /// Its four processes' CPU, and their sum (cores).
    pub cpu: Vec<ProcessCpu>,
    pub cpu_cores: f64,
}

fn loops(s: &Summary) -> impl Iterator<Item = &LoopFigures> {
    let t = &s.timing;
    [&t.master, &t.slave, &t.sim_left, &t.sim_right].into_iter().flatten()
}

impl PairFigures {
    pub fn of(pair: usize, session: &str, s: &Summary, held: crate::faults::Held, cpu: Vec<ProcessCpu>) -> Self {
        let t = &s.timing;
        let stations = [&t.master, &t.slave];
        let age = |f: fn(&LoopFigures) -> Option<f64>| {
            stations.iter().filter_map(|l| l.as_ref().and_then(f)).fold(0.0, f64::max)
        };
        Self {
            pair,
            session: session.to_string(),
            stable: s.stable,
            interrupted: s.interrupted,
            teleop_error_rms_m: s.metrics.teleop_error_rms_m,
            aligned_error_rms_m: s.delay.free_aligned_error_rms_m,
            pose_age_us_p50: age(|l| l.pose_age_us_p50),
            pose_age_us_p99: age(|l| l.pose_age_us_p99),
            pose_age_us_max: age(|l| l.pose_age_us_max),
            jitter_us_p99: loops(s).map(|l| l.period_jitter_us_p99).fold(0.0, f64::max),
            overruns: loops(s).map(|l| l.overruns).sum(),
            overloaded_cycles: loops(s).map(|l| l.overloaded_cycles).sum(),
            trace_rows_dropped: loops(s).map(|l| l.trace_rows_dropped).sum(),
            held_unjudged: held_unjudged(&s.stability, &held),
            held,
            cpu_cores: cpu.iter().map(|c| c.cores).sum(),
            cpu,
        }
    }
}

/// A run that held (`held`) and fails the verdict on one criterion only: no window with the
/// pair engaged to judge an oscillation in.
pub fn held_unjudged(v: &crate::verdict::Stability, held: &crate::faults::Held) -> bool {
    let failed: Vec<&str> = v.criteria().into_iter().filter(|c| !c.holds).map(|c| c.name).collect();
    held.windows > 0 && failed == ["oscillation windows judged"]
}

/// Worst, median and best of a figure over the pairs.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self { min: v[0], median: v[v.len() / 2], max: v[v.len() - 1] })
    }
}

/// What the host and the network did over the window.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Shared {
    /// The window the CPU and link counters were sampled over (run time, s).
    pub window_s: [f64; 2],
    /// The host's cores, and how many of them its processes kept busy (the sum of every
    /// process's CPU time over the window).
    pub host_cores: usize,
    pub host_busy_cores: f64,
    /// The routers and the link service (compose), or the one router (loopback).
    pub infrastructure: Vec<ProcessCpu>,
    /// Bytes per second through the link, both directions (compose only).
    pub link_bytes_per_s: Option<f64>,
}

/// fleet.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FleetSummary {
    /// `processes` (one router on loopback) or `compose` (the two sites).
    pub driver: setup::Driver,
    pub scenario: String,
    pub pairs: usize,
    pub rate_hz: f64,
    pub duration_s: f64,
    /// The link's configured one-way delay (compose), ms.
    pub link_delay_ms: f64,
    pub pairs_stable: usize,
    /// Pairs that held all along, with nothing for the verdict to judge ([`PairFigures::held_unjudged`]).
    #[serde(default)]
    pub pairs_held_unjudged: usize,
    pub all_stable: bool,
    /// The worst pair's pose age p99 above the link's configured delay and one control period
    /// (ms). A station uses the peer's pose at its next cycle on the run's shared time grid, so
    /// one period of the age is sampling, not network: what is left is the network's and the
    /// hosts' share.
    pub pose_age_p99_over_link_ms: Option<f64>,
    pub pose_age_us_p99: Option<Spread>,
    pub pose_age_us_max: Option<Spread>,
    pub teleop_error_rms_m: Option<Spread>,
    pub aligned_error_rms_m: Option<Spread>,
    pub jitter_us_p99: Option<Spread>,
    pub overruns: u64,
    pub overloaded_cycles: u64,
    pub trace_rows_dropped: u64,
    /// Mean over the pairs of a pair's four processes' CPU (cores).
    pub cpu_cores_per_pair: f64,
    pub link_bytes_per_s_per_pair: Option<f64>,
    pub shared: Shared,
    pub pair: Vec<PairFigures>,
}

impl FleetSummary {
    pub fn of(
        driver: setup::Driver,
        scenario: &str,
        rate_hz: f64,
        duration_s: f64,
        link_delay_ms: f64,
        pairs: Vec<PairFigures>,
        shared: Shared,
    ) -> Self {
        let n = pairs.len();
        let spread = |f: fn(&PairFigures) -> Option<f64>| Spread::of(pairs.iter().filter_map(f));
        let pose_age_us_p99 = spread(|p| Some(p.pose_age_us_p99));
        let stable = pairs.iter().filter(|p| p.stable && !p.interrupted).count();
        Self {
            driver,
            scenario: scenario.into(),
            pairs: n,
            rate_hz,
            duration_s,
            link_delay_ms,
            pairs_stable: stable,
            pairs_held_unjudged: pairs.iter().filter(|p| p.held_unjudged).count(),
            all_stable: n > 0 && stable == n,
            pose_age_p99_over_link_ms: pose_age_us_p99.map(|s| s.max / 1000.0 - link_delay_ms - 1000.0 / rate_hz),
            pose_age_us_p99,
            pose_age_us_max: spread(|p| Some(p.pose_age_us_max)),
            teleop_error_rms_m: spread(|p| p.teleop_error_rms_m),
            aligned_error_rms_m: spread(|p| p.aligned_error_rms_m),
            jitter_us_p99: spread(|p| Some(p.jitter_us_p99)),
            overruns: pairs.iter().map(|p| p.overruns).sum(),
            overloaded_cycles: pairs.iter().map(|p| p.overloaded_cycles).sum(),
            trace_rows_dropped: pairs.iter().map(|p| p.trace_rows_dropped).sum(),
            cpu_cores_per_pair: if n == 0 { 0.0 } else { pairs.iter().map(|p| p.cpu_cores).sum::<f64>() / n as f64 },
            link_bytes_per_s_per_pair: shared.link_bytes_per_s.map(|b| b / n.max(1) as f64),
            shared,
            pair: pairs,
        }
    }

    /// fleet.md: one row per pair, then the fleet's line.
    pub fn table(&self) -> String {
        let mm = |v: Option<f64>| v.map_or("–".into(), |x| format!("{:.2}", x * 1e3));
        let mut s = format!(
            "# {} pairs, {} ({}), {} Hz, {} s, link delay {} ms\n\n\
             | pair | stable | teleop error [mm] | aligned error [mm] | pose age p50 / p99 / max [ms] | jitter p99 [µs] | overruns | held [s] (times) | slave moved while held [mm] | CPU [cores] |\n\
             |---|---|---|---|---|---|---|---|---|---|\n",
            self.pairs, self.driver, self.scenario, self.rate_hz, self.duration_s, self.link_delay_ms
        );
        for p in &self.pair {
            s += &format!(
                "| {} | {} | {} | {} | {:.1} / {:.1} / {:.1} | {:.0} | {} | {:.2} ({}) | {} | {:.3} |\n",
                p.pair,
                if p.stable {
                    "yes"
                } else if p.held_unjudged {
                    "held (not judged)"
                } else {
                    "**no**"
                },
                mm(p.teleop_error_rms_m),
                mm(p.aligned_error_rms_m),
                p.pose_age_us_p50 / 1e3,
                p.pose_age_us_p99 / 1e3,
                p.pose_age_us_max / 1e3,
                p.jitter_us_p99,
                p.overruns,
                p.held.seconds,
                p.held.windows,
                mm(p.held.slave_motion_max_m),
                p.cpu_cores,
            );
        }
        s += &format!(
            "\n{}/{} stable ({} held, not judged); worst pose age p99 {} ms over the link's delay and one period; CPU {:.3} cores per pair; \
             host {:.2} of {} cores busy",
            self.pairs_stable,
            self.pairs,
            self.pairs_held_unjudged,
            self.pose_age_p99_over_link_ms.map_or("–".into(), |v| format!("{v:.2}")),
            self.cpu_cores_per_pair,
            self.shared.host_busy_cores,
            self.shared.host_cores
        );
        if let Some(b) = self.link_bytes_per_s_per_pair {
            s += &format!("; link {:.1} kB/s per pair", b / 1e3);
        }
        for c in &self.shared.infrastructure {
            let [lo, hi] = c.rt_priority;
            s += &format!(
                "; {} {:.3} cores (busiest thread {:.3}, SCHED_FIFO {lo}..{hi})",
                c.name, c.cores, c.busiest_thread_cores
            );
        }
        s + "\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(i: usize, stable: bool, age_p99_us: f64, err: f64) -> PairFigures {
        PairFigures {
            pair: i,
            session: format!("s{i}"),
            stable,
            interrupted: false,
            teleop_error_rms_m: Some(err),
            aligned_error_rms_m: None,
            pose_age_us_p50: age_p99_us / 2.0,
            pose_age_us_p99: age_p99_us,
            pose_age_us_max: age_p99_us * 2.0,
            jitter_us_p99: 100.0,
            overruns: 1,
            overloaded_cycles: 0,
            trace_rows_dropped: 0,
            held: Default::default(),
            held_unjudged: false,
            cpu: vec![ProcessCpu { name: "m".into(), cores: 0.1, busiest_thread_cores: 0.05, rt_priority: [0, 0] }],
            cpu_cores: 0.1,
        }
    }

    /// Held all along with nothing to judge; the controls: a pair that never held, and one that
    /// held and handed energy back.
    #[test]
    fn a_pair_that_held_all_along_is_held_not_stable() {
        let v = crate::verdict::Stability {
            finite: true,
            traced_rows: 1000,
            oscillation_judgeable: true,
            oscillation_windows: 0,
            ..Default::default()
        };
        let held = crate::faults::Held { seconds: 29.5, windows: 1, slave_motion_max_m: Some(0.0007) };
        assert!(!v.stable() && held_unjudged(&v, &held));
        assert!(!held_unjudged(&v, &crate::faults::Held::default()));
        let mut e = v.clone();
        e.energy.ports_returned_max_j = 1.0;
        assert!(!held_unjudged(&e, &held));
    }

    #[test]
    fn the_fleet_is_its_worst_pair() {
        let shared = Shared { link_bytes_per_s: Some(9000.0), ..Default::default() };
        let f = FleetSummary::of(
            setup::Driver::Compose,
            "teleop",
            100.0,
            60.0,
            20.0,
            vec![pair(0, true, 21_000.0, 0.004), pair(1, false, 30_000.0, 0.006), pair(2, true, 22_000.0, 0.005)],
            shared,
        );
        assert_eq!((f.pairs_stable, f.all_stable), (2, false));
        // 30 ms p99 against a 20 ms link and a 10 ms period
        assert!(f.pose_age_p99_over_link_ms.unwrap().abs() < 1e-9);
        assert_eq!(f.teleop_error_rms_m, Some(Spread { min: 0.004, median: 0.005, max: 0.006 }));
        assert_eq!(f.link_bytes_per_s_per_pair, Some(3000.0));
        assert_eq!(f.overruns, 3);
        assert!((f.cpu_cores_per_pair - 0.1).abs() < 1e-12);
        let t = f.table();
        assert!(t.contains("| 1 | **no** |") && t.contains("2/3 stable"), "{t}");
    }

    #[test]
    fn no_pairs_is_not_all_stable() {
        let f = FleetSummary::of(setup::Driver::Processes, "teleop", 100.0, 60.0, 0.0, vec![], Shared::default());
        assert!(!f.all_stable);
        assert!(f.pose_age_us_p99.is_none() && f.pose_age_p99_over_link_ms.is_none());
        assert_eq!(Spread::of([f64::NAN]), None);
    }
}
