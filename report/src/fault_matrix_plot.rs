//! faults.png of `teleop faults`: for each situation, rate and kind of fault, each fault's slave
//! motion (the slave arm's own record: its real tool's distance from where it was when the
//! fault began) against the time since it began, over the fault, with the bound.

use crate::plot::{PlotError, Series, PALETTE, VF};
use std::path::Path;

/// One fault's curve: its panel (situation and rate), its label, (s since start, mm) points, and
/// its bound (mm).
pub struct Curve {
    pub panel: String,
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub bound_mm: f64,
}

pub fn plot(curves: &[Curve], path: &Path) -> Result<(), PlotError> {
    let mut names: Vec<&str> = curves.iter().map(|c| c.panel.as_str()).collect();
    names.dedup();
    let mut panels = Vec::new();
    for name in names {
        let mine: Vec<&Curve> = curves.iter().filter(|c| c.panel == name).collect();
        let x1 = mine.iter().flat_map(|c| c.points.last().map(|p| p.0)).fold(1.0, f64::max);
        let mut series: Vec<Series> = mine
            .iter()
            .enumerate()
            .map(|(i, c)| Series {
                label: c.label.clone(),
                color: PALETTE[i % PALETTE.len()],
                width: if i < PALETTE.len() { 2 } else { 1 },
                points: c.points.clone(),
            })
            .collect();
        let bound = mine.first().map_or(5.0, |c| c.bound_mm);
        series.push(Series {
            label: format!("bound {bound} mm"),
            color: VF,
            width: 1,
            points: vec![(0.0, bound), (x1, bound)],
        });
        panels.push((
            name.to_string(),
            "time since the fault began [s]",
            "slave real tool from its start [mm]".to_string(),
            series,
        ));
    }
    if panels.is_empty() {
        return Ok(());
    }
    let title =
        "fault matrix: the slave's real tool (its arm's record) from where it was as each fault began, over the fault";
    crate::plot::panels(path, title, 2, &panels)
}
