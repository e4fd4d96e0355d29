//! Shared plotting helpers (plotters, bitmap PNG): x-y charts with lines and markers, linear or
//! logarithmic axes, with the embedded DejaVu Sans font so that no system font is needed.

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The embedded font, registered once as "sans-serif".
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Registers the embedded font with plotters (idempotent).
pub fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded at build time; failure would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(dead_code)]
pub enum Mark {
    /// A polyline.
    Line,
    /// Circles at the points.
    Points,
    /// Both.
    LinePoints,
}

/// One data series of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// The points (non-finite ones, and non-positive ones on a log axis, are skipped).
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub mark: Mark,
}

/// A chart: title, axis labels, scales.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
}

/// The colour cycle of every chart (matplotlib's first six).
pub const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn usable(p: &(f64, f64), c: &Chart) -> bool {
    p.0.is_finite() && p.1.is_finite() && (!c.log_x || p.0 > 0.0) && (!c.log_y || p.1 > 0.0)
}

fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    if log {
        (lo / 1.25, hi * 1.25)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12);
        (lo - pad, hi + pad)
    }
}

/// A compact tick label: 3 significant digits, scientific outside [1e-3, 1e4).
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

macro_rules! draw_chart {
    ($area:expr, $chart:expr, $series:expr, $xr:expr, $yr:expr) => {{
        let mut ch = ChartBuilder::on($area)
            .caption(&$chart.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d($xr, $yr)?;
        ch.configure_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
            .x_desc($chart.x_label.as_str())
            .y_desc($chart.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()?;
        for (i, s) in $series.iter().enumerate() {
            let col = COLOURS[i % COLOURS.len()];
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| usable(p, $chart)).collect();
            if matches!(s.mark, Mark::Line | Mark::LinePoints) {
                ch.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
            }
            if matches!(s.mark, Mark::Points | Mark::LinePoints) {
                let a = ch.draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
                if s.mark == Mark::Points {
                    a.label(s.name.as_str()).legend(move |(x, y)| Circle::new((x + 9, y), 3, col.filled()));
                }
            }
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }};
}

/// Draws one chart into `area`.
pub fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, chart: &Chart, series: &[Series]) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    ensure_font();
    let all = || series.iter().flat_map(|s| s.points.iter().copied()).filter(|p| usable(p, chart));
    let (x0, x1) = range(all().map(|p| p.0), chart.log_x);
    let (y0, y1) = range(all().map(|p| p.1), chart.log_y);
    match (chart.log_x, chart.log_y) {
        (false, false) => draw_chart!(area, chart, series, x0..x1, y0..y1),
        (true, false) => draw_chart!(area, chart, series, (x0..x1).log_scale(), y0..y1),
        (false, true) => draw_chart!(area, chart, series, x0..x1, (y0..y1).log_scale()),
        (true, true) => draw_chart!(area, chart, series, (x0..x1).log_scale(), (y0..y1).log_scale()),
    }
    Ok(())
}

/// Writes a PNG with the given charts side by side (each `width` x `height` pixels).
pub fn write_png(path: &Path, width: u32, height: u32, charts: &[(Chart, Vec<Series>)]) -> Result<(), Box<dyn std::error::Error>> {
    let n = charts.len().max(1) as u32;
    let root = BitMapBackend::new(path, (width * n, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let areas = root.split_evenly((1, n as usize));
    for (area, (chart, series)) in areas.iter().zip(charts) {
        draw(area, chart, series)?;
    }
    root.present()?;
    Ok(())
}
