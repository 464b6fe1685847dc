//! The standard ROS 2 messages the bridge publishes, each with its CDR encoding, its DDS type
//! name (rmw_zenoh's key uses it) and its RIHS01 type hash (Jazzy; checked against `rosbags`).

use crate::cdr::Writer;

/// A ROS 2 message type: `(ROS name, RIHS01 hash)` and how it is written.
pub trait RosMessage {
    /// e.g. `sensor_msgs/msg/JointState`.
    const NAME: &'static str;
    const HASH: &'static str;
    fn write(&self, w: &mut Writer);

    /// The payload: the encapsulation header and the message.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.write(&mut w);
        w.finish()
    }

    /// The DDS type name rmw_zenoh puts in the key: `sensor_msgs::msg::dds_::JointState_`.
    fn dds_name() -> String {
        dds_name(Self::NAME)
    }
}

/// `pkg/msg/Type` → `pkg::msg::dds_::Type_`.
pub fn dds_name(ros: &str) -> String {
    match ros.rsplit_once('/') {
        Some((pkg, ty)) => format!("{}::dds_::{ty}_", pkg.replace('/', "::")),
        None => ros.to_string(),
    }
}

/// `(ROS name, hash)` of every type here: the test script reads them from this table.
pub const HASHES: [(&str, &str); 7] = [
    ("sensor_msgs/msg/JointState", "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"),
    ("geometry_msgs/msg/PoseStamped", "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"),
    ("geometry_msgs/msg/WrenchStamped", "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77"),
    ("tf2_msgs/msg/TFMessage", "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"),
    ("std_msgs/msg/String", "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"),
    ("std_msgs/msg/Bool", "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9"),
    ("std_msgs/msg/Float64MultiArray", "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f"),
];

pub(crate) const fn hash(i: usize) -> &'static str {
    HASHES[i].1
}

/// builtin_interfaces/Time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From seconds (Unix, or the run's clock); negative times clamp to 0.
    pub fn from_secs(t: f64) -> Self {
        let t = t.max(0.0);
        let sec = t.floor();
        Self { sec: sec.min(i32::MAX as f64) as i32, nanosec: (((t - sec) * 1e9).round() as u32).min(999_999_999) }
    }
}

/// std_msgs/Header.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut Writer) {
        w.i32(self.stamp.sec);
        w.u32(self.stamp.nanosec);
        w.string(&self.frame_id);
    }
}

fn vec3(w: &mut Writer, v: [f64; 3]) {
    for x in v {
        w.f64(x);
    }
}

/// sensor_msgs/JointState.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl RosMessage for JointState {
    const NAME: &'static str = HASHES[0].0;
    const HASH: &'static str = hash(0);
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        w.strings(&self.name);
        w.f64s(&self.position);
        w.f64s(&self.velocity);
        w.f64s(&self.effort);
    }
}

/// geometry_msgs/Pose: a position and a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub position: [f64; 3],
    pub orientation: [f64; 4],
}

/// geometry_msgs/PoseStamped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    pub header: Header,
    pub pose: Pose,
}

impl RosMessage for PoseStamped {
    const NAME: &'static str = HASHES[1].0;
    const HASH: &'static str = hash(1);
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        vec3(w, self.pose.position);
        for x in self.pose.orientation {
            w.f64(x);
        }
    }
}

/// geometry_msgs/WrenchStamped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WrenchStamped {
    pub header: Header,
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

impl RosMessage for WrenchStamped {
    const NAME: &'static str = HASHES[2].0;
    const HASH: &'static str = hash(2);
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        vec3(w, self.force);
        vec3(w, self.torque);
    }
}

/// geometry_msgs/TransformStamped: `child_frame_id` placed in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub translation: [f64; 3],
    /// `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// tf2_msgs/TFMessage (`/tf`, `/tf_static`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TfMessage {
    const NAME: &'static str = HASHES[3].0;
    const HASH: &'static str = hash(3);
    fn write(&self, w: &mut Writer) {
        w.seq(&self.transforms, |w, t| {
            t.header.write(w);
            w.string(&t.child_frame_id);
            vec3(w, t.translation);
            for x in t.rotation {
                w.f64(x);
            }
        });
    }
}

/// std_msgs/String (`/robot_description`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StringMsg {
    pub data: String,
}

impl RosMessage for StringMsg {
    const NAME: &'static str = HASHES[4].0;
    const HASH: &'static str = hash(4);
    fn write(&self, w: &mut Writer) {
        w.string(&self.data);
    }
}

/// std_msgs/Bool (the clutch).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bool {
    pub data: bool,
}

impl RosMessage for Bool {
    const NAME: &'static str = HASHES[5].0;
    const HASH: &'static str = hash(5);
    fn write(&self, w: &mut Writer) {
        w.bool(self.data);
    }
}

/// A payload that is not a CDR `std_msgs/Bool`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadBool {
    #[error("{0} bytes: a CDR Bool is 5 (the 4-byte header and one byte)")]
    Length(usize),
    #[error("encapsulation {0:02x?}: only CDR little-endian (00 01) is read")]
    Encapsulation([u8; 2]),
    #[error("value byte {0}: a bool is 0 or 1")]
    Value(u8),
}

impl Bool {
    /// Read a subscriber's payload (the clutch topic), refusing anything but a CDR LE Bool.
    pub fn from_cdr(b: &[u8]) -> Result<Bool, BadBool> {
        // XCDR1 pads a message to a multiple of 4: up to 8 bytes
        if b.len() < 5 || b.len() > 8 {
            return Err(BadBool::Length(b.len()));
        }
        if b[..2] != [0x00, 0x01] {
            return Err(BadBool::Encapsulation([b[0], b[1]]));
        }
        match b[4] {
            0 => Ok(Bool { data: false }),
            1 => Ok(Bool { data: true }),
            v => Err(BadBool::Value(v)),
        }
    }
}

#[cfg(test)]
mod bool_tests {
    use super::*;

    #[test]
    fn bool_reads_back_and_refuses_others() {
        assert_eq!(Bool::from_cdr(&Bool { data: true }.to_cdr()), Ok(Bool { data: true }));
        assert_eq!(Bool::from_cdr(&[0, 1, 0, 0, 0, 0, 0, 0]), Ok(Bool { data: false }));
        assert_eq!(Bool::from_cdr(&[0, 1, 0, 0]), Err(BadBool::Length(4)));
        assert_eq!(Bool::from_cdr(&[0, 0, 0, 0, 1]), Err(BadBool::Encapsulation([0, 0])));
        assert_eq!(Bool::from_cdr(&[0, 1, 0, 0, 2]), Err(BadBool::Value(2)));
    }
}
