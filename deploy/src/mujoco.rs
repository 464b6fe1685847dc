//! A MuJoCo arm in place of `sim-arm` (`[hardware]`, `teleop run --arms mujoco`): the plan it
//! reads (the arm's process file resolved against its robot profile: the URDF, the chain, the
//! tool frame, the joint controller, the hand, the object, the run's epoch, the ROS names) and
//! its process, `python3 sim-mujoco/sim_mujoco.py`, spawned into the group like any other. Its
//! record has `sim-arm`'s columns and its report `sim-arm`'s fields, so the run's outputs are the
//! same ([`record_name`]).

use crate::group::ProcessGroup;
use anyhow::{bail, Context, Result};
use serde_json::json;
use sim_arm::ArmProcessConfig;
use station::config::ArmDriver;
use std::path::{Path, PathBuf};

/// MuJoCo's contact parameters for the object (`solref` as direct stiffness and damping,
/// `solimp` constant): chosen to come near `sim-arm`'s 5 kN/m object at the PR2's tool. MuJoCo
/// scales them by the contact's effective mass, so the stiffness the arm met is measured on
/// MuJoCo's contact forces (a bench press, `sim-mujoco/calibrate.py`) and reported
/// (`mujoco.contact_stiffness_n_per_m`: 7.9 kN/m at the PR2's rest pose, R² 0.999), not taken
/// from these.
pub const SOLREF: [f64; 2] = [-10.0, -6.0];
pub const SOLIMP: [f64; 5] = [0.95, 0.95, 0.001, 0.5, 2.0];
/// The tool's sliding friction on the object (MuJoCo's Coulomb coefficient; a steel tool on a
/// plastic or wooden surface is 0.2–0.4). `sim-arm`'s object is frictionless.
pub const FRICTION: f64 = 0.3;
/// The object's face, width and height (m), about the scenario's contact point: a block, so that
/// the tool meets it before an arm's wrist does (a 1 m wall met the Panda's wrist 3.4 cm before its
/// tool: 52 N on the link, 0.33 J handed back, not stable).
pub const FACE_M: [f64; 2] = [0.30, 0.08];

/// The process's script: `sim-mujoco/sim_mujoco.py` of this workspace (or `TELEOP_SIM_MUJOCO`).
pub fn script() -> Result<PathBuf> {
    let p = std::env::var_os("TELEOP_SIM_MUJOCO")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim-mujoco/sim_mujoco.py"));
    if !p.exists() {
        bail!(
            "the MuJoCo arm's script {} is not there (set TELEOP_SIM_MUJOCO to sim-mujoco/sim_mujoco.py)",
            p.display()
        );
    }
    Ok(p)
}

/// The process name of a MuJoCo arm on `side`'s keys (`mujoco-right`).
pub fn process_name(arm_file: &str) -> String {
    arm_file.replacen("sim-arm", "mujoco", 1)
}

/// The arm's record in a run folder: `sim-arm-<side>` or, for a MuJoCo arm, `mujoco-<side>`.
pub fn record_name(dir: &Path, sim_arm: &str) -> String {
    let m = process_name(sim_arm);
    if dir.join(format!("{m}.csv")).exists() || dir.join(format!("{m}.json")).exists() {
        m
    } else {
        sim_arm.to_string()
    }
}

/// The plan of a MuJoCo arm (JSON), its URDF written beside it.
pub fn plan(
    arm: &ArmProcessConfig,
    driver: &ArmDriver,
    dir: &Path,
    name: &str,
    publish_effort: bool,
) -> Result<serde_json::Value> {
    let robot = arm.robot.clone().unwrap_or_else(|| arm.side.profile().into());
    let p = itasc::profile::Profile::load(&robot).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    let urdf = dir.join(format!("{name}.urdf"));
    std::fs::write(&urdf, &p.urdf).with_context(|| format!("writing {}", urdf.display()))?;
    let ArmDriver::Ros2Control { controller, namespace, domain, .. } = driver else {
        bail!("{name}: a MuJoCo arm is driven over ros2_control, its station's driver is sim-arm");
    };
    let (r, pi, y) = p.tool.r.euler_angles();
    let joints: Vec<&str> = p.model.joints.iter().map(|j| j.name.as_str()).collect();
    Ok(json!({
        "side": arm.side.name(),
        "robot": p.name,
        "urdf": urdf,
        "base_link": p.model.base,
        "tip_link": p.model.tip,
        "tool": { "xyz": [p.tool.p.x, p.tool.p.y, p.tool.p.z], "rpy": [r, pi, y] },
        "joints": joints,
        "effort_limit": p.model.joints.iter().map(|j| j.effort).collect::<Vec<_>>(),
        "kq": arm.arm.kq,
        "kd": arm.arm.kd,
        "gravity": arm.arm.gravity,
        "physics_hz": arm.arm.physics_hz,
        "interface_hz": arm.arm.interface_hz,
        "q0": arm.q0,
        "setpoint0": arm.setpoint0,
        "hand": arm.hand,
        "object": arm.object,
        "contact": { "solref": SOLREF, "solimp": SOLIMP, "friction": FRICTION, "face_m": FACE_M },
        "run": { "epoch_unix": arm.run.epoch_unix, "duration_s": arm.run.duration_s },
        "ros": { "domain": domain, "namespace": namespace, "controller": controller },
        "publish_effort": publish_effort,
    }))
}

/// Start the MuJoCo arm `name` (`mujoco-right`) with `plan`, listening on `listen` and
/// connecting to `connect` (loopback TCP), its record and report in the group's folder.
pub fn spawn(
    group: &mut ProcessGroup,
    name: &str,
    plan: &serde_json::Value,
    listen: u16,
    connect: &[u16],
) -> Result<()> {
    let plan_path = group.dir.join(format!("{name}.plan.json"));
    std::fs::write(&plan_path, serde_json::to_string_pretty(plan)? + "\n")
        .with_context(|| format!("writing {}", plan_path.display()))?;
    let mut args = vec![script()?.display().to_string(), "--plan".into(), plan_path.display().to_string()];
    args.extend(["--listen".into(), format!("tcp/127.0.0.1:{listen}")]);
    for p in connect {
        args.extend(["--connect".into(), format!("tcp/127.0.0.1:{p}")]);
    }
    if group.traces {
        args.extend(["--trace".into(), group.dir.join(format!("{name}.csv")).display().to_string()]);
    }
    args.extend(["--report".into(), group.dir.join(format!("{name}.json")).display().to_string()]);
    // the arm's loop at the arms' priority, as sim-arm's (the real robot's control loop is real time)
    args.extend(["--rt-priority".into(), group.realtime.loop_priority(true).to_string()]);
    group.spawn_program(name, Path::new("python3"), &args)
}
