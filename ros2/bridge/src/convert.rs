//! The session's messages as ROS 2 messages (pure): joints, tool poses by the arm's FK, the
//! wrenches, `/tf` from every link's frame. Stamps are Unix time: the run's clock (`t`, s since
//! the run's epoch) plus the epoch.

use itasc::model::ArmModel;
use nalgebra::{DVector, UnitQuaternion};
use protocol::{ArmTruth, JointMeasurement, JointSetpoint, StationTelemetry};
use teleop_ros2::msgs::{Header, JointState, Pose, PoseStamped, TfMessage, Time, TransformStamped, WrenchStamped};
use teleop_ros2::scene::ArmScene;

/// One arm as the bridge sees it: its prefix (`master`, `slave`), model and scene.
pub struct Arm {
    pub prefix: String,
    pub model: ArmModel,
    pub scene: ArmScene,
    pub joint_names: Vec<String>,
    /// The frame the tool poses and wrenches are given in (the arm's base, prefixed).
    pub base_frame: String,
}

impl Arm {
    pub fn new(prefix: &str, model: ArmModel, urdf: &str, color: [f64; 4]) -> anyhow::Result<Self> {
        let joint_names = model.joint_names();
        let scene = ArmScene::new(prefix, urdf, &joint_names, color)?;
        let base_frame = format!("{prefix}/{}", model.base);
        Ok(Arm { prefix: prefix.into(), model, scene, joint_names, base_frame })
    }

    fn header(&self, epoch: f64, t: f64, frame: &str) -> Header {
        Header { stamp: Time::from_secs(epoch + t), frame_id: frame.into() }
    }

    /// The measured joints (position, velocity, the joint controller's torque).
    pub fn joint_states(&self, epoch: f64, m: &JointMeasurement) -> JointState {
        JointState {
            header: self.header(epoch, m.t, ""),
            name: self.joint_names.clone(),
            position: m.qr.clone(),
            velocity: m.qr_dot.clone(),
            effort: m.tau.clone(),
        }
    }

    /// The station's simulated robot: the setpoint, stamped when it was sent.
    pub fn joint_setpoints(&self, epoch: f64, sp: &JointSetpoint) -> JointState {
        JointState {
            header: self.header(epoch, sp.t_send, ""),
            name: self.joint_names.clone(),
            position: sp.q.clone(),
            ..Default::default()
        }
    }

    /// The tool at joints `q` (the real tool from the measurement, the simulated from the setpoint).
    pub fn tool_pose(&self, epoch: f64, t: f64, q: &[f64]) -> Option<PoseStamped> {
        if q.len() != self.model.dof() {
            return None;
        }
        let p = self.model.fk(&DVector::from_column_slice(q));
        let r = UnitQuaternion::from_rotation_matrix(&p.r);
        Some(PoseStamped {
            header: self.header(epoch, t, &self.base_frame),
            pose: Pose { position: p.p.into(), orientation: [r.i, r.j, r.k, r.w] },
        })
    }

    pub fn wrench_estimate(&self, epoch: f64, s: &StationTelemetry) -> WrenchStamped {
        let w = s.wrench;
        WrenchStamped {
            header: self.header(epoch, s.t, &self.base_frame),
            force: [w[0], w[1], w[2]],
            torque: [w[3], w[4], w[5]],
        }
    }

    /// The simulator's hand and object wrenches together (what acts on the tool).
    pub fn wrench_true(&self, epoch: f64, a: &ArmTruth) -> WrenchStamped {
        let w: Vec<f64> = a.hand.iter().zip(&a.contact).map(|(h, c)| h + c).collect();
        WrenchStamped {
            header: self.header(epoch, a.t, &self.base_frame),
            force: [w[0], w[1], w[2]],
            torque: [w[3], w[4], w[5]],
        }
    }

    /// Every link's frame at the measured joints.
    pub fn tf(&self, epoch: f64, m: &JointMeasurement) -> TfMessage {
        let stamp = Time::from_secs(epoch + m.t);
        TfMessage {
            transforms: self
                .scene
                .frames(&m.qr)
                .into_iter()
                .map(|f| TransformStamped {
                    header: Header { stamp, frame_id: f.parent },
                    child_frame_id: f.child,
                    translation: f.translation,
                    rotation: f.rotation,
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use itasc::pr2::{arm, Side};

    #[test]
    fn stamps_are_unix_and_the_tool_is_the_fk() {
        let a = Arm::new("master", arm(Side::Left), Side::Left.urdf(), [0.0, 0.0, 1.0, 1.0]).unwrap();
        let m = JointMeasurement { seq: 1, t: 1.25, qr: vec![0.1; 7], qr_dot: vec![0.0; 7], tau: vec![0.5; 7] };
        let js = a.joint_states(1_700_000_000.0, &m);
        assert_eq!((js.header.stamp.sec, js.header.stamp.nanosec), (1_700_000_001, 250_000_000));
        assert_eq!(js.name[0], "l_shoulder_pan_joint");
        let p = a.tool_pose(0.0, 1.0, &m.qr).unwrap();
        let fk = a.model.fk(&DVector::from_element(7, 0.1));
        assert!((nalgebra::Vector3::from(p.pose.position) - fk.p).norm() < 1e-15);
        assert_eq!(p.header.frame_id, "master/torso_lift_link");
        assert!(a.tool_pose(0.0, 1.0, &[0.0; 3]).is_none(), "a wrong joint count gives no pose");
        assert_eq!(a.tf(0.0, &m).transforms.len(), 16, "world→root and the 15 joints");
        let t =
            ArmTruth { seq: 1, t: 1.0, hand: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0], contact: [0.5, 2.0, 0.0, 0.0, 0.0, 0.1] };
        assert_eq!(a.wrench_true(0.0, &t).force, [1.5, 2.0, 0.0]);
    }
}
