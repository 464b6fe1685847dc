//! forces_estimated.png: each station's force estimates against the arm simulator's true force,
//! per axis, in the teleoperation frame: at the master the operator's hand, at the slave the
//! object; the paper's quasi-static estimate (`west_torque`) and the momentum observer's
//! (`west_obs`). The truth is the simulator's, which a real robot does not have.

use crate::plot::{panels, PlotError, Series, MR, SR, VF};
use analysis::series::v3_if;
use setup::config::TeleopConfig;
use station::config::Frame;
use station::trace::Trace;
use std::path::Path;

/// The plot, when the trace has the observer's columns (else nothing is written).
pub fn plot(tr: &Trace, cfg: &TeleopConfig, path: &Path, title: &str) -> Result<bool, PlotError> {
    let t = tr.col("t");
    let in_tele = |reg: &Frame, name: &str| {
        let r = reg.pose().r.inverse();
        v3_if(tr, name).map(|v| v.into_iter().map(|f| r * f).collect::<Vec<_>>())
    };
    let mut stations = Vec::new();
    for (who, p, truth, reg) in
        [("master", "m", "m_hand", &cfg.master.registration), ("slave", "s", "s_contact", &cfg.slave.registration)]
    {
        let (Some(qs), Some(obs)) = (v3_if(tr, &format!("{p}_west_torque")), v3_if(tr, &format!("{p}_west_obs")))
        else {
            continue;
        };
        stations.push((who, in_tele(reg, truth), qs, obs));
    }
    if stations.is_empty() {
        return Ok(false);
    }
    let line = |label: &str, color, width, xs: &[nalgebra::Vector3<f64>], i: usize| Series {
        label: label.into(),
        color,
        width,
        points: t.iter().zip(xs).map(|(t, v)| (*t, v[i])).collect(),
    };
    let mut all = Vec::new();
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        for (who, truth, qs, obs) in &stations {
            let mut s = Vec::new();
            if let Some(truth) = truth {
                s.push(line("truth (simulator)", VF, 5, truth, i));
            }
            s.push(line("quasi-static Ko J (q - qr)", SR, 2, qs, i));
            s.push(line("momentum observer", MR, 2, obs, i));
            let what = if *who == "master" { "hand" } else { "object" };
            all.push((format!("{who}: {what} force {a}"), "time [s]", format!("f{a} [N], teleoperation frame"), s));
        }
    }
    panels(path, title, stations.len(), &all)?;
    Ok(true)
}
