//! Rigid-body dynamics of a serial arm from its URDF inertias: the recursive Newton-Euler
//! algorithm (inverse dynamics, bias forces) and the composite-rigid-body algorithm (joint-space
//! inertia `M(q)`), then forward dynamics `qdd = M⁻¹ (tau - h(q, qd))`. Here, beside the arm
//! model, so that a station can use the arm's dynamics without the simulator (the arm simulator,
//! `sim-arm`, steps its physics with the same code); allocation-free with a [`Workspace`].

use crate::model::{turn_about_principal_axis, ArmModel, JointKind};
use crate::pose::{Pose, Twist};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, Vector3};

mod cholesky;
use cholesky::cholesky_solve_in_place;

/// Per-joint constants, in the joint's own frame.
#[derive(Debug, Clone)]
struct Link {
    kind: JointKind,
    origin: Pose,
    /// [`crate::model::Joint::principal_axis`]
    principal: Option<(usize, f64)>,
    axis: Vector3<f64>,
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// The rotational inertia about the joint origin, `I + m c̃ c̃ᵀ` (the CRBA's start).
    inertia_origin: Matrix3<f64>,
}

/// Parent → joint transforms of every joint at one configuration, computed once per physics step
/// and shared by RNEA, CRBA and the tool Jacobian.
#[derive(Debug, Clone)]
pub struct Kinematics {
    pub rot: Vec<Matrix3<f64>>,
    pub pos: Vec<Vector3<f64>>,
}

/// Everything a physics step computes, allocated once ([`Dynamics::workspace`]) and reused:
/// no allocation per step.
#[derive(Debug, Clone)]
pub struct Workspace {
    pub kin: Kinematics,
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
    composite: Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    frames: Vec<(Matrix3<f64>, Vector3<f64>)>,
    /// `M(q)`, then its Cholesky factor (lower triangle).
    pub m: DMatrix<f64>,
    /// The bias forces `h(q, qd)`.
    pub h: DVector<f64>,
    /// The tool Jacobian (rows `[v; w]`, base frame).
    pub jac: Matrix6xX<f64>,
}

#[derive(Debug, Clone)]
pub struct Dynamics {
    links: Vec<Link>,
    tip: Pose,
    /// Gravity in the base frame (zero when off, as on the PR2's counterbalanced arm).
    pub gravity: Vector3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Dynamics {
    pub fn new(model: &ArmModel, gravity: Vector3<f64>) -> Self {
        let links = model
            .joints
            .iter()
            .zip(&model.bodies)
            .map(|(j, b)| Link {
                kind: j.kind,
                origin: j.origin,
                principal: j.principal_axis(),
                axis: j.axis,
                mass: b.mass,
                com: b.com,
                inertia: b.inertia,
                inertia_origin: b.inertia + skew(&b.com) * skew(&b.com).transpose() * b.mass,
            })
            .collect();
        Self { links, tip: model.tip_offset, gravity }
    }

    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// A workspace for this arm's physics steps.
    pub fn workspace(&self) -> Workspace {
        let n = self.dof();
        Workspace {
            kin: Kinematics { rot: vec![Matrix3::identity(); n], pos: vec![Vector3::zeros(); n] },
            force: vec![Vector3::zeros(); n],
            moment: vec![Vector3::zeros(); n],
            composite: vec![(0.0, Vector3::zeros(), Matrix3::zeros()); n],
            frames: vec![(Matrix3::identity(), Vector3::zeros()); n],
            m: DMatrix::zeros(n, n),
            h: DVector::zeros(n),
            jac: Matrix6xX::zeros(n),
        }
    }

    pub fn kinematics(&self, q: &DVector<f64>) -> Kinematics {
        let mut k = self.workspace().kin;
        self.kinematics_into(q, &mut k);
        k
    }

    /// [`Dynamics::kinematics`] into `k` (sized for this arm).
    pub fn kinematics_into(&self, q: &DVector<f64>, k: &mut Kinematics) {
        for i in 0..self.dof() {
            let (r, p) = self.transform(i, q[i]);
            k.rot[i] = r;
            k.pos[i] = p;
        }
    }

    /// Tool pose and geometric Jacobian (rows `[v; w]`, base frame), from shared kinematics.
    pub fn tool_jacobian(&self, k: &Kinematics) -> (Pose, DMatrix<f64>) {
        let mut ws = self.workspace();
        let pose = self.tool_jacobian_into(k, &mut ws.frames, &mut ws.jac);
        (pose, DMatrix::from_column_slice(6, self.dof(), ws.jac.as_slice()))
    }

    fn tool_jacobian_into(
        &self,
        k: &Kinematics,
        frames: &mut [(Matrix3<f64>, Vector3<f64>)],
        jac: &mut Matrix6xX<f64>,
    ) -> Pose {
        let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
        for (i, f) in frames.iter_mut().enumerate() {
            p += r * k.pos[i];
            r *= k.rot[i];
            *f = (r, p);
        }
        let tool_p = p + r * self.tip.p;
        let tool_r = nalgebra::Rotation3::from_matrix_unchecked(r * self.tip.r.matrix());
        for (i, (fr, fp)) in frames.iter().enumerate() {
            let z = fr * self.links[i].axis;
            let (v, w) = match self.links[i].kind {
                JointKind::Revolute => (z.cross(&(tool_p - fp)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }
        Pose::new(tool_p, tool_r)
    }

    /// Parent → joint frame transform at `qi`: rotation (child axes in parent) and translation.
    /// A principal-axis rotation turns only two of the origin rotation's columns.
    fn transform(&self, i: usize, qi: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let l = &self.links[i];
        match (l.kind, l.principal) {
            (JointKind::Revolute, Some((k, sign))) => {
                let mut r = *l.origin.r.matrix();
                turn_about_principal_axis(&mut r, k, qi * sign);
                (r, l.origin.p)
            }
            (JointKind::Revolute, None) => {
                // the axis is a unit vector (the URDF reader normalises it)
                let r = l.origin.r * nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(l.axis), qi);
                (*r.matrix(), l.origin.p)
            }
            (JointKind::Prismatic, _) => (*l.origin.r.matrix(), l.origin.p + l.origin.r * (l.axis * qi)),
        }
    }

    /// Inverse dynamics (RNEA): joint forces that produce `qdd` at `(q, qd)`, with gravity if
    /// `with_gravity`.
    pub fn rnea(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>, with_gravity: bool) -> DVector<f64> {
        self.rnea_k(&self.kinematics(q), qd, qdd, with_gravity)
    }

    pub fn rnea_k(&self, k: &Kinematics, qd: &DVector<f64>, qdd: &DVector<f64>, with_gravity: bool) -> DVector<f64> {
        let mut ws = self.workspace();
        let mut tau = DVector::zeros(self.dof());
        self.rnea_into(k, qd, Some(qdd), with_gravity, &mut ws.force, &mut ws.moment, &mut tau);
        tau
    }

    /// RNEA into `tau`, `qdd` zero when `None` (the bias forces), with the per-link force and
    /// moment buffers given.
    #[allow(clippy::too_many_arguments)]
    fn rnea_into(
        &self,
        k: &Kinematics,
        qd: &DVector<f64>,
        qdd: Option<&DVector<f64>>,
        with_gravity: bool,
        force: &mut [Vector3<f64>],
        moment: &mut [Vector3<f64>],
        tau: &mut DVector<f64>,
    ) {
        let n = self.dof();
        let (rot, pos) = (&k.rot, &k.pos);
        let (mut w, mut dw) = (Vector3::zeros(), Vector3::zeros());
        let mut a: Vector3<f64> = if with_gravity { -self.gravity } else { Vector3::zeros() };
        for i in 0..n {
            let l = &self.links[i];
            let qdd_i = qdd.map_or(0.0, |v| v[i]);
            let (r, p) = (rot[i], pos[i]);
            let a_origin = r.tr_mul(&(a + dw.cross(&p) + w.cross(&w.cross(&p))));
            let w_in = r.tr_mul(&w);
            let dw_in = r.tr_mul(&dw);
            match l.kind {
                JointKind::Revolute => {
                    w = w_in + l.axis * qd[i];
                    dw = dw_in + l.axis * qdd_i + w_in.cross(&(l.axis * qd[i]));
                    a = a_origin;
                }
                JointKind::Prismatic => {
                    w = w_in;
                    dw = dw_in;
                    a = a_origin + w.cross(&(l.axis * qd[i])) * 2.0 + l.axis * qdd_i;
                }
            }
            let a_com = a + dw.cross(&l.com) + w.cross(&w.cross(&l.com));
            force[i] = a_com * l.mass;
            moment[i] = l.inertia * dw + w.cross(&(l.inertia * w));
        }
        let (mut f_next, mut n_next) = (Vector3::zeros(), Vector3::zeros());
        for i in (0..n).rev() {
            let l = &self.links[i];
            let (f_child, n_child) = if i + 1 < n {
                let r = rot[i + 1];
                let fc = r * f_next;
                (fc, r * n_next + pos[i + 1].cross(&fc))
            } else {
                (Vector3::zeros(), Vector3::zeros())
            };
            let f = force[i] + f_child;
            let m = moment[i] + l.com.cross(&force[i]) + n_child;
            tau[i] = match l.kind {
                JointKind::Revolute => l.axis.dot(&m),
                JointKind::Prismatic => l.axis.dot(&f),
            };
            f_next = f;
            n_next = m;
        }
    }

    /// Joint-space inertia `M(q)` by the composite-rigid-body algorithm.
    pub fn mass_matrix(&self, q: &DVector<f64>) -> DMatrix<f64> {
        self.mass_matrix_k(&self.kinematics(q))
    }

    pub fn mass_matrix_k(&self, k: &Kinematics) -> DMatrix<f64> {
        let mut ws = self.workspace();
        self.mass_matrix_into(k, &mut ws.composite, &mut ws.m);
        ws.m
    }

    /// CRBA into `m` (n x n), with each composite inertia kept as its mass `m`, first moment
    /// `h = m c` and rotational inertia `A` about the joint origin (the spatial inertia
    /// `[[A, h̃], [h̃ᵀ, m I]]`): carried to the parent frame by a rotation and the parallel-axis
    /// shift `A + h̃ p̃ᵀ + p̃ h̃ᵀ + m p̃ p̃ᵀ`, `h + m p`, and the joint forces carried back by
    /// `[r f_w + p × r f_v; r f_v]`, instead of 6 × 6 spatial transforms.
    fn mass_matrix_into(&self, k: &Kinematics, ic: &mut [(f64, Vector3<f64>, Matrix3<f64>)], m: &mut DMatrix<f64>) {
        let n = self.dof();
        for (c, l) in ic.iter_mut().zip(&self.links) {
            *c = (l.mass, l.com * l.mass, l.inertia_origin);
        }
        for i in (1..n).rev() {
            let (r, p) = (k.rot[i], k.pos[i]);
            let (mass, h, a) = ic[i];
            let h = r * h;
            let a = r * a * r.transpose();
            // h̃ p̃ᵀ + p̃ h̃ᵀ + m p̃ p̃ᵀ, with ã b̃ᵀ = (a·b) I - b aᵀ
            let a = a + Matrix3::from_diagonal_element(2.0 * h.dot(&p) + mass * p.norm_squared())
                - p * h.transpose()
                - h * p.transpose()
                - p * (p * mass).transpose();
            let parent = &mut ic[i - 1];
            parent.0 += mass;
            parent.1 += h + p * mass;
            parent.2 += a;
        }
        for i in 0..n {
            let (mass, h, a) = ic[i];
            let ax = self.links[i].axis;
            // f = I_c S_i, S = [axis; 0] (revolute) or [0; axis] (prismatic)
            let (mut fw, mut fv) = match self.links[i].kind {
                JointKind::Revolute => (a * ax, ax.cross(&h)),
                JointKind::Prismatic => (h.cross(&ax), ax * mass),
            };
            let sdot = |j: usize, fw: &Vector3<f64>, fv: &Vector3<f64>| match self.links[j].kind {
                JointKind::Revolute => self.links[j].axis.dot(fw),
                JointKind::Prismatic => self.links[j].axis.dot(fv),
            };
            m[(i, i)] = sdot(i, &fw, &fv);
            let mut j = i;
            while j > 0 {
                let (r, p) = (k.rot[j], k.pos[j]);
                let rv = r * fv;
                fw = r * fw + p.cross(&rv);
                fv = rv;
                j -= 1;
                let v = sdot(j, &fw, &fv);
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
    }

    /// Forward dynamics: `qdd = M⁻¹ (tau - h)`. `None` if `M` is not positive definite.
    pub fn forward(&self, q: &DVector<f64>, qd: &DVector<f64>, tau: &DVector<f64>) -> Option<DVector<f64>> {
        let mut ws = self.workspace();
        self.kinematics_into(q, &mut ws.kin);
        let mut qdd = DVector::zeros(self.dof());
        self.forward_into(&mut ws, qd, tau, &mut qdd).then_some(qdd)
    }

    /// One physics step's dynamics in `ws`, whose kinematics are already at `q`: the bias forces
    /// (`ws.h`), `M(q)` (`ws.m`, left factorised) and `qdd = M⁻¹ (tau - h)`. No allocation.
    /// `false` if `M` is not positive definite.
    pub fn forward_into(
        &self,
        ws: &mut Workspace,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        qdd: &mut DVector<f64>,
    ) -> bool {
        self.rnea_into(&ws.kin, qd, None, true, &mut ws.force, &mut ws.moment, &mut ws.h);
        self.mass_matrix_into(&ws.kin, &mut ws.composite, &mut ws.m);
        qdd.copy_from(tau);
        *qdd -= &ws.h;
        cholesky_solve_in_place(&mut ws.m, qdd)
    }

    /// As [`Self::forward_into`], with a joint damping `d` (N·m·s/rad, per joint) integrated
    /// implicitly over a step `dt`: `(M + dt diag(d)) q̈ = tau − h`, where `tau` already holds the
    /// explicit `−d q̇`. The next velocity `q̇ + dt q̈` then carries the damping at the step's
    /// end, which is stable for any `d dt / M` (explicit Euler is not once it passes 2). No
    /// allocation.
    pub fn forward_damped_into(
        &self,
        ws: &mut Workspace,
        qd: &DVector<f64>,
        tau: &DVector<f64>,
        d: &DVector<f64>,
        dt: f64,
        qdd: &mut DVector<f64>,
    ) -> bool {
        self.rnea_into(&ws.kin, qd, None, true, &mut ws.force, &mut ws.moment, &mut ws.h);
        self.mass_matrix_into(&ws.kin, &mut ws.composite, &mut ws.m);
        for i in 0..d.len() {
            ws.m[(i, i)] += dt * d[i];
        }
        qdd.copy_from(tau);
        *qdd -= &ws.h;
        cholesky_solve_in_place(&mut ws.m, qdd)
    }

    /// The bias forces `h(q, qd)` (`ws.h`: Coriolis and centrifugal, and gravity with this
    /// model's gravity) and `M(q)` (`ws.m`, not factorised) from `ws`'s kinematics. No allocation.
    pub fn bias_and_mass_into(&self, ws: &mut Workspace, qd: &DVector<f64>) {
        self.rnea_into(&ws.kin, qd, None, true, &mut ws.force, &mut ws.moment, &mut ws.h);
        self.mass_matrix_into(&ws.kin, &mut ws.composite, &mut ws.m);
    }

    /// The tool pose and Jacobian (`ws.jac`) from `ws`'s kinematics. No allocation.
    pub fn tool_into(&self, ws: &mut Workspace) -> Pose {
        self.tool_jacobian_into(&ws.kin, &mut ws.frames, &mut ws.jac)
    }

    /// The tool pose, its twist and the kinetic energy at `(q, qd)`, in `ws` (no allocation).
    pub fn tool_and_energy(&self, ws: &mut Workspace, q: &DVector<f64>, qd: &DVector<f64>) -> (Pose, Twist, f64) {
        self.kinematics_into(q, &mut ws.kin);
        let pose = self.tool_into(ws);
        let tw: nalgebra::Vector6<f64> = &ws.jac * qd;
        self.mass_matrix_into(&ws.kin, &mut ws.composite, &mut ws.m);
        let mut e = 0.0;
        for i in 0..qd.len() {
            for j in 0..qd.len() {
                e += qd[i] * ws.m[(i, j)] * qd[j];
            }
        }
        (pose, Twist::from_stacked(tw.as_slice()), 0.5 * e)
    }

    pub fn kinetic_energy(&self, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }

    /// Gravity torque `g(q)` (zero when gravity is off).
    pub fn gravity_torque(&self, q: &DVector<f64>) -> DVector<f64> {
        let z = DVector::zeros(self.dof());
        self.rnea(q, &z, &z, true)
    }
}

#[cfg(test)]
mod tests;
