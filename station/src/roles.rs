//! The two stations' constraint sets (equations.md §3 in the paper; docs/method.md here). The
//! master: loop b (backdrivability) always, loop a (teleoperation) when paired, 12 rows for 7
//! joints. The slave: loops a and b, and loop c (the virtual fixture) when one is configured,
//! 6 + 6 + 5 = 17 rows with the paper's fixture. The process binaries and the virtual-time rigs
//! both build their stations here.

use crate::config::{Loops, StationArm};
use crate::Station;
use itasc::controller::Controller;
use itasc::model::ArmModel;
use itasc::solver::SolverConfig;
use nalgebra::DVector;
use protocol::Role;

/// The master's constraint set. `teleop = false` is the paper's Fig. 4 (loop b only).
pub fn master_loops(cfg: &Loops, teleop: bool) -> Vec<itasc::LoopSpec> {
    let mut l = Vec::new();
    if teleop {
        l.push(cfg.loop_a());
    }
    l.push(cfg.loop_b());
    l
}

pub fn slave_loops(cfg: &Loops, registration: &itasc::Pose, fixture: bool) -> Vec<itasc::LoopSpec> {
    let mut l = vec![cfg.loop_a(), cfg.loop_b()];
    if fixture {
        l.push(cfg.loop_c(registration));
    }
    l
}

pub fn master(
    model: ArmModel,
    arm: &StationArm,
    (kq, kd): (&[f64], &[f64]),
    cfg: &Loops,
    solver: SolverConfig,
    teleop: bool,
) -> Station {
    let controller = Controller {
        model,
        loops: master_loops(cfg, teleop),
        kq: DVector::from_column_slice(kq),
        solver,
        force_limit: None,
    };
    let mut st = Station::new(Role::Master, controller, DVector::from_column_slice(&arm.q0), arm.registration.pose());
    with_observer(&mut st, cfg);
    with_setpoint_lead(&mut st, cfg, kd);
    // a master of a pair holds until its first engagement (alone for good, `backdrive`, it is free)
    st.hold_until_paired = teleop;
    st
}

/// The setpoint's lead on a PD arm, `loops.b.d_compensation` of `Kq⁻¹ Kd` per joint (`kd`
/// empty: no D term, no lead).
fn with_setpoint_lead(st: &mut Station, cfg: &Loops, kd: &[f64]) {
    for (i, d) in kd.iter().enumerate() {
        st.setpoint_lead[i] = cfg.b.d_compensation * d / st.controller.kq[i];
    }
}

/// The station's momentum observer as `loops.observer` configures it.
fn with_observer(st: &mut Station, cfg: &Loops) {
    let o = &cfg.observer;
    st.observer =
        itasc::observer::ArmObserver::new(&st.controller.model, o.scales(), o.k_o).with_joint_gains(&st.controller.kq);
    st.correction_bandwidth = cfg.b.correction_bandwidth;
    st.damping_compensation = cfg.b.damping_compensation;
    let observer = crate::config::WrenchEstimate::Observer;
    st.blend_read = cfg.b.wrench == observer || cfg.f.wrench == observer;
}

pub fn slave(
    model: ArmModel,
    arm: &StationArm,
    (kq, kd): (&[f64], &[f64]),
    cfg: &Loops,
    solver: SolverConfig,
    fixture: bool,
) -> Station {
    let reg = arm.registration.pose();
    let controller = Controller {
        model,
        loops: slave_loops(cfg, &reg, fixture),
        kq: DVector::from_column_slice(kq),
        solver,
        force_limit: cfg.f.to_core(),
    };
    let mut st = Station::new(Role::Slave, controller, DVector::from_column_slice(&arm.q0), reg);
    with_observer(&mut st, cfg);
    with_setpoint_lead(&mut st, cfg, kd);
    // without its master the slave holds its pose (the master falls back to backdrivability)
    st.hold_on_loss = true;
    st
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_per_station() {
        let cfg = Loops::default();
        let reg = itasc::Pose::identity();
        let rows = |l: &[itasc::LoopSpec]| l.iter().map(|s| s.selection.count()).sum::<usize>();
        assert_eq!(rows(&master_loops(&cfg, true)), 12);
        assert_eq!(rows(&master_loops(&cfg, false)), 6);
        assert_eq!(rows(&slave_loops(&cfg, &reg, true)), 17);
        assert_eq!(rows(&slave_loops(&cfg, &reg, false)), 12);
    }
}
