//! The chart machinery of [`super`]: layers (lines, dashed lines, markers with error bars),
//! panels with linear or log axes, clipping to the box, log ticks, legend placement, rendering to
//! a PNG through a temporary file.

use super::FigureError;
use crate::plot::{ensure_font, tick, COLOURS};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Marker shapes, one per data group.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

pub(super) const MARKERS: [Marker; 4] = [
    Marker::Circle,
    Marker::Triangle,
    Marker::Square,
    Marker::Cross,
];

/// How a layer is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Style {
    Line,
    Dashed,
    /// Markers, with error bars where sx or sy > 0.
    Points(Marker),
}

/// One drawn layer: points (x, y, sigma_x, sigma_y).
pub(super) struct Layer {
    pub name: String,
    pub style: Style,
    pub colour: RGBColor,
    pub pts: Vec<[f64; 4]>,
}

impl Layer {
    pub fn curve(
        name: &str,
        style: Style,
        colour: RGBColor,
        pts: impl IntoIterator<Item = (f64, f64)>,
    ) -> Self {
        Self {
            name: name.into(),
            style,
            colour,
            pts: pts.into_iter().map(|(x, y)| [x, y, 0.0, 0.0]).collect(),
        }
    }

    /// The markers of data group `i` (its colour and marker shape).
    pub fn markers(name: &str, i: usize, pts: Vec<[f64; 4]>) -> Self {
        Self {
            name: name.into(),
            style: Style::Points(MARKERS[i % 4]),
            colour: colour(i),
            pts,
        }
    }

    /// The markers of data group `i` joined by an unlabelled line of colour `line`, drawn first.
    pub fn joined(name: &str, i: usize, pts: Vec<[f64; 4]>, line: RGBColor) -> [Self; 2] {
        [
            Self {
                name: String::new(),
                style: Style::Line,
                colour: line,
                pts: pts.clone(),
            },
            Self::markers(name, i, pts),
        ]
    }
}

/// (x, y) points as layer points without error bars.
pub(super) fn plain(pts: &[(f64, f64)]) -> Vec<[f64; 4]> {
    pts.iter().map(|&(x, y)| [x, y, 0.0, 0.0]).collect()
}

/// One chart.
pub(super) struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub legend: SeriesLabelPosition,
    pub layers: Vec<Layer>,
}

/// A range over the finite values (positive ones on a log axis), padded; None if there are none.
pub(super) fn auto_range(vals: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    Some(if log {
        let (lo, hi) = if hi / lo < 1.01 {
            (lo / 2.0, hi * 2.0)
        } else {
            (lo, hi)
        };
        (lo / 1.7, hi * 1.3)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    })
}

/// `n` + 1 points of `f` on [lo, hi] (geometric spacing if `log`).
pub(super) fn sample(
    f: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    n: usize,
    log: bool,
) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let x = if log {
                lo * (hi / lo).powf(s)
            } else {
                lo + (hi - lo) * s
            };
            (x, f(x))
        })
        .collect()
}

/// Clips a polyline to the panel's box (Liang-Barsky in axis coordinates, i.e. ln on log axes);
/// non-finite points (and non-positive ones on a log axis) break the line.
pub(super) fn clip(pts: &[[f64; 4]], p: &Panel) -> Vec<Vec<(f64, f64)>> {
    let fx = |v: f64| if p.log_x { v.ln() } else { v };
    let fy = |v: f64| if p.log_y { v.ln() } else { v };
    let gx = |v: f64| if p.log_x { v.exp() } else { v };
    let gy = |v: f64| if p.log_y { v.exp() } else { v };
    let (x0, x1, y0, y1) = (
        fx(p.x_range.0),
        fx(p.x_range.1),
        fy(p.y_range.0),
        fy(p.y_range.1),
    );
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        let (ax, ay, bx, by) = (fx(w[0][0]), fy(w[0][1]), fx(w[1][0]), fy(w[1][1]));
        let (dx, dy) = (bx - ax, by - ay);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut keep = [ax, ay, bx, by].iter().all(|v| v.is_finite());
        for (q, r) in [(-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)] {
            if !keep {
                break;
            }
            if q == 0.0 {
                keep = r >= 0.0;
            } else if q < 0.0 {
                t0 = t0.max(r / q);
            } else {
                t1 = t1.min(r / q);
            }
        }
        if !keep || t0 > t1 {
            if cur.len() > 1 {
                out.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        }
        let a = (gx(ax + t0 * dx), gy(ay + t0 * dy));
        let b = (gx(ax + t1 * dx), gy(ay + t1 * dy));
        if cur.is_empty() || t0 > 0.0 {
            if cur.len() > 1 {
                out.push(std::mem::take(&mut cur));
            }
            cur = vec![a];
        }
        cur.push(b);
        if t1 < 1.0 {
            out.push(std::mem::take(&mut cur));
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Draws the markers of one layer; returns the legend hook on the first call.
macro_rules! markers {
    ($ch:expr, $pts:expr, $name:expr, $col:expr, $m:expr) => {{
        let c = $col;
        let pts = $pts;
        let ann = match $m {
            Marker::Circle => {
                $ch.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?
            }
            Marker::Triangle => {
                $ch.draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 6, c.filled())))?
            }
            Marker::Square => $ch
                .draw_series(pts.iter().map(|&p| {
                    EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())
                }))?,
            Marker::Cross => {
                $ch.draw_series(pts.iter().map(|&p| Cross::new(p, 5, c.stroke_width(2))))?
            }
        };
        if !$name.is_empty() {
            let m = $m;
            ann.label($name.as_str())
                .legend(move |(x, y)| -> DynElement<'static, _, (i32, i32)> {
                    match m {
                        Marker::Circle => Circle::new((x + 9, y), 4, c.filled()).into_dyn(),
                        Marker::Triangle => {
                            TriangleMarker::new((x + 9, y), 6, c.filled()).into_dyn()
                        }
                        Marker::Square => {
                            Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], c.filled()).into_dyn()
                        }
                        Marker::Cross => Cross::new((x + 9, y), 5, c.stroke_width(2)).into_dyn(),
                    }
                });
        }
    }};
}

/// A tick value within rounding of zero on a linear axis (2.8e-17 from stepping -0.15 by 0.05)
/// shown as 0.
pub(super) fn snap(v: f64, range: (f64, f64), log: bool) -> f64 {
    if !log && v.abs() < 1e-9 * (range.1 - range.0).abs() {
        0.0
    } else {
        v
    }
}

macro_rules! draw_panel {
    ($area:expr, $p:expr, $xr:expr, $yr:expr) => {{
        let p = $p;
        let mut ch = ChartBuilder::on($area)
            .caption(&p.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d($xr, $yr)?;
        ch.configure_mesh()
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| tick(snap(*v, p.x_range, p.log_x), p.x_range, p.log_x))
            .y_label_formatter(&|v| tick(snap(*v, p.y_range, p.log_y), p.y_range, p.log_y))
            .x_desc(p.x_label.as_str())
            .y_desc(p.y_label.as_str())
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let (xr, yr) = (p.x_range, p.y_range);
        let inside = |x: f64, y: f64| x >= xr.0 && x <= xr.1 && y >= yr.0 && y <= yr.1;
        for l in &p.layers {
            let col = l.colour;
            match l.style {
                Style::Line | Style::Dashed => {
                    for (k, seg) in clip(&l.pts, p).into_iter().enumerate() {
                        let ann = if l.style == Style::Line {
                            ch.draw_series(LineSeries::new(seg, col.stroke_width(2)))?
                        } else {
                            ch.draw_series(DashedLineSeries::new(seg, 9, 6, col.stroke_width(2)))?
                        };
                        if k == 0 && !l.name.is_empty() {
                            let dashed = l.style == Style::Dashed;
                            ann.label(l.name.as_str()).legend(move |(x, y)| {
                                let w = if dashed { 8 } else { 20 };
                                PathElement::new(vec![(x, y), (x + w, y)], col.stroke_width(2))
                            });
                        }
                    }
                }
                Style::Points(m) => {
                    let pts: Vec<[f64; 4]> = l
                        .pts
                        .iter()
                        .copied()
                        .filter(|q| inside(q[0], q[1]))
                        .collect();
                    let bar = col.mix(0.8).stroke_width(1);
                    for q in &pts {
                        let (ylo, yhi) = ((q[1] - q[3]).max(yr.0), (q[1] + q[3]).min(yr.1));
                        let (xlo, xhi) = ((q[0] - q[2]).max(xr.0), (q[0] + q[2]).min(xr.1));
                        let cap_h = |x: f64, y: f64| {
                            EmptyElement::at((x, y)) + PathElement::new(vec![(-4, 0), (4, 0)], bar)
                        };
                        let cap_v = |x: f64, y: f64| {
                            EmptyElement::at((x, y)) + PathElement::new(vec![(0, -4), (0, 4)], bar)
                        };
                        if q[3] > 0.0 {
                            ch.draw_series([PathElement::new(
                                vec![(q[0], ylo), (q[0], yhi)],
                                bar,
                            )])?;
                            ch.draw_series([cap_h(q[0], ylo), cap_h(q[0], yhi)])?;
                        }
                        if q[2] > 0.0 {
                            ch.draw_series([PathElement::new(
                                vec![(xlo, q[1]), (xhi, q[1])],
                                bar,
                            )])?;
                            ch.draw_series([cap_v(xlo, q[1]), cap_v(xhi, q[1])])?;
                        }
                    }
                    let xy: Vec<(f64, f64)> = pts.iter().map(|q| (q[0], q[1])).collect();
                    markers!(ch, xy, l.name, col, m);
                }
            }
        }
        if p.layers.iter().any(|l| !l.name.is_empty()) {
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.mix(0.5))
                .label_font(("sans-serif", 15))
                .position(legend_corner(p, $area.dim_in_pixel()))
                .draw()?;
        }
    }};
}

/// The corner for the legend with the fewest drawn points under it (the panel's own choice on
/// ties), from the legend's estimated size in pixels on an area of `px` pixels.
pub(super) fn legend_corner(p: &Panel, px: (u32, u32)) -> SeriesLabelPosition {
    let named: Vec<&Layer> = p.layers.iter().filter(|l| !l.name.is_empty()).collect();
    let chars = named
        .iter()
        .map(|l| l.name.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let (pw, ph) = (
        (px.0 as f64 - 110.0).max(50.0),
        (px.1 as f64 - 110.0).max(50.0),
    );
    let (w, h) = (
        (chars * 8.5 + 50.0) / pw,
        (named.len() as f64 * 21.0 + 14.0) / ph,
    );
    let f = |v: f64, r: (f64, f64), log: bool| {
        if log {
            (v / r.0).ln() / (r.1 / r.0).ln()
        } else {
            (v - r.0) / (r.1 - r.0)
        }
    };
    let pts: Vec<(f64, f64)> = p
        .layers
        .iter()
        .flat_map(|l| l.pts.iter())
        .map(|q| (f(q[0], p.x_range, p.log_x), f(q[1], p.y_range, p.log_y)))
        .filter(|q| q.0.is_finite() && q.1.is_finite())
        .collect();
    use SeriesLabelPosition as S;
    let boxes = [
        (S::UpperRight, 1.0 - w, 1.0 - h),
        (S::UpperLeft, 0.0, 1.0 - h),
        (S::LowerRight, 1.0 - w, 0.0),
        (S::LowerLeft, 0.0, 0.0),
    ];
    let count = |x0: f64, y0: f64| {
        pts.iter()
            .filter(|q| {
                q.0 >= x0 - 0.02 && q.0 <= x0 + w + 0.02 && q.1 >= y0 - 0.02 && q.1 <= y0 + h + 0.02
            })
            .count()
    };
    let mut best = (p.legend.clone(), usize::MAX);
    for (pos, x0, y0) in boxes.iter().cloned() {
        let c = count(x0, y0) + if pos == p.legend { 0 } else { 1 };
        if c < best.1 || (c == best.1 && pos == p.legend) {
            best = (pos, c);
        }
    }
    best.0
}

/// Tick values of a log axis over `r`: labelled ones (`major`: 1, 2, 5 per decade over at most 2.5
/// decades, powers of ten up to 8 decades, every other power beyond) or the grid lines (1..9 per
/// decade).
pub(super) fn log_ticks(r: (f64, f64), major: bool) -> Vec<f64> {
    let decades = (r.1 / r.0).log10();
    let mantissas: &[f64] = match (major, decades) {
        (false, _) => &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        (true, d) if d <= 2.5 => &[1.0, 2.0, 5.0],
        _ => &[1.0],
    };
    let step = if major && decades > 8.0 { 2 } else { 1 };
    let (k0, k1) = (r.0.log10().floor() as i32, r.1.log10().ceil() as i32);
    let mut out = Vec::new();
    for k in (k0..=k1).filter(|k| (k - k0) % step == 0) {
        for m in mantissas {
            let v = m * 10f64.powi(k);
            if v >= r.0 && v <= r.1 {
                out.push(v);
            }
        }
    }
    out
}

fn draw_one<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let (x, y) = (p.x_range.0..p.x_range.1, p.y_range.0..p.y_range.1);
    let lx = || {
        x.clone()
            .log_scale()
            .with_key_points(log_ticks(p.x_range, true))
            .with_light_points(log_ticks(p.x_range, false))
    };
    let ly = || {
        y.clone()
            .log_scale()
            .with_key_points(log_ticks(p.y_range, true))
            .with_light_points(log_ticks(p.y_range, false))
    };
    match (p.log_x, p.log_y) {
        (false, false) => draw_panel!(area, p, x, y),
        (true, false) => draw_panel!(area, p, lx(), y),
        (false, true) => draw_panel!(area, p, x, ly()),
        (true, true) => draw_panel!(area, p, lx(), ly()),
    }
    Ok(())
}

/// Renders the panels side by side into `path` (size in pixels), through a temporary file.
pub(super) fn render(path: &Path, size: (u32, u32), panels: &[Panel]) -> Result<(), FigureError> {
    render_with(path, size, |root| {
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (a, p) in areas.iter().zip(panels) {
            draw_one(a, p)?;
        }
        Ok(())
    })
}

/// Renders `top` over `bottom` into `path`, the top panel taking `top_share` of the height.
pub(super) fn render_stacked(
    path: &Path,
    size: (u32, u32),
    top: &Panel,
    bottom: &Panel,
    top_share: f64,
) -> Result<(), FigureError> {
    render_with(path, size, |root| {
        let (a, b) = root.split_vertically((size.1 as f64 * top_share).round() as u32);
        draw_one(&a, top)?;
        draw_one(&b, bottom)
    })
}

/// A PNG of `size` pixels drawn by `draw` on a white canvas with the embedded font, written
/// through a temporary file and renamed into `path` (no half-drawn figure is ever left there).
pub(super) fn render_with(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), FigureError> {
    let name = path.display().to_string();
    if size.0 < 200 || size.1 < 150 {
        return Err(FigureError::TooSmall {
            path: name,
            w: size.0,
            h: size.1,
        });
    }
    ensure_font();
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("figure");
    let tmp = path.with_file_name(format!(".{stem}.tmp.png"));
    let run = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
        Ok(())
    };
    let fail = |message: String| FigureError::Draw {
        path: name.clone(),
        message,
    };
    run().map_err(|e| fail(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| fail(e.to_string()))
}

pub(super) fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

pub(super) const GREY: RGBColor = RGBColor(60, 60, 60);

/// Halfway to white.
pub(super) fn lighten(c: RGBColor) -> RGBColor {
    let h = |v: u8| ((v as u16 + 255) / 2) as u8;
    RGBColor(h(c.0), h(c.1), h(c.2))
}
