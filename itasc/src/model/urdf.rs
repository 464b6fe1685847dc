//! URDF → [`ArmModel`]. The only file that sees urdf-rs types.

use super::{ArmModel, Body, Joint, JointKind, ModelError};
use crate::pose::Pose;
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::collections::HashMap;
use urdf_rs::{JointType, Robot};

pub(super) fn chain_from_str(source: &str, text: &str, base: &str, tip: &str) -> Result<ArmModel, ModelError> {
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| ModelError::Parse { source_name: source.to_string(), message: e.to_string() })?;
    from_robot(source, &robot, base, tip)
}

fn pose_of(p: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = *p.xyz;
    let [r, pi, ya] = *p.rpy;
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    Pose::new(Vector3::new(x, y, z), Rotation3::from_euler_angles(r, pi, ya))
}

fn finite_pose(p: &urdf_rs::Pose) -> bool {
    p.xyz.iter().chain(p.rpy.iter()).all(|v| v.is_finite())
}

fn from_robot(source: &str, robot: &Robot, base: &str, tip: &str) -> Result<ArmModel, ModelError> {
    let src = || source.to_string();
    for name in [base, tip] {
        if !robot.links.iter().any(|l| l.name == name) {
            return Err(ModelError::NoSuchLink { source_name: src(), link: name.to_string() });
        }
    }
    // child link -> index of the joint that carries it
    let parent_joint: HashMap<&str, usize> =
        robot.joints.iter().enumerate().map(|(i, j)| (j.child.link.as_str(), i)).collect();

    // Walk from tip up to base.
    let mut path = Vec::new();
    let mut link = tip;
    while link != base {
        let Some(&ji) = parent_joint.get(link) else {
            return Err(ModelError::NoChain { source_name: src(), base: base.into(), tip: tip.into() });
        };
        path.push(ji);
        link = robot.joints[ji].parent.link.as_str();
        if path.len() > robot.joints.len() {
            return Err(ModelError::NoChain { source_name: src(), base: base.into(), tip: tip.into() });
        }
    }
    path.reverse();

    let mut joints = Vec::new();
    // link name -> (body index or None for base, pose of the link in that body's frame)
    let mut link_frame: HashMap<String, (Option<usize>, Pose)> = HashMap::new();
    link_frame.insert(base.to_string(), (None, Pose::identity()));
    let mut pending = Pose::identity();
    for &ji in &path {
        let j = &robot.joints[ji];
        let bad = |problem: String| ModelError::BadJoint { source_name: src(), joint: j.name.clone(), problem };
        if !finite_pose(&j.origin) {
            return Err(bad("origin has a non-finite number".into()));
        }
        let origin = pose_of(&j.origin);
        let kind = match j.joint_type {
            JointType::Fixed => {
                pending = pending.compose(&origin);
                let body = joints.len().checked_sub(1);
                link_frame.insert(j.child.link.clone(), (body, pending));
                continue;
            }
            JointType::Revolute | JointType::Continuous => JointKind::Revolute,
            JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(ModelError::UnsupportedJoint {
                    source_name: src(),
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        let axis = Vector3::from(*j.axis.xyz);
        if !axis.iter().all(|v| v.is_finite()) || axis.norm() < 1e-9 {
            return Err(bad(format!("axis {:?} is not a usable direction", *j.axis.xyz)));
        }
        let (lower, upper) = if j.joint_type == JointType::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(bad(format!("limits lower={lower} upper={upper} are not an interval")));
        }
        let velocity = j.limit.velocity;
        if !(velocity.is_finite() && velocity > 0.0) {
            return Err(bad(format!("velocity limit {velocity} must be positive and finite")));
        }
        let effort = j.limit.effort;
        if !(effort.is_finite() && effort > 0.0) {
            return Err(bad(format!("effort limit {effort} must be positive and finite")));
        }
        let (damping, friction) = j.dynamics.as_ref().map_or((0.0, 0.0), |d| (d.damping, d.friction));
        if !(damping.is_finite() && damping >= 0.0 && friction.is_finite() && friction >= 0.0) {
            return Err(bad(format!("dynamics damping={damping} friction={friction} must be finite and >= 0")));
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            origin: pending.compose(&origin),
            axis: axis.normalize(),
            lower,
            upper,
            velocity,
            effort,
            damping,
            friction,
            mimic: j.mimic.as_ref().map(|m| m.joint.clone()),
        });
        pending = Pose::identity();
        link_frame.insert(j.child.link.clone(), (Some(joints.len() - 1), Pose::identity()));
    }
    if joints.is_empty() {
        return Err(ModelError::NoDof { source_name: src(), base: base.into(), tip: tip.into() });
    }

    let bodies = merge_bodies(source, robot, &parent_joint, &mut link_frame, joints.len())?;
    Ok(ArmModel {
        name: format!("{}:{base}->{tip}", robot.name),
        base: base.into(),
        tip: tip.into(),
        joints,
        bodies,
        tip_offset: pending,
    })
}

/// Every link that hangs off a chain body through joints not in the chain (fixed joints, or
/// moving joints such as gripper fingers, locked at zero) is merged into that body.
fn merge_bodies(
    source: &str,
    robot: &Robot,
    parent_joint: &HashMap<&str, usize>,
    link_frame: &mut HashMap<String, (Option<usize>, Pose)>,
    n: usize,
) -> Result<Vec<Body>, ModelError> {
    fn resolve(
        link: &str,
        robot: &Robot,
        parent_joint: &HashMap<&str, usize>,
        memo: &mut HashMap<String, (Option<usize>, Pose)>,
        depth: usize,
    ) -> Option<(Option<usize>, Pose)> {
        if let Some(v) = memo.get(link) {
            return Some(*v);
        }
        if depth > robot.joints.len() {
            return None;
        }
        let &ji = parent_joint.get(link)?; // a root that is not the base: not part of the arm
        let j = &robot.joints[ji];
        let (body, parent_pose) = resolve(&j.parent.link, robot, parent_joint, memo, depth + 1)?;
        let pose = parent_pose.compose(&pose_of(&j.origin));
        memo.insert(link.to_string(), (body, pose));
        Some((body, pose))
    }

    /// Per body: total mass, first moment, and each part's (mass, com, inertia about its com).
    type Parts = (f64, Vector3<f64>, Vec<(f64, Vector3<f64>, Matrix3<f64>)>);
    let mut acc: Vec<Parts> = vec![(0.0, Vector3::zeros(), Vec::new()); n];
    for l in &robot.links {
        let Some((Some(bi), pose)) = resolve(&l.name, robot, parent_joint, link_frame, 0) else {
            continue;
        };
        let inl = &l.inertial;
        let m = inl.mass.value;
        let bad =
            |problem: String| ModelError::BadLink { source_name: source.to_string(), link: l.name.clone(), problem };
        if !(m.is_finite() && m >= 0.0) {
            return Err(bad(format!("mass {m} must be finite and >= 0")));
        }
        if m == 0.0 {
            continue;
        }
        let i = &inl.inertia;
        let local = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
        if !local.iter().all(|v| v.is_finite()) || !finite_pose(&inl.origin) {
            return Err(bad("inertial has a non-finite number".into()));
        }
        let io = pose.compose(&pose_of(&inl.origin));
        let r = io.r.matrix();
        let inertia = r * local * r.transpose();
        acc[bi].0 += m;
        acc[bi].1 += io.p * m;
        acc[bi].2.push((m, io.p, inertia));
    }
    Ok(acc
        .into_iter()
        .map(|(mass, moment, parts)| {
            if mass == 0.0 {
                return Body { mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() };
            }
            let com = moment / mass;
            let inertia = parts.iter().fold(Matrix3::zeros(), |s, (m, c, ic)| {
                let d = c - com;
                s + ic + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m
            });
            Body { mass, com, inertia }
        })
        .collect())
}
