//! fleet.png: each pair's pose age, teleop error, jitter and CPU, side by side (one point per
//! pair; a pair that stands out from the others is the one to look at).

use crate::plot::{panels, PlotError, Series};
use analysis::fleet::{FleetSummary, PairFigures};
use plotters::style::RGBColor;
use std::path::Path;

const BLUE: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREEN: RGBColor = RGBColor(44, 160, 44);

fn series(f: &FleetSummary, label: &str, color: RGBColor, get: impl Fn(&PairFigures) -> Option<f64>) -> Series {
    Series {
        label: label.into(),
        color,
        width: 0,
        points: f.pair.iter().filter_map(|p| get(p).map(|v| (p.pair as f64, v))).collect(),
    }
}

pub fn plot(f: &FleetSummary, path: &Path) -> Result<(), PlotError> {
    let all = vec![
        (
            format!("peer pose age (link delay {} ms)", f.link_delay_ms),
            "pair",
            "ms".to_string(),
            vec![
                series(f, "p50", BLUE, |p| Some(p.pose_age_us_p50 / 1e3)),
                series(f, "p99", ORANGE, |p| Some(p.pose_age_us_p99 / 1e3)),
                series(f, "max", GREEN, |p| Some(p.pose_age_us_max / 1e3)),
            ],
        ),
        (
            "teleop error, RMS".to_string(),
            "pair",
            "mm".to_string(),
            vec![
                series(f, "simulated tools", BLUE, |p| p.teleop_error_rms_m.map(|e| e * 1e3)),
                series(f, "real tools, time-aligned", ORANGE, |p| p.aligned_error_rms_m.map(|e| e * 1e3)),
            ],
        ),
        (
            "worst process period jitter p99".to_string(),
            "pair",
            "µs".to_string(),
            vec![series(f, "jitter p99", BLUE, |p| Some(p.jitter_us_p99))],
        ),
        (
            "CPU of the pair's four processes".to_string(),
            "pair",
            "cores".to_string(),
            vec![series(f, "cores", BLUE, |p| Some(p.cpu_cores))],
        ),
    ];
    let title = format!(
        "{} pairs, {} ({}), {} Hz: {}/{} stable",
        f.pairs, f.driver, f.scenario, f.rate_hz, f.pairs_stable, f.pairs
    );
    panels(path, &title, 2, &all)?;
    Ok(())
}
