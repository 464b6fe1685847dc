//! The paper's experiments (Sec. V, equations.md §6) and the two checks of its formulas
//! (eqs. 16 and 20), as set-ups of the same stations, arms and world.

use crate::config::TeleopConfig;
use itasc::pose::Pose;
use itasc::pr2;
use nalgebra::{DVector, Vector3};
use serde::{Deserialize, Serialize};
use sim_arm::{ArmSim, Hand, HandGrasp, HandMotion, Object, World};
use station::Station;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Scenario {
    /// Fig. 4: master only, loop b only, the operator draws circles.
    Backdrive,
    /// Fig. 5: circles, the slave touches the object from about t = 30 s.
    Teleop,
    /// Fig. 6: the slave's virtual fixture leaves only x free; contact from about t = 50 s.
    Fixture,
    /// Eq. 16: loop b only, real arm held still, simulated robot starts a few cm away.
    Admittance,
    /// Eq. 20: both real arms held still (master pushed with a known force, slave on the object).
    Stiffness,
}

impl Scenario {
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Backdrive => "backdrive",
            Scenario::Teleop => "teleop",
            Scenario::Fixture => "fixture",
            Scenario::Admittance => "admittance",
            Scenario::Stiffness => "stiffness",
        }
    }

    pub fn default_duration_s(self) -> f64 {
        match self {
            Scenario::Backdrive => 30.0,
            Scenario::Teleop => 60.0,
            Scenario::Fixture => 80.0,
            Scenario::Admittance => 1.0,
            Scenario::Stiffness => 20.0,
        }
    }

    pub fn has_slave(self) -> bool {
        !matches!(self, Scenario::Backdrive | Scenario::Admittance)
    }
}

/// Scenario parameters (all overridable with `--set scenario.KEY=VALUE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioSettings {
    /// When the circles' centre starts moving forward (+x) by `contact_shift_m`, over
    /// `contact_ramp_s`, so that the slave meets the object.
    pub teleop_contact_s: f64,
    pub fixture_contact_s: f64,
    pub contact_shift_m: f64,
    pub contact_ramp_s: f64,
    /// Admittance: initial offset of the simulated tool from the real one, and its axis.
    pub admittance_gap_m: f64,
    pub admittance_axis: String,
    /// The grasp that holds a real arm still (admittance scenario).
    pub hold_grasp: HandGrasp,
    /// Stiffness: the known force on the master (N) along `stiffness_axis`, and how far ahead
    /// of the slave's rest pose the object's face sits on that axis.
    pub stiffness_force_n: f64,
    pub stiffness_axis: String,
    pub stiffness_object_gap_m: f64,
    /// Averaging window at the end of a stiffness run, s.
    pub settle_window_s: f64,
    /// In virtual time, how long after the master the slave steps within each period, s.
    pub slave_phase_s: f64,
}

impl Default for ScenarioSettings {
    fn default() -> Self {
        Self {
            teleop_contact_s: 30.0,
            fixture_contact_s: 50.0,
            contact_shift_m: 0.05,
            contact_ramp_s: 4.0,
            admittance_gap_m: 0.03,
            admittance_axis: "y".into(),
            hold_grasp: HandGrasp { k_lin: 20000.0, d_lin: 150.0, k_rot: 100.0, d_rot: 1.0 },
            stiffness_force_n: 2.0,
            stiffness_axis: "y".into(),
            stiffness_object_gap_m: 0.01,
            settle_window_s: 2.0,
            slave_phase_s: 0.005,
        }
    }
}

pub fn axis(name: &str) -> Result<Vector3<f64>, String> {
    match name {
        "x" => Ok(Vector3::x()),
        "y" => Ok(Vector3::y()),
        "z" => Ok(Vector3::z()),
        other => Err(format!("axis '{other}': expected x, y or z")),
    }
}

impl ScenarioSettings {
    pub fn validate(&self) -> Result<(), String> {
        axis(&self.admittance_axis).map_err(|e| format!("scenario.admittance_axis: {e}"))?;
        axis(&self.stiffness_axis).map_err(|e| format!("scenario.stiffness_axis: {e}"))?;
        if !(self.admittance_gap_m > 0.0 && self.admittance_gap_m < 0.2) {
            return Err(format!("scenario.admittance_gap_m must be in (0, 0.2) m, got {}", self.admittance_gap_m));
        }
        if !(0.0..1.0).contains(&self.slave_phase_s) {
            return Err(format!("scenario.slave_phase_s must be in [0, 1) s, got {}", self.slave_phase_s));
        }
        if self.settle_window_s.is_nan() || self.settle_window_s <= 0.0 {
            return Err("scenario.settle_window_s must be > 0".into());
        }
        Ok(())
    }
}

/// Everything a run steps: the stations and the arms they drive.
pub struct Rig {
    pub scenario: Scenario,
    pub master: Station,
    pub m_arm: ArmSim,
    pub slave: Option<(Station, ArmSim)>,
}

fn teleop_shift(cfg: &TeleopConfig, at: f64) -> (Vector3<f64>, f64, f64) {
    let reg = cfg.master.registration.pose();
    (reg.r * Vector3::x() * cfg.scenario.contact_shift_m, at, cfg.scenario.contact_ramp_s)
}

pub fn build(scenario: Scenario, cfg: &TeleopConfig) -> Result<Rig, String> {
    let m_model = pr2::try_arm(cfg.master.side).map_err(|e| e.to_string())?;
    let s_model = pr2::try_arm(cfg.slave.side).map_err(|e| e.to_string())?;
    let m_q0 = DVector::from_column_slice(&cfg.master.q0);
    let m_anchor = m_model.fk(&m_q0);
    let solver = cfg.solver.to_core();
    let sc = &cfg.scenario;
    let circles = |shift: (Vector3<f64>, f64, f64)| HandMotion::Circles {
        radius: cfg.hand.radius_m,
        period_s: cfg.hand.period_s,
        ramp_s: cfg.hand.ramp_s,
        shift: shift.0,
        shift_at_s: shift.1,
        shift_ramp_s: shift.2,
    };
    let (motion, grasp) = match scenario {
        Scenario::Backdrive => (circles((Vector3::zeros(), 0.0, 0.0)), cfg.hand.grasp),
        Scenario::Teleop => (circles(teleop_shift(cfg, sc.teleop_contact_s)), cfg.hand.grasp),
        Scenario::Fixture => (circles(teleop_shift(cfg, sc.fixture_contact_s)), cfg.hand.grasp),
        Scenario::Admittance => (HandMotion::Hold { offset: Vector3::zeros() }, sc.hold_grasp),
        Scenario::Stiffness => {
            let f = cfg.master.registration.pose().r * axis(&sc.stiffness_axis)? * sc.stiffness_force_n;
            (HandMotion::Force { force: f, ramp_s: 1.0 }, cfg.hand.grasp)
        }
    };
    let m_world = World { hand: Some(Hand { grasp, motion, anchor: m_anchor }), object: None };
    let m_arm = ArmSim::new(m_model.clone(), cfg.arm.clone(), m_q0.clone(), m_world).map_err(|e| e.to_string())?;

    let mut sim_q0 = m_q0.clone();
    if scenario == Scenario::Admittance {
        let gap = cfg.master.registration.pose().r * axis(&sc.admittance_axis)? * sc.admittance_gap_m;
        let target = Pose::new(m_anchor.p + gap, m_anchor.r);
        let (q, err) = m_model.inverse_kinematics(&m_q0, &target, 100);
        if err > 1e-6 {
            return Err(format!(
                "admittance: cannot place the simulated tool {} m away (IK error {err:.2e} m)",
                sc.admittance_gap_m
            ));
        }
        sim_q0 = q;
    }
    let mut m_arm_cfg = cfg.master.clone();
    m_arm_cfg.q0 = sim_q0.as_slice().to_vec();
    let master = master_station::build(m_model, &m_arm_cfg, &cfg.arm.kq, &cfg.loops, solver, scenario.has_slave());

    let slave = if scenario.has_slave() {
        let s_q0 = DVector::from_column_slice(&cfg.slave.q0);
        let object = match scenario {
            Scenario::Stiffness => {
                let reg = cfg.slave.registration.pose();
                let a = reg.r * axis(&sc.stiffness_axis)?;
                let p = s_model.fk(&s_q0).p + a * sc.stiffness_object_gap_m;
                Object { point: p.into(), normal: (-a).into(), ..cfg.object }
            }
            _ => cfg.object,
        };
        let world = World { hand: None, object: Some(object) };
        let s_arm = ArmSim::new(s_model.clone(), cfg.arm.clone(), s_q0, world).map_err(|e| e.to_string())?;
        let st =
            slave_station::build(s_model, &cfg.slave, &cfg.arm.kq, &cfg.loops, solver, scenario == Scenario::Fixture);
        Some((st, s_arm))
    } else {
        None
    };
    Ok(Rig { scenario, master, m_arm, slave })
}
