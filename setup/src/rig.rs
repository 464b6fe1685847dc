//! The paper's experiments (Sec. V, equations.md §6) and the two checks of its formulas
//! (eqs. 16 and 20), as set-ups of the same stations, arms and world.

use crate::config::TeleopConfig;
use crate::settings::axis;
use itasc::pose::Pose;
use itasc::Invalid;
use nalgebra::{DVector, Vector3};
use serde::Serialize;
use sim_arm::{ArmNode, ArmSim, Hand, HandMotion, Object, World};
use station::{NodeSettings, Station, StationNode};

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
    /// Loop f: the stiffness set-up with the master pushed at twice the slave's force limit.
    #[serde(rename = "force-limit")]
    ForceLimit,
    /// As `teleop`, and the operator lets go of the master mid-circle, then again while the
    /// slave is in contact (`scenario.release_windows`): the master must come to rest.
    Release,
}

impl Scenario {
    /// Every scenario, in the README's order.
    pub const ALL: [Scenario; 7] = [
        Scenario::Backdrive,
        Scenario::Teleop,
        Scenario::Fixture,
        Scenario::Admittance,
        Scenario::Stiffness,
        Scenario::ForceLimit,
        Scenario::Release,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::Backdrive => "backdrive",
            Scenario::Teleop => "teleop",
            Scenario::Fixture => "fixture",
            Scenario::Admittance => "admittance",
            Scenario::Stiffness => "stiffness",
            Scenario::ForceLimit => "force-limit",
            Scenario::Release => "release",
        }
    }

    pub fn default_duration_s(self) -> f64 {
        match self {
            Scenario::Backdrive => 30.0,
            Scenario::Teleop => 60.0,
            Scenario::Fixture => 80.0,
            Scenario::Admittance => 1.0,
            Scenario::Stiffness => 20.0,
            Scenario::ForceLimit => 20.0,
            Scenario::Release => 60.0,
        }
    }

    /// What the scenario itself sets in the configuration: the force-limit scenario turns loop f
    /// on at `scenario.force_limit_n` (unless `scenario.force_limit_on = false`, its control run).
    pub fn adjust(self, cfg: &mut TeleopConfig) {
        if self == Scenario::ForceLimit && cfg.scenario.force_limit_on {
            cfg.loops.f.threshold_n = cfg.scenario.force_limit_n;
        }
    }

    pub fn has_slave(self) -> bool {
        !matches!(self, Scenario::Backdrive | Scenario::Admittance)
    }
}

/// Everything a run ticks: the station nodes and the arm nodes they drive.
pub struct Rig {
    pub scenario: Scenario,
    pub master: StationNode,
    pub m_arm: ArmNode,
    pub slave: Option<(StationNode, ArmNode)>,
}

/// The outward normal of the object on the slave's side in `scenario`, in its arm's base
/// frame: the configured one, or for the stiffness and force-limit pushes against the push.
pub fn slave_object_normal(scenario: Scenario, cfg: &TeleopConfig) -> Result<Vector3<f64>, Invalid> {
    let r = cfg.slave.registration.pose().r;
    Ok(match scenario {
        Scenario::Stiffness | Scenario::ForceLimit => {
            -(r * axis("scenario.stiffness_axis", &cfg.scenario.stiffness_axis)?)
        }
        _ => r * Vector3::from(cfg.object.normal),
    })
}

/// The object on the slave's side in `scenario`, in its arm's base frame: the configured one
/// (given in the slave's teleoperation frame), or for the stiffness and force-limit pushes one
/// placed a gap ahead of the slave's start along the push.
pub fn slave_object(scenario: Scenario, cfg: &TeleopConfig, s_model: &itasc::ArmModel) -> Result<Object, RigError> {
    let sc = &cfg.scenario;
    Ok(match scenario {
        Scenario::Stiffness | Scenario::ForceLimit => {
            let n = slave_object_normal(scenario, cfg)?;
            let p = s_model.fk(&DVector::from_column_slice(&cfg.slave.q0)).p - n * sc.stiffness_object_gap_m;
            Object { point: p.into(), normal: n.into(), ..cfg.object }
        }
        _ => {
            let reg = cfg.slave.registration.pose();
            let p = reg.r * Vector3::from(cfg.object.point) + reg.p;
            Object { point: p.into(), normal: slave_object_normal(scenario, cfg)?.into(), ..cfg.object }
        }
    })
}

/// A scenario that cannot be set up with this configuration.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Invalid(#[from] Invalid),
    #[error("{0}")]
    Arm(#[from] sim_arm::ArmError),
    #[error("arm model: {0}")]
    Model(#[from] itasc::ModelError),
    #[error("admittance: cannot place the simulated tool {gap} m away (IK error {err:.2e} m)")]
    Unreachable { gap: f64, err: f64 },
}

fn teleop_shift(cfg: &TeleopConfig, at: f64) -> (Vector3<f64>, f64, f64) {
    let reg = cfg.master.registration.pose();
    (reg.r * Vector3::x() * cfg.scenario.contact_shift_m, at, cfg.scenario.contact_ramp_s)
}

/// The node settings of a station: its incoming channel, and where its simulated robot starts.
pub fn node_settings(
    scenario: Scenario,
    cfg: &TeleopConfig,
    kq: &[f64],
    channel: station::ChannelConfig,
) -> NodeSettings {
    NodeSettings {
        rate_hz: cfg.rate_hz,
        kq: kq.to_vec(),
        supervision: cfg.supervision,
        channel,
        // the admittance check starts the simulated robot away from the arm on purpose
        start_from_arm: scenario != Scenario::Admittance,
        teleop: cfg.teleop,
        coupling: station::passivity::Coupling::of(&cfg.loops),
        // the master's (the slave's own offset is unused): its peer's fixture holds the orientation
        peer_holds_orientation: scenario == Scenario::Fixture && cfg.loops.c.hold_rotation,
    }
}

pub fn build(scenario: Scenario, cfg: &TeleopConfig) -> Result<Rig, RigError> {
    let (m, s) = cfg.arms()?;
    let (m_model, s_model) = (m.profile.model.clone(), s.profile.model.clone());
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
        Scenario::Teleop | Scenario::Release => (circles(teleop_shift(cfg, sc.teleop_contact_s)), cfg.hand.grasp),
        Scenario::Fixture => (circles(teleop_shift(cfg, sc.fixture_contact_s)), cfg.hand.grasp),
        Scenario::Admittance => (HandMotion::Hold { offset: Vector3::zeros() }, sc.hold_grasp),
        Scenario::Stiffness | Scenario::ForceLimit => {
            let (f, ramp_s) = match scenario {
                Scenario::Stiffness => (sc.stiffness_force_n, 1.0),
                _ => (sc.force_limit_push * sc.force_limit_n, sc.force_limit_ramp_s),
            };
            let f = cfg.master.registration.pose().r * axis("scenario.stiffness_axis", &sc.stiffness_axis)? * f;
            (HandMotion::Force { force: f, ramp_s }, cfg.hand.grasp)
        }
    };
    // a person at a console instead of the script: the hand pulls toward a target they move
    let motion = if cfg.hand.live { HandMotion::Live { offset: Vector3::zeros() } } else { motion };
    let releases = if scenario == Scenario::Release { sc.release_windows.clone() } else { Vec::new() };
    let m_world = World { hand: Some(Hand::new(grasp, motion, m_anchor, releases)), object: None };
    let m_arm = ArmSim::new(m_model.clone(), m.sim.clone(), m_q0.clone(), m_world)?;

    let mut sim_q0 = m_q0.clone();
    if scenario == Scenario::Admittance {
        let gap = cfg.master.registration.pose().r
            * axis("scenario.admittance_axis", &sc.admittance_axis)?
            * sc.admittance_gap_m;
        let target = Pose::new(m_anchor.p + gap, m_anchor.r);
        let (q, err) = m_model.inverse_kinematics(&m_q0, &target, 100);
        if err.is_nan() || err > 1e-6 {
            return Err(RigError::Unreachable { gap: sc.admittance_gap_m, err });
        }
        sim_q0 = q;
    }
    // the spring pre-loaded toward the simulated robot: its first setpoint is no jump
    let mut m_arm = m_arm;
    let preloaded = m_arm.preload(&sim_q0);
    debug_assert!(preloaded, "the IK's answer has the arm's joints");
    let mut m_arm_cfg = cfg.master.clone();
    m_arm_cfg.q0 = sim_q0.as_slice().to_vec();
    let master: Station =
        station::roles::master(m_model, &m_arm_cfg, (&m.sim.kq, &m.sim.kd), &cfg.loops, solver, scenario.has_slave());
    let master = StationNode::new(master, node_settings(scenario, cfg, &m.sim.kq, cfg.channel.for_master()));

    let slave = if scenario.has_slave() {
        let s_q0 = DVector::from_column_slice(&cfg.slave.q0);
        let object = slave_object(scenario, cfg, &s_model)?;
        let world = World { hand: None, object: Some(object) };
        let s_arm = ArmSim::new(s_model.clone(), s.sim.clone(), s_q0, world)?;
        let st = station::roles::slave(
            s_model,
            &cfg.slave,
            (&s.sim.kq, &s.sim.kd),
            &cfg.loops,
            solver,
            scenario == Scenario::Fixture,
        );
        let settings = node_settings(scenario, cfg, &s.sim.kq, cfg.channel.for_slave());
        Some((StationNode::new(st, settings), ArmNode::new(s_arm)))
    } else {
        None
    };
    Ok(Rig { scenario, master, m_arm: ArmNode::new(m_arm), slave })
}
