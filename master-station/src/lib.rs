//! The master station: loop b (backdrivability) always, loop a (teleoperation) when it is paired
//! with a slave. Stacked as 12 rows for 7 joints (equations.md §3).

use itasc::controller::Controller;
use itasc::model::ArmModel;
use itasc::solver::SolverConfig;
use nalgebra::DVector;
use protocol::Role;
use station::config::{Loops, StationArm};
use station::Station;

/// The master's constraint set. `teleop = false` is the paper's Fig. 4 (loop b only).
pub fn loops(cfg: &Loops, teleop: bool) -> Vec<itasc::LoopSpec> {
    let mut l = Vec::new();
    if teleop {
        l.push(cfg.loop_a());
    }
    l.push(cfg.loop_b());
    l
}

pub fn build(
    model: ArmModel,
    arm: &StationArm,
    kq: &[f64],
    cfg: &Loops,
    solver: SolverConfig,
    teleop: bool,
) -> Station {
    let controller =
        Controller { model, loops: loops(cfg, teleop), kq: DVector::from_column_slice(kq), solver, force_limit: None };
    Station::new(Role::Master, controller, DVector::from_column_slice(&arm.q0), arm.registration.pose())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn master_rows() {
        let cfg = Loops::default();
        let rows = |l: &[itasc::LoopSpec]| l.iter().map(|s| s.selection.count()).sum::<usize>();
        assert_eq!(rows(&loops(&cfg, true)), 12);
        assert_eq!(rows(&loops(&cfg, false)), 6);
    }
}
