//! Issue 9's teleoperation features in virtual time: the registration between the two stations'
//! frames, the clutch, the force limit (loop f) and the hold's braking. The same features on the
//! running processes are in `features_processes.rs`.

use setup::Scenario;
use test_support::*;

/// `teleop.registration.rpy = [0, 0, 90°]`: the master's x motion is the slave's y motion and
/// its y motion the slave's -x (each traced in its own station's frame), over the free-space
/// circles; the pair follows as closely as unregistered.
#[test]
fn registration_90_deg_about_z_turns_master_x_into_slave_y() {
    let q0 = slave_q0_turned(std::f64::consts::FRAC_PI_2);
    let q0s = format!("slave.q0=[{}]", q0.iter().map(|v| format!("{v:.12}")).collect::<Vec<_>>().join(","));
    let (out, j) = run(Scenario::Teleop, "reg90", &["teleop.registration.rpy=[0, 0, 1.5707963267948966]", &q0s], |r| {
        r.duration_s = Some(25.0)
    });
    assert!(j.stable, "{:?}", j.stability);
    let tr = &out.trace;
    let (m, s, t) = (v3(tr, "m_sim"), v3(tr, "s_sim"), tr.col("t"));
    let ks: Vec<usize> = (0..t.len()).filter(|k| t[*k] >= 5.0).collect();
    let rms = |f: &dyn Fn(usize) -> f64| (ks.iter().map(|k| f(*k).powi(2)).sum::<f64>() / ks.len() as f64).sqrt();
    let amp = rms(&|k| m[k].x);
    let x_to_y = rms(&|k| s[k].y - m[k].x);
    let y_to_x = rms(&|k| s[k].x + m[k].y);
    let unturned = rms(&|k| s[k].x - m[k].x);
    eprintln!(
        "registration 90°: master x RMS {:.1} mm; slave y - master x {:.2} mm, slave x + master y {:.2} mm (slave x - master x {:.1} mm); teleop error {:.2} mm",
        amp * 1e3,
        x_to_y * 1e3,
        y_to_x * 1e3,
        unturned * 1e3,
        fig!(j.metrics.teleop_error_rms_m) * 1e3
    );
    assert!(amp > 0.02, "the master moves in x ({amp} m)");
    assert!(x_to_y < 0.005 && y_to_x < 0.005, "{x_to_y} {y_to_x}");
    assert!(unturned > 0.02, "and not into the slave's x ({unturned} m)");
    assert!(fig!(j.metrics.teleop_error_rms_m) < 0.005);
    let speed = j.stability.max_joint_speed_ratio;
    assert!(speed < 0.5, "no swing at engagement: joint speeds <= {speed} of their limits");
}

/// Misregistration is refused, with the key named: a matrix that is not a rotation, a
/// reflection, NaN.
#[test]
fn misregistration_is_rejected_with_the_key_named() {
    for (set, key, why) in [
        ("teleop.registration.rotation=[[1,0,0],[0,1,0],[0,0.1,1]]", "teleop.registration.rotation", "orthonormal"),
        ("teleop.registration.rotation=[[1,0,0],[0,1,0],[0,0,-1]]", "teleop.registration.rotation", "reflection"),
        ("teleop.registration.rpy=[nan,0,0]", "teleop.registration.rpy", "finite"),
        ("teleop.registration.xyz=[0,inf,0]", "teleop.registration.xyz", "finite"),
    ] {
        let e = setup::TeleopConfig::load(None, &[set.to_string()]).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(why), "{set}: {e}");
    }
    // a proper rotation given as a matrix is the same registration as its roll-pitch-yaw
    let m = setup::TeleopConfig::load(None, &["teleop.registration.rotation=[[0,-1,0],[1,0,0],[0,0,1]]".into()]);
    let r = setup::TeleopConfig::load(None, &["teleop.registration.rpy=[0,0,1.5707963267948966]".into()]);
    let (m, r) = (m.unwrap().teleop.registration.pose(), r.unwrap().teleop.registration.pose());
    assert!((m.rotation_matrix() - r.rotation_matrix()).norm() < 1e-12);
}

#[test]
fn clutch_mid_motion_in_virtual_time() {
    let (out, _) = run(Scenario::Teleop, "clutch", &["scenario.clutch=[[20, 21]]"], |r| r.duration_s = Some(34.0));
    check_clutch(&out.summary, "clutch, virtual time", 1.0);
}

/// Loop f: pushing the master with twice the threshold, the slave's contact force (the object's,
/// from the arm simulator) settles at the threshold and peaks where the README says; without the
/// limit it goes to the push. The operator feels the whole push (the master's hand force).
#[test]
fn force_limit_on_and_off() {
    let (_, on) = run(Scenario::ForceLimit, "flimit-on", &[], |_| {});
    let (_, off) = run(Scenario::ForceLimit, "flimit-off", &["scenario.force_limit_on=false"], |_| {});
    let peak = |j: &Summary| fig!(j.metrics.slave_contact_force_peak_n);
    eprintln!(
        "force limit 3 N, push 6 N: on: peak {:.3} N, end {:.3} N, master hand {:.2} N; off: peak {:.3} N, end {:.3} N",
        peak(&on),
        fig!(on.checks.force_limit_slave_contact_end_n),
        fig!(on.checks.force_limit_master_hand_end_n),
        peak(&off),
        fig!(off.checks.force_limit_slave_contact_end_n)
    );
    assert!(on.stable, "{:?}", on.stability);
    assert_eq!(on.checks.force_limit_threshold_n, Some(3.0));
    assert!((fig!(on.checks.force_limit_slave_contact_end_n) - 3.0).abs() < 0.03, "settles at the threshold");
    // the README's figure: the quasi-static torque estimate lets the contact run 20 % over while
    // the push ramps (a miss against the 1.1)
    assert!(peak(&on) <= 1.25 * 3.0, "peak {} N", peak(&on));
    assert!((fig!(on.checks.force_limit_master_hand_end_n) - 6.0).abs() < 0.01, "the operator pushes on");
    assert!(peak(&off) > 1.9 * 3.0 && fig!(off.checks.force_limit_slave_contact_end_n) > 5.9, "no limit: the push");
    assert!(off.checks.force_limit_threshold_n.is_none());
}

/// The hold after the master is lost: from the detection (50 ms watchdog) the slave's real tool
/// moves < 1 mm (Cartesian damping through the setpoint brakes it), and stays.
#[test]
fn hold_brakes_within_1_mm_of_detection() {
    for kill in [20.0, 21.3] {
        let (out, j) =
            run(Scenario::Teleop, &format!("hold-{kill}"), &[&format!("scenario.master_dies_s={kill}")], |r| {
                r.duration_s = Some(kill + 6.0)
            });
        assert!(j.stable, "{:?}", j.stability);
        let tr = &out.trace;
        let (t, hold, p) = (tr.col("t"), tr.col("s_holding"), v3(tr, "s_real"));
        let k_kill = t.iter().position(|v| *v >= kill).unwrap();
        let k_det = (k_kill..t.len()).find(|k| hold[*k] == 1.0).expect("detected");
        let after = |k0: usize| (k0..t.len()).map(|k| (p[k] - p[k0]).norm()).fold(0.0, f64::max);
        eprintln!(
            "hold, master dead at {kill} s: detected after {:.3} s; real tool moved {:.3} mm from the detection, {:.3} mm from the kill",
            t[k_det] - kill,
            after(k_det) * 1e3,
            after(k_kill) * 1e3
        );
        assert!(t[k_det] - kill <= 0.06, "the 50 ms watchdog");
        assert!(after(k_det) < 1e-3, "< 1 mm from the detection");
    }
}
