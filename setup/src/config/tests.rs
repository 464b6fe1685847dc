use super::*;

/// The flags each kind of process gets, and `priority = 0` turning the scheduling off.
#[test]
fn realtime_flags_per_process() {
    let r = RealtimeSettings::default();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(
        r.process_args(false),
        s(&["--rt-priority", "20", "--rt-threads-priority", "20", "--cpu-latency-us", "0"])
    );
    assert_eq!(
        r.process_args(true),
        s(&["--rt-priority", "30", "--rt-threads-priority", "20", "--cpu-latency-us", "0"])
    );
    let off = RealtimeSettings { priority: 0, ..r };
    assert_eq!(off.process_args(true), s(&["--rt-priority", "0", "--cpu-latency-us", "0"]));
    assert_eq!(RealtimeSettings::off().process_args(true), s(&["--rt-priority", "0"]));
    let e = TeleopConfig::default().with_set("realtime.arm_priority=0").unwrap().validate().unwrap_err();
    assert!(e.to_string().contains("realtime.arm_priority"), "{e}");
    let e = TeleopConfig::default().with_set("realtime.router_priority=100").unwrap().validate().unwrap_err();
    assert!(e.to_string().contains("realtime.router_priority"), "{e}");
    assert_eq!((TeleopConfig::default().realtime.router(), RealtimeSettings::off().router()), (25, 0));
}

#[test]
fn defaults_are_table_one() {
    let c = TeleopConfig::default();
    let (m, s) = c.arms().unwrap();
    for a in [&m, &s] {
        assert_eq!(a.sim.kq, vec![240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]);
        assert_eq!((a.sim.kd.clone(), a.sim.gravity), (vec![0.0; 7], itasc::profile::Gravity::Off));
    }
    assert_eq!((m.profile.name.as_str(), s.profile.name.as_str()), ("pr2-left", "pr2-right"));
    assert_eq!(c.loops.a.kp.axes(), [20.0; 6]);
    assert_eq!((c.loops.b.admittance_lin, c.loops.b.admittance_rot), (0.05, 0.1));
    assert_eq!(c.loops.c.kp.axes(), [1.0; 6]);
    assert_eq!((c.loops.a.weight, c.loops.b.weight, c.loops.c.weight), (1.0, 1.0, 35.0));
    assert_eq!(c.arm.interface_hz, 100.0);
    c.validate().unwrap();
}

#[test]
fn set_changes_values_and_coerces() {
    let c = TeleopConfig::default().with_set("loops.a.kp=10").unwrap();
    assert_eq!(c.loops.a.kp.axes(), [10.0; 6]);
    let c = c.with_set("loops.b.weight=2").unwrap().with_set("loops.b.wrench=pose").unwrap();
    assert_eq!(c.loops.b.weight, 2.0);
    assert_eq!(c.loops.b.wrench, station::config::WrenchEstimate::Pose);
    let c = c.with_set("arm.kq=[200,100,100,70,30,30,30]").unwrap();
    assert_eq!(c.arms().unwrap().1.sim.kq[0], 200.0);
    let c = c.with_set("arm.gravity=compensated").unwrap();
    assert_eq!(c.arms().unwrap().0.sim.gravity, itasc::profile::Gravity::Compensated);
    let c = c.with_set("loops.c.translations=[\"z\"]").unwrap();
    assert_eq!(c.loops.c.translations, vec!["z".to_string()]);
}

#[test]
fn unknown_keys_are_named() {
    let e = TeleopConfig::default().with_set("loops.a.kpp=3").unwrap_err().to_string();
    assert!(e.contains("'loops.a.kpp'") && e.contains("kp"), "{e}");
    let e = TeleopConfig::from_toml("x.toml", "[loops.b]\nadmitance_lin = 0.1\n").unwrap_err().to_string();
    assert!(e.contains("admitance_lin") && e.contains("x.toml"), "{e}");
    let e = TeleopConfig::default().with_set("rate_hz").unwrap_err().to_string();
    assert!(e.contains("KEY=VALUE"), "{e}");
    let e = TeleopConfig::default().with_set("loops.b.wrench=magic").unwrap_err().to_string();
    assert!(e.contains("magic") || e.contains("wrench"), "{e}");
    let e = TeleopConfig::default().with_set("loops.a.kp=abc").unwrap_err().to_string();
    assert!(e.contains("expected a number") && e.contains("'abc'") && !e.contains("untagged"), "{e}");
}

#[test]
fn invalid_values_are_named() {
    let c = TeleopConfig::default().with_set("loops.b.admittance_lin=-1").unwrap();
    assert!(c.validate().unwrap_err().to_string().contains("loops.b.admittance_lin"));
    let c = TeleopConfig::default().with_set("channel.to_slave.loss=2").unwrap();
    assert!(c.validate().unwrap_err().to_string().contains("channel.to_slave.loss"));
    let c = TeleopConfig::default().with_set("master.registration.xyz=[0, nan, 0]").unwrap();
    assert!(c.validate().unwrap_err().to_string().contains("master.registration"));
}

#[test]
fn a_robot_brings_its_rest_pose_and_its_frame() {
    let c = TeleopConfig::default().with_set("master.robot=panda").unwrap();
    let panda = itasc::profile::Profile::load("panda").unwrap();
    assert_eq!((c.master.robot.as_str(), &c.master.q0), ("panda", &panda.rest));
    assert_eq!((c.master.registration.xyz, c.master.registration.rpy), panda.teleop_frame);
    assert_eq!(c.slave, TeleopConfig::default().slave, "the slave is untouched");
    c.validate().unwrap();
    let (m, _) = c.arms().unwrap();
    assert_eq!((m.sim.kq.clone(), m.sim.kd.clone()), (panda.kq.clone(), panda.kd.clone()));
    // set after the robot, q0 stays
    let q = "master.q0=[0.1, -0.785398163, 0.0, -2.35619449, 0.0, 1.570796327, 0.785398163]";
    assert_eq!(c.with_set(q).unwrap().master.q0[0], 0.1);
    // in a file, the same
    let f = TeleopConfig::from_toml("f.toml", "[master]\nside = \"left\"\nrobot = \"panda\"\n").unwrap();
    assert_eq!(f.master, c.master);
    let back = TeleopConfig::from_toml("printed", &c.to_toml()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn a_bad_robot_is_named() {
    let e = TeleopConfig::default().with_set("slave.robot=no-such-robot").unwrap_err().to_string();
    assert!(e.contains("slave.robot") && e.contains("no-such-robot") && e.contains("panda"), "{e}");
    let e = TeleopConfig::from_toml("f.toml", "[slave]\nside = \"right\"\nrobot = \"nope\"\n").unwrap_err();
    assert!(e.to_string().contains("f.toml") && e.to_string().contains("nope"), "{e}");
    // seven joint values for a seven-joint arm, named by the arm's key
    let c = TeleopConfig::default().with_set("master.q0=[0, 1]").unwrap();
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("master.q0") && e.contains("pr2-left"), "{e}");
    // a joint interface faster than the arm's
    let c = TeleopConfig::default().with_set("arm.physics_hz=2000").unwrap().with_set("arm.interface_hz=2000");
    let e = c.unwrap().validate().unwrap_err().to_string();
    assert!(e.contains("arm.interface_hz") && e.contains("pr2-left") && e.contains("1000"), "{e}");
}

#[test]
fn the_scale_from_the_reaches() {
    let c = TeleopConfig::default().with_set("master.robot=panda").unwrap().with_set("teleop.scale=reach").unwrap();
    let (p, r) = (itasc::profile::Profile::load("panda").unwrap(), itasc::profile::Profile::load("pr2-right").unwrap());
    assert_eq!(c.teleop.scale, r.reach() / p.reach());
    assert!((c.teleop.scale - 0.919).abs() < 0.01, "{}", c.teleop.scale);
    assert_eq!(TeleopConfig::default().with_set("teleop.scale=reach").unwrap().teleop.scale, 1.0);
    let note = c.reach_note().unwrap();
    assert!(note.contains("the slave (pr2-right) reaches") && note.contains("the master (panda)"), "{note}");
    assert!(note.ends_with(&format!("s = {:.4}", c.teleop.scale)), "{note}");
}

/// Scaling up: for a master that reaches less (the PR2 master of a Panda slave, 1.0886), up to
/// the reaches' ratio; past it refused, naming the scale, both reaches and the ratio.
#[test]
fn scaling_up_to_the_reaches_ratio_and_no_further() {
    let c = TeleopConfig::default().with_set("slave.robot=panda").unwrap().with_set("teleop.scale=reach").unwrap();
    c.validate().unwrap();
    let (m, s) = (itasc::profile::Profile::load("pr2-left").unwrap(), itasc::profile::Profile::load("panda").unwrap());
    assert_eq!(c.teleop.scale, s.reach() / m.reach());
    assert!(c.teleop.scale > 1.05, "{}", c.teleop.scale);
    let over = c.with_set(&format!("teleop.scale={}", c.teleop.scale * 1.01)).unwrap();
    let e = over.validate().unwrap_err().to_string();
    assert!(e.contains("teleop.scale") && e.contains("past the slave's (panda"), "{e}");
    assert!(e.contains(&format!("{:.4} for this pair", c.teleop.scale)), "{e}");
    // the PR2 pair: the reaches are equal, so 1 is as far as it goes
    let e = TeleopConfig::default().with_set("teleop.scale=1.5").unwrap().validate().unwrap_err().to_string();
    assert!(e.contains("1.5 maps the master's reach (pr2-left") && e.contains("1.0000 for this pair"), "{e}");
    for bad in ["0", "-1", "nan", "inf"] {
        let e = TeleopConfig::default().with_set(&format!("teleop.scale={bad}")).map(|c| c.validate());
        let text = match e {
            Ok(Err(e)) => e.to_string(),
            Err(e) => e.to_string(),
            Ok(Ok(())) => panic!("teleop.scale={bad} accepted"),
        };
        assert!(text.contains("teleop.scale"), "{bad}: {text}");
    }
}

#[test]
fn printed_config_parses_back() {
    let c = TeleopConfig::default().with_set("loops.a.kp=7.5").unwrap();
    let back = TeleopConfig::from_toml("printed", &c.to_toml()).unwrap();
    assert_eq!(back, c);
}

/// Every config file the project ships parses and validates.
#[test]
fn shipped_configs_parse() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            TeleopConfig::load(Some(&p), &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n > 0, "no configs in {}", dir.display());
}

/// The README's real-arm command: the driver set key by key (the router is optional), the
/// hardware a robot the launcher does not start; a robot with the sim-arm driver is refused.
#[test]
fn a_real_ros2_control_arm_is_configured_from_the_command_line() {
    let sets: Vec<String> = [
        "slave.driver.kind=ros2_control",
        "slave.driver.router=tcp/127.0.0.1:7447",
        "slave.driver.namespace=/",
        "hardware.slave=robot",
    ]
    .map(String::from)
    .to_vec();
    let cfg = TeleopConfig::load(None, &sets).unwrap();
    let station::config::ArmDriver::Ros2Control { router, namespace, controller, .. } = &cfg.slave.driver else {
        panic!("{:?}", cfg.slave.driver)
    };
    assert_eq!(
        (router.as_deref(), namespace.as_str(), controller.as_str()),
        (Some("tcp/127.0.0.1:7447"), "/", "forward_position_controller")
    );
    assert_eq!(cfg.slave.driver.topics().unwrap().1, "/forward_position_controller/commands");
    let e = TeleopConfig::load(None, &["hardware.slave=robot".to_string()]).unwrap_err().to_string();
    assert!(e.contains("hardware.slave") && e.contains("ros2_control"), "{e}");
}
