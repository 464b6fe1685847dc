//! The slave station: loops a and b, and loop c (the virtual fixture) when one is configured.
//! With the paper's fixture that is 6 + 6 + 5 = 17 rows for 7 joints (equations.md §3).

use itasc::controller::Controller;
use itasc::model::ArmModel;
use itasc::solver::SolverConfig;
use nalgebra::DVector;
use protocol::Role;
use station::config::{Loops, StationArm};
use station::Station;

pub fn loops(cfg: &Loops, registration: &itasc::Pose, fixture: bool) -> Vec<itasc::LoopSpec> {
    let mut l = vec![cfg.loop_a(), cfg.loop_b()];
    if fixture {
        l.push(cfg.loop_c(registration));
    }
    l
}

pub fn build(
    model: ArmModel,
    arm: &StationArm,
    kq: &[f64],
    cfg: &Loops,
    solver: SolverConfig,
    fixture: bool,
) -> Station {
    let reg = arm.registration.pose();
    let controller = Controller {
        model,
        loops: loops(cfg, &reg, fixture),
        kq: DVector::from_column_slice(kq),
        solver,
        force_limit: cfg.f.to_core(),
    };
    let mut st = Station::new(Role::Slave, controller, DVector::from_column_slice(&arm.q0), reg);
    // without its master the slave holds its pose (the master falls back to backdrivability)
    st.hold_on_loss = true;
    st
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slave_rows() {
        let cfg = Loops::default();
        let reg = itasc::Pose::identity();
        let rows = |l: &[itasc::LoopSpec]| l.iter().map(|s| s.selection.count()).sum::<usize>();
        assert_eq!(rows(&loops(&cfg, &reg, true)), 17);
        assert_eq!(rows(&loops(&cfg, &reg, false)), 12);
    }
}
