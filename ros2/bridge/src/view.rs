//! What the live view serves, from the same session messages the ROS topics come from: per arm
//! (`/master/…`, `/slave/…`) the joints, the setpoints, the real and simulated tool poses (in
//! the arm's base frame, by FK), the force estimate and the simulator's true force on the tool,
//! the station's status; and `/tf`, `/robot_description` and, given the object, `/scene`.

use crate::convert::Arm;
use crate::live::{Channel, Live};
use protocol::{ArmTruth, JointMeasurement, JointSetpoint, StationStatus, StationTelemetry};
use serde_json::{json, Value};
use teleop_ros2::foxglove::{frame_transforms, micro, object_update, pose_in_frame, schema, time, vector3};

const PER_ARM: [(&str, &str); 7] = [
    ("joint_states", "sensor_msgs/msg/JointState"),
    ("joint_setpoints", "sensor_msgs/msg/JointState"),
    ("real_pose", "foxglove.PoseInFrame"),
    ("sim_pose", "foxglove.PoseInFrame"),
    ("force_estimate", "foxglove.Vector3"),
    ("force_true", "foxglove.Vector3"),
    ("status", "teleop.StationStatus"),
];

/// The object for `/scene`: a point on its face, the face's normal, its stiffness; in the slave's base.
#[derive(Debug, Clone, Copy)]
pub struct ObjectArg {
    pub point: [f64; 3],
    pub normal: [f64; 3],
    pub stiffness: f64,
}

impl std::str::FromStr for ObjectArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|x| x.trim().parse::<f64>().map_err(|e| format!("'{x}': {e}")))
            .collect::<Result<_, _>>()?;
        if v.len() != 7 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!("'{s}': seven finite numbers: px,py,pz,nx,ny,nz,stiffness"));
        }
        Ok(ObjectArg { point: [v[0], v[1], v[2]], normal: [v[3], v[4], v[5]], stiffness: v[6] })
    }
}

fn joint_state_schema() -> String {
    let nums = json!({"type": "array", "items": {"type": "number"}});
    json!({"type": "object", "title": "sensor_msgs/msg/JointState", "properties": {
        "header": {"type": "object", "properties": {"stamp": {"type": "object"}, "frame_id": {"type": "string"}}},
        "name": {"type": "array", "items": {"type": "string"}}, "position": nums, "velocity": nums, "effort": nums}})
    .to_string()
}

fn schema_of(name: &str) -> String {
    match name {
        "sensor_msgs/msg/JointState" => joint_state_schema(),
        "std_msgs/msg/String" => {
            json!({"type": "object", "title": name, "properties": {"data": {"type": "string"}}}).to_string()
        }
        n => schema(n).map_or_else(|| json!({"type": "object", "title": n}).to_string(), str::to_string),
    }
}

pub struct View {
    pub live: Live,
    epoch: f64,
}

const DESCRIPTION: u32 = 1;
const TF: u32 = 2;
const SCENE: u32 = 3;

/// The channel id of arm `i`'s topic `k` of [`PER_ARM`].
fn id(i: usize, k: usize) -> u32 {
    10 + (i * PER_ARM.len() + k) as u32
}

impl View {
    pub fn serve(addr: &str, arms: &[Arm], object: Option<ObjectArg>, epoch: f64) -> anyhow::Result<Self> {
        let ch = |id: u32, topic: &str, name: &str, latched: bool| Channel {
            id,
            topic: topic.into(),
            schema_name: name.into(),
            schema: schema_of(name),
            latched,
        };
        let mut channels = vec![
            ch(DESCRIPTION, "/robot_description", "std_msgs/msg/String", true),
            ch(TF, "/tf", "foxglove.FrameTransforms", false),
        ];
        if object.is_some() {
            channels.push(ch(SCENE, "/scene", "foxglove.SceneUpdate", true));
        }
        for (i, a) in arms.iter().enumerate() {
            for (k, (topic, name)) in PER_ARM.iter().enumerate() {
                channels.push(ch(id(i, k), &format!("/{}/{topic}", a.prefix), name, false));
            }
        }
        let live = Live::serve(addr, channels)?;
        let view = View { live, epoch };
        let scenes: Vec<_> = arms.iter().map(|a| &a.scene).collect();
        let now = teleop_zenoh::unix_now();
        view.send(DESCRIPTION, now - epoch, &json!({"data": teleop_ros2::scene::description("pr2_teleop", &scenes)}));
        if let (Some(o), Some(slave)) = (object, arms.get(1)) {
            view.send(
                SCENE,
                now - epoch,
                &object_update(now - epoch, &slave.base_frame, o.point, o.normal, o.stiffness),
            );
        }
        Ok(view)
    }

    fn send(&self, id: u32, t: f64, v: &Value) {
        self.live.publish(id, ((self.epoch + t).max(0.0) * 1e9) as u64, v);
    }

    fn joints(&self, t: f64, names: &[String], p: &[f64], v: &[f64], e: &[f64]) -> Value {
        let m = |x: &[f64]| x.iter().map(|x| micro(*x)).collect::<Vec<_>>();
        json!({"header": {"stamp": time(self.epoch + t), "frame_id": ""}, "name": names,
            "position": m(p), "velocity": m(v), "effort": m(e)})
    }

    pub fn measurement(&self, i: usize, a: &Arm, m: &JointMeasurement) {
        self.send(id(i, 0), m.t, &self.joints(m.t, &a.joint_names, &m.qr, &m.qr_dot, &m.tau));
        if let Some(p) = a.tool_pose(self.epoch, m.t, &m.qr) {
            self.send(
                id(i, 2),
                m.t,
                &pose_in_frame(self.epoch + m.t, &a.base_frame, p.pose.position, p.pose.orientation),
            );
        }
        self.send(TF, m.t, &frame_transforms(self.epoch + m.t, &a.scene.frames(&m.qr)));
    }

    pub fn setpoint(&self, i: usize, a: &Arm, sp: &JointSetpoint) {
        self.send(id(i, 1), sp.t_send, &self.joints(sp.t_send, &a.joint_names, &sp.q, &[], &[]));
        if let Some(p) = a.tool_pose(self.epoch, sp.t_send, &sp.q) {
            let v = pose_in_frame(self.epoch + sp.t_send, &a.base_frame, p.pose.position, p.pose.orientation);
            self.send(id(i, 3), sp.t_send, &v);
        }
    }

    pub fn telemetry(&self, i: usize, s: &StationTelemetry) {
        self.send(id(i, 4), s.t, &vector3([s.wrench[0], s.wrench[1], s.wrench[2]]));
    }

    pub fn truth(&self, i: usize, a: &ArmTruth) {
        let f = [0, 1, 2].map(|k| a.hand[k] + a.contact[k]);
        self.send(id(i, 5), a.t, &vector3(f));
    }

    pub fn status(&self, i: usize, s: &StationStatus) {
        self.send(id(i, 6), s.t, &serde_json::to_value(s).unwrap_or(Value::Null));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_object_is_named() {
        let o: ObjectArg = "0.6,-0.2,0,-1,0,0,1000".parse().unwrap();
        assert_eq!((o.point, o.normal, o.stiffness), ([0.6, -0.2, 0.0], [-1.0, 0.0, 0.0], 1000.0));
        let e = "0.6,-0.2,0".parse::<ObjectArg>().unwrap_err();
        assert!(e.contains("seven finite numbers"), "{e}");
        let e = "0.6,x,0,1,0,0,1".parse::<ObjectArg>().unwrap_err();
        assert!(e.contains("'x'"), "{e}");
        assert!("0,0,0,1,0,0,inf".parse::<ObjectArg>().is_err());
    }
}
