//! The virtual-time driver: both station nodes and both arm nodes in one process on a simulated
//! clock. The nodes are the ones the processes run; only the clock and the transport differ:
//! here the in-memory ports ([`station::ports::Bus`]), whose poses the receiving node's
//! injected channel delays. [`Pair`] is the pair's tick loop, written once, for the harness,
//! the benches and the tests.

use crate::clutch::ClutchScript;
use crate::progress::Progress;
use crate::rig::Rig;
use crate::settings::ScenarioSettings;
use crate::stats::RunStats;
use protocol::{ClutchCmd, JointInterface, Role};
use sim_arm::ArmNode;
use station::ports::{deliver, Bus, Inbox};
use station::trace::Trace;
use station::{StationNode, Tick};
use std::time::Instant;

/// What wraps each station node's tick (the allocation test counts inside it); by default it
/// just calls it.
pub type Wrap = fn(&mut dyn FnMut());

fn plain(f: &mut dyn FnMut()) {
    f()
}

/// One station with its arm: what one side ticks.
struct Side {
    inbox: Inbox,
    tick: Tick,
}

impl Side {
    fn new() -> Self {
        Self { inbox: Inbox::default(), tick: Tick::default() }
    }

    /// Tick the arm and its station at `now` (buffers reused); the setpoint goes to the arm,
    /// the pose and the status to the bus. Returns the station tick's wall time, µs.
    fn tick(
        &mut self,
        node: &mut StationNode,
        arm: &mut ArmNode,
        bus: &mut Bus,
        role: Role,
        now: f64,
        wrap: Wrap,
    ) -> f64 {
        arm.tick(now);
        let meas = arm.read();
        let mut ports = bus.ports(role);
        self.inbox.fill(&mut ports);
        let t0 = Instant::now();
        let (inbox, tick) = (&self.inbox, &mut self.tick);
        wrap(&mut || node.tick_into(now, inbox.inputs(meas.as_ref().map(|(m, a)| (m, *a))), tick));
        let us = t0.elapsed().as_secs_f64() * 1e6;
        if let Some(sp) = &self.tick.setpoint {
            let _ = arm.write(sp); // refused setpoints are counted in the arm's report
        }
        let Ok(()) = deliver(&mut ports, now, &self.tick);
        us
    }
}

/// A rig ticking in virtual time: the master side, then the slave side `slave_phase_s` later in
/// each period (unsynchronised stations, as real processes are), so the slave sees the master's
/// newest pose while the master sees the slave's from the previous period.
pub struct Pair {
    pub rig: Rig,
    pub bus: Bus,
    master: Side,
    slave: Side,
    pub slave_phase_s: f64,
    pub wrap: Wrap,
}

impl Pair {
    pub fn new(rig: Rig, slave_phase_s: f64) -> Self {
        Self { rig, bus: Bus::default(), master: Side::new(), slave: Side::new(), slave_phase_s, wrap: plain }
    }

    /// One period at `t`: `clutch` reaches both stations; a master that is `dead` does not tick
    /// (its arm runs on, holding its last setpoint). Pushes each station tick's wall time (µs)
    /// to `us`.
    pub fn step(&mut self, t: f64, clutch: Option<ClutchCmd>, dead: bool, us: &mut Vec<f64>) {
        if let Some(c) = clutch {
            self.bus.clutch(c);
        }
        let rig = &mut self.rig;
        if dead {
            rig.m_arm.tick(t);
            // what the master would have read is gone with it
            self.master.inbox.fill(&mut self.bus.ports(Role::Master));
            self.master.tick.row = None;
            self.master.tick.pose = None;
        } else {
            us.push(self.master.tick(&mut rig.master, &mut rig.m_arm, &mut self.bus, Role::Master, t, self.wrap));
        }
        if let Some((slave, s_arm)) = rig.slave.as_mut() {
            us.push(self.slave.tick(slave, s_arm, &mut self.bus, Role::Slave, t + self.slave_phase_s, self.wrap));
        }
    }

    /// The last tick of each station.
    pub fn master_tick(&self) -> &Tick {
        &self.master.tick
    }

    pub fn slave_tick(&self) -> &Tick {
        &self.slave.tick
    }

    /// The trace's column names: the master's, its arm's, then the slave's and its arm's.
    pub fn columns(&self) -> Vec<String> {
        let rig = &self.rig;
        let mut names = rig.master.columns().to_vec();
        names.extend(arm_columns("m"));
        if let Some((slave, _)) = &rig.slave {
            names.extend(slave.columns()[1..].iter().cloned());
            names.extend(arm_columns("s"));
        }
        names
    }
}

fn arm_columns(prefix: &str) -> impl Iterator<Item = String> + '_ {
    sim_arm::node::COLUMNS[1..].iter().map(move |c| format!("{prefix}_{c}"))
}

/// Run `rig` for `duration_s` of virtual time (see [`Pair`]). With `master_dies_s` > 0 the
/// master's station stops ticking then (its arm runs on, holding its last setpoint, as a
/// sim-arm does when its station is killed).
pub fn run_in_process(
    rig: Rig,
    sc: &ScenarioSettings,
    rate_hz: f64,
    duration_s: f64,
    progress: &mut Progress,
) -> (Trace, RunStats) {
    let dies = if sc.master_dies_s > 0.0 { sc.master_dies_s } else { f64::INFINITY };
    let dt = 1.0 / rate_hz;
    let n = (duration_s * rate_hz).round() as u64;
    let mut pair = Pair::new(rig, sc.slave_phase_s);
    let mut rec = Recorder::default();
    let wall = Instant::now();
    let mut clutch = ClutchScript::new(&sc.clutch);
    for k in 0..n {
        let t = k as f64 * dt;
        // the operator's clutch reaches both stations in this period
        let cmd = clutch.due(t);
        pair.bus.cut = sc.partition.iter().any(|[a, b]| t >= *a && t < *b);
        pair.step(t, cmd, t >= dies, &mut rec.us);
        rec.row(&mut pair, t, t >= dies);
        progress.update(t);
    }
    progress.update(duration_s);
    progress.finish();
    rec.finish(&pair, wall.elapsed().as_secs_f64(), false)
}

/// A [`Pair`]'s trace and timing as it runs: one row per period (the master's, its arm's, the
/// slave's, its arm's), and each station tick's wall time.
#[derive(Default)]
pub struct Recorder {
    pub trace: Trace,
    pub us: Vec<f64>,
    last_m: Vec<f64>,
    width: usize,
}

impl Recorder {
    /// The row of the period at `t` just stepped (`dead`: the master did not tick).
    pub fn row(&mut self, pair: &mut Pair, t: f64, dead: bool) {
        let mut row = Vec::with_capacity(self.width);
        match pair.master_tick().row.as_ref() {
            Some(r) => {
                self.last_m.clone_from(r);
                row.extend_from_slice(r);
            }
            None => {
                assert!(dead, "the master steps every period");
                // its last row stands, as the merge of the processes' traces keeps it
                row.extend_from_slice(&self.last_m);
                row[0] = t;
            }
        }
        row.extend_from_slice(&pair.rig.m_arm.row()[1..]);
        let slave_row = pair.slave.tick.row.as_deref();
        if let Some((_, s_arm)) = pair.rig.slave.as_mut() {
            row.extend_from_slice(slave_row.map_or(&[][..], |r| &r[1..]));
            row.extend_from_slice(&s_arm.row()[1..]);
        }
        self.width = row.len();
        if self.trace.names.is_empty() {
            self.trace = Trace::new(pair.columns());
        }
        self.trace.push(row);
    }

    /// The trace and the run's counters.
    pub fn finish(mut self, pair: &Pair, wall_s: f64, interrupted: bool) -> (Trace, RunStats) {
        let rig = &pair.rig;
        let stats = RunStats {
            wall_s,
            step_us_p50: station::percentile(&mut self.us, 0.5),
            step_us_p99: station::percentile(&mut self.us, 0.99),
            master: rig.master.report(),
            slave: rig.slave.as_ref().map(|(s, _)| s.report()),
            arms: std::iter::once(&rig.m_arm).chain(rig.slave.as_ref().map(|(_, a)| a)).map(|a| a.report()).collect(),
            interrupted,
        };
        (self.trace, stats)
    }
}
