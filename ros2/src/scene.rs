//! Both arms as ROS tools draw them: every link's transform from its parent at given joint
//! positions (what `robot_state_publisher` puts on `/tf`), each arm's frames prefixed
//! (`master/…`, `slave/…`) under one `world`, and one robot description of both arms with
//! primitive geometry (a cylinder along each link to the next joint, a sphere at each joint),
//! because meshes under `package://` do not resolve offline.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::fmt::Write;

/// The root frame of the scene.
pub const WORLD: &str = "world";

/// The arms' colours (RGBA), master and slave, as the plots draw them: blue and orange.
pub const COLORS: [[f64; 4]; 2] = [[0.25, 0.45, 0.95, 1.0], [0.95, 0.55, 0.15, 1.0]];

/// A URDF the scene cannot use.
#[derive(Debug, thiserror::Error)]
#[error("robot description for '{prefix}': {message}")]
pub struct BadDescription {
    pub prefix: String,
    pub message: String,
}

#[derive(Debug, Clone)]
struct SceneJoint {
    name: String,
    parent: String,
    child: String,
    origin_p: Vector3<f64>,
    origin_r: Rotation3<f64>,
    /// The unit axis of a revolute or continuous joint; `None` for a fixed joint.
    axis: Option<Vector3<f64>>,
}

/// One arm: its prefix, root link and joints (parents before children, as the URDF lists them).
#[derive(Debug, Clone)]
pub struct ArmScene {
    pub prefix: String,
    pub root: String,
    /// Where the arm's root sits in `world`.
    pub mount: [f64; 3],
    joints: Vec<SceneJoint>,
    /// Each moving joint's index into the measured joint vector.
    index: HashMap<String, usize>,
    color: [f64; 4],
}

/// A transform from `parent` to `child`: translation and quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

impl ArmScene {
    /// `urdf` with its frames under `prefix`, its moving joints read from a joint vector in the
    /// order `joint_names` (the arm model's).
    pub fn new(prefix: &str, urdf: &str, joint_names: &[String], color: [f64; 4]) -> Result<Self, BadDescription> {
        let bad = |message: String| BadDescription { prefix: prefix.into(), message };
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| bad(format!("cannot parse: {e}")))?;
        let children: std::collections::HashSet<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let root = robot
            .links
            .iter()
            .find(|l| !children.contains(l.name.as_str()))
            .ok_or_else(|| bad("no root link".into()))?
            .name
            .clone();
        let mut joints = Vec::new();
        for j in &robot.joints {
            let axis = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                    Some(a.try_normalize(1e-12).ok_or_else(|| bad(format!("joint '{}' has a zero axis", j.name)))?)
                }
                // a sliding joint off the arm's chain (the Panda's fingers) is locked at zero, as
                // the arm's model locks it
                _ if !joint_names.contains(&j.name) => None,
                ref other => return Err(bad(format!("joint '{}' of type {other:?} is not drawn", j.name))),
            };
            let (p, r) = (j.origin.xyz, j.origin.rpy);
            joints.push(SceneJoint {
                name: j.name.clone(),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin_p: Vector3::new(p[0], p[1], p[2]),
                origin_r: Rotation3::from_euler_angles(r[0], r[1], r[2]),
                axis,
            });
        }
        let index: HashMap<String, usize> = joint_names.iter().enumerate().map(|(i, n)| (n.clone(), i)).collect();
        for j in joints.iter().filter(|j| j.axis.is_some()) {
            if !index.contains_key(&j.name) {
                return Err(bad(format!("moving joint '{}' is not in the arm's joint vector", j.name)));
            }
        }
        Ok(ArmScene { prefix: prefix.into(), root, mount: [0.0; 3], joints, index, color })
    }

    fn name(&self, link: &str) -> String {
        format!("{}/{link}", self.prefix)
    }

    /// Every link's frame at joint positions `q`: `world` → root, then each joint's child from
    /// its parent. A `q` shorter than the arm leaves the missing joints at 0.
    pub fn frames(&self, q: &[f64]) -> Vec<Frame> {
        let mut out = Vec::with_capacity(self.joints.len() + 1);
        out.push(Frame {
            parent: WORLD.into(),
            child: self.name(&self.root),
            translation: self.mount,
            rotation: [0.0, 0.0, 0.0, 1.0],
        });
        for j in &self.joints {
            let mut r = j.origin_r;
            if let Some(axis) = j.axis {
                let qi = self.index.get(&j.name).and_then(|&i| q.get(i)).copied().unwrap_or(0.0);
                r *= Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), qi);
            }
            let uq = UnitQuaternion::from_rotation_matrix(&r);
            out.push(Frame {
                parent: self.name(&j.parent),
                child: self.name(&j.child),
                translation: j.origin_p.into(),
                rotation: [uq.i, uq.j, uq.k, uq.w],
            });
        }
        out
    }

    /// Every link of the arm, prefixed.
    pub fn links(&self) -> Vec<String> {
        std::iter::once(self.name(&self.root)).chain(self.joints.iter().map(|j| self.name(&j.child))).collect()
    }
}

/// One URDF of the arms, each under its prefix, fixed to `world` at its mount, with primitive
/// visuals: a robot description that rviz2 and Foxglove draw without any other file.
pub fn description(name: &str, arms: &[&ArmScene]) -> String {
    let mut s = format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n  <link name=\"{WORLD}\"/>\n");
    for arm in arms {
        let c = arm.color;
        let material = format!(
            "<material name=\"{}\"><color rgba=\"{} {} {} {}\"/></material>",
            arm.prefix, c[0], c[1], c[2], c[3]
        );
        let m = arm.mount;
        let _ = writeln!(
            s,
            "  <joint name=\"{p}/mount\" type=\"fixed\"><parent link=\"{WORLD}\"/><child link=\"{p}/{r}\"/>\
             <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/></joint>",
            m[0],
            m[1],
            m[2],
            p = arm.prefix,
            r = arm.root
        );
        for link in std::iter::once(&arm.root).chain(arm.joints.iter().map(|j| &j.child)) {
            let _ = writeln!(s, "  <link name=\"{}/{link}\">", arm.prefix);
            // a cylinder to each child joint's origin, a sphere at the link's own origin
            for j in arm.joints.iter().filter(|j| &j.parent == link) {
                let len = j.origin_p.norm();
                if len < 0.01 {
                    continue;
                }
                let mid = j.origin_p / 2.0;
                let rot = Rotation3::rotation_between(&Vector3::z(), &j.origin_p)
                    .unwrap_or_else(|| Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
                let (r, p, y) = rot.euler_angles();
                let _ = writeln!(
                    s,
                    "    <visual><origin xyz=\"{:.6} {:.6} {:.6}\" rpy=\"{r:.6} {p:.6} {y:.6}\"/>\
                     <geometry><cylinder radius=\"0.025\" length=\"{len:.6}\"/></geometry>{material}</visual>",
                    mid.x, mid.y, mid.z
                );
            }
            let _ = writeln!(
                s,
                "    <visual><origin xyz=\"0 0 0\" rpy=\"0 0 0\"/><geometry><sphere radius=\"0.035\"/></geometry>{material}</visual>"
            );
            s.push_str("  </link>\n");
        }
        for j in &arm.joints {
            let (r, p, y) = j.origin_r.euler_angles();
            let o = j.origin_p;
            let kind = if j.axis.is_some() { "continuous" } else { "fixed" };
            let _ = write!(
                s,
                "  <joint name=\"{pre}/{n}\" type=\"{kind}\"><parent link=\"{pre}/{pa}\"/><child link=\"{pre}/{c}\"/>\
                 <origin xyz=\"{} {} {}\" rpy=\"{r} {p} {y}\"/>",
                o.x,
                o.y,
                o.z,
                pre = arm.prefix,
                n = j.name,
                pa = j.parent,
                c = j.child
            );
            if let Some(a) = j.axis {
                let _ = write!(s, "<axis xyz=\"{} {} {}\"/>", a.x, a.y, a.z);
            }
            s.push_str("</joint>\n");
        }
    }
    s.push_str("</robot>\n");
    s
}

#[cfg(test)]
mod tests;
