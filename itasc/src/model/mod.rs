//! The arm as a serial chain: joint frames, FK of the tool frame, the geometric Jacobian, and
//! the rigid-body data the arm simulator needs. Built from a URDF in [`urdf`] (the only module
//! that sees urdf-rs types).

mod urdf;

use crate::pose::Pose;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Why a model could not be built. Each names the input that was wrong.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("URDF {source_name}: cannot parse: {message}")]
    Parse { source_name: String, message: String },
    #[error("URDF {source_name}: cannot read file: {message}")]
    Read { source_name: String, message: String },
    #[error("URDF {source_name}: no link named '{link}'")]
    NoSuchLink { source_name: String, link: String },
    #[error("URDF {source_name}: link '{tip}' does not descend from '{base}' through a chain of joints")]
    NoChain { source_name: String, base: String, tip: String },
    #[error("URDF {source_name}: joint '{joint}' of type {kind} is not supported in a serial arm chain (revolute, continuous, prismatic and fixed are)")]
    UnsupportedJoint { source_name: String, joint: String, kind: String },
    #[error("URDF {source_name}: joint '{joint}': {problem}")]
    BadJoint { source_name: String, joint: String, problem: String },
    #[error("URDF {source_name}: link '{link}': {problem}")]
    BadLink { source_name: String, link: String, problem: String },
    #[error("URDF {source_name}: the chain from '{base}' to '{tip}' has no moving joint")]
    NoDof { source_name: String, base: String, tip: String },
    #[error("joint vector has {got} entries, the model '{model}' has {expected} joints")]
    WrongDof { model: String, expected: usize, got: usize },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// One moving joint. `origin` places the joint frame (at q = 0) in the previous moving joint's
/// frame (or the base), with any fixed joints in between folded in.
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub origin: Pose,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Position limits; infinite for a continuous joint.
    pub lower: f64,
    pub upper: f64,
    /// Velocity limit (rad/s or m/s) and effort limit (N·m or N).
    pub velocity: f64,
    pub effort: f64,
    /// Viscous damping (N·m·s/rad) and Coulomb friction from the URDF.
    pub damping: f64,
    pub friction: f64,
    /// The joint this one mimics in the URDF (`<mimic joint=…>`), if any: the chain moves it
    /// as its own joint, which a robot profile refuses.
    pub mimic: Option<String>,
}

impl Joint {
    /// A revolute joint about a principal axis of its frame (every PR2 joint): the axis's index
    /// and sign. `None` otherwise (a general axis, a prismatic joint).
    pub fn principal_axis(&self) -> Option<(usize, f64)> {
        match self.kind {
            JointKind::Revolute => (0..3).find(|k| self.axis[*k].abs() == 1.0).map(|k| (k, self.axis[k])),
            JointKind::Prismatic => None,
        }
    }
}

/// `r ← r · Rot(e_k, angle)`: a rotation about principal axis `k` turns only two of `r`'s
/// columns (FK's and the dynamics' joint transforms).
pub fn turn_about_principal_axis(r: &mut Matrix3<f64>, k: usize, angle: f64) {
    let (s, c) = angle.sin_cos();
    let (a, b) = ((k + 1) % 3, (k + 2) % 3);
    let (ca, cb): (Vector3<f64>, Vector3<f64>) = (r.column(a).into(), r.column(b).into());
    r.set_column(a, &(ca * c + cb * s));
    r.set_column(b, &(cb * c - ca * s));
}

/// Rigid body moved by one joint: every link rigidly attached to that joint's frame, merged.
#[derive(Debug, Clone)]
pub struct Body {
    pub mass: f64,
    /// Centre of mass in the joint frame.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, joint-frame axes.
    pub inertia: Matrix3<f64>,
}

/// A serial chain from `base` to `tip`.
#[derive(Debug, Clone)]
pub struct ArmModel {
    pub name: String,
    pub base: String,
    pub tip: String,
    pub joints: Vec<Joint>,
    pub bodies: Vec<Body>,
    /// The tip frame in the last joint's frame.
    pub tip_offset: Pose,
}

impl ArmModel {
    /// Parse a URDF document and extract the chain `base` → `tip`.
    pub fn from_urdf_str(source_name: &str, text: &str, base: &str, tip: &str) -> Result<Self, ModelError> {
        urdf::chain_from_str(source_name, text, base, tip)
    }

    pub fn from_urdf_file(path: &std::path::Path, base: &str, tip: &str) -> Result<Self, ModelError> {
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ModelError::Read { source_name: source_name.clone(), message: e.to_string() })?;
        Self::from_urdf_str(&source_name, &text, base, tip)
    }

    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    pub fn check_dof(&self, q: &DVector<f64>) -> Result<(), ModelError> {
        if q.len() != self.dof() {
            return Err(ModelError::WrongDof { model: self.name.clone(), expected: self.dof(), got: q.len() });
        }
        Ok(())
    }

    /// Local motion of joint `i` at position `qi`.
    pub fn joint_motion(&self, i: usize, qi: f64) -> Pose {
        let j = &self.joints[i];
        match j.kind {
            // the axis is a unit vector (the URDF reader normalises it)
            JointKind::Revolute => {
                Pose::new(Vector3::zeros(), Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(j.axis), qi))
            }
            JointKind::Prismatic => Pose::from_translation(j.axis * qi),
        }
    }

    /// World (base) pose of every joint frame, after the joint's own motion.
    pub fn joint_frames(&self, q: &DVector<f64>) -> Vec<Pose> {
        let mut t = Pose::identity();
        let mut frames = Vec::with_capacity(self.dof());
        for (i, j) in self.joints.iter().enumerate() {
            t = t.compose(&j.origin).compose(&self.joint_motion(i, q[i]));
            frames.push(t);
        }
        frames
    }

    /// `t ← t · origin_i · motion_i(qi)`, the next joint's frame: the same as composing with
    /// [`ArmModel::joint_motion`], with the fixed origin's rotation skipped when it is the
    /// identity and a rotation about a principal axis (every PR2 joint) applied to the two
    /// columns it changes.
    fn advance(&self, t: &mut Pose, i: usize, qi: f64) {
        let j = &self.joints[i];
        t.p += t.r * j.origin.p;
        if j.origin.r != Rotation3::identity() {
            t.r *= j.origin.r;
        }
        match j.kind {
            JointKind::Prismatic => t.p += t.r * (j.axis * qi),
            JointKind::Revolute => match j.principal_axis() {
                Some((k, sign)) => turn_about_principal_axis(t.r.matrix_mut_unchecked(), k, qi * sign),
                None => t.r *= self.joint_motion(i, qi).r,
            },
        }
    }

    /// Pose of the tip (tool) frame in the base.
    pub fn fk(&self, q: &DVector<f64>) -> Pose {
        let mut t = Pose::identity();
        for i in 0..self.dof() {
            self.advance(&mut t, i, q[i]);
        }
        t.compose(&self.tip_offset)
    }

    /// Tool pose and geometric Jacobian (6 x n, rows `[v; w]` in the base frame, `v` the linear
    /// velocity of the tool frame's origin).
    pub fn fk_jacobian(&self, q: &DVector<f64>) -> (Pose, DMatrix<f64>) {
        let mut jac = DMatrix::zeros(6, self.dof());
        let tool = self.fk_jacobian_into(q, &mut jac);
        (tool, jac)
    }

    /// [`ArmModel::fk_jacobian`] into `jac` (6 x n), allocating nothing: a first pass leaves
    /// each joint's origin and axis in its column, a second turns them into `[z × (p_tool - p); z]`.
    pub fn fk_jacobian_into(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>) -> Pose {
        let mut t = Pose::identity();
        for (i, j) in self.joints.iter().enumerate() {
            self.advance(&mut t, i, q[i]);
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&t.p);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&(t.r * j.axis));
        }
        let tool = t.compose(&self.tip_offset);
        for (i, j) in self.joints.iter().enumerate() {
            let p: Vector3<f64> = jac.fixed_view::<3, 1>(0, i).into();
            let z: Vector3<f64> = jac.fixed_view::<3, 1>(3, i).into();
            let (v, w) = match j.kind {
                JointKind::Revolute => (z.cross(&(tool.p - p)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }
        tool
    }

    pub fn jacobian(&self, q: &DVector<f64>) -> DMatrix<f64> {
        self.fk_jacobian(q).1
    }

    pub fn lower_limits(&self) -> DVector<f64> {
        DVector::from_iterator(self.dof(), self.joints.iter().map(|j| j.lower))
    }

    pub fn upper_limits(&self) -> DVector<f64> {
        DVector::from_iterator(self.dof(), self.joints.iter().map(|j| j.upper))
    }

    pub fn velocity_limits(&self) -> DVector<f64> {
        DVector::from_iterator(self.dof(), self.joints.iter().map(|j| j.velocity))
    }

    pub fn effort_limits(&self) -> DVector<f64> {
        DVector::from_iterator(self.dof(), self.joints.iter().map(|j| j.effort))
    }

    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }
}

#[cfg(test)]
mod tests;

impl ArmModel {
    /// Damped Newton iterations from `seed` toward `target` (position and orientation), within
    /// the joint limits. Returns the joints and the remaining position error (m).
    pub fn inverse_kinematics(&self, seed: &DVector<f64>, target: &Pose, iterations: usize) -> (DVector<f64>, f64) {
        let mut q = seed.clone();
        let (lo, hi) = (self.lower_limits(), self.upper_limits());
        for _ in 0..iterations {
            let (t, j) = self.fk_jacobian(&q);
            let dp = target.p - t.p;
            let dr = (target.r * t.r.inverse()).scaled_axis();
            // at a rotation error of a few ulps the axis is 0/0: no rotation error, not a NaN
            let dr = if dr.iter().all(|v| v.is_finite()) { dr } else { nalgebra::Vector3::zeros() };
            let e = DVector::from_row_slice(&[dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]);
            if e.norm() < 1e-12 {
                break;
            }
            let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * 1e-6;
            let Some(step) = jjt.cholesky().map(|c| j.transpose() * c.solve(&e)) else {
                break;
            };
            if !step.iter().all(|v| v.is_finite()) {
                break;
            }
            q += step;
            for i in 0..q.len() {
                q[i] = q[i].clamp(lo[i], hi[i]);
            }
        }
        let err = (self.fk(&q).p - target.p).norm();
        (q, err)
    }
}
