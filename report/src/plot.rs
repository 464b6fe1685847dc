//! PNG plots of a run, like the paper's Figs. 4-6: tool positions of m.r., m.s., s.s., s.r. (and
//! v.f.) per axis over time, and the forces the joint controllers exert at master and slave
//! (slave sign inverted). Plus the admittance and stiffness checks.

use plotters::prelude::*;
use station::trace::Trace;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn font() {
    FONT.call_once(|| {
        // the font ships inside the binary (dejavu crate), so plots need no system fonts
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// A plot that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("plot: {0}")]
pub struct PlotError(pub String);

macro_rules! ok {
    ($e:expr) => {
        $e.map_err(|e| PlotError(e.to_string()))?
    };
}

/// One named series for a panel.
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    /// Line width; 0 draws a cross at each point instead.
    pub width: u32,
    pub points: Vec<(f64, f64)>,
}

fn bounds(series: &[Series]) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for (x, y) in s.points.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
    }
    if !x0.is_finite() {
        return (0.0, 1.0, -1.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.08).max(1e-4);
    (x0, x1.max(x0 + 1e-9), y0 - pad, y1 + pad)
}

/// Draw a grid of panels; each panel is (title, x label, y label, series).
pub fn panels(
    path: &Path,
    title: &str,
    cols: usize,
    panels: &[(String, &str, String, Vec<Series>)],
) -> Result<(), PlotError> {
    font();
    let rows = panels.len().div_ceil(cols);
    let root = BitMapBackend::new(path, (900 * cols as u32, 380 * rows as u32 + 50)).into_drawing_area();
    ok!(root.fill(&WHITE));
    let (head, body) = root.split_vertically(50);
    ok!(head.titled(title, ("sans-serif", 26)));
    let areas = body.split_evenly((rows, cols));
    for (area, (ptitle, xl, yl, series)) in areas.iter().zip(panels) {
        let (x0, x1, y0, y1) = bounds(series);
        let mut chart = ok!(ChartBuilder::on(area)
            .caption(ptitle, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1));
        ok!(chart.configure_mesh().x_desc(*xl).y_desc(yl.as_str()).label_style(("sans-serif", 15)).draw());
        for s in series {
            let style = ShapeStyle::from(&s.color).stroke_width(s.width);
            let pts: Vec<(f64, f64)> =
                s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
            let c = s.color;
            if s.width == 0 {
                // width 0: markers only (a cross per point)
                ok!(chart.draw_series(pts.iter().map(|p| Cross::new(*p, 9, ShapeStyle::from(&c).stroke_width(3)))))
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Cross::new((x + 12, y), 6, ShapeStyle::from(&c).stroke_width(2)));
                continue;
            }
            ok!(chart.draw_series(LineSeries::new(pts, style))).label(s.label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], ShapeStyle::from(&c).stroke_width(3))
            });
        }
        ok!(chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw());
    }
    ok!(root.present());
    Ok(())
}

pub const MR: RGBColor = RGBColor(31, 119, 180);
pub const MS: RGBColor = RGBColor(23, 190, 207);
pub const SS: RGBColor = RGBColor(255, 127, 14);
pub const SR: RGBColor = RGBColor(214, 39, 40);
pub const VF: RGBColor = RGBColor(150, 150, 150);

/// Colours for a panel's many series (a sweep's, a fault matrix's), in order.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
];

pub fn series(tr: &Trace, col: &str, label: &str, color: RGBColor, sign: f64) -> Series {
    let t = tr.col("t");
    let v = tr.col(col);
    Series { label: label.into(), color, width: 2, points: t.into_iter().zip(v).map(|(a, b)| (a, b * sign)).collect() }
}

/// The paper-style figure: positions per axis (left) and controller forces per axis (right).
/// `fixture` gives the v.f. line's (y, z) in the teleoperation frame.
pub fn experiment(tr: &Trace, path: &Path, title: &str, fixture: Option<[f64; 3]>) -> Result<(), PlotError> {
    let has_slave = tr.has("s_real_x");
    let t = tr.col("t");
    let mut all = Vec::new();
    for (i, a) in ["x", "y", "z"].iter().enumerate() {
        let mut pos = vec![
            series(tr, &format!("m_real_{a}"), "m.r.", MR, 1.0),
            series(tr, &format!("m_sim_{a}"), "m.s.", MS, 1.0),
        ];
        if has_slave {
            pos.push(series(tr, &format!("s_sim_{a}"), "s.s.", SS, 1.0));
            pos.push(series(tr, &format!("s_real_{a}"), "s.r.", SR, 1.0));
        }
        if let (Some(f), true) = (fixture, i > 0) {
            pos.push(Series {
                label: "v.f.".into(),
                color: VF,
                width: 5,
                points: vec![(t[0], f[i]), (*t.last().unwrap_or(&0.0), f[i])],
            });
        }
        let mut force = vec![series(tr, &format!("m_force_{a}"), "master", MR, 1.0)];
        if has_slave {
            force.push(series(tr, &format!("s_force_{a}"), "slave (inverted)", SR, -1.0));
        }
        all.push((format!("position {a}"), "time [s]", format!("{a} [m], teleoperation frame"), pos));
        all.push((format!("force {a}"), "time [s]", format!("f{a} [N] at the tool"), force));
    }
    panels(path, title, 2, &all)
}
