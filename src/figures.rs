//! The figures of the letter and of the model checks, as PNG files (plotters, bitmap backend, the
//! embedded DejaVu font of [`crate::plot`]): the scaled VDF against the Gaussian, the 2D
//! Coulomb-Langevin x-marginal and the Laplace density (Figs. 2, 3), D against T with the fits and
//! the Langevin prediction (Fig. 4), time series (K per cycle, T(t)), and simulated densities
//! against exact ones.
//!
//! Every function takes plain data and writes one PNG of the stated size (atomically: a temporary
//! file, then a rename); errors are typed ([`FigureError`]) and nothing prints.
// Library API for `granvdf reproduce`; the `fit` command uses only part of it.
#![allow(dead_code)]

use crate::fit::{langevin_spatial_diffusion, power_model, sqrt_model, Point};
use crate::plot::{ensure_font, short, COLOURS};
use granvdf_langevin::exact::Stationary;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Default sizes in pixels (width, height).
pub const VDF_SIZE: (u32, u32) = (900, 650);
/// Two panels side by side.
pub const DIFFUSION_SIZE: (u32, u32) = (1500, 640);
pub const TIMESERIES_SIZE: (u32, u32) = (900, 520);
pub const DENSITY_SIZE: (u32, u32) = (900, 650);

/// Errors while drawing a figure.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("{0}: nothing to draw (every series is empty or has no finite point); pass some data")]
    Empty(String),
    #[error("{path}: the figure must be at least 200 x 150 pixels, got {w} x {h}")]
    TooSmall { path: String, w: u32, h: u32 },
    #[error("drawing {path}: {message}")]
    Draw { path: String, message: String },
}

/// The standard normal density exp(-c^2/2)/sqrt(2 pi): the Gaussian VDF in scaled units c = v/sqrt(T/m).
pub fn gaussian_scaled(c: f64) -> f64 {
    (-0.5 * c * c).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// The x-marginal of the 2D Coulomb-Langevin P_st in scaled units c = u_x / sqrt(T/m):
/// (a^2/pi) |c| K_1(a |c|) with a = sqrt(3), since <u_x^2> = (d+1)/a^2 = 3/a^2 must be 1.
pub fn k1_marginal_scaled(c: f64) -> f64 {
    Stationary::new(2, 3f64.sqrt(), 1.0).expect("a = sqrt(3) > 0").component_pdf(c)
}

/// The Laplace density of unit variance, exp(-sqrt(2) |c|) / sqrt(2) (flatness 6).
pub fn laplace_scaled(c: f64) -> f64 {
    (-(2f64.sqrt()) * c.abs()).exp() / 2f64.sqrt()
}

/// Marker shapes, one per data group.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

const MARKERS: [Marker; 4] = [Marker::Circle, Marker::Triangle, Marker::Square, Marker::Cross];

/// How a layer is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Style {
    Line,
    Dashed,
    /// Markers, with error bars where sx or sy > 0.
    Points(Marker),
}

/// One drawn layer: points (x, y, sigma_x, sigma_y).
struct Layer {
    name: String,
    style: Style,
    colour: RGBColor,
    pts: Vec<[f64; 4]>,
}

impl Layer {
    fn curve(name: &str, style: Style, colour: RGBColor, pts: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self { name: name.into(), style, colour, pts: pts.into_iter().map(|(x, y)| [x, y, 0.0, 0.0]).collect() }
    }
}

/// One chart.
struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    log_x: bool,
    log_y: bool,
    x_range: (f64, f64),
    y_range: (f64, f64),
    legend: SeriesLabelPosition,
    layers: Vec<Layer>,
}

/// A range over the finite values (positive ones on a log axis), padded; None if there are none.
fn auto_range(vals: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    Some(if log {
        let (lo, hi) = if hi / lo < 1.01 { (lo / 2.0, hi * 2.0) } else { (lo, hi) };
        (lo / 1.3, hi * 1.3)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    })
}

/// `n` + 1 points of `f` on [lo, hi] (geometric spacing if `log`).
fn sample(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize, log: bool) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            let x = if log { lo * (hi / lo).powf(s) } else { lo + (hi - lo) * s };
            (x, f(x))
        })
        .collect()
}

/// Clips a polyline to the panel's box (Liang-Barsky in axis coordinates, i.e. ln on log axes);
/// non-finite points (and non-positive ones on a log axis) break the line.
fn clip(pts: &[[f64; 4]], p: &Panel) -> Vec<Vec<(f64, f64)>> {
    let fx = |v: f64| if p.log_x { v.ln() } else { v };
    let fy = |v: f64| if p.log_y { v.ln() } else { v };
    let gx = |v: f64| if p.log_x { v.exp() } else { v };
    let gy = |v: f64| if p.log_y { v.exp() } else { v };
    let (x0, x1, y0, y1) = (fx(p.x_range.0), fx(p.x_range.1), fy(p.y_range.0), fy(p.y_range.1));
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
            Marker::Circle => $ch.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?,
            Marker::Triangle => $ch.draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 6, c.filled())))?,
            Marker::Square => $ch.draw_series(pts.iter().map(|&p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], c.filled())))?,
            Marker::Cross => $ch.draw_series(pts.iter().map(|&p| Cross::new(p, 5, c.stroke_width(2))))?,
        };
        if !$name.is_empty() {
            let m = $m;
            ann.label($name.as_str()).legend(move |(x, y)| -> DynElement<'static, _, (i32, i32)> {
                match m {
                    Marker::Circle => Circle::new((x + 9, y), 4, c.filled()).into_dyn(),
                    Marker::Triangle => TriangleMarker::new((x + 9, y), 6, c.filled()).into_dyn(),
                    Marker::Square => Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], c.filled()).into_dyn(),
                    Marker::Cross => Cross::new((x + 9, y), 5, c.stroke_width(2)).into_dyn(),
                }
            });
        }
    }};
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
            .x_label_formatter(&|v| short(*v))
            .y_label_formatter(&|v| short(*v))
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
                    let pts: Vec<[f64; 4]> = l.pts.iter().copied().filter(|q| inside(q[0], q[1])).collect();
                    let bar = col.mix(0.8).stroke_width(1);
                    for q in &pts {
                        let (ylo, yhi) = ((q[1] - q[3]).max(yr.0), (q[1] + q[3]).min(yr.1));
                        let (xlo, xhi) = ((q[0] - q[2]).max(xr.0), (q[0] + q[2]).min(xr.1));
                        let cap_h = |x: f64, y: f64| EmptyElement::at((x, y)) + PathElement::new(vec![(-4, 0), (4, 0)], bar);
                        let cap_v = |x: f64, y: f64| EmptyElement::at((x, y)) + PathElement::new(vec![(0, -4), (0, 4)], bar);
                        if q[3] > 0.0 {
                            ch.draw_series([PathElement::new(vec![(q[0], ylo), (q[0], yhi)], bar)])?;
                            ch.draw_series([cap_h(q[0], ylo), cap_h(q[0], yhi)])?;
                        }
                        if q[2] > 0.0 {
                            ch.draw_series([PathElement::new(vec![(xlo, q[1]), (xhi, q[1])], bar)])?;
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
fn legend_corner(p: &Panel, px: (u32, u32)) -> SeriesLabelPosition {
    let named: Vec<&Layer> = p.layers.iter().filter(|l| !l.name.is_empty()).collect();
    let chars = named.iter().map(|l| l.name.chars().count()).max().unwrap_or(0) as f64;
    let (pw, ph) = ((px.0 as f64 - 110.0).max(50.0), (px.1 as f64 - 110.0).max(50.0));
    let (w, h) = ((chars * 8.5 + 50.0) / pw, (named.len() as f64 * 21.0 + 14.0) / ph);
    let f = |v: f64, r: (f64, f64), log: bool| if log { (v / r.0).ln() / (r.1 / r.0).ln() } else { (v - r.0) / (r.1 - r.0) };
    let pts: Vec<(f64, f64)> = p.layers.iter().flat_map(|l| l.pts.iter()).map(|q| (f(q[0], p.x_range, p.log_x), f(q[1], p.y_range, p.log_y))).filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
    use SeriesLabelPosition as S;
    let boxes = [(S::UpperRight, 1.0 - w, 1.0 - h), (S::UpperLeft, 0.0, 1.0 - h), (S::LowerRight, 1.0 - w, 0.0), (S::LowerLeft, 0.0, 0.0)];
    let count = |x0: f64, y0: f64| pts.iter().filter(|q| q.0 >= x0 - 0.02 && q.0 <= x0 + w + 0.02 && q.1 >= y0 - 0.02 && q.1 <= y0 + h + 0.02).count();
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
fn log_ticks(r: (f64, f64), major: bool) -> Vec<f64> {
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

fn draw_one<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let (x, y) = (p.x_range.0..p.x_range.1, p.y_range.0..p.y_range.1);
    let lx = || x.clone().log_scale().with_key_points(log_ticks(p.x_range, true)).with_light_points(log_ticks(p.x_range, false));
    let ly = || y.clone().log_scale().with_key_points(log_ticks(p.y_range, true)).with_light_points(log_ticks(p.y_range, false));
    match (p.log_x, p.log_y) {
        (false, false) => draw_panel!(area, p, x, y),
        (true, false) => draw_panel!(area, p, lx(), y),
        (false, true) => draw_panel!(area, p, x, ly()),
        (true, true) => draw_panel!(area, p, lx(), ly()),
    }
    Ok(())
}

/// Renders the panels side by side into `path` (size in pixels), through a temporary file.
fn render(path: &Path, size: (u32, u32), panels: &[Panel]) -> Result<(), FigureError> {
    let name = path.display().to_string();
    if size.0 < 200 || size.1 < 150 {
        return Err(FigureError::TooSmall { path: name, w: size.0, h: size.1 });
    }
    ensure_font();
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("figure");
    let tmp = path.with_file_name(format!(".{stem}.tmp.png"));
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (a, p) in areas.iter().zip(panels) {
            draw_one(a, p)?;
        }
        root.present()?;
        Ok(())
    };
    let fail = |message: String| FigureError::Draw { path: name.clone(), message };
    draw().map_err(|e| fail(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| fail(e.to_string()))
}

fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

const GREY: RGBColor = RGBColor(60, 60, 60);

/// Halfway to white.
fn lighten(c: RGBColor) -> RGBColor {
    let h = |v: u8| ((v as u16 + 255) / 2) as u8;
    RGBColor(h(c.0), h(c.1), h(c.2))
}

/// Which reference densities [`fig_vdf`] draws over the data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VdfOverlays {
    /// The Gaussian exp(-c^2/2)/sqrt(2 pi).
    pub gaussian: bool,
    /// The Coulomb-Langevin 2D x-marginal (3/pi) |c| K_1(sqrt(3) |c|) (SPEC section 4).
    pub k1: bool,
    /// The unit-variance Laplace density (what a 1D exponential would give).
    pub laplace: bool,
}

impl Default for VdfOverlays {
    fn default() -> Self {
        Self { gaussian: true, k1: true, laplace: false }
    }
}

/// The scaled horizontal VDF (letter's Figs. 2, 3): each series is (label, [(c, density)]) with
/// c = v_x / sqrt(T/m) and the density of c (integral 1), on a log-y axis, with the chosen
/// reference densities. Size in pixels; [`VDF_SIZE`] is the default.
pub fn fig_vdf(path: &Path, title: &str, series: &[(String, Vec<(f64, f64)>)], overlays: &VdfOverlays, size: (u32, u32)) -> Result<(), FigureError> {
    let data = || series.iter().flat_map(|s| s.1.iter().copied()).filter(|p| p.0.is_finite() && p.1 > 0.0 && p.1.is_finite());
    let cmax = data().map(|p| p.0.abs()).fold(0.0, f64::max);
    let (ylo, yhi) = auto_range(data().map(|p| p.1), true).ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    let x_range = (-cmax.max(1.0) * 1.05, cmax.max(1.0) * 1.05);
    let y_range = (ylo, yhi.max(0.5) * 3.0);
    let mut layers: Vec<Layer> = series
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| Layer { name: name.clone(), style: Style::Points(MARKERS[i % 4]), colour: colour(i), pts: pts.iter().map(|&(x, y)| [x, y, 0.0, 0.0]).collect() })
        .collect();
    let grid = |f: fn(f64) -> f64| sample(f, x_range.0, x_range.1, 600, false);
    if overlays.gaussian {
        layers.push(Layer::curve("Gaussian", Style::Line, GREY, grid(gaussian_scaled)));
    }
    if overlays.k1 {
        layers.push(Layer::curve("Langevin 2D: (3/π)|c| K₁(√3 |c|)", Style::Line, RGBColor(200, 30, 30), grid(k1_marginal_scaled)));
    }
    if overlays.laplace {
        layers.push(Layer::curve("Laplace: e^(-√2|c|)/√2", Style::Dashed, RGBColor(90, 90, 200), grid(laplace_scaled)));
    }
    let p = Panel {
        title: title.into(),
        x_label: "c = v_x / √(T/m)".into(),
        y_label: "probability density of c".into(),
        log_x: false,
        log_y: true,
        x_range,
        y_range,
        legend: SeriesLabelPosition::UpperRight,
        layers,
    };
    render(path, size, &[p])
}

/// The curves [`fig_diffusion`] draws over the points (parameters as fitted; None to omit).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiffusionCurves {
    /// D = a sqrt(T) + b: [a, b].
    pub sqrt_fit: Option<[f64; 2]>,
    /// D = a T^b + c: [a, b, c].
    pub power_fit: Option<[f64; 3]>,
    /// The letter's D = 0.0735 T^0.452 - 0.0078 and D = 0.0744 sqrt(T) - 0.0054, dashed.
    pub letter: bool,
    /// gamma (g) of the Langevin spatial D_x = 10.5 (T/3m)^(3/2) / gamma drawn in panel (b)
    /// (also at the letter's 0.129 if `letter`).
    pub langevin_gamma: Option<f64>,
    /// Mass m of the Langevin relation (1 in the SPEC's units).
    pub mass: f64,
}

/// "+ 0.0012" or "- 0.0012".
fn signed(v: f64) -> String {
    format!("{} {:.4}", if v < 0.0 { '-' } else { '+' }, v.abs())
}

fn diffusion_layers(points: &[Point], log: bool) -> Vec<Layer> {
    let mut groups: Vec<&str> = Vec::new();
    for p in points {
        if !groups.contains(&p.group.as_str()) {
            groups.push(&p.group);
        }
    }
    groups
        .iter()
        .enumerate()
        .map(|(i, g)| Layer {
            name: if g.is_empty() { "DEM".into() } else { format!("DEM {g}") },
            style: Style::Points(MARKERS[i % 4]),
            colour: colour(i),
            pts: points.iter().filter(|p| p.group == *g && (!log || p.d > 0.0)).map(|p| [p.t, p.d, p.t_err, p.d_err]).collect(),
        })
        .collect()
}

/// D against T with error bars per group (letter's Fig. 4): panel (a) linear axes with the fits
/// and the letter's curves; panel (b) log-log with the Langevin model's own spatial diffusion at
/// the fitted gamma. T in m g d, D in d^(1/2) g^(3/2). [`DIFFUSION_SIZE`] is the default size.
pub fn fig_diffusion(path: &Path, points: &[Point], curves: &DiffusionCurves, size: (u32, u32)) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let ok: Vec<Point> = points.iter().filter(|p| p.t.is_finite() && p.d.is_finite() && p.t > 0.0).cloned().collect();
    let tmax = ok.iter().map(|p| p.t + p.t_err.max(0.0)).fold(0.0, f64::max);
    if ok.is_empty() {
        return Err(empty());
    }
    let x_range = (0.0, tmax * 1.08);
    let (d0, d1) = auto_range(ok.iter().flat_map(|p| [p.d - p.d_err.max(0.0), p.d + p.d_err.max(0.0)]), false).ok_or_else(empty)?;
    let y_range = (d0.min(0.0), d1 + 0.15 * (d1 - d0.min(0.0)));
    let lin = |f: &dyn Fn(f64) -> f64| sample(f, 0.0, x_range.1, 400, false);
    let mut a = diffusion_layers(&ok, false);
    if let Some(q) = curves.sqrt_fit {
        a.push(Layer::curve(&format!("fit: {:.4} √T {}", q[0], signed(q[1])), Style::Line, RGBColor(0, 0, 0), lin(&|t| sqrt_model(&q, t))));
    }
    if let Some(q) = curves.power_fit {
        a.push(Layer::curve(&format!("fit: {:.4} T^{:.3} {}", q[0], q[1], signed(q[2])), Style::Line, colour(4), lin(&|t| power_model(&q, t))));
    }
    if curves.letter {
        let (pw, sq) = ([0.0735, 0.452, -0.0078], [0.0744, -0.0054]);
        a.push(Layer::curve("letter: 0.0735 T^0.452 - 0.0078", Style::Dashed, colour(3), lin(&|t| power_model(&pw, t))));
        a.push(Layer::curve("letter: 0.0744 √T - 0.0054", Style::Dashed, GREY, lin(&|t| sqrt_model(&sq, t))));
    }
    let pa = Panel {
        title: "(a) D against T".into(),
        x_label: "T  (m g d)".into(),
        y_label: "D  (d^1/2 g^3/2)".into(),
        log_x: false,
        log_y: false,
        x_range,
        y_range,
        legend: SeriesLabelPosition::UpperLeft,
        layers: a,
    };
    let pb = diffusion_log_panel(&ok, curves, path)?;
    render(path, size, &[pa, pb])
}

/// Panel (b) of [`fig_diffusion`]: log-log, data, the sqrt fit and the Langevin D_x(T).
fn diffusion_log_panel(ok: &[Point], curves: &DiffusionCurves, path: &Path) -> Result<Panel, FigureError> {
    let (t0, t1) = auto_range(ok.iter().map(|p| p.t), true).ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    let logc = |f: &dyn Fn(f64) -> f64| sample(f, t0, t1, 200, true);
    let mut b = diffusion_layers(ok, true);
    let mut ys: Vec<f64> = ok.iter().map(|p| p.d).collect();
    let m = if curves.mass > 0.0 { curves.mass } else { 1.0 };
    let mut gammas: Vec<(String, f64, Style)> = Vec::new();
    if let Some(g) = curves.langevin_gamma {
        gammas.push((format!("Langevin D_x, γ = {g:.3} g (fit)"), g, Style::Line));
    }
    if curves.letter {
        gammas.push(("Langevin D_x, γ = 0.129 g (letter)".into(), 0.129, Style::Dashed));
    }
    if let Some(q) = curves.sqrt_fit {
        b.push(Layer::curve("fit: a √T + b", Style::Line, RGBColor(0, 0, 0), logc(&|t| sqrt_model(&q, t))));
    }
    for (k, (name, g, st)) in gammas.into_iter().enumerate() {
        let c = logc(&|t| langevin_spatial_diffusion(t, g, m));
        ys.extend(c.iter().map(|p| p.1));
        b.push(Layer::curve(&name, st, [RGBColor(200, 30, 30), RGBColor(230, 120, 120)][k], c));
    }
    let (y0, y1) = auto_range(ys.into_iter(), true).ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    Ok(Panel {
        title: "(b) measured D and the Langevin model's spatial D_x".into(),
        x_label: "T  (m g d)".into(),
        y_label: "D  (d^1/2 g^3/2)".into(),
        log_x: true,
        log_y: true,
        x_range: (t0, t1),
        y_range: (y0, y1 * 8.0),
        legend: SeriesLabelPosition::UpperLeft,
        layers: b,
    })
}

/// Time series with error bars (K per cycle, T(t), ...): each series is (label, [(t, y, y_err)]),
/// with optional dashed horizontal references (label, y), e.g. K = 3 (Gaussian) and 6 (Laplace).
/// Linear axes; [`TIMESERIES_SIZE`] is the default size.
pub fn fig_timeseries(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64, f64)>)],
    hlines: &[(String, f64)],
    size: (u32, u32),
) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let all = || series.iter().flat_map(|s| s.1.iter().copied()).filter(|p| p.0.is_finite() && p.1.is_finite());
    let x_range = auto_range(all().map(|p| p.0), false).ok_or_else(empty)?;
    let ys = all().flat_map(|p| [p.1 - p.2.max(0.0), p.1 + p.2.max(0.0)]).chain(hlines.iter().map(|h| h.1));
    let (y0, y1) = auto_range(ys, false).ok_or_else(empty)?;
    let y_range = (y0, y1 + 0.3 * (y1 - y0));
    let mut layers: Vec<Layer> = Vec::new();
    for (i, (name, pts)) in series.iter().enumerate() {
        let q: Vec<[f64; 4]> = pts.iter().map(|&(t, y, e)| [t, y, 0.0, e.max(0.0)]).collect();
        layers.push(Layer { name: String::new(), style: Style::Line, colour: lighten(colour(i)), pts: q.clone() });
        layers.push(Layer { name: name.clone(), style: Style::Points(MARKERS[i % 4]), colour: colour(i), pts: q });
    }
    for (k, (name, y)) in hlines.iter().enumerate() {
        layers.push(Layer::curve(name, Style::Dashed, [GREY, RGBColor(150, 150, 150)][k % 2], [(x_range.0, *y), (x_range.1, *y)]));
    }
    let p = Panel {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        log_x: false,
        log_y: false,
        x_range,
        y_range,
        legend: SeriesLabelPosition::UpperRight,
        layers,
    };
    render(path, size, &[p])
}

/// Simulated densities (histograms of a Langevin ensemble, Fokker-Planck solutions), each
/// (label, [(u, density)]) as markers, against exact densities (label, [(u, density)]) as lines, on
/// a log-y axis (log-x too if `log_x`). The y range follows the simulated data. Use
/// [`exact_curve`] to tabulate P_st. [`DENSITY_SIZE`] is the default size.
#[allow(clippy::too_many_arguments)]
pub fn fig_density_vs_exact(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    samples: &[(String, Vec<(f64, f64)>)],
    exact: &[(String, Vec<(f64, f64)>)],
    log_x: bool,
    size: (u32, u32),
) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let data = || samples.iter().flat_map(|s| s.1.iter().copied()).filter(|p| p.1 > 0.0 && p.1.is_finite() && (!log_x || p.0 > 0.0));
    let x_range = auto_range(data().map(|p| p.0), log_x).ok_or_else(empty)?;
    let (y0, y1) = auto_range(data().map(|p| p.1), true).ok_or_else(empty)?;
    let ex_max = exact.iter().flat_map(|s| s.1.iter()).filter(|p| p.0 >= x_range.0 && p.0 <= x_range.1).map(|p| p.1).fold(0.0, f64::max);
    let y_range = (y0, y1.max(ex_max) * 4.0);
    let mut layers: Vec<Layer> = samples
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| Layer { name: name.clone(), style: Style::Points(MARKERS[i % 4]), colour: colour(i), pts: pts.iter().map(|&(x, y)| [x, y, 0.0, 0.0]).collect() })
        .collect();
    for (k, (name, pts)) in exact.iter().enumerate() {
        let st = if k == 0 { Style::Line } else { Style::Dashed };
        layers.push(Layer::curve(name, st, [RGBColor(0, 0, 0), RGBColor(200, 30, 30), GREY][k % 3], pts.iter().copied()));
    }
    let p = Panel {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        log_x,
        log_y: true,
        x_range,
        y_range,
        legend: SeriesLabelPosition::UpperRight,
        layers,
    };
    render(path, size, &[p])
}

/// Tabulates `f` at `n` + 1 points on [lo, hi] (geometric spacing if `log`), e.g. P_st for
/// [`fig_density_vs_exact`].
pub fn exact_curve(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize, log: bool) -> Vec<(f64, f64)> {
    sample(f, lo, hi, n.max(1), log)
}

#[cfg(test)]
#[path = "figures_tests.rs"]
mod tests;
