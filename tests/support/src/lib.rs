//! What the integration tests share, once (the pose builder is `protocol::PoseMsg::at_rest`): a run in virtual time with
//! its typed [`Summary`] (and the JSON it was written as), a typed summary.json reader, waits
//! with timeouts, tolerances, and the series helpers of the analysis. No Zenoh: the
//! virtual-time test binary links none; the processes' binary passes its launcher in
//! ([`run_by`]).

pub mod wire;

pub use analysis::series::v3;
pub use analysis::Summary;
use report::run::RunOutput;
use setup::{RunRequest, Scenario};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A fresh, empty folder for one test's outputs (numbered: two tests of one binary that run
/// the same settings at once do not share it). The first call of a test binary removes the
/// folders of test binaries that have ended ([`sweep_ended`]): a suite's traces are a few GB,
/// and kept from run to run they filled a CI machine's disk.
pub fn out_dir(name: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    static SWEEP: std::sync::Once = std::sync::Once::new();
    SWEEP.call_once(|| sweep_ended(&std::env::temp_dir()));
    let k = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("teleop-test-{}-{k}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Remove the `teleop-test-<pid>-…` folders in `dir` whose process has ended (no `/proc/<pid>`):
/// the outputs of the test binaries before this one. Those of a binary still running stay.
pub fn sweep_ended(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().and_then(|n| n.strip_prefix("teleop-test-")).and_then(|r| r.split('-').next())
        else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let p = e.path();
            let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
        }
    }
}

/// Run a scenario with `--set` overrides through `runner` (virtual time: [`run`]); returns the
/// outputs and summary.json as written, read back typed ([`read_summary`]): what the tests
/// check is the file a user gets.
pub fn run_by(
    runner: fn(&RunRequest) -> anyhow::Result<RunOutput>,
    scenario: Scenario,
    name: &str,
    sets: &[&str],
    tweak: impl FnOnce(&mut RunRequest),
) -> (RunOutput, Summary) {
    let mut req = RunRequest::new(scenario);
    req.sets = sets.iter().map(|s| s.to_string()).collect();
    req.out = Some(out_dir(name));
    tweak(&mut req);
    let out = runner(&req).unwrap_or_else(|e| panic!("{name}: {e:#}"));
    let back = read_summary(&out.dir.join("summary.json"));
    (out, back)
}

/// [`run_by`] in virtual time.
pub fn run(scenario: Scenario, name: &str, sets: &[&str], tweak: impl FnOnce(&mut RunRequest)) -> (RunOutput, Summary) {
    run_by(report::run::in_process, scenario, name, sets, tweak)
}

/// A summary figure that must be there: an `Option` that is `Some`, or a plain number.
pub trait Figure {
    fn value(self, what: &str) -> f64;
}

impl Figure for f64 {
    fn value(self, _: &str) -> f64 {
        self
    }
}

impl Figure for Option<f64> {
    fn value(self, what: &str) -> f64 {
        self.unwrap_or_else(|| panic!("{what}: null in summary.json"))
    }
}

/// `fig!(s.metrics.teleop_error_rms_m)`: the figure, or a panic naming it.
#[macro_export]
macro_rules! fig {
    ($e:expr) => {
        $crate::Figure::value($e, stringify!($e))
    };
}

/// summary.json read back as the typed [`Summary`].
pub fn read_summary(path: &Path) -> Summary {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not a Summary: {e}", path.display()))
}

/// `measured` within `tol` (relative) of `predicted`; prints the error either way.
pub fn within(measured: f64, predicted: f64, tol: f64, what: &str) {
    let err = (measured - predicted).abs() / predicted.abs();
    assert!(
        err <= tol,
        "{what}: measured {measured}, predicted {predicted}, error {:.2} % > {:.1} %",
        err * 100.0,
        tol * 100.0
    );
    eprintln!("{what}: measured {measured:.6}, predicted {predicted:.6}, error {:.3} %", err * 100.0);
}

/// Poll `f` every 10 ms until it holds; `Err` with `what` after `timeout`.
pub fn wait_until(timeout: Duration, what: &str, mut f: impl FnMut() -> bool) -> Result<(), String> {
    let t0 = Instant::now();
    while !f() {
        if t0.elapsed() > timeout {
            return Err(format!("{what}: not within {timeout:?}"));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// The slave's start with its tool turned by `yaw` about the base's z (so that a registration
/// turned by `yaw` starts aligned instead of swinging the slave's wrist round at engagement).
pub fn slave_q0_turned(yaw: f64) -> Vec<f64> {
    let m = itasc::pr2::arm(itasc::pr2::Side::Right);
    let q0 = nalgebra::DVector::from_column_slice(&station::config::RIGHT_Q0);
    let tool = m.fk(&q0);
    let target = itasc::Pose::new(tool.p, nalgebra::Rotation3::from_euler_angles(0.0, 0.0, yaw) * tool.r);
    let (q, err) = m.inverse_kinematics(&q0, &target, 200);
    assert!(err < 1e-9, "IK to the turned tool: error {err}");
    q.as_slice().to_vec()
}

/// Clutch pressed for 1 s mid-circle: the slave's real tool moves < 1 mm while clutched; on
/// release the master takes the offset anew, so the slave's simulated tool re-engages under the
/// cap, and 2 s later the teleop error is back to its level before the clutch.
/// `cap_slack`: 1 in virtual time; as processes the speed is taken over 0.1 s windows of tick
/// times that jitter by a few ms on two shared cores (the compose and kill tests allow 1.3 too).
pub fn check_clutch(s: &Summary, what: &str, cap_slack: f64) {
    assert!(s.stable, "{what}: {:?}", s.stability);
    let c = &s.clutch.as_ref().unwrap_or_else(|| panic!("{what}: no clutch figures"))[0];
    let rejoin = c.rejoin_sim_speed_max_mps.unwrap_or_else(|| panic!("{what}: never re-engaged: {c:?}"));
    let before = c.teleop_error_before_rms_m.unwrap_or_else(|| panic!("{what}: no error before: {c:?}"));
    let after = c.teleop_error_after_2s_rms_m.unwrap_or_else(|| panic!("{what}: no error after: {c:?}"));
    eprintln!(
        "{what}: clutched {:.3}-{:.3} s; slave real tool moved {:.3} mm; re-engaged at {rejoin:.3} m/s (cap {}); teleop error {:.2} mm before, {:.2} mm from 2 s after",
        c.fault.start_s,
        c.fault.end_s,
        c.slave_real_motion_max_m * 1e3,
        c.speed_cap_mps,
        before * 1e3,
        after * 1e3
    );
    assert!(c.slave_real_motion_max_m < 1e-3, "{what}: < 1 mm while clutched");
    assert!(rejoin <= cap_slack * c.speed_cap_mps, "{what}: re-engagement under the cap");
    assert!(after <= 1.2 * before, "{what}: the teleop error settles back within 2 s");
}

/// Whether this host wakes a sleeping thread on time for a loop at `rate_hz`: the p99 overshoot
/// of 1 ms sleeps over 0.5 s, against a quarter of the period. A 500 Hz or 1 kHz processes run
/// on a host that misses it spends its time `Overloaded` (the stations hold), which says nothing
/// about the arm under test: such a test skips, naming the figure.
pub fn host_keeps_up(rate_hz: f64) -> Result<f64, String> {
    let mut late: Vec<f64> = (0..500)
        .map(|_| {
            let t = Instant::now();
            std::thread::sleep(Duration::from_millis(1));
            t.elapsed().as_secs_f64() * 1e6 - 1000.0
        })
        .collect();
    late.sort_by(f64::total_cmp);
    let p99 = late[495];
    let bound = 0.25e6 / rate_hz;
    if p99 <= bound {
        Ok(p99)
    } else {
        Err(format!("this host wakes a 1 ms sleep {p99:.0} µs late (p99), above {bound:.0} µs for {rate_hz} Hz"))
    }
}

/// Eq. 16 in an `admittance` run: the measured admittance within `tol` of 𝒦p.
pub fn eq16_within(j: &Summary, tol: f64, what: &str) {
    within(
        fig!(j.metrics.measured_admittance_m_per_s_per_n),
        fig!(j.metrics.predicted_admittance_m_per_s_per_n),
        tol,
        what,
    );
}

/// Eq. 20 in a `stiffness` run, within `tol`, twice: from the master's joint torques, and from
/// the physical input, the hand's known push over the simulated tools' separation.
pub fn eq20_within(j: &Summary, tol: f64, what: &str) {
    let predicted = fig!(j.metrics.predicted_stiffness_n_per_m);
    within(fig!(j.metrics.measured_stiffness_n_per_m), predicted, tol, what);
    let k = fig!(j.checks.stiffness_applied_force_n) / fig!(j.checks.stiffness_sim_gap_m);
    within(k, predicted, tol, &format!("{what}, from the hand's push"));
}

#[cfg(test)]
mod sweep_tests {
    #[test]
    fn the_sweep_removes_ended_binaries_outputs_and_keeps_running_ones() {
        let root = std::env::temp_dir().join(format!("sweep-check-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        // a pid past the kernel's largest is never running
        let max: u64 =
            std::fs::read_to_string("/proc/sys/kernel/pid_max").map_or(4_194_304, |s| s.trim().parse().unwrap());
        let ended = root.join(format!("teleop-test-{}-0-run", max + 1));
        let ended_file = root.join(format!("teleop-test-{}-live.json", max + 2));
        let own = root.join(format!("teleop-test-{}-0-run", std::process::id()));
        let running = root.join("teleop-test-1-0-run"); // init's pid: always running
        let other = root.join(format!("other-{}", max + 1));
        for d in [&ended, &own, &running, &other] {
            std::fs::create_dir_all(d.join("sub")).unwrap();
        }
        std::fs::write(&ended_file, "{}").unwrap();
        super::sweep_ended(&root);
        assert!(!ended.exists() && !ended_file.exists(), "an ended binary's outputs go");
        assert!(own.exists() && running.exists() && other.exists(), "a running one's, and anything else, stay");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
