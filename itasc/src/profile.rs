//! A robot profile: one TOML file that says which arm a station drives and an arm simulator
//! simulates, so that nothing else in the system needs PR2 facts (docs/robot-profiles.md has
//! the schema). Shipped: `pr2-left`, `pr2-right` (the defaults, the paper's arms) and `panda`
//! (the Franka Emika Panda, from example-robot-data).
//!
//! ```toml
//! name = "panda"
//! urdf = "embedded:panda"          # or a URDF file, relative to the profile
//! base_link = "panda_link0"
//! tip_link = "panda_hand_tcp"
//! interface_hz = 1000.0            # the fastest rate the arm's joint interface takes
//! gravity = "compensated"          # "off" (counterbalanced, the PR2) or "compensated"
//! rest = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
//! [joint_controller]               # a PD joint controller: kq (P), kd (D, optional: zeros)
//! kq = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]
//! [limits]                         # optional, per joint: overrides the URDF's
//! velocity = [...]
//! [tool]                           # the tool frame in the tip link (optional)
//! xyz = [0.0, 0.0, 0.0]
//! rpy = [0.0, 0.0, 0.0]
//! [teleop_frame]                   # the teleoperation frame in the base (optional: the tool at rest)
//! xyz = [0.62, -0.188, -0.10]
//! ```
//!
//! Pure: a profile is parsed from text ([`Profile::from_toml_str`]); [`Profile::load`] reads a
//! shipped name or a file. Every refusal names the profile and the key.

use crate::model::{ArmModel, JointKind, ModelError};
use crate::pose::Pose;
use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded URDFs a profile may name as `embedded:<name>`.
pub const EMBEDDED_URDFS: [(&str, &str); 3] = [
    ("pr2_left_arm", crate::pr2::LEFT_ARM_URDF),
    ("pr2_right_arm", crate::pr2::RIGHT_ARM_URDF),
    ("panda", include_str!("../models/panda.urdf")),
];

/// The shipped profiles, by name.
pub const SHIPPED: [(&str, &str); 3] = [
    ("pr2-left", include_str!("../profiles/pr2-left.toml")),
    ("pr2-right", include_str!("../profiles/pr2-right.toml")),
    ("panda", include_str!("../profiles/panda.toml")),
];

/// Gravity on the arm's links, as its real joint controller sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gravity {
    /// No gravity on the links: the PR2 arm is held up by a spring counterbalance.
    Off,
    /// Gravity on, cancelled by the joint controller's own `g(q)` feed-forward.
    Compensated,
}

/// A rejected profile: which one, which key, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("robot profile {profile}: {key}: {problem}")]
pub struct ProfileError {
    pub profile: String,
    pub key: String,
    pub problem: String,
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    urdf: String,
    base_link: String,
    tip_link: String,
    interface_hz: f64,
    gravity: Gravity,
    rest: Vec<f64>,
    joint_controller: JointController,
    #[serde(default)]
    limits: Limits,
    #[serde(default)]
    tool: Tool,
    /// The teleoperation frame in the base link (default: the tool's pose at rest).
    #[serde(default)]
    teleop_frame: Option<Tool>,
    /// Where the description came from, and its licence (documentation only).
    #[serde(default)]
    source: Option<toml::Table>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointController {
    kq: Vec<f64>,
    #[serde(default)]
    kd: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Limits {
    lower: Option<Vec<f64>>,
    upper: Option<Vec<f64>>,
    velocity: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Tool {
    #[serde(default)]
    xyz: [f64; 3],
    #[serde(default)]
    rpy: [f64; 3],
}

/// A loaded, checked profile.
#[derive(Debug, Clone)]
pub struct Profile {
    pub name: String,
    /// The URDF's text (for a robot description on the wire) and its name.
    pub urdf: String,
    pub urdf_name: String,
    /// The chain `base_link` → `tip_link` with the tool frame and the limits applied.
    pub model: ArmModel,
    /// The joint controller: `Kq` (N·m/rad) and its D gains (N·m·s/rad, zeros: P only).
    pub kq: Vec<f64>,
    pub kd: Vec<f64>,
    pub interface_hz: f64,
    pub gravity: Gravity,
    pub rest: Vec<f64>,
    /// The tool frame in the tip link.
    pub tool: Pose,
    /// The teleoperation frame in the base link, as position and roll-pitch-yaw (the poses the
    /// stations exchange are expressed in it: equations.md §7).
    pub teleop_frame: ([f64; 3], [f64; 3]),
}

impl Profile {
    /// A shipped profile by name (`pr2-left`), or a profile file.
    pub fn load(name_or_path: &str) -> Result<Self, ProfileError> {
        if let Some((_, text)) = SHIPPED.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_str(name_or_path, text, None);
        }
        let path = Path::new(name_or_path);
        let text = std::fs::read_to_string(path).map_err(|e| ProfileError {
            profile: name_or_path.into(),
            key: "file".into(),
            problem: format!(
                "is neither a shipped profile ({}) nor a readable file: {e}",
                SHIPPED.map(|(n, _)| n).join(", ")
            ),
        })?;
        Self::from_toml_str(name_or_path, &text, path.parent())
    }

    /// Parse and check a profile; `dir` is where a relative `urdf` path is looked up.
    pub fn from_toml_str(source: &str, text: &str, dir: Option<&Path>) -> Result<Self, ProfileError> {
        let err = |key: &str, problem: String| ProfileError { profile: source.into(), key: key.into(), problem };
        let f: File = toml::from_str(text).map_err(|e| {
            let key = e.span().map(|s| text[..s.start].lines().count()).map_or("file".into(), |l| format!("line {l}"));
            err(&key, e.message().to_string())
        })?;
        let _ = &f.source;
        let (urdf_name, urdf) = match f.urdf.strip_prefix("embedded:") {
            Some(n) => {
                let Some((_, t)) = EMBEDDED_URDFS.iter().find(|(e, _)| *e == n) else {
                    let known = EMBEDDED_URDFS.map(|(e, _)| e).join(", ");
                    return Err(err("urdf", format!("no embedded URDF '{n}' (there are {known})")));
                };
                (format!("embedded {n}.urdf"), t.to_string())
            }
            None => {
                let path = dir.map_or_else(|| Path::new(&f.urdf).to_path_buf(), |d| d.join(&f.urdf));
                let t = std::fs::read_to_string(&path)
                    .map_err(|e| err("urdf", format!("cannot read {}: {e}", path.display())))?;
                (path.display().to_string(), t)
            }
        };
        let mut model = ArmModel::from_urdf_str(&urdf_name, &urdf, &f.base_link, &f.tip_link).map_err(|e| {
            let key = match &e {
                ModelError::NoSuchLink { link, .. } if *link == f.tip_link => "tip_link",
                ModelError::NoSuchLink { .. } => "base_link",
                ModelError::NoChain { .. } | ModelError::NoDof { .. } => "tip_link",
                _ => "urdf",
            };
            err(key, e.to_string())
        })?;
        let chain = format!("the chain {} → {}", f.base_link, f.tip_link);
        for j in &model.joints {
            if j.kind == JointKind::Prismatic {
                return Err(err(
                    "tip_link",
                    format!("joint '{}' in {chain} is prismatic: a profile's chain takes revolute joints only", j.name),
                ));
            }
            if let Some(m) = &j.mimic {
                return Err(err(
                    "tip_link",
                    format!("joint '{}' in {chain} mimics '{m}': mimic joints are not supported in a chain", j.name),
                ));
            }
        }
        for (j, b) in model.joints.iter().zip(&model.bodies) {
            let d = b.inertia.diagonal();
            let positive = |x: f64| x > 0.0; // false for NaN too
            if !positive(b.mass) || !d.iter().all(|v| positive(*v)) {
                return Err(err(
                    "urdf",
                    format!(
                        "the body joint '{}' moves has mass {} kg and inertia diagonal {:?}: a simulated arm needs every moving body's mass and inertia (missing or zero <inertial>)",
                        j.name, b.mass, d.as_slice()
                    ),
                ));
            }
        }
        let n = model.dof();
        let names = model.joint_names();
        let per_joint = |key: &str, v: &[f64], ok: fn(f64) -> bool, what: &str| {
            if v.len() != n {
                return Err(err(key, format!("has {} entries, {chain} has {n} joints", v.len())));
            }
            match v.iter().position(|x| !ok(*x)) {
                Some(i) => Err(err(key, format!("entry {i} ({}) must be {what}, got {}", names[i], v[i]))),
                None => Ok(()),
            }
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        per_joint("joint_controller.kq", &f.joint_controller.kq, positive, "finite and > 0")?;
        let kd = f.joint_controller.kd.clone().unwrap_or_else(|| vec![0.0; n]);
        per_joint("joint_controller.kd", &kd, |x| x.is_finite() && x >= 0.0, "finite and >= 0")?;
        if !positive(f.interface_hz) {
            return Err(err("interface_hz", format!("must be finite and > 0, got {}", f.interface_hz)));
        }
        if let Some(v) = &f.limits.lower {
            per_joint("limits.lower", v, |x| !x.is_nan(), "a number")?;
        }
        if let Some(v) = &f.limits.upper {
            per_joint("limits.upper", v, |x| !x.is_nan(), "a number")?;
        }
        if let Some(v) = &f.limits.velocity {
            per_joint("limits.velocity", v, positive, "finite and > 0")?;
        }
        for (i, j) in model.joints.iter_mut().enumerate() {
            j.lower = f.limits.lower.as_ref().map_or(j.lower, |v| v[i]);
            j.upper = f.limits.upper.as_ref().map_or(j.upper, |v| v[i]);
            j.velocity = f.limits.velocity.as_ref().map_or(j.velocity, |v| v[i]);
            if j.lower > j.upper {
                return Err(err("limits", format!("joint '{}': lower {} is above upper {}", j.name, j.lower, j.upper)));
            }
        }
        per_joint("rest", &f.rest, f64::is_finite, "finite")?;
        for (j, q) in model.joints.iter().zip(&f.rest) {
            if *q < j.lower || *q > j.upper {
                return Err(err(
                    "rest",
                    format!("joint '{}' at {q} is outside its limits [{}, {}]", j.name, j.lower, j.upper),
                ));
            }
        }
        let t = &f.tool;
        if t.xyz.iter().chain(&t.rpy).any(|v| !v.is_finite()) {
            return Err(err("tool", format!("xyz and rpy must be finite, got {:?} {:?}", t.xyz, t.rpy)));
        }
        let tool = Pose::new(Vector3::from(t.xyz), Rotation3::from_euler_angles(t.rpy[0], t.rpy[1], t.rpy[2]));
        model.tip_offset = model.tip_offset.compose(&tool);
        let teleop_frame = match &f.teleop_frame {
            Some(t) if t.xyz.iter().chain(&t.rpy).any(|v| !v.is_finite()) => {
                return Err(err("teleop_frame", format!("xyz and rpy must be finite, got {:?} {:?}", t.xyz, t.rpy)))
            }
            Some(t) => (t.xyz, t.rpy),
            None => {
                let at_rest = model.fk(&nalgebra::DVector::from_column_slice(&f.rest));
                let (r, p, y) = at_rest.r.euler_angles();
                (at_rest.p.into(), [r, p, y])
            }
        };
        Ok(Self {
            name: f.name,
            urdf,
            urdf_name,
            model,
            kq: f.joint_controller.kq,
            kd,
            interface_hz: f.interface_hz,
            gravity: f.gravity,
            rest: f.rest,
            tool,
            teleop_frame,
        })
    }

    /// The tool's pose at the rest configuration, in the base link.
    pub fn rest_tool(&self) -> Pose {
        self.model.fk(&nalgebra::DVector::from_column_slice(&self.rest))
    }

    /// The motion scale that matches a master's workspace to a slave's: the ratio of their
    /// reaches (`teleop.scale = "reach"`).
    pub fn workspace_scale(master: &Profile, slave: &Profile) -> f64 {
        slave.reach() / master.reach()
    }

    /// The arm's reach: the largest distance from the first joint's axis origin to the tool
    /// over its links' lengths (the sum of the joint-to-joint offsets and the tool's), m.
    pub fn reach(&self) -> f64 {
        let links: f64 = self.model.joints.iter().skip(1).map(|j| j.origin.p.norm()).sum();
        links + self.model.tip_offset.p.norm()
    }
}

#[cfg(test)]
mod tests;
