//! What a ros2_control robot speaks: `sensor_msgs/JointState` from its `joint_state_broadcaster`
//! (read here: the station is its subscriber) and `std_msgs/Float64MultiArray` to a
//! `position_controllers/JointGroupPositionController` (`/<controller>/commands`, one entry per
//! joint of the controller, in its order), and the mapping of a robot's joint names onto a
//! profile's chain. Pure: bytes in and out.

use crate::cdr::{BadCdr, Reader, Writer};
use crate::msgs::{hash, Header, JointState, RosMessage, Time, HASHES};

/// std_msgs/Float64MultiArray with an empty layout (as `ros2 topic pub` and the controllers'
/// clients send it: the controller reads `data` only).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Float64MultiArray {
    pub data: Vec<f64>,
}

impl RosMessage for Float64MultiArray {
    const NAME: &'static str = HASHES[6].0;
    const HASH: &'static str = hash(6);
    fn write(&self, w: &mut Writer) {
        // layout: dim (an empty sequence of MultiArrayDimension), data_offset
        w.u32(0);
        w.u32(0);
        w.f64s(&self.data);
    }
}

impl Float64MultiArray {
    /// Read a payload; a layout's dimensions are read past (their labels, sizes and strides).
    pub fn from_cdr(b: &[u8]) -> Result<Self, BadCdr> {
        let mut r = Reader::new(b)?;
        let dims = r.u32("layout.dim")?;
        for _ in 0..dims.min(64) {
            r.string("layout.dim.label")?;
            r.u32("layout.dim.size")?;
            r.u32("layout.dim.stride")?;
        }
        r.u32("layout.data_offset")?;
        Ok(Self { data: r.f64s("data")? })
    }
}

impl JointState {
    /// Read a `joint_state_broadcaster`'s payload.
    pub fn from_cdr(b: &[u8]) -> Result<Self, BadCdr> {
        let mut r = Reader::new(b)?;
        let stamp = Time { sec: r.i32("header.stamp.sec")?, nanosec: r.u32("header.stamp.nanosec")? };
        let header = Header { stamp, frame_id: r.string("header.frame_id")? };
        Ok(Self {
            header,
            name: r.strings("name")?,
            position: r.f64s("position")?,
            velocity: r.f64s("velocity")?,
            effort: r.f64s("effort")?,
        })
    }
}

/// Why a robot's `/joint_states` does not fit a profile's chain.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadJoints {
    #[error("the robot's /joint_states has no joint '{missing}' of the profile's chain (it has {have:?})")]
    Missing { missing: String, have: Vec<String> },
    #[error("/joint_states has {names} names but {field} has {n} entries")]
    Lengths { names: usize, field: &'static str, n: usize },
    #[error("/joint_states reports no effort for '{joint}': a measured torque is needed (or arm.driver.effort = \"servo_model\")")]
    NoEffort { joint: String },
}

/// Where each of a chain's joints is in a robot's `/joint_states` (any order; joints not in
/// the chain ignored).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointMap {
    index: Vec<usize>,
    /// The robot reports an effort for every joint of the chain.
    pub has_effort: bool,
}

impl JointMap {
    /// The map of `chain`'s joint names onto the names of `js`.
    pub fn new(chain: &[String], js: &JointState) -> Result<Self, BadJoints> {
        check_lengths(js)?;
        let index = chain
            .iter()
            .map(|c| {
                js.name
                    .iter()
                    .position(|n| n == c)
                    .ok_or_else(|| BadJoints::Missing { missing: c.clone(), have: js.name.clone() })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { index, has_effort: !js.effort.is_empty() })
    }

    /// The first joint of the chain without an effort, if the robot reports none.
    pub fn no_effort(&self, chain: &[String]) -> Option<BadJoints> {
        (!self.has_effort).then(|| BadJoints::NoEffort { joint: chain.first().cloned().unwrap_or_default() })
    }

    /// The chain's positions, velocities and efforts from `js` (into the buffers; an empty
    /// velocity or effort field gives zeros). `js` must have the names the map was made from.
    pub fn pick(&self, js: &JointState, q: &mut [f64], qd: &mut [f64], tau: &mut [f64]) -> Result<(), BadJoints> {
        check_lengths(js)?;
        for (k, &i) in self.index.iter().enumerate() {
            q[k] = *js.position.get(i).ok_or(BadJoints::Lengths {
                names: js.name.len(),
                field: "position",
                n: js.position.len(),
            })?;
            qd[k] = js.velocity.get(i).copied().unwrap_or(0.0);
            tau[k] = js.effort.get(i).copied().unwrap_or(0.0);
        }
        Ok(())
    }

    /// Whether `js` carries the joints in the order the map was made for (a broadcaster keeps
    /// its order; a change is re-mapped by the caller).
    pub fn fits(&self, chain: &[String], js: &JointState) -> bool {
        self.index.iter().zip(chain).all(|(&i, c)| js.name.get(i) == Some(c))
    }
}

fn check_lengths(js: &JointState) -> Result<(), BadJoints> {
    let names = js.name.len();
    for (field, n) in [("position", js.position.len()), ("velocity", js.velocity.len()), ("effort", js.effort.len())] {
        // velocity and effort may be empty (not reported); position may not
        if n != names && (field == "position" || n != 0) {
            return Err(BadJoints::Lengths { names, field, n });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Vec<String> {
        ["a", "b", "c"].map(String::from).to_vec()
    }

    fn state(names: &[&str], effort: bool) -> JointState {
        let n = names.len();
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: (0..n).map(|i| i as f64).collect(),
            velocity: (0..n).map(|i| 10.0 + i as f64).collect(),
            effort: if effort { (0..n).map(|i| 20.0 + i as f64).collect() } else { vec![] },
            ..Default::default()
        }
    }

    #[test]
    fn joints_map_in_any_order_with_extras_ignored() {
        let js = state(&["x", "c", "a", "b"], true);
        let m = JointMap::new(&chain(), &js).unwrap();
        let (mut q, mut qd, mut tau) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        m.pick(&js, &mut q, &mut qd, &mut tau).unwrap();
        assert_eq!((q, qd, tau), ([2.0, 3.0, 1.0], [12.0, 13.0, 11.0], [22.0, 23.0, 21.0]));
        assert!(m.fits(&chain(), &js) && !m.fits(&chain(), &state(&["a", "b", "c"], true)));
        assert_eq!(m.no_effort(&chain()), None);
    }

    #[test]
    fn a_missing_joint_and_a_missing_effort_are_named() {
        let e = JointMap::new(&chain(), &state(&["a", "c"], true)).unwrap_err();
        assert_eq!(e, BadJoints::Missing { missing: "b".into(), have: vec!["a".into(), "c".into()] });
        assert!(e.to_string().contains("no joint 'b'"), "{e}");
        let m = JointMap::new(&chain(), &state(&["a", "b", "c"], false)).unwrap();
        let e = m.no_effort(&chain()).unwrap();
        assert!(e.to_string().contains("no effort for 'a'") && e.to_string().contains("servo_model"), "{e}");
        let mut bad = state(&["a", "b", "c"], true);
        bad.position.pop();
        assert_eq!(JointMap::new(&chain(), &bad), Err(BadJoints::Lengths { names: 3, field: "position", n: 2 }));
    }

    #[test]
    fn messages_read_back_what_was_written() {
        let js = JointState {
            header: Header { stamp: Time { sec: 3, nanosec: 4 }, frame_id: "f".into() },
            ..state(&["a", "b"], true)
        };
        assert_eq!(JointState::from_cdr(&js.to_cdr()), Ok(js));
        let c = Float64MultiArray { data: vec![0.5, -1.0, 2.0] };
        assert_eq!(Float64MultiArray::from_cdr(&c.to_cdr()), Ok(c));
        assert!(matches!(JointState::from_cdr(&[0, 1, 0, 0, 1]), Err(BadCdr::Short { what: "header.stamp.sec", .. })));
    }
}
