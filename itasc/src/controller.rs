//! One iTaSC step for one station (equations.md §1-4): every loop turns the geometry into rows
//! `C_i Jchi_i qdot = C_i (ydot_d,i - u_i)`; the rows are stacked and solved together.

use crate::features::{self, LoopFeatures};
use crate::force_limit::{ForceLimit, ForceLimitReport};
use crate::loops::{Gain, LoopSpec, ObjectFrame, Source, WrenchEstimate};
use crate::model::ArmModel;
use crate::pose::{Pose, Twist};
use crate::solver::{self, SolverConfig};
use crate::wrench;
use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

/// A station's iTaSC controller: the arm model, the constraint set, the joint gains `Kq` of the
/// real arm's position controller (loop b needs them for `Ko`), and the solver settings.
#[derive(Debug, Clone)]
pub struct Controller {
    pub model: ArmModel,
    pub loops: Vec<LoopSpec>,
    pub kq: DVector<f64>,
    pub solver: SolverConfig,
    /// Loop f, the force limit (one row on loop b's torque wrench), when configured.
    pub force_limit: Option<ForceLimit>,
}

/// Inputs of one step. Poses are in this arm's base frame.
#[derive(Debug, Clone, Copy)]
pub struct ControllerInput<'a> {
    /// Simulated robot joints.
    pub q: &'a DVector<f64>,
    /// Real robot joints and joint velocities (the arm's measurement).
    pub qr: &'a DVector<f64>,
    pub qr_dot: &'a DVector<f64>,
    /// The other station's simulated tool `o1a` and its twist; `None` drops every peer loop.
    pub peer: Option<(Pose, Twist)>,
    pub dt: f64,
}

/// What one loop did this step.
#[derive(Debug, Clone)]
pub struct LoopReport {
    pub name: String,
    /// False when the loop's object frame was unavailable (peer absent) or singular.
    pub active: bool,
    pub chi: Vector6<f64>,
    /// Loop b: whether the eigenvalue clip of `Kp,b·dt` was active, and the largest unclipped
    /// eigenvalue of `𝒦p Ko` (1/s).
    pub clipped: bool,
    pub max_rate: f64,
    /// Loop b: the wrench the joint controller balances, world frame, from the joint torque
    /// (`Ko J(qr) (qr - q)`) and from the pose difference (`-Ko Jf chi_b`).
    pub wrench_torque: Option<Vector6<f64>>,
    pub wrench_pose: Option<Vector6<f64>>,
}

#[derive(Debug, Clone)]
pub struct ControllerOutput {
    pub qdot: DVector<f64>,
    /// Simulated tool `o2` and real tool `o1b` at this step, with the real tool's twist.
    pub o2: Pose,
    pub jacobian: DMatrix<f64>,
    pub o1b: Pose,
    pub o1b_twist: Twist,
    pub loops: Vec<LoopReport>,
    pub sigma_min: f64,
    pub damping: f64,
    /// Loop f, when configured (the estimated force and the row's weight this step).
    pub force_limit: Option<ForceLimitReport>,
}

impl Controller {
    pub fn step(&self, inp: &ControllerInput) -> ControllerOutput {
        let (o2, jac) = self.model.fk_jacobian(inp.q);
        let (o1b, jac_r) = self.model.fk_jacobian(inp.qr);
        let tr = &jac_r * inp.qr_dot;
        let o1b_twist = Twist::from_stacked(tr.as_slice());
        let dq = inp.q - inp.qr;

        let n = self.model.dof();
        let total_rows: usize =
            self.loops.iter().map(|l| l.selection.count()).sum::<usize>() + usize::from(self.force_limit.is_some());
        let mut a = DMatrix::zeros(total_rows, n);
        let mut rhs = DVector::zeros(total_rows);
        let mut w = DVector::zeros(total_rows);
        let mut used = 0;
        let mut reports = Vec::with_capacity(self.loops.len());
        // loop f, before the loops: its estimate bounds loop a's target (see `force_limit`)
        let limit = self.force_limit.as_ref().map(|fl| {
            let w = wrench::tool_wrench(&jac_r, &self.kq, &self.kq.component_mul(&dq));
            (fl, fl.assess(&-w))
        });
        let peer = inp.peer.map(|(p, t)| match &limit {
            Some((fl, est)) => fl.bound_target(est, &o2.p, p, t),
            None => (p, t),
        });

        for spec in &self.loops {
            let frame = match &spec.source {
                Source::Real => Some(ObjectFrame::from_pose(&o1b, o1b_twist)),
                Source::Peer => peer.map(|(p, t)| ObjectFrame::from_pose(&p, t)),
                Source::Fixture { line, hold } => {
                    Some(ObjectFrame { p: line.p, r_lin: line.r, r_rot: *hold, twist: Twist::zero() })
                }
            };
            let mut report = LoopReport {
                name: spec.name.clone(),
                active: false,
                chi: Vector6::zeros(),
                clipped: false,
                max_rate: 0.0,
                wrench_torque: None,
                wrench_pose: None,
            };
            let Some(frame) = frame else {
                reports.push(report);
                continue;
            };
            let Some(f) = features::loop_features(&o2, &jac, &frame) else {
                reports.push(report);
                continue;
            };
            report.active = true;
            report.chi = f.chi;
            let ydot_d = match &spec.gain {
                Gain::Fixed(kp) => -f.chi.component_mul(&Vector6::from_column_slice(kp)),
                Gain::Admittance { lin, rot, wrench: mode, clip } => {
                    self.admittance_rate(&f, &frame, &jac_r, &dq, (*lin, *rot, *mode, *clip), inp.dt, &mut report)
                }
            };
            for r in spec.selection.rows() {
                a.row_mut(used).copy_from(&f.jchi.row(r));
                rhs[used] = ydot_d[r] - spec.feed_forward * f.u[r];
                w[used] = spec.weight;
                used += 1;
            }
            reports.push(report);
        }
        let force_limit = limit.map(|(fl, est)| {
            if let Some(row) = fl.row(&est, &jac) {
                a.row_mut(used).copy_from(&row.a);
                rhs[used] = row.rhs;
                w[used] = row.w;
                used += 1;
            }
            est.report
        });
        let a = a.rows(0, used).into_owned();
        let rhs = rhs.rows(0, used).into_owned();
        let w = w.rows(0, used).into_owned();
        let sol = solver::solve(&a, &rhs, &w, &self.solver, 6);
        ControllerOutput {
            qdot: sol.qdot,
            o2,
            jacobian: jac,
            o1b,
            o1b_twist,
            loops: reports,
            sigma_min: sol.sigma_min,
            damping: sol.damping,
            force_limit,
        }
    }

    /// Loop b's desired output rates: `ydot_d = -Jf⁻¹ (𝒦p Ko)_clipped dy`, with `dy` the
    /// displacement of `o2` from `o1b` in `o1b` coordinates, either `Jf chi` (eq. 17 as printed)
    /// or `J(qr) (q - qr)` (exact from the joint torque, equations.md §4).
    #[allow(clippy::too_many_arguments)]
    fn admittance_rate(
        &self,
        f: &LoopFeatures,
        frame: &ObjectFrame,
        jac_r: &DMatrix<f64>,
        dq: &DVector<f64>,
        (lin, rot, mode, clip): (f64, f64, WrenchEstimate, f64),
        dt: f64,
        report: &mut LoopReport,
    ) -> Vector6<f64> {
        let to_o1 = features::to_object(frame);
        let j1 = DMatrix::from_fn(6, jac_r.ncols(), |r, c| (0..6).map(|k| to_o1[(r, k)] * jac_r[(k, c)]).sum());
        let g = wrench::admittance_gain(&j1, &self.kq, lin, rot, clip, dt);
        let jdq = &j1 * dq;
        let dy_torque = Vector6::from_iterator(jdq.iter().copied());
        let dy_pose = f.jf * f.chi;
        let back: Matrix6<f64> = to_o1.transpose();
        report.clipped = g.clipped;
        report.max_rate = g.max_rate;
        report.wrench_torque = Some(-(back * g.ko * dy_torque));
        report.wrench_pose = Some(-(back * g.ko * dy_pose));
        let dy = match mode {
            WrenchEstimate::Torque => dy_torque,
            WrenchEstimate::Pose => dy_pose,
        };
        -(f.jf_inv * g.k_op * dy)
    }
}

#[cfg(test)]
mod tests;
