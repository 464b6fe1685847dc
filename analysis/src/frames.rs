//! The slave's traced positions in the master's teleoperation frame: through the registration
//! and the motion scale between the two frames (`teleop.registration`, `teleop.scale`), less the
//! master's clutch offset at that row (`m_offset_*`). Every figure that compares the two
//! stations (teleop error, separation, the coupling spring, eq. 20's gap, the plots) compares
//! them here, so that a scaled, rotated or re-clutched pair is judged as the operator sees it.

use crate::series::v3;
use nalgebra::Vector3;
use setup::config::TeleopConfig;
use station::mapping::Mapping;
use station::trace::Trace;

/// `prefix` (`s_sim`, `s_real`) in the master's frame, row by row.
pub fn slave_in_master(tr: &Trace, cfg: &TeleopConfig, prefix: &str) -> Vec<Vector3<f64>> {
    let map = Mapping::of(&cfg.teleop);
    let offset = tr.has("m_offset_x").then(|| v3(tr, "m_offset"));
    v3(tr, prefix)
        .into_iter()
        .enumerate()
        .map(|(k, p)| map.slave_to_master(&p) - offset.as_ref().map_or(Vector3::zeros(), |o| o[k]))
        .collect()
}

/// Whether the mapping is the identity and no clutch offset was ever taken (the slave's columns
/// are then already in the master's frame).
pub fn identity(tr: &Trace, cfg: &TeleopConfig) -> bool {
    let map = Mapping::of(&cfg.teleop);
    let offset = tr.has("m_offset_x")
        && ["x", "y", "z"].iter().any(|a| tr.col(&format!("m_offset_{a}")).iter().any(|v| *v != 0.0));
    map.scale == 1.0
        && map.registration.p == Vector3::zeros()
        && map.registration.r == nalgebra::Rotation3::identity()
        && !offset
}

/// A copy of `tr` with the slave's positions (`s_sim_*`, `s_real_*`) in the master's frame, for
/// plots that draw the four tools on one axis.
pub fn for_plots(tr: &Trace, cfg: &TeleopConfig) -> Trace {
    let mut out = tr.clone();
    for prefix in ["s_sim", "s_real"] {
        if !tr.has(&format!("{prefix}_x")) {
            continue;
        }
        let p = slave_in_master(tr, cfg, prefix);
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            let c = tr.index(&format!("{prefix}_{a}")).expect("checked");
            for (row, v) in out.rows.iter_mut().zip(&p) {
                row[c] = v[i];
            }
        }
    }
    out
}
