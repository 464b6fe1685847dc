//! faults.png (and clutch.png): what each fault did, drawn.

use crate::plot::{PlotError, Series, SR, SS, VF};
use analysis::faults::{self, Fault};
use station::trace::Trace;
use station::Supervision;
use std::path::Path;

/// faults.png: for each fault, the slave's real tool distance from its start point, and the
/// slave's simulated tool speed against the cap, from 2 s before to 6 s after.
pub fn plot(tr: &Trace, slave: &Trace, faults: &[Fault], sup: &Supervision, path: &Path) -> Result<(), PlotError> {
    let t = tr.col("t");
    let Some(tool) = analysis::series::v3_if(tr, "s_tool") else { return Ok(()) };
    let sim_speed = faults::speeds(slave, "s_sim", 10);
    let mut panels = Vec::new();
    for f in faults {
        let (a, b) = (f.start_s - 2.0, f.end_s + sup.ramp_s + 4.0);
        let Some(k0) = t.iter().position(|v| *v >= f.start_s) else { continue };
        let ks: Vec<usize> = (1..t.len()).filter(|k| t[*k] >= a && t[*k] <= b && t[*k] > t[*k - 1]).collect();
        let dist = ks.iter().map(|k| (t[*k], (tool[*k] - tool[k0]).norm() * 1000.0)).collect();
        let speed = sim_speed.iter().copied().filter(|(ts, _)| *ts >= a && *ts <= b).collect();
        let window = vec![(f.start_s, 0.0), (f.start_s, 1.0), (f.end_s, 1.0), (f.end_s, 0.0)];
        panels.push((
            format!("{}: s.r. tool moved (mm), fault window in grey", f.kind),
            "time [s]",
            "distance from the start [mm]".to_string(),
            vec![
                Series { label: "s.r.".into(), color: SR, width: 2, points: dist },
                Series { label: "fault (1 mm)".into(), color: VF, width: 1, points: window },
            ],
        ));
        let cap = vec![(a, sup.ramp_max_speed), (b, sup.ramp_max_speed)];
        panels.push((
            format!("{}: s.s. tool speed", f.kind),
            "time [s]",
            "speed [m/s]".to_string(),
            vec![
                Series { label: "s.s.".into(), color: SS, width: 2, points: speed },
                Series { label: "re-engagement cap".into(), color: VF, width: 1, points: cap },
            ],
        ));
    }
    if panels.is_empty() {
        return Ok(());
    }
    crate::plot::panels(path, "faults: slave real tool motion and re-engagement speed", 2, &panels)
}
