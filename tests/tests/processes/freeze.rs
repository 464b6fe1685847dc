//! A station frozen and continued (`SIGSTOP`, 1.1 s, then `SIGCONT`), the four processes of
//! `teleop` on loopback mid-circle: the slave station's first step after the freeze already holds
//! (`Overloaded`: the periods it skipped fill the overload window alone), so the slave's real
//! tool, on the arm simulator's own record, stays under the re-engagement cap in the second after
//! (before: 0.185 m/s, the station still `Engaged` and pulling toward where the master had gone).
//! The slave says it holds (`PoseMsg::holding`), so the master does not pull toward it: its force
//! while the slave holds stays within 2 N of its peak before the freeze (after, as the pair
//! re-engages, printed: 1.13 N against 1.45 N; the fault matrix asserts it, `faults.rs`). While
//! the station is frozen the arm's setpoint watchdog (30 ms, a damped hold) holds it: its real
//! tool moves under issue 36's 5 mm (2.2 mm measured; 4.2-4.6 mm undamped, 5.1-5.5 mm with the
//! watchdog at 50 ms).

use deploy::TeleopConfig;
use std::time::{Duration, Instant};
use test_support::out_dir;

#[test]
fn a_frozen_slave_station_holds_on_its_first_step_after() {
    let _serial = crate::serial();
    let cfg = TeleopConfig::default();
    let (duration, freeze_at, freeze_s) = (16.0, 8.0, 1.1);
    let epoch = teleop_zenoh::unix_now() + 2.0;
    let (mut g, _) = crate::four("freeze", duration, epoch, &out_dir("freeze"));
    let pid = g.procs.iter().find(|p| p.name == "slave-station").unwrap().child.id() as libc::pid_t;
    let until = |t: f64| std::thread::sleep(Duration::from_secs_f64((epoch + t - teleop_zenoh::unix_now()).max(0.0)));
    until(freeze_at);
    // SAFETY: a signal to our own child
    assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0);
    std::thread::sleep(Duration::from_secs_f64(freeze_s));
    assert_eq!(unsafe { libc::kill(pid, libc::SIGCONT) }, 0);
    let deadline = Instant::now() + Duration::from_secs_f64(duration - freeze_at + 15.0);
    while !g.all_exited() {
        assert!(Instant::now() < deadline, "the run did not end");
        std::thread::sleep(Duration::from_millis(100));
    }
    let st = g.trace("slave-station").unwrap();
    let (t, mode) = (st.col("t"), st.col("s_mode"));
    // the freeze as the station's own trace shows it: a gap of about its length
    let k = (1..t.len()).max_by(|&a, &b| (t[a] - t[a - 1]).total_cmp(&(t[b] - t[b - 1]))).unwrap();
    let (from, to) = (t[k - 1], t[k]);
    assert!(to - from > 0.9 * freeze_s, "the station's trace has no freeze: its largest gap {:.3} s", to - from);
    assert_eq!(mode[k], 4.0, "the first step after the freeze (t = {to:.2} s) holds, Overloaded");
    let arm = g.trace("sim-arm-right").unwrap();
    let (ta, vx, vy, vz) = (arm.col("t"), arm.col("tool_vx"), arm.col("tool_vy"), arm.col("tool_vz"));
    let speed = |i: usize| (vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]).sqrt();
    let after = (0..ta.len()).filter(|&i| ta[i] > to && ta[i] <= to + 1.0).map(speed).fold(0.0, f64::max);
    let (x, y, z) = (arm.col("tool_x"), arm.col("tool_y"), arm.col("tool_z"));
    let i0 = ta.iter().position(|&s| s >= from).unwrap();
    let moved = (i0..ta.len())
        .filter(|&i| ta[i] <= to)
        .map(|i| ((x[i] - x[i0]).powi(2) + (y[i] - y[i0]).powi(2) + (z[i] - z[i0]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    eprintln!(
        "slave station frozen {from:.2}-{to:.2} s: the slave's real tool moved {:.1} mm while frozen, {:.3} m/s at most in the second after",
        moved * 1e3,
        after
    );
    assert!(moved < 0.005, "the slave's real tool moved {moved} m while its station was frozen");
    let cap = cfg.supervision.ramp_max_speed;
    assert!(after <= 1.3 * cap, "{after} m/s in the second after the freeze, over the re-engagement cap {cap}");
    // the master is not pulled toward the held slave: its force (its joint controller's, at the
    // tool) while the slave holds within 2 N of its peak before the freeze. After the slave lets
    // go the master re-engages with the rejoin's offset washing out, which pulls it: reported.
    let held_until = (k..t.len()).find(|&i| mode[i] != 4.0).map_or(duration, |i| t[i]);
    let ms = g.trace("master-station").unwrap();
    let (tm, f) = (ms.col("t"), test_support::v3(&ms, "m_force"));
    let peak =
        |a: f64, b: f64| (0..tm.len()).filter(|&i| tm[i] >= a && tm[i] < b).map(|i| f[i].norm()).fold(0.0, f64::max);
    let (before, held, after) = (peak(2.0, from), peak(from, held_until), peak(held_until, duration));
    eprintln!(
        "the master's force: {before:.2} N at most before the freeze, {held:.2} N while the slave held (to {held_until:.2} s), {after:.2} N after"
    );
    assert!(held_until > to + 1.0, "the slave held on after the freeze (to {held_until:.2} s)");
    assert!(
        held <= before + 2.0,
        "the master was pulled toward the held slave: {held:.2} N against {before:.2} N before"
    );
}
