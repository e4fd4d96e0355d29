//! The figures of the letter and of the model checks, as PNG files (plotters, bitmap backend, the
//! embedded DejaVu font of [`crate::plot`]): the scaled VDF against the Gaussian, the 2D
//! Coulomb-Langevin x-marginal and the Laplace density (Figs. 2, 3), D against T with the fits and
//! the Langevin prediction (Fig. 4), time series (K per cycle, T(t)), and simulated densities
//! against exact ones.
//!
//! Every function takes plain data and writes one PNG of the stated size (atomically: a temporary
//! file, then a rename); errors are typed ([`FigureError`]) and nothing prints.
// Library API for `granvdf reproduce`; the `fit` command uses only part of it.

use crate::fit::{langevin_spatial_diffusion, power_model, sqrt_model, Point};
use plotters::prelude::*;
use std::path::Path;

/// Default sizes in pixels (width, height).
pub const VDF_SIZE: (u32, u32) = (900, 650);
/// Two panels side by side.
pub const DIFFUSION_SIZE: (u32, u32) = (1500, 640);
pub const TIMESERIES_SIZE: (u32, u32) = (900, 520);
pub const DENSITY_SIZE: (u32, u32) = (900, 650);

/// A labelled series of (x, y) points.
pub type Series = (String, Vec<(f64, f64)>);

/// A labelled series of (t, y, y_err) points.
pub type ErrSeries = (String, Vec<(f64, f64, f64)>);

/// A group of runs' curves: (label, one [(x, y)] per run), for [`fig_runs_by_group`].
pub type RunGroup = (String, Vec<Vec<(f64, f64)>>);

/// The colour of the Langevin model's curves: brown, outside the data's colour cycle
/// ([`crate::plot::COLOURS`]), so that no run is drawn in the model's colour.
pub const MODEL: RGBColor = RGBColor(140, 70, 20);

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

/// The Laplace density of unit variance, exp(-sqrt(2) |c|) / sqrt(2) (flatness 6).
pub fn laplace_scaled(c: f64) -> f64 {
    (-(2f64.sqrt()) * c.abs()).exp() / 2f64.sqrt()
}

mod panel;
use panel::*;

/// Which reference densities [`fig_vdf`] draws over the data.
#[derive(Clone, Copy, Debug)]
pub struct VdfOverlays {
    /// The Gaussian exp(-c^2/2)/sqrt(2 pi).
    pub gaussian: bool,
    /// The Coulomb-Langevin 2D x-marginal (3/pi) |c| K_1(sqrt(3) |c|), handed in by the caller
    /// ([`crate::fit::k1_marginal_scaled`] in [`VdfOverlays::letter`]).
    pub k1: Option<fn(f64) -> f64>,
    /// The unit-variance Laplace density (what a 1D exponential would give).
    pub laplace: bool,
    /// What the error bars are, for the y label ("counting error"; seeds pooled: "standard
    /// error over seeds").
    pub bars: &'static str,
}

impl VdfOverlays {
    /// The letter's figures: the Gaussian and the model's K_1 marginal.
    pub fn letter() -> Self {
        Self {
            gaussian: true,
            k1: Some(crate::fit::k1_marginal_scaled),
            laplace: false,
            bars: "counting error",
        }
    }
}

/// The scaled horizontal VDF (letter's Figs. 2, 3): each series is (label, [(c, density, error)])
/// with c = v_x / sqrt(T/m) and the density of c (integral 1), on a log-y axis, the errors as bars
/// (0: none), with the chosen reference densities. Size in pixels; [`VDF_SIZE`] is the default.
pub fn fig_vdf(
    path: &Path,
    title: &str,
    series: &[ErrSeries],
    overlays: &VdfOverlays,
    size: (u32, u32),
) -> Result<(), FigureError> {
    let data = || {
        series
            .iter()
            .flat_map(|s| s.1.iter().map(|p| (p.0, p.1)))
            .filter(|p| p.0.is_finite() && p.1 > 0.0 && p.1.is_finite())
    };
    let barred = series.iter().any(|s| s.1.iter().any(|p| p.2 > 0.0));
    let cmax = data().map(|p| p.0.abs()).fold(0.0, f64::max);
    let (ylo, yhi) = auto_range(data().map(|p| p.1), true)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    let x_range = (-cmax.max(1.0) * 1.05, cmax.max(1.0) * 1.05);
    let y_range = (ylo, yhi.max(0.5) * 3.0);
    let mut layers: Vec<Layer> = series
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| {
            Layer::markers(name, i, pts.iter().map(|p| [p.0, p.1, 0.0, p.2]).collect())
        })
        .collect();
    let grid = |f: fn(f64) -> f64| sample(f, x_range.0, x_range.1, 600, false);
    if overlays.gaussian {
        layers.push(Layer::curve(
            "Gaussian",
            Style::Line,
            GREY,
            grid(gaussian_scaled),
        ));
    }
    if let Some(k1) = overlays.k1 {
        layers.push(Layer::curve(
            "Langevin 2D: (3/π)|c| K₁(√3 |c|)",
            Style::Line,
            MODEL,
            grid(k1),
        ));
    }
    if overlays.laplace {
        layers.push(Layer::curve(
            "Laplace: e^(-√2|c|)/√2",
            Style::Dashed,
            RGBColor(120, 120, 120),
            grid(laplace_scaled),
        ));
    }
    let p = Panel {
        title: title.into(),
        x_label: "c = v_x / √(T/m)".into(),
        y_label: if barred {
            format!("probability density of c (bars: {})", overlays.bars)
        } else {
            "probability density of c".into()
        },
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
    /// Mass m of the Langevin relation (1 in granvdf's units).
    pub mass: f64,
    /// Legend label of the sqrt(T) fit (default "fit").
    pub fit_label: String,
    /// What leads each group's legend label: None for "DEM" (the reproduction's runs), Some("")
    /// for the group names alone (a user's own table, `granvdf fit`).
    pub data_prefix: Option<String>,
}

impl DiffusionCurves {
    fn fit_name(&self) -> &str {
        if self.fit_label.is_empty() {
            "fit"
        } else {
            &self.fit_label
        }
    }
}

/// "+ 0.0012" or "- 0.0012".
fn signed(v: f64) -> String {
    format!("{} {:.4}", if v < 0.0 { '-' } else { '+' }, v.abs())
}

fn diffusion_layers(points: &[Point], log: bool, prefix: Option<&str>) -> Vec<Layer> {
    let prefix = prefix.unwrap_or("DEM");
    let mut groups: Vec<&str> = Vec::new();
    for p in points {
        if !groups.contains(&p.group.as_str()) {
            groups.push(&p.group);
        }
    }
    groups
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let name = match (prefix.is_empty(), g.is_empty()) {
                (true, true) => "data".to_string(),
                (true, false) => g.to_string(),
                (false, true) => prefix.to_string(),
                (false, false) => format!("{prefix} {g}"),
            };
            Layer::markers(
                &name,
                i,
                points
                    .iter()
                    .filter(|p| p.group == *g && (!log || p.d > 0.0))
                    .map(|p| [p.t, p.d, p.t_err, p.d_err])
                    .collect(),
            )
        })
        .collect()
}

/// D against T with error bars per group (letter's Fig. 4): panel (a) linear axes with the fits
/// and the letter's curves; panel (b) log-log with the Langevin model's own spatial diffusion at
/// the fitted gamma. T in m g d, D in d^(1/2) g^(3/2). [`DIFFUSION_SIZE`] is the default size.
pub fn fig_diffusion(
    path: &Path,
    points: &[Point],
    curves: &DiffusionCurves,
    size: (u32, u32),
) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let ok: Vec<Point> = points
        .iter()
        .filter(|p| p.t.is_finite() && p.d.is_finite() && p.t > 0.0)
        .cloned()
        .collect();
    let tmax = ok
        .iter()
        .map(|p| p.t + p.t_err.max(0.0))
        .fold(0.0, f64::max);
    if ok.is_empty() {
        return Err(empty());
    }
    let x_range = (0.0, tmax * 1.08);
    let (d0, d1) = auto_range(
        ok.iter()
            .flat_map(|p| [p.d - p.d_err.max(0.0), p.d + p.d_err.max(0.0)]),
        false,
    )
    .ok_or_else(empty)?;
    let y_range = (d0.min(0.0), d1 + 0.15 * (d1 - d0.min(0.0)));
    let lin = |f: &dyn Fn(f64) -> f64| sample(f, 0.0, x_range.1, 400, false);
    let mut a = diffusion_layers(&ok, false, curves.data_prefix.as_deref());
    if let Some(q) = curves.sqrt_fit {
        a.push(Layer::curve(
            &format!("{}: {:.4} √T {}", curves.fit_name(), q[0], signed(q[1])),
            Style::Line,
            RGBColor(0, 0, 0),
            lin(&|t| sqrt_model(&q, t)),
        ));
    }
    if let Some(q) = curves.power_fit {
        a.push(Layer::curve(
            &format!("fit: {:.4} T^{:.3} {}", q[0], q[1], signed(q[2])),
            Style::Line,
            RGBColor(90, 60, 150),
            lin(&|t| power_model(&q, t)),
        ));
    }
    if curves.letter {
        let (pw, sq) = (
            crate::study::letter::LETTER.power_fit,
            crate::study::letter::LETTER.sqrt_fit,
        );
        a.push(Layer::curve(
            "letter: 0.0735 T^0.452 - 0.0078",
            Style::Dashed,
            RGBColor(70, 70, 70),
            lin(&|t| power_model(&pw, t)),
        ));
        a.push(Layer::curve(
            "letter: 0.0744 √T - 0.0054",
            Style::Dashed,
            GREY,
            lin(&|t| sqrt_model(&sq, t)),
        ));
    }
    let pa = Panel {
        title: "(a) D against T".into(),
        x_label: "T  (m g d)".into(),
        y_label: "D  (d^3/2 g^1/2)".into(),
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
fn diffusion_log_panel(
    ok: &[Point],
    curves: &DiffusionCurves,
    path: &Path,
) -> Result<Panel, FigureError> {
    let (t0, t1) = auto_range(ok.iter().map(|p| p.t), true)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    let logc = |f: &dyn Fn(f64) -> f64| sample(f, t0, t1, 200, true);
    let mut b = diffusion_layers(ok, true, curves.data_prefix.as_deref());
    let mut ys: Vec<f64> = ok.iter().map(|p| p.d).collect();
    let m = if curves.mass > 0.0 { curves.mass } else { 1.0 };
    let mut gammas: Vec<(String, f64, Style)> = Vec::new();
    if let Some(g) = curves.langevin_gamma {
        gammas.push((format!("Langevin D_x, γ = {g:.3} g (fit)"), g, Style::Line));
    }
    if curves.letter {
        gammas.push((
            "Langevin D_x, γ = 0.129 g (letter)".into(),
            0.129,
            Style::Dashed,
        ));
    }
    if let Some(q) = curves.sqrt_fit {
        b.push(Layer::curve(
            &format!("{}: a √T + b", curves.fit_name()),
            Style::Line,
            RGBColor(0, 0, 0),
            logc(&|t| sqrt_model(&q, t)),
        ));
    }
    for (k, (name, g, st)) in gammas.into_iter().enumerate() {
        let c = logc(&|t| langevin_spatial_diffusion(t, g, m));
        ys.extend(c.iter().map(|p| p.1));
        b.push(Layer::curve(&name, st, [MODEL, lighten(MODEL)][k], c));
    }
    let (y0, y1) = auto_range(ys.into_iter(), true)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    Ok(Panel {
        title: "(b) measured D and the Langevin model's spatial D_x".into(),
        x_label: "T  (m g d)".into(),
        y_label: "D  (d^3/2 g^1/2)".into(),
        log_x: true,
        log_y: true,
        x_range: (t0, t1),
        y_range: (y0, y1 * 8.0),
        legend: SeriesLabelPosition::UpperLeft,
        layers: b,
    })
}

/// Series with error bars against a time or a parameter (K per cycle, T(t), K against a sweep
/// option): each series is (label, [(x, y, y_err)]), markers joined by light lines, with optional
/// dashed horizontal references (label, y), e.g. K = 3 (Gaussian) and 6 (Laplace). Linear x; y
/// linear or logarithmic (`log_y`: points and error bar ends that are not positive are left
/// out). [`TIMESERIES_SIZE`] is the default size.
#[allow(clippy::too_many_arguments)]
pub fn fig_timeseries(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[ErrSeries],
    hlines: &[(String, f64)],
    log_y: bool,
    size: (u32, u32),
) -> Result<(), FigureError> {
    let labels = [title, x_label, y_label];
    let p = series_panel(labels, series, &[], hlines, log_y)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    render(path, size, &[p])
}

/// [`fig_timeseries`] with fitted or reference curves beside the series, drawn as dashed black
/// and grey lines with markers (labels: title, x, y; linear axes).
pub fn fig_series_with_fits(
    path: &Path,
    labels: [&str; 3],
    series: &[ErrSeries],
    fits: &[ErrSeries],
    hlines: &[(String, f64)],
    size: (u32, u32),
) -> Result<(), FigureError> {
    let p = series_panel(labels, series, fits, hlines, false)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    render(path, size, &[p])
}

/// The panel of [`fig_timeseries`] (labels: title, x, y), with reference curves drawn as dashed
/// black and grey lines with markers; None when no point is finite.
fn series_panel(
    labels: [&str; 3],
    series: &[ErrSeries],
    references: &[ErrSeries],
    hlines: &[(String, f64)],
    log_y: bool,
) -> Option<Panel> {
    let all = || {
        series
            .iter()
            .chain(references)
            .flat_map(|s| s.1.iter().copied())
            .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0))
    };
    let x_range = auto_range(all().map(|p| p.0), false)?;
    let ys = all()
        .flat_map(|p| [p.1 - p.2.max(0.0), p.1 + p.2.max(0.0)])
        .chain(hlines.iter().map(|h| h.1));
    let y_data = auto_range(ys, log_y)?;
    let kept = |pts: &[(f64, f64, f64)]| -> Vec<[f64; 4]> {
        pts.iter()
            .filter(|p| !log_y || p.1 > 0.0)
            .map(|&(t, y, e)| [t, y, 0.0, e.max(0.0)])
            .collect()
    };
    let mut layers: Vec<Layer> = Vec::new();
    for (i, (name, pts)) in series.iter().enumerate() {
        layers.extend(Layer::joined(name, i, kept(pts), lighten(colour(i))));
    }
    for (k, (name, pts)) in references.iter().enumerate() {
        let ink = [RGBColor(0, 0, 0), RGBColor(120, 120, 120)][k % 2];
        let q = kept(pts);
        layers.push(Layer::curve(
            "",
            Style::Dashed,
            ink,
            q.iter().map(|p| (p[0], p[1])),
        ));
        layers.push(Layer {
            name: name.clone(),
            style: Style::Points(MARKERS[(k + 2) % 4]),
            colour: ink,
            pts: q,
        });
    }
    Some(lined_panel(labels, layers, x_range, y_data, hlines, log_y))
}

/// A linear-x panel of `layers` over `x_range`, with room above the data range `y_data` for
/// the legend and the dashed grey horizontal references (label, y) drawn last.
fn lined_panel(
    labels: [&str; 3],
    mut layers: Vec<Layer>,
    x_range: (f64, f64),
    (y0, y1): (f64, f64),
    hlines: &[(String, f64)],
    log_y: bool,
) -> Panel {
    let y_range = if log_y {
        (y0, y1 * 3.0)
    } else {
        (y0, y1 + 0.3 * (y1 - y0))
    };
    for (k, (name, y)) in hlines.iter().enumerate() {
        layers.push(Layer::curve(
            name,
            Style::Dashed,
            [GREY, RGBColor(150, 150, 150)][k % 2],
            [(x_range.0, *y), (x_range.1, *y)],
        ));
    }
    Panel {
        title: labels[0].into(),
        x_label: labels[1].into(),
        y_label: labels[2].into(),
        log_x: false,
        log_y,
        x_range,
        y_range,
        legend: SeriesLabelPosition::UpperRight,
        layers,
    }
}

/// What [`fig_sweep`] draws: a sweep's series against an option, reference curves (the letter's
/// values) in black and grey so that no series shares their colour, and optionally each series
/// over its reference in a lower panel.
pub struct SweepFigure<'a> {
    /// Title, x label and y label of the upper panel.
    pub labels: [&'a str; 3],
    pub series: &'a [ErrSeries],
    pub references: &'a [ErrSeries],
    pub hlines: &'a [(String, f64)],
    pub log_y: bool,
    /// One entry per series (same order, so the same colour): y over its reference at the same
    /// x, with the error scaled alike; empty for a series without a reference. No lower panel
    /// when every entry is empty.
    pub ratio: &'a [Vec<(f64, f64, f64)>],
    /// The lower panel's y label.
    pub ratio_label: &'a str,
}

/// A sweep plot (`granvdf sweep plot`): the series of [`SweepFigure`] with error bars; with
/// ratios, a lower panel (a third of the height) of each ratio around 1 with dashed lines at
/// 0.95 and 1.05, where differences of a few per cent that a log axis hides are read.
pub fn fig_sweep(path: &Path, f: &SweepFigure, size: (u32, u32)) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let top =
        series_panel(f.labels, f.series, f.references, f.hlines, f.log_y).ok_or_else(empty)?;
    if f.ratio.iter().all(|r| r.is_empty()) {
        return render(path, size, &[top]);
    }
    let finite = |p: &&(f64, f64, f64)| p.1.is_finite() && p.2.is_finite();
    let vals = f.ratio.iter().flatten().filter(finite);
    let (y0, y1) = ratio_range(vals.map(|p| (p.1, p.2))).ok_or_else(empty)?;
    let mut clipped = false;
    let mut layers: Vec<Layer> = Vec::new();
    for (i, r) in f.ratio.iter().enumerate() {
        // a ratio beyond the panel (a dead bed's K over the letter's, say) sits on its edge,
        // without its error bar, so that the per-cent differences keep the panel
        let q: Vec<[f64; 4]> = r
            .iter()
            .filter(finite)
            .map(|&(x, y, e)| {
                if y < y0 || y > y1 {
                    clipped = true;
                    [x, y.clamp(y0, y1), 0.0, 0.0]
                } else {
                    [x, y, 0.0, e]
                }
            })
            .collect();
        layers.extend(Layer::joined("", i, q, lighten(colour(i))));
    }
    let x = top.x_range;
    layers.push(Layer::curve(
        "",
        Style::Line,
        GREY,
        [(x.0, 1.0), (x.1, 1.0)],
    ));
    for (k, y) in [0.95, 1.05].into_iter().enumerate() {
        let name = match (k, clipped) {
            (0, false) => "reference ± 5 %",
            (0, true) => "reference ± 5 % (points beyond the axis: on its edge)",
            _ => "",
        };
        layers.push(Layer::curve(
            name,
            Style::Dashed,
            GREY,
            [(x.0, y), (x.1, y)],
        ));
    }
    let bottom = Panel {
        title: String::new(),
        x_label: f.labels[1].into(),
        y_label: f.ratio_label.into(),
        log_x: false,
        log_y: false,
        x_range: x,
        y_range: (y0, y1 + 0.15 * (y1 - y0)),
        legend: SeriesLabelPosition::UpperRight,
        layers,
    };
    let top = Panel {
        x_label: String::new(),
        ..top
    };
    render_stacked(path, size, &top, &bottom, 0.64)
}

/// The lower panel's range: the ratios with their errors and 0.9-1.1, padded, but never beyond
/// [`RATIO_LIMITS`], where per-cent differences would vanish beside one far ratio.
fn ratio_range(vals: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64)> {
    let ys = vals.flat_map(|(y, e)| [y - e, y + e]).chain([0.9, 1.1]);
    let (y0, y1) = auto_range(ys, false)?;
    Some((y0.max(RATIO_LIMITS.0), y1.min(RATIO_LIMITS.1)))
}

/// The widest range of a ratio panel.
const RATIO_LIMITS: (f64, f64) = (0.5, 1.5);

/// Many runs' curves against a time, one colour per group (solid for the first six groups,
/// dashed for the next six) and one legend entry per group: each group is (label, its runs'
/// [(x, y)]). Dashed grey horizontal references (label, y). Linear x; y linear or logarithmic
/// (`log_y`: values that are not positive are left out).
#[allow(clippy::too_many_arguments)]
pub fn fig_runs_by_group(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[RunGroup],
    hlines: &[(String, f64)],
    log_y: bool,
    size: (u32, u32),
) -> Result<(), FigureError> {
    let empty = || FigureError::Empty(path.display().to_string());
    let keep = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0);
    let all = || {
        groups
            .iter()
            .flat_map(|g| g.1.iter().flatten())
            .filter(keep)
    };
    let x_range = auto_range(all().map(|p| p.0), false).ok_or_else(empty)?;
    let ys = all().map(|p| p.1).chain(hlines.iter().map(|h| h.1));
    let y_data = auto_range(ys, log_y).ok_or_else(empty)?;
    let mut layers: Vec<Layer> = Vec::new();
    for (g, (name, runs)) in groups.iter().enumerate() {
        let style = if (g / crate::plot::COLOURS.len()).is_multiple_of(2) {
            Style::Line
        } else {
            Style::Dashed
        };
        for (k, run) in runs.iter().enumerate() {
            let label = if k == 0 { name.as_str() } else { "" };
            let pts = run.iter().filter(keep).copied();
            layers.push(Layer::curve(label, style, colour(g), pts));
        }
    }
    let labels = [title, x_label, y_label];
    let p = lined_panel(labels, layers, x_range, y_data, hlines, log_y);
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
    let data = || {
        samples
            .iter()
            .flat_map(|s| s.1.iter().copied())
            .filter(|p| p.1 > 0.0 && p.1.is_finite() && (!log_x || p.0 > 0.0))
    };
    let x_range = auto_range(data().map(|p| p.0), log_x).ok_or_else(empty)?;
    let (y0, y1) = auto_range(data().map(|p| p.1), true).ok_or_else(empty)?;
    let ex_max = exact
        .iter()
        .flat_map(|s| s.1.iter())
        .filter(|p| p.0 >= x_range.0 && p.0 <= x_range.1)
        .map(|p| p.1)
        .fold(0.0, f64::max);
    let y_range = (y0, y1.max(ex_max) * 4.0);
    let mut layers: Vec<Layer> = samples
        .iter()
        .enumerate()
        .map(|(i, (name, pts))| Layer::markers(name, i, plain(pts)))
        .collect();
    for (k, (name, pts)) in exact.iter().enumerate() {
        let st = if k == 0 { Style::Line } else { Style::Dashed };
        layers.push(Layer::curve(
            name,
            st,
            [RGBColor(0, 0, 0), RGBColor(200, 30, 30), GREY][k % 3],
            pts.iter().copied(),
        ));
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

/// One panel of [`fig_loglog_panels`]: curves drawn as lines with markers, references as dashed
/// lines, each (label, [(x, y)]).
pub struct LogLogPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
    pub references: Vec<(String, Vec<(f64, f64)>)>,
}

/// Panels side by side on log-log axes (error and cost against the step size, say), each
/// `panel_size` pixels; points that are not positive are left out.
pub fn fig_loglog_panels(
    path: &Path,
    panels: &[LogLogPanel],
    panel_size: (u32, u32),
) -> Result<(), FigureError> {
    let positive: Vec<Vec<(f64, f64)>> = panels
        .iter()
        .map(|lp| {
            let pts = lp
                .curves
                .iter()
                .chain(&lp.references)
                .flat_map(|c| c.1.iter().copied());
            pts.filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
                .collect()
        })
        .collect();
    // A panel with no finite positive point (no scheme reached a target, say) is drawn empty,
    // on the x range of the others, with a note in its title; only all panels empty is an error.
    let shared_x = auto_range(positive.iter().flatten().map(|p| p.0), true)
        .ok_or_else(|| FigureError::Empty(path.display().to_string()))?;
    let mut out = Vec::new();
    for (lp, pts) in panels.iter().zip(&positive) {
        let x_range = auto_range(pts.iter().map(|p| p.0), true).unwrap_or(shared_x);
        let y_range = auto_range(pts.iter().map(|p| p.1), true).unwrap_or((1.0, 10.0));
        let title = if pts.is_empty() {
            format!("{} (no finite point)", lp.title)
        } else {
            lp.title.clone()
        };
        let mut layers = Vec::new();
        for (i, (name, pts)) in lp.curves.iter().enumerate() {
            layers.extend(Layer::joined(name, i, plain(pts), colour(i)));
        }
        for (name, pts) in &lp.references {
            layers.push(Layer::curve(name, Style::Dashed, GREY, pts.iter().copied()));
        }
        out.push(Panel {
            title,
            x_label: lp.x_label.clone(),
            y_label: lp.y_label.clone(),
            log_x: true,
            log_y: true,
            x_range,
            y_range,
            legend: SeriesLabelPosition::UpperLeft,
            layers,
        });
    }
    render(path, (panel_size.0 * out.len() as u32, panel_size.1), &out)
}

/// Tabulates `f` at `n` + 1 points on [lo, hi] (geometric spacing if `log`), e.g. P_st for
/// [`fig_density_vs_exact`].
pub fn exact_curve(
    f: impl Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    n: usize,
    log: bool,
) -> Vec<(f64, f64)> {
    sample(f, lo, hi, n.max(1), log)
}

#[cfg(test)]
mod tests;

/// Density maps side by side (letter's free cooling: clusters grow): each map is (label, cells
/// per side, cell density / mean, x fastest), on one colour scale from 0 (white) to 3 x the mean
/// (black), the mean in mid grey-blue.
pub fn fig_density_maps(
    path: &Path,
    title: &str,
    maps: &[(String, usize, Vec<f64>)],
) -> Result<(), FigureError> {
    if maps.is_empty() || maps.iter().any(|m| m.1 == 0 || m.2.len() != m.1 * m.1) {
        return Err(FigureError::Empty(path.display().to_string()));
    }
    let size = (300 * maps.len() as u32 + 40, 380);
    let colour = |d: f64| {
        let t = (d / 3.0).clamp(0.0, 1.0);
        // white -> steel blue -> near black
        let (r, g, b) = if t < 0.5 {
            let u = t / 0.5;
            (
                255.0 - u * (255.0 - 70.0),
                255.0 - u * (255.0 - 110.0),
                255.0 - u * (255.0 - 170.0),
            )
        } else {
            let u = (t - 0.5) / 0.5;
            (70.0 - u * 60.0, 110.0 - u * 100.0, 170.0 - u * 140.0)
        };
        RGBColor(r as u8, g as u8, b as u8)
    };
    panel::render_with(path, size, |root| {
        let root = root.titled(title, ("sans-serif", 18))?;
        let areas = root.split_evenly((1, maps.len()));
        for (a, (label, m, d)) in areas.iter().zip(maps) {
            let mut c = ChartBuilder::on(a)
                .caption(label, ("sans-serif", 15))
                .margin(12)
                .x_label_area_size(22)
                .y_label_area_size(28)
                .build_cartesian_2d(0.0..*m as f64, 0.0..*m as f64)?;
            c.configure_mesh()
                .disable_mesh()
                .x_labels(3)
                .y_labels(3)
                .label_style(("sans-serif", 12))
                .draw()?;
            c.draw_series((0..m * m).map(|k| {
                let (i, j) = ((k % m) as f64, (k / m) as f64);
                Rectangle::new([(i, j), (i + 1.0, j + 1.0)], colour(d[k]).filled())
            }))?;
        }
        Ok(())
    })
}

/// Spheres seen from the side: (x, z, radius) of each, d.
pub type Discs = Vec<(f64, f64, f64)>;

/// Side views of a bed, one panel per (label, [(x, z, radius)]), stacked: x over [0, lx], z from
/// the plate (0) to above the highest sphere, the spheres drawn as discs to scale (the panels'
/// height follows the aspect of the bed, 1400 pixels for lx).
pub fn fig_side_view(
    path: &Path,
    title: &str,
    panels: &[(String, Discs)],
    lx: f64,
) -> Result<(), FigureError> {
    let top = panels
        .iter()
        .flat_map(|p| p.1.iter().map(|s| s.1 + s.2))
        .fold(0.0f64, f64::max);
    if panels.is_empty() || !(top > 0.0 && lx > 0.0) {
        return Err(FigureError::Empty(path.display().to_string()));
    }
    let z_top = top.ceil() + 0.5;
    let (w, margin, y_area, x_area, caption) = (1400u32, 10u32, 40u32, 26u32, 26u32);
    let plot_w = (w - 2 * margin - y_area) as f64;
    let px = plot_w / lx;
    let panel_h = (z_top * px) as u32 + 2 * margin + x_area + caption;
    let size = (w, panel_h * panels.len() as u32 + 40);
    panel::render_with(path, size, |root| {
        let root = root.titled(title, ("sans-serif", 18))?;
        let areas = root.split_evenly((panels.len(), 1));
        for (a, (label, spheres)) in areas.iter().zip(panels) {
            let mut c = ChartBuilder::on(a)
                .caption(label, ("sans-serif", 15))
                .margin(margin)
                .x_label_area_size(x_area)
                .y_label_area_size(y_area)
                .build_cartesian_2d(0.0..lx, 0.0..z_top)?;
            c.configure_mesh()
                .disable_mesh()
                .x_labels(13)
                .y_labels(4)
                .label_style(("sans-serif", 12))
                .draw()?;
            // the discs' radius in pixels from the chart's own x scale
            let (x0, _) = c.backend_coord(&(0.0, 0.0));
            let (x1, _) = c.backend_coord(&(lx, 0.0));
            let scale = (x1 - x0) as f64 / lx;
            c.draw_series(spheres.iter().map(|&(x, z, r)| {
                Circle::new(
                    (x, z),
                    ((r * scale).round() as i32).max(1),
                    RGBColor(70, 110, 170).filled(),
                )
            }))?;
            c.draw_series(spheres.iter().map(|&(x, z, r)| {
                Circle::new(
                    (x, z),
                    ((r * scale).round() as i32).max(1),
                    BLACK.stroke_width(1),
                )
            }))?;
        }
        Ok(())
    })
}

/// The board seen from below, for a mobile sphere pressed against it ([`granvdf_dem::lid`]): grey
/// where its top meets a fixed sphere, and the free points coloured by their pocket radius (pale
/// yellow for a tight pocket to dark red for `pocket_scale` d and more), the board `lx` x `ly`
/// at most `max_px` pixels a side.
pub fn fig_lid_map(
    path: &Path,
    title: &str,
    map: &granvdf_dem::lid::LidMap,
    pocket_scale: f64,
    max_px: u32,
) -> Result<(), FigureError> {
    let rep = &map.report;
    if map.pocket.len() != rep.nx * rep.ny || rep.nx < 2 || rep.ny < 2 {
        return Err(FigureError::Empty(path.display().to_string()));
    }
    // one drawn cell per block of grid points (the block's first point)
    let block = ((rep.nx.max(rep.ny) as f64 / max_px.max(100) as f64).ceil() as usize).max(1);
    let (bx, by) = (rep.nx.div_ceil(block), rep.ny.div_ceil(block));
    let cell = rep.resolution * block as f64;
    let aspect = by as f64 / bx as f64;
    let w = (bx as u32).clamp(300, max_px.max(300)) + 110;
    let h = ((w - 110) as f64 * aspect) as u32 + 110;
    let colour = |p: f32| -> RGBColor {
        if p.is_nan() {
            return RGBColor(150, 150, 150);
        }
        let t = (p as f64 / pocket_scale.max(1e-9)).clamp(0.0, 1.0);
        // pale yellow -> orange -> dark red
        let (r, g, b) = if t < 0.5 {
            let u = t / 0.5;
            (255.0 - u * 20.0, 240.0 - u * 110.0, 170.0 - u * 140.0)
        } else {
            let u = (t - 0.5) / 0.5;
            (235.0 - u * 115.0, 130.0 - u * 120.0, 30.0 - u * 10.0)
        };
        RGBColor(r as u8, g as u8, b as u8)
    };
    let r0 = rep.sphere_radius;
    let (x1, y1) = (r0 + bx as f64 * cell, r0 + by as f64 * cell);
    panel::render_with(path, (w, h.max(220)), |root| {
        let root = root.titled(title, ("sans-serif", 16))?;
        let (root, foot) = root.split_vertically(root.dim_in_pixel().1 - 22);
        foot.draw_text(
            &format!("grey: the sphere's top touches a fixed sphere; colour: pocket radius, pale 0 to dark red {pocket_scale} d and more"),
            &("sans-serif", 13).into_text_style(&foot),
            (12, 2),
        )?;
        let mut c = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(r0..x1, r0..y1)?;
        c.configure_mesh()
            .disable_mesh()
            .x_desc("x (d)")
            .y_desc("y (d)")
            .label_style(("sans-serif", 12))
            .draw()?;
        c.draw_series((0..bx * by).map(|k| {
            let (i, j) = (k % bx, k / bx);
            let p = map.pocket[(j * block).min(rep.ny - 1) * rep.nx + (i * block).min(rep.nx - 1)];
            let (x, y) = (r0 + i as f64 * cell, r0 + j as f64 * cell);
            Rectangle::new([(x, y), (x + cell, y + cell)], colour(p).filled())
        }))?;
        Ok(())
    })
}
