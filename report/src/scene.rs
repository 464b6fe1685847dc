//! What `run.mcap` adds for Foxglove's 3D panel: `/robot_description` (both arms, primitive
//! visuals, prefixed frames: `teleop_ros2::scene`), `/tf` (`foxglove.FrameTransforms`, every
//! link of both arms from the trace's measured joints, and each station's teleoperation frame
//! `{master,slave}/teleop` that the tool poses are in, at [`TF_RATE_HZ`]) and `/scene`
//! (`foxglove.SceneUpdate`: the object on the slave's side, in its arm's base frame).

use serde_json::{json, Value};
use sim_arm::Object;
use teleop_ros2::scene::{description, ArmScene, Frame};

/// `/tf`'s rate in the recording (the trace's rows are decimated to it).
pub const TF_RATE_HZ: f64 = 50.0;

/// Both arms' scenes (trace prefix `m`/`s` with each) and the object.
pub struct RecordingScene {
    pub arms: Vec<(&'static str, ArmScene, Vec<String>)>,
    /// Each station's teleoperation frame in its arm's base (its registration): the frame
    /// `{who}/teleop` of the tool poses.
    pub teleop_frames: Vec<Frame>,
    pub object: Option<(Object, String)>,
}

impl RecordingScene {
    /// The PR2 arms of `cfg` and the object of `scenario` (none without a slave).
    pub fn of(scenario: setup::rig::Scenario, cfg: &setup::config::TeleopConfig) -> anyhow::Result<Self> {
        let mut arms = Vec::new();
        let mut object = None;
        let mut teleop_frames = Vec::new();
        let sides = [
            ("m", "master", cfg.master.side, [0.25, 0.45, 0.95, 1.0]),
            ("s", "slave", cfg.slave.side, [0.95, 0.55, 0.15, 1.0]),
        ];
        for (p, who, side, color) in sides {
            if p == "s" && !scenario.has_slave() {
                continue;
            }
            let model = itasc::pr2::try_arm(side)?;
            let names = model.joint_names();
            let scene = ArmScene::new(who, side.urdf(), &names, color)?;
            if p == "s" {
                let o = setup::rig::slave_object(scenario, cfg, &model)?;
                object = Some((o, format!("{who}/{}", model.base)));
            }
            let reg = if p == "m" { cfg.master.registration.pose() } else { cfg.slave.registration.pose() };
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(&reg.r);
            teleop_frames.push(Frame {
                parent: format!("{who}/{}", model.base),
                child: format!("{who}/teleop"),
                translation: reg.p.into(),
                rotation: [q.i, q.j, q.k, q.w],
            });
            arms.push((p, scene, names));
        }
        Ok(Self { arms, teleop_frames, object })
    }

    /// The URDF of the arms, as `/robot_description` carries it.
    pub fn description(&self) -> String {
        let scenes: Vec<&ArmScene> = self.arms.iter().map(|(_, s, _)| s).collect();
        description("pr2_teleop", &scenes)
    }
}

pub fn time(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Frames as a `foxglove.FrameTransforms` message.
pub fn frame_transforms(t: f64, frames: &[Frame]) -> Value {
    let transforms: Vec<Value> = frames
        .iter()
        .map(|f| {
            let [x, y, z] = f.translation.map(crate::recording::micro);
            let [qx, qy, qz, qw] = f.rotation.map(crate::recording::micro);
            json!({"timestamp": time(t), "parent_frame_id": f.parent, "child_frame_id": f.child,
                "translation": {"x": x, "y": y, "z": z}, "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}})
        })
        .collect();
    json!({ "transforms": transforms })
}

/// The object as a `foxglove.SceneUpdate`: a 0.4 m × 0.4 m slab, 2 cm thick, its face on the
/// contact plane, the body on the side its normal points away from.
pub fn object_update(t: f64, object: &Object, frame: &str) -> Value {
    let n = nalgebra::Vector3::from(object.normal).normalize();
    let thick = 0.02;
    let c = nalgebra::Vector3::from(object.point) - n * (thick / 2.0);
    // the cube's z axis along the normal
    let r = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &n).unwrap_or_else(|| {
        nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI)
    });
    let cube = json!({
        "pose": {"position": {"x": c.x, "y": c.y, "z": c.z}, "orientation": {"x": r.i, "y": r.j, "z": r.k, "w": r.w}},
        "size": {"x": 0.4, "y": 0.4, "z": thick},
        "color": {"r": 0.55, "g": 0.6, "b": 0.55, "a": 0.8}
    });
    let entity = json!({
        "timestamp": time(t), "frame_id": frame, "id": "object",
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": true,
        "metadata": [{"key": "stiffness_n_per_m", "value": object.stiffness.to_string()}],
        "arrows": [], "cubes": [cube], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    });
    json!({"deletions": [], "entities": [entity]})
}
