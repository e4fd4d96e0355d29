//! The velocity-space Fokker-Planck steady state as a library call: solve, compare with P_st where
//! it is known, write density.csv, and get a typed [`FpSummary`] back (also in summary.json).

use crate::output::{ensure_dir, write_atomic, write_json};
use crate::Result;
use granvdf_langevin::fp::*;
use serde::{Deserialize, Serialize};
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
type Reference = (Box<dyn Fn([f64; 2]) -> f64>, f64);

/// P_st where it is known (force-free Coulomb friction): (P_st, P_st renormalised on the domain).
/// Taken from the model itself: None unless it is isotropic Coulomb friction with no external or
/// user drift.
fn reference(grid: Grid, model: &FpModel) -> Option<Reference> {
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

pub fn density_csv(d: &Density, exact: Option<&dyn Fn([f64; 2]) -> f64>) -> String {
    let axis = d.grid.axis();
    let mut s = String::from(match d.grid {
        Grid::Line { .. } => "u,p,p_st\n",
        Grid::Radial { .. } => "r,p,p_st\n",
        Grid::Cartesian { .. } => "ux,uy,p,p_st\n",
    });
    for (k, v) in d.values.iter().enumerate() {
        let u = d.grid.point(&axis, k);
        let e = exact.map(|f| f(u)).unwrap_or(f64::NAN);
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
    pub exact_flatness: Option<f64>,
    pub exact_var_component: Option<f64>,
    pub solve_seconds: f64,
    pub iterations: usize,
    pub relative_residual: f64,
    pub max_cell_peclet: f64,
}

/// Solves the steady state of `model` on `grid`, compares it with P_st where the model has one,
/// writes density.csv and summary.json into `out`, and returns the summary.
pub fn solve_steady(
    grid: Grid,
    model: &FpModel,
    flat_start: bool,
    out: &Path,
) -> Result<FpSummary> {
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
    ensure_dir(out)?;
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
        exact_flatness: refp.is_some().then(|| stationary_flatness(grid.dim())),
        exact_var_component: refp
            .is_some()
            .then(|| stationary_var_component(grid.dim(), gamma / noise)),
        solve_seconds,
        iterations: st.iterations,
        relative_residual: st.relative_residual,
        max_cell_peclet: st.max_peclet,
    };
    let exact = refp.as_ref().map(|(f, _)| f.as_ref());
    write_atomic(
        &out.join("density.csv"),
        density_csv(&st.density, exact).as_bytes(),
    )?;
    // last: the folder's marker of finished results
    write_json(&out.join("summary.json"), &serde_json::to_value(&summary)?)?;
    Ok(summary)
}
