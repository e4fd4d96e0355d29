//! The velocity-space Fokker-Planck steady state as a library call: solve, compare with P_st where
//! it is known, write density.csv, and get a typed [`FpSummary`] back (also in summary.json).
//!
//! ```
//! use granvdf::jobs::fokker_planck::{steady, GridKind, Problem};
//! # fn main() -> granvdf::Result {
//! // d = 1, gamma = D = 1 on a line: the steady density is the Laplace law (gamma/2D) e^(-gamma|u|/D)
//! let p = Problem { dim: 1, grid: GridKind::Line, ..Default::default() };
//! let (grid, model) = p.build()?;
//! let (s, _density) = steady(grid, &model, false)?;
//! assert!(s.l1_error.unwrap() < 1e-3, "{:?}", s.l1_error);
//! # Ok(())
//! # }
//! ```

use crate::output::{claim_dir, write_atomic};
use crate::Result;
use granvdf_langevin::fp::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The grid as a summary records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSummary {
    /// "line", "radial" or "cartesian".
    pub kind: String,
    pub dim: usize,
    pub cells: usize,
    pub nodes: usize,
    pub extent: f64,
    pub spacing: f64,
}

impl GridSummary {
    /// The summary of a grid.
    pub fn of(g: &Grid) -> GridSummary {
        let kind = match g {
            Grid::Line { .. } => "line",
            Grid::Radial { .. } => "radial",
            Grid::Cartesian { .. } => "cartesian",
        };
        GridSummary {
            kind: kind.to_string(),
            dim: g.dim(),
            cells: g.cells(),
            nodes: g.len(),
            extent: g.extent(),
            spacing: g.spacing(),
        }
    }
}

/// The drift and diffusion as a summary records them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelSummary {
    /// "none", "coulomb" or "smoothed".
    pub friction: String,
    pub gamma: f64,
    /// Smoothing speed of the smoothed friction (null otherwise).
    pub eps: Option<f64>,
    /// Constant external acceleration (x, y).
    pub external: [f64; 2],
    /// D per axis (x, y).
    pub diffusion: [f64; 2],
    /// "edge-mean" or "midpoint".
    pub rule: String,
    /// Whether a user drift field is added (never from the command line).
    pub user_field: bool,
}

impl ModelSummary {
    /// The summary of a model.
    pub fn of(m: &FpModel) -> ModelSummary {
        let (friction, gamma, eps) = match m.friction {
            Friction::None => ("none", 0.0, None),
            Friction::Coulomb { gamma } => ("coulomb", gamma, None),
            Friction::Smoothed { gamma, eps } => ("smoothed", gamma, Some(eps)),
        };
        let rule = match m.rule {
            EdgeRule::EdgeMean => "edge-mean",
            EdgeRule::Midpoint => "midpoint",
        };
        ModelSummary {
            friction: friction.to_string(),
            gamma,
            eps,
            external: m.external,
            diffusion: m.diffusion,
            rule: rule.to_string(),
            user_field: m.field.is_some(),
        }
    }
}

/// P_st as a function of the velocity, and its mass on the truncated domain.
pub type Reference = (Box<dyn Fn([f64; 2]) -> f64>, f64);

/// P_st where it is known (force-free Coulomb friction): (P_st, P_st renormalised on the domain).
/// Taken from the model itself: None unless it is isotropic Coulomb friction with no external or
/// user drift.
pub fn reference(grid: Grid, model: &FpModel) -> Option<Reference> {
    let Friction::Coulomb { gamma } = model.friction else {
        return None;
    };
    let noise = model.diffusion[0];
    if model.external != [0.0, 0.0] || model.field.is_some() || model.diffusion[1] != noise {
        return None;
    }
    let (dim, a) = (grid.dim(), gamma / noise);
    let trunc = match grid {
        Grid::Cartesian { .. } => 1.0,
        _ => truncated_mass(dim, a, grid.extent()),
    };
    Some((
        Box::new(move |u: [f64; 2]| stationary_density(dim, a, u[0].hypot(u[1]))),
        trunc,
    ))
}

/// Each grid node with the density there and the exact density (NaN where none is known): the
/// rows of density.csv.
pub fn density_nodes(
    d: &Density,
    exact: Option<&dyn Fn([f64; 2]) -> f64>,
) -> Vec<([f64; 2], f64, f64)> {
    let axis = d.grid.axis();
    d.values
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let u = d.grid.point(&axis, k);
            (u, v, exact.map(|f| f(u)).unwrap_or(f64::NAN))
        })
        .collect()
}

/// density.csv of a density: its nodes ([`density_nodes`]) under the grid's columns.
pub fn density_csv(d: &Density, exact: Option<&dyn Fn([f64; 2]) -> f64>) -> String {
    let about = "granvdf density.csv: the Fokker-Planck steady state at the grid nodes (P normalised\nover the velocity space of the grid's dimension) and P_st where it is known (NaN otherwise).";
    let (p, e) = (
        ("p", "the numerical density P at the node"),
        ("p_st", "the exact stationary density at the node"),
    );
    let mut s = match d.grid {
        Grid::Line { .. } => crate::output::csv_head(about, &[("u", "node, [u]"), p, e]),
        Grid::Radial { .. } => {
            crate::output::csv_head(about, &[("r", "speed |u| at the node, [u]"), p, e])
        }
        Grid::Cartesian { .. } => {
            crate::output::csv_head(about, &[("ux", "node, [u]"), ("uy", "node, [u]"), p, e])
        }
    };
    for (u, v, e) in density_nodes(d, exact) {
        match d.grid {
            Grid::Cartesian { .. } => s.push_str(&format!("{},{},{:e},{:e}\n", u[0], u[1], v, e)),
            _ => s.push_str(&format!("{},{:e},{:e}\n", u[0], v, e)),
        }
    }
    s
}

/// What `granvdf fp steady` writes to summary.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FpSummary {
    pub grid: GridSummary,
    pub dim: usize,
    pub cells: usize,
    pub nodes: usize,
    pub extent: f64,
    pub spacing: f64,
    pub gamma: f64,
    pub noise: f64,
    pub model: ModelSummary,
    /// L1 distance to P_st and the largest relative error at the nodes (None: no closed form).
    pub l1_error: Option<f64>,
    pub max_rel_error_nodes: Option<f64>,
    pub max_rel_error_note: String,
    pub flatness: Vec<f64>,
    pub var_component: Vec<f64>,
    pub mean_component: Vec<f64>,
    pub speed2: f64,
    pub speed4: f64,
    pub mass: f64,
    /// The exact flatness and <u_x^2> of P_st (None where the model has no closed form).
    #[serde(alias = "exact_flatness")]
    pub flatness_exact: Option<f64>,
    #[serde(alias = "exact_var_component")]
    pub var_component_exact: Option<f64>,
    pub solve_seconds: f64,
    pub iterations: usize,
    pub relative_residual: f64,
    pub max_cell_peclet: f64,
    /// Where the grid stands against the law's width D/gamma: its extent and spacing in that
    /// unit, the mass of P_st beyond the extent, the expected L1 error of the spacing (the
    /// square's measured 0.036 (h gamma/D)^3; 0 on the line and radial grids, exact per cell for
    /// Coulomb friction), and why the grid may not give what its exact column promises.
    #[serde(default)]
    pub grid_advice: Option<GridAdvice>,
}

/// A grid against the law's width D/gamma (see [`grid_advice`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GridAdvice {
    pub extent_over_width: Option<f64>,
    pub spacing_over_width: Option<f64>,
    pub mass_beyond_extent: Option<f64>,
    pub expected_l1_error: Option<f64>,
    pub warnings: Vec<String>,
}

/// The square's L1 error against P_st per (h gamma / D)^3, measured (`granvdf fp steady --grid
/// cartesian --cells 100, 200, 400` at gamma = D = 1, range 30: 0.0078, 9.8e-4, 1.2e-4), valid to
/// h = 1.2 D/gamma.
pub const CARTESIAN_L1_PER_H3: f64 = 0.036;

/// The mass of the d-dimensional P_st ~ exp(-|u| gamma/D) beyond the speed x D/gamma:
/// e^-x sum_{k<d} x^k / k!.
fn tail_mass(dim: usize, x: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 0.0);
    for k in 0..dim {
        if k > 0 {
            term *= x / k as f64;
        }
        sum += term;
    }
    (-x).exp() * sum
}

/// Where `grid` stands for the Coulomb model of friction `gamma` and noise `noise` (`coulomb`:
/// the plain Coulomb drift, for which the line and radial grids are exact per cell).
///
/// ```
/// use granvdf::jobs::fokker_planck::grid_advice;
/// use granvdf_langevin::fp::Grid;
/// let short = grid_advice(Grid::Line { cells: 400, extent: 5.0 }, 1.0, 1.0, true);
/// assert!(short.warnings[0].contains("beyond"));
/// assert!(grid_advice(Grid::Line { cells: 400, extent: 40.0 }, 1.0, 1.0, true).warnings.is_empty());
/// ```
pub fn grid_advice(grid: Grid, gamma: f64, noise: f64, coulomb: bool) -> GridAdvice {
    let mut a = GridAdvice::default();
    if !(gamma > 0.0 && noise > 0.0) {
        a.warnings.push(format!(
            "gamma = {gamma}, D = {noise}: {}, so the steady state is the zero-flux boundary's, not a law of the model",
            if gamma > 0.0 { "no noise" } else { "no friction: no stationary state" }
        ));
        return a;
    }
    let w = noise / gamma;
    let (x, h) = (grid.extent() / w, grid.spacing() / w);
    a.extent_over_width = Some(x);
    a.spacing_over_width = Some(h);
    let tail = tail_mass(grid.dim(), x);
    a.mass_beyond_extent = Some(tail);
    if tail > 1e-6 {
        a.warnings.push(format!(
            "the grid reaches {x:.3} D/gamma: P_st holds a mass {tail:.2e} beyond it, which the zero-flux boundary folds back (the moments err by that much or more, the high ones most); widen --extent to at least 25 D/gamma"
        ));
    }
    a.expected_l1_error = match grid {
        Grid::Cartesian { .. } => Some(CARTESIAN_L1_PER_H3 * h.powi(3)),
        _ if coulomb => Some(0.0),
        _ => None,
    };
    if let (Grid::Cartesian { .. }, Some(e)) = (grid, a.expected_l1_error) {
        if h > 1.2 {
            a.warnings.push(format!(
                "the square's cells are {h:.3} D/gamma wide, beyond the measured error law (to 1.2): expect an L1 error above {:.2}; use more --cells",
                CARTESIAN_L1_PER_H3 * 1.2f64.powi(3)
            ));
        } else if e > 1e-2 {
            a.warnings.push(format!(
                "the square's cells are {h:.3} D/gamma wide: expected L1 error {CARTESIAN_L1_PER_H3} (h gamma/D)^3 = {e:.2e}; use more --cells"
            ));
        }
    }
    a
}

/// Solves the steady state of `model` on `grid`, compares it with P_st where the model has one,
/// writes density.csv and summary.json into `out`, and returns the summary and the density.
pub fn solve_steady(
    grid: Grid,
    model: &FpModel,
    flat_start: bool,
    out: &Path,
) -> Result<(FpSummary, Density)> {
    let (summary, density) = steady(grid, model, flat_start)?;
    let _lock = claim_dir(out)?;
    let refp = reference(grid, model);
    let exact = refp.as_ref().map(|(f, _)| f.as_ref());
    write_atomic(
        &out.join("density.csv"),
        density_csv(&density, exact).as_bytes(),
    )?;
    // last: the folder's marker of finished results
    crate::output::write_summary_json(
        &out.join("summary.json"),
        serde_json::to_value(&summary)?,
        None,
    )?;
    Ok((summary, density))
}

/// Solves the steady state of `model` on `grid` and compares it with P_st where the model has
/// one: the summary and the density, nothing written.
pub fn steady(grid: Grid, model: &FpModel, flat_start: bool) -> Result<(FpSummary, Density)> {
    let gamma = match model.friction {
        Friction::None => 0.0,
        Friction::Coulomb { gamma } | Friction::Smoothed { gamma, .. } => gamma,
    };
    let noise = model.diffusion[0];
    let opts = SteadyOptions {
        guess: if flat_start {
            Guess::Flat
        } else {
            Guess::Gibbs
        },
        ..Default::default()
    };
    let t0 = Instant::now();
    let st = steady_state(grid, model, &opts)?;
    let solve_seconds = t0.elapsed().as_secs_f64();
    let m = st.density.moments();
    let refp = reference(grid, model);
    let (l1_error, max_rel_error_nodes) = match &refp {
        Some((f, trunc)) => (
            Some(st.density.l1_distance(f)),
            Some(st.density.max_rel_error(|u| f(u) / trunc, 1e-300)),
        ),
        None => (None, None),
    };
    let summary = FpSummary {
        grid: GridSummary::of(&grid),
        dim: grid.dim(),
        cells: grid.cells(),
        nodes: grid.len(),
        extent: grid.extent(),
        spacing: grid.spacing(),
        gamma,
        noise,
        model: ModelSummary::of(model),
        l1_error,
        max_rel_error_nodes,
        max_rel_error_note:
            "nodes vs P_st renormalised over the truncated domain (line, radial) or P_st (square)"
                .into(),
        flatness: m.flatness,
        var_component: m.var_component,
        mean_component: m.mean_component,
        speed2: m.speed2,
        speed4: m.speed4,
        mass: m.mass,
        flatness_exact: refp.is_some().then(|| stationary_flatness(grid.dim())),
        var_component_exact: refp
            .is_some()
            .then(|| stationary_var_component(grid.dim(), gamma / noise)),
        solve_seconds,
        iterations: st.iterations,
        relative_residual: st.relative_residual,
        max_cell_peclet: st.max_peclet,
        grid_advice: Some(grid_advice(
            grid,
            gamma,
            noise,
            matches!(model.friction, Friction::Coulomb { .. }) && model.speed_noise.is_none(),
        )),
    };
    Ok((summary, st.density))
}

/// The grid of a problem: the line (d = 1), the isotropic radial line (d = 1..3), the square (d = 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GridKind {
    Line,
    Radial,
    Cartesian,
}

/// The friction law: Coulomb gamma sign(u) or the smoothed gamma tanh(|u|/eps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrictionKind {
    Coulomb,
    Smoothed,
}

/// The drift at a cell edge: the mean of the two nodes' drifts, or the drift at the edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RuleKind {
    EdgeMean,
    Midpoint,
}

/// The time scheme of a relaxation: backward Euler or Crank-Nicolson (two Euler start-up steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeKind {
    Be,
    Cn,
}

/// The names a choice enum takes on the command line and in Python (kebab-case, as in
/// summary.json), and their parse.
macro_rules! choices {
    ($t:ident { $($v:ident = $n:literal),+ $(,)? }) => {
        impl $t {
            /// The names this choice takes.
            pub const NAMES: &'static [&'static str] = &[$($n),+];
        }
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> std::result::Result<Self, String> {
                $(if s == $n {
                    return Ok($t::$v);
                })+
                Err(format!("`{s}` is not one of: {}", Self::NAMES.join(", ")))
            }
        }
    };
}

choices!(GridKind { Line = "line", Radial = "radial", Cartesian = "cartesian" });
choices!(FrictionKind { Coulomb = "coulomb", Smoothed = "smoothed" });
choices!(RuleKind { EdgeMean = "edge-mean", Midpoint = "midpoint" });
choices!(TimeKind { Be = "be", Cn = "cn" });

/// A Fokker-Planck problem in plain numbers (what `granvdf fp` takes as flags).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    /// Dimension of velocity space.
    pub dim: usize,
    /// Friction gamma, \[u\]/\[t\].
    pub gamma: f64,
    /// Noise strength D, \[u\]^2/\[t\].
    pub noise: f64,
    /// Intervals per axis.
    pub cells: usize,
    /// Half-width or outer radius; None: 40 D/gamma (the square: 30 D/gamma).
    pub extent: Option<f64>,
    pub grid: GridKind,
    pub friction: FrictionKind,
    /// Smoothing speed of the smoothed friction, \[u\].
    pub eps: f64,
    pub rule: RuleKind,
    /// External acceleration (x, y), \[u\]/\[t\] (the square; the line uses x).
    pub external: [f64; 2],
}

impl Default for Problem {
    fn default() -> Self {
        Problem {
            dim: 2,
            gamma: 1.0,
            noise: 1.0,
            cells: 400,
            extent: None,
            grid: GridKind::Radial,
            friction: FrictionKind::Coulomb,
            eps: 0.1,
            rule: RuleKind::EdgeMean,
            external: [0.0, 0.0],
        }
    }
}

impl Problem {
    /// The grid and model, checked (a grid that does not fit the dimension is refused by name).
    pub fn build(&self) -> Result<(Grid, FpModel)> {
        let a = self.gamma / self.noise;
        let grid = match self.grid {
            GridKind::Line if self.dim != 1 => {
                return Err(format!(
                    "--grid line needs --dim 1 (got {}); use --grid radial",
                    self.dim
                )
                .into())
            }
            GridKind::Cartesian if self.dim != 2 => {
                return Err(format!("--grid cartesian needs --dim 2 (got {})", self.dim).into())
            }
            GridKind::Line => Grid::Line {
                cells: self.cells,
                extent: self.extent.unwrap_or(40.0 / a),
            },
            GridKind::Radial => Grid::Radial {
                dim: self.dim,
                cells: self.cells,
                extent: self.extent.unwrap_or(40.0 / a),
            },
            GridKind::Cartesian => Grid::Cartesian {
                cells: self.cells,
                extent: self.extent.unwrap_or(30.0 / a),
            },
        };
        let friction = match self.friction {
            FrictionKind::Coulomb => Friction::Coulomb { gamma: self.gamma },
            FrictionKind::Smoothed => Friction::Smoothed {
                gamma: self.gamma,
                eps: self.eps,
            },
        };
        let mut model = FpModel::with_friction(friction, self.noise)?;
        model.rule = match self.rule {
            RuleKind::EdgeMean => EdgeRule::EdgeMean,
            RuleKind::Midpoint => EdgeRule::Midpoint,
        };
        model.external = self.external;
        grid.validate()?;
        Ok((grid, model))
    }
}

/// A relaxation from a Gaussian initial density.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaxSettings {
    /// Final time, \[t\].
    pub until: f64,
    /// Time step, \[t\].
    pub dt: f64,
    pub scheme: TimeKind,
    /// Centre (x, y) and width of the initial Gaussian, \[u\].
    pub centre: [f64; 2],
    pub width: f64,
    /// Record every this many steps.
    pub every: usize,
}

impl Default for RelaxSettings {
    fn default() -> Self {
        RelaxSettings {
            until: 30.0,
            dt: 0.01,
            scheme: TimeKind::Cn,
            centre: [0.0, 0.0],
            width: 0.5,
            every: 10,
        }
    }
}

impl RelaxSettings {
    /// Refuses a step, time or width that is not positive, and `every` = 0, by flag name.
    pub fn validate(&self) -> Result {
        for (flag, v) in [
            ("--dt", self.dt),
            ("--until", self.until),
            ("--width", self.width),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{flag} = {v} is out of range: must be > 0 and finite").into());
            }
        }
        if self.every == 0 {
            return Err(
                "--every = 0 is out of range: must be >= 1 (record every this many steps)".into(),
            );
        }
        Ok(())
    }
}

/// The recorded moments of a relaxation, one entry per record.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RelaxSeries {
    pub t: Vec<f64>,
    pub speed2: Vec<f64>,
    pub var_x: Vec<f64>,
    pub flatness_x: Vec<f64>,
    pub mean_x: Vec<f64>,
    pub fv_mass: Vec<f64>,
    /// L1 distance to the steady density.
    pub l1_to_steady: Vec<f64>,
}

/// What `granvdf fp relax` writes to summary.json: the fitted decay rate of <|u|^2> towards its
/// steady value beside the continuum edge gamma^2/(4D) and, on the even line, the box's own rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaxSummary {
    pub grid: GridSummary,
    pub cells: usize,
    pub dt: f64,
    pub until: f64,
    pub steps: usize,
    pub seconds: f64,
    pub iterations: usize,
    pub decay_rate: Option<f64>,
    pub fit_window: Option<[f64; 2]>,
    pub fit_points: Option<usize>,
    pub fit_quantity: String,
    pub continuum_edge: f64,
    pub box_rate_line_even: Option<f64>,
    pub steady_speed2: f64,
    pub steady_flatness: Vec<f64>,
}

/// Relaxes a Gaussian initial density towards the steady state of `model` on `grid`: the
/// summary with the fitted decay rate and the series of moments, nothing written.
pub fn relax(
    grid: Grid,
    model: &FpModel,
    s: &RelaxSettings,
) -> Result<(RelaxSummary, RelaxSeries)> {
    s.validate()?;
    let steady = steady_state(grid, model, &SteadyOptions::default())?.density;
    let sm = steady.moments();
    let axis = grid.axis();
    let w = s.width;
    let mut p0: Vec<f64> = (0..grid.len())
        .map(|k| {
            let u = grid.point(&axis, k);
            let (dx, dy) = (u[0] - s.centre[0], u[1] - s.centre[1]);
            (-(dx * dx + dy * dy) / (2.0 * w * w)).exp()
        })
        .collect();
    let m0 = Density {
        grid,
        values: p0.clone(),
    }
    .fv_mass();
    p0.iter_mut().for_each(|p| *p /= m0);
    let scheme = match s.scheme {
        TimeKind::Be => TimeScheme::BackwardEuler,
        TimeKind::Cn => TimeScheme::CrankNicolson { startup: 2 },
    };
    let mut r = Relaxation::new(grid, model, p0, scheme, s.dt)?;
    let mut series = RelaxSeries::default();
    let mut dev = Vec::new();
    let volumes = grid.control_volumes();
    let t0 = Instant::now();
    r.run_until(s.until, s.every, |st| {
        let d = st.density();
        let m = d.moments();
        let l1: f64 = d
            .values
            .iter()
            .zip(&steady.values)
            .zip(&volumes)
            .map(|((p, q), v)| v * (p - q).abs())
            .sum();
        series.t.push(st.time);
        series.speed2.push(m.speed2);
        series.var_x.push(m.var_component[0]);
        series.flatness_x.push(m.flatness[0]);
        series.mean_x.push(m.mean_component[0]);
        series.fv_mass.push(d.fv_mass());
        series.l1_to_steady.push(l1);
        dev.push((m.speed2 - sm.speed2).abs());
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    let fit = fit_decay_rate(&series.t, &dev, 1e-10 * sm.speed2);
    let (gamma, noise) = (
        match model.friction {
            Friction::None => 0.0,
            Friction::Coulomb { gamma } | Friction::Smoothed { gamma, .. } => gamma,
        },
        model.diffusion[0],
    );
    let summary = RelaxSummary {
        grid: GridSummary::of(&grid),
        cells: grid.cells(),
        dt: s.dt,
        until: s.until,
        steps: r.steps,
        seconds,
        iterations: r.iterations,
        decay_rate: fit.map(|f| f.rate),
        fit_window: fit.map(|f| [f.t_start, f.t_end]),
        fit_points: fit.map(|f| f.points),
        fit_quantity: "|<|u|^2>(t) - <|u|^2>_steady|".into(),
        continuum_edge: gamma * gamma / (4.0 * noise),
        box_rate_line_even: matches!(grid, Grid::Line { .. })
            .then(|| box_relaxation_rate(gamma, noise, grid.extent())),
        steady_speed2: sm.speed2,
        steady_flatness: sm.flatness,
    };
    Ok((summary, series))
}

/// [`relax()`], then moments.csv and summary.json (last) into `out`.
pub fn write_relax(
    grid: Grid,
    model: &FpModel,
    s: &RelaxSettings,
    out: &Path,
) -> Result<RelaxSummary> {
    let (summary, q) = relax(grid, model, s)?;
    let mut csv = crate::output::csv_head(
        "granvdf moments.csv: moments of the relaxing density, one line per record.",
        &[
            ("t", "time, [t]"),
            ("speed2", "<|u|^2>, [u]^2"),
            ("var_x", "<u_x^2> - <u_x>^2, [u]^2"),
            ("flatness_x", "flatness of u_x"),
            ("mean_x", "<u_x>, [u]"),
            ("fv_mass", "finite-volume mass (1 up to round-off)"),
            ("l1_to_steady", "L1 distance to the steady density"),
        ],
    );
    for k in 0..q.t.len() {
        writeln!(
            csv,
            "{},{:e},{:e},{:e},{:e},{:.17e},{:e}",
            q.t[k],
            q.speed2[k],
            q.var_x[k],
            q.flatness_x[k],
            q.mean_x[k],
            q.fv_mass[k],
            q.l1_to_steady[k]
        )?;
    }
    let _lock = claim_dir(out)?;
    write_atomic(&out.join("moments.csv"), csv.as_bytes())?;
    crate::output::write_summary_json(
        &out.join("summary.json"),
        serde_json::to_value(&summary)?,
        None,
    )?;
    Ok(summary)
}

/// One square-grid case of the solver benchmark.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchCase {
    pub case: String,
    pub seconds: f64,
    pub iterations: usize,
    pub relative_residual: f64,
}

/// What `granvdf fp bench` prints: best-of-`repeat` wall times (assembly included) of the 1e5-cell
/// line by recursion and by Thomas, and of the 512 x 512 square by rule and start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FpBench {
    pub threads: usize,
    pub repeat: usize,
    pub line_1e5_recursion_seconds: f64,
    pub line_1e5_thomas_seconds: f64,
    pub line_target_seconds: f64,
    pub cartesian_512: Vec<BenchCase>,
    pub cartesian_target_seconds: f64,
    pub note: String,
}

/// The best wall time of `repeat` calls of `f`, and the last value.
fn best_of<T>(repeat: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let v = f()?;
        best = best.min(t0.elapsed().as_secs_f64());
        out = Some(v);
    }
    Ok((best, out.expect("at least one repetition")))
}

/// Times the steady solvers (one thread): the 1e5-cell line and the 512 x 512 square.
pub fn bench(repeat: usize) -> Result<FpBench> {
    let model = FpModel::coulomb(1.0, 1.0)?;
    let line = Grid::Line {
        cells: 100_000,
        extent: 40.0,
    };
    let (t_rec, _) = best_of(repeat, || {
        Ok(steady_state(line, &model, &SteadyOptions::default())?)
    })?;
    let thomas = SteadyOptions {
        line_method: LineMethod::Thomas,
        ..Default::default()
    };
    let (t_tho, _) = best_of(repeat, || Ok(steady_state(line, &model, &thomas)?))?;
    let sq = Grid::Cartesian {
        cells: 512,
        extent: 30.0,
    };
    let mut runs = Vec::new();
    for (name, rule, guess) in [
        ("edge_mean_flat_start", EdgeRule::EdgeMean, Guess::Flat),
        ("midpoint_flat_start", EdgeRule::Midpoint, Guess::Flat),
        ("midpoint_gibbs_start", EdgeRule::Midpoint, Guess::Gibbs),
        ("edge_mean_gibbs_start", EdgeRule::EdgeMean, Guess::Gibbs),
    ] {
        let m = FpModel {
            rule,
            ..model.clone()
        };
        let opts = SteadyOptions {
            guess,
            ..Default::default()
        };
        let (t, st) = best_of(repeat, || Ok(steady_state(sq, &m, &opts)?))?;
        runs.push(BenchCase {
            case: name.into(),
            seconds: t,
            iterations: st.iterations,
            relative_residual: st.relative_residual,
        });
    }
    Ok(FpBench {
        threads: 1,
        repeat,
        line_1e5_recursion_seconds: t_rec,
        line_1e5_thomas_seconds: t_tho,
        line_target_seconds: 5e-3,
        cartesian_512: runs,
        cartesian_target_seconds: 1.0,
        note: "seconds include assembly; best of `repeat`".into(),
    })
}
