//! What `run.mcap` adds for Foxglove's 3D panel: `/robot_description` (both arms, primitive
//! visuals, prefixed frames: `teleop_ros2::scene`), `/tf` (`foxglove.FrameTransforms`, every
//! link of both arms from the trace's measured joints, and each station's teleoperation frame
//! `{master,slave}/teleop` that the tool poses are in, at [`TF_RATE_HZ`]) and `/scene`
//! (`foxglove.SceneUpdate`: the object on the slave's side, in its arm's base frame).

use serde_json::Value;
use sim_arm::Object;
pub use teleop_ros2::foxglove::frame_transforms;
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
    /// The arms of `cfg` (each from its robot profile) and the object of `scenario` (none without a slave).
    pub fn of(scenario: setup::rig::Scenario, cfg: &setup::config::TeleopConfig) -> anyhow::Result<Self> {
        let mut arms = Vec::new();
        let mut object = None;
        let mut teleop_frames = Vec::new();
        let sides = [
            ("m", "master", &cfg.master, teleop_ros2::scene::COLORS[0]),
            ("s", "slave", &cfg.slave, teleop_ros2::scene::COLORS[1]),
        ];
        for (p, who, arm, color) in sides {
            if p == "s" && !scenario.has_slave() {
                continue;
            }
            let profile = arm.profile()?;
            let model = profile.model;
            let names = model.joint_names();
            let scene = ArmScene::new(who, &profile.urdf, &names, color)?;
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

/// The object as a `foxglove.SceneUpdate` in `frame`.
pub fn object_update(t: f64, object: &Object, frame: &str) -> Value {
    teleop_ros2::foxglove::object_update(t, frame, object.point, object.normal, object.stiffness)
}
