//! One iTaSC step for one station (equations.md §1-4): every loop turns the geometry into rows
//! `C_i Jchi_i qdot = C_i (ydot_d,i - u_i)`; the rows are stacked and solved together.

use crate::features::{self, LoopFeatures};
use crate::force_limit::{ForceLimit, ForceLimitReport};
use crate::loops::{Gain, LoopSpec, ObjectFrame, Source, WrenchEstimate};
use crate::model::ArmModel;
use crate::pose::{Pose, Twist};
use crate::solver::{self, SolverConfig};
use crate::wrench;
use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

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
    /// The momentum observer's external joint torques (`crate::observer`), mapped to the tool
    /// for loop b's and loop f's `Observer` estimate; `None`: no observer, whose wrench is then
    /// taken as zero (a station always gives one).
    pub tau_ext: Option<&'a DVector<f64>>,
    /// What loop b's `Observer` estimate reads instead of `tau_ext`, when given (a station's
    /// blend of the quasi-static and the observed torques, `station::Station`).
    pub tau_loop_b: Option<&'a DVector<f64>>,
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
    /// The Jacobian at the real arm's joints `qr`.
    pub jacobian_real: DMatrix<f64>,
    pub o1b: Pose,
    pub o1b_twist: Twist,
    pub loops: Vec<LoopReport>,
    /// The smallest task singular value of the weighted stack: exact near the damping
    /// threshold, else a certified lower bound within √6 of it ([`solver::TaskRows`]).
    pub sigma_min: f64,
    pub damping: f64,
    /// Loop f, when configured (the estimated force and the row's weight this step).
    pub force_limit: Option<ForceLimitReport>,
    /// The observer's external wrench at the real tool (force; torque about the tool point),
    /// world frame: `tau_ext` through the weighted `J(qr)⁻ᵀ`, when given.
    pub wrench_observer: Option<Vector6<f64>>,
    scratch: Scratch,
}

/// The step's working buffers, kept with its output so that a step allocates nothing.
#[derive(Debug, Clone)]
struct Scratch {
    dq: DVector<f64>,
    /// Loop b's `J(qr)` in `o1b` coordinates, and the top eigenvector of its scaled stiffness
    /// (the warm start of `max_rate`'s power iteration, [`wrench::admittance_gain_warm`]).
    j1: DMatrix<f64>,
    rate_vec: Vector6<f64>,
    rows: solver::TaskRows,
}

impl ControllerOutput {
    /// Buffers for `n` joints and `loops` loops (a step resizes them if the controller differs).
    pub fn new(n: usize, loops: &[LoopSpec]) -> Self {
        Self {
            qdot: DVector::zeros(n),
            o2: Pose::identity(),
            jacobian: DMatrix::zeros(6, n),
            jacobian_real: DMatrix::zeros(6, n),
            o1b: Pose::identity(),
            o1b_twist: Twist::zero(),
            loops: loops.iter().map(|l| LoopReport::idle(&l.name)).collect(),
            sigma_min: f64::INFINITY,
            damping: 0.0,
            force_limit: None,
            wrench_observer: None,
            scratch: Scratch {
                dq: DVector::zeros(n),
                j1: DMatrix::zeros(6, n),
                rate_vec: Vector6::zeros(),
                rows: solver::TaskRows::new(),
            },
        }
    }

    fn fits(&self, n: usize, loops: &[LoopSpec]) -> bool {
        self.qdot.len() == n && self.loops.len() == loops.len() && self.scratch.j1.ncols() == n
    }
}

impl LoopReport {
    fn idle(name: &str) -> Self {
        Self {
            name: name.to_string(),
            active: false,
            chi: Vector6::zeros(),
            clipped: false,
            max_rate: 0.0,
            wrench_torque: None,
            wrench_pose: None,
        }
    }

    fn reset(&mut self, name: &str) {
        if self.name != name {
            self.name = name.to_string();
        }
        self.active = false;
        self.chi = Vector6::zeros();
        self.clipped = false;
        self.max_rate = 0.0;
        self.wrench_torque = None;
        self.wrench_pose = None;
    }
}

impl Controller {
    /// One step, into a fresh output (allocates; [`Controller::step_into`] reuses one).
    pub fn step(&self, inp: &ControllerInput) -> ControllerOutput {
        let mut out = ControllerOutput::new(self.model.dof(), &self.loops);
        self.step_into(inp, &mut out);
        out
    }

    /// One step into `out`, whose buffers are reused: no allocation once `out` fits this
    /// controller (a 7-joint arm; see [`solver::Rows`]).
    pub fn step_into(&self, inp: &ControllerInput, out: &mut ControllerOutput) {
        let n = self.model.dof();
        if !out.fits(n, &self.loops) {
            *out = ControllerOutput::new(n, &self.loops);
        }
        let o2 = self.model.fk_jacobian_into(inp.q, &mut out.jacobian);
        let o1b = self.model.fk_jacobian_into(inp.qr, &mut out.jacobian_real);
        let (jac, jac_r) = (&out.jacobian, &out.jacobian_real);
        let mut tr = Vector6::zeros();
        for c in 0..n {
            tr += jac_r.fixed_view::<6, 1>(0, c) * inp.qr_dot[c];
        }
        let o1b_twist = Twist::from_stacked(tr.as_slice());
        // `Ko` at the real arm, once, for every wrench read off torques or displacements
        let needs_ko = inp.tau_ext.is_some() || inp.tau_loop_b.is_some() || self.force_limit.is_some();
        let ko = if needs_ko { wrench::operational_stiffness(jac_r, &self.kq) } else { Matrix6::zeros() };
        let w_obs = inp.tau_ext.map(|t| ko * wrench::compliant_motion(jac_r, &self.kq, t));
        out.wrench_observer = w_obs;
        let w_b = match inp.tau_loop_b {
            Some(t) => Some(ko * wrench::compliant_motion(jac_r, &self.kq, t)),
            None => w_obs,
        };
        let sc = &mut out.scratch;
        sc.dq.copy_from(inp.q);
        sc.dq -= inp.qr;
        sc.rows.clear();
        // loop f, before the loops: its estimate bounds loop a's target (see `force_limit`)
        let limit = self.force_limit.as_ref().map(|fl| {
            let w_ext = match fl.estimate {
                WrenchEstimate::Observer => w_b.unwrap_or_else(Vector6::zeros),
                _ => -(ko * wrench::tool_displacement(jac_r, &sc.dq)),
            };
            (fl, fl.assess(&w_ext))
        });
        let peer = inp.peer.map(|(p, t)| match &limit {
            Some((fl, est)) => fl.bound_target(est, &o2.p, p, t),
            None => (p, t),
        });

        for (spec, report) in self.loops.iter().zip(out.loops.iter_mut()) {
            report.reset(&spec.name);
            let frame = match &spec.source {
                Source::Real => Some(ObjectFrame::from_pose(&o1b, o1b_twist)),
                Source::Peer => peer.map(|(p, t)| ObjectFrame::from_pose(&p, t)),
                Source::Fixture { line, hold } => {
                    Some(ObjectFrame { p: line.p, r_lin: line.r, r_rot: *hold, twist: Twist::zero() })
                }
            };
            let Some(frame) = frame else { continue };
            let Some(f) = features::features(&o2, &frame) else { continue };
            report.active = true;
            report.chi = f.chi;
            let ydot_d = match &spec.gain {
                Gain::Fixed(kp) => -f.chi.component_mul(&Vector6::from_column_slice(kp)),
                Gain::Admittance { lin, rot, wrench: mode, clip } => {
                    let gains = (*lin, *rot, *mode, *clip);
                    let bufs = (&mut sc.j1, &mut sc.rate_vec);
                    self.admittance_rate(&f, &frame, (jac_r, &sc.dq, w_b), bufs, gains, inp.dt, report)
                }
            };
            // on the observer, loop b is an admittance against the world: the exact force with the
            // real tool's twist fed forward would integrate the force into the gap (not passive)
            let ff = match spec.gain {
                Gain::Admittance { wrench: WrenchEstimate::Observer, .. } => 0.0,
                _ => spec.feed_forward,
            };
            for r in spec.selection.rows() {
                // row r of Jchi is b's row r times J; b is block-diagonal (linear, angular)
                let half = r / 3;
                let c3: Vector3<f64> = f.b.fixed_view::<1, 3>(r, 3 * half).transpose();
                debug_assert!(f.b.fixed_view::<1, 3>(r, 3 * (1 - half)).iter().all(|x| *x == 0.0));
                sc.rows.push_half(half, &c3, ydot_d[r] - ff * f.u[r], spec.weight);
            }
        }
        out.force_limit = limit.map(|(fl, est)| {
            if let Some((rhs, w)) = fl.row_target(&est) {
                let n = est.n;
                sc.rows.push(&Vector6::new(n.x, n.y, n.z, 0.0, 0.0, 0.0), rhs, w);
            }
            est.report
        });
        let sol = sc.rows.solve(jac, &self.solver, 6, &mut out.qdot);
        out.o2 = o2;
        out.o1b = o1b;
        out.o1b_twist = o1b_twist;
        out.sigma_min = sol.sigma_min;
        out.damping = sol.damping;
    }

    /// Loop b's desired output rates: `ydot_d = -Jf⁻¹ (𝒦p Ko)_clipped dy`, with `dy` the
    /// displacement of `o2` from `o1b` in `o1b` coordinates, either `Jf chi` (eq. 17 as printed)
    /// or `J(qr) (q - qr)` (exact from the joint torque, equations.md §4); or, on the observer's
    /// external wrench `w` (`o1b` coordinates), `ydot_d = Jf⁻¹ 𝒦p' w` with `𝒦p' = 𝒦p` unless the
    /// clip acts, and `(𝒦p Ko)_clipped Ko⁻¹` when it does (the same bound on the loop's rate: in
    /// contact the arm's stiffness `Ko` in series with the object's is the most the loop sees).
    #[allow(clippy::too_many_arguments)]
    fn admittance_rate(
        &self,
        f: &LoopFeatures,
        frame: &ObjectFrame,
        (jac_r, dq, w_obs): (&DMatrix<f64>, &DVector<f64>, Option<Vector6<f64>>),
        (j1, warm): (&mut DMatrix<f64>, &mut Vector6<f64>),
        (lin, rot, mode, clip): (f64, f64, WrenchEstimate, f64),
        dt: f64,
        report: &mut LoopReport,
    ) -> Vector6<f64> {
        let to_o1 = features::to_object(frame);
        let mut dy_torque = Vector6::zeros();
        for c in 0..jac_r.ncols() {
            let col = to_o1 * jac_r.fixed_view::<6, 1>(0, c);
            j1.fixed_view_mut::<6, 1>(0, c).copy_from(&col);
            dy_torque += col * dq[c];
        }
        let g = wrench::admittance_gain_warm(j1, &self.kq, (lin, rot), clip, dt, warm);
        let dy_pose = f.jf * f.chi;
        let back: Matrix6<f64> = to_o1.transpose();
        report.clipped = g.clipped;
        report.max_rate = g.max_rate;
        report.wrench_torque = Some(-(back * g.ko * dy_torque));
        report.wrench_pose = Some(-(back * g.ko * dy_pose));
        let dy = match mode {
            WrenchEstimate::Torque => dy_torque,
            WrenchEstimate::Pose => dy_pose,
            WrenchEstimate::Observer => {
                let w = to_o1 * w_obs.unwrap_or_else(Vector6::zeros);
                let k = if g.clipped {
                    crate::spd::Chol6::new(&g.ko).map_or(g.k_op, |ch| g.k_op * ch.inverse())
                } else {
                    Matrix6::from_diagonal(&Vector6::new(lin, lin, lin, rot, rot, rot))
                };
                return f.jf_inv * k * w;
            }
        };
        -(f.jf_inv * g.k_op * dy)
    }
}

#[cfg(test)]
mod tests;
