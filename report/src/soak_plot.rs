//! soak.png: memory, step time, jitter and overruns per window, per process.

use crate::plot::{panels, PlotError, Series};
use analysis::soak::WindowRow;
use plotters::style::RGBColor;
use std::path::Path;

const COLORS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(255, 127, 14), RGBColor(44, 160, 44), RGBColor(214, 39, 40)];

pub fn plot(rows: &[WindowRow], path: &Path, title: &str) -> Result<(), PlotError> {
    let names = ["sim-arm-left", "sim-arm-right", "master", "slave"];
    let series = |f: fn(&WindowRow) -> f64| -> Vec<Series> {
        names
            .iter()
            .zip(COLORS)
            .map(|(n, c)| Series {
                label: n.to_string(),
                color: c,
                width: 2,
                points: rows.iter().filter(|r| r.process == *n).map(|r| (r.t / 60.0, f(r))).collect(),
            })
            .collect()
    };
    let all = vec![
        ("resident memory".to_string(), "time [min]", "RSS [MB]".to_string(), series(|r| r.rss_kb / 1024.0)),
        ("step time p50".to_string(), "time [min]", "µs".to_string(), series(|r| r.step_us_p50)),
        ("period jitter p99".to_string(), "time [min]", "µs".to_string(), series(|r| r.jitter_us_p99)),
        ("overruns per window".to_string(), "time [min]", "count".to_string(), series(|r| r.overruns)),
    ];
    panels(path, title, 2, &all)?;
    Ok(())
}
