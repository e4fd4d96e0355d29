//! Assembly of the Scharfetter-Gummel finite-volume generator K, with V dP/dt = -K P (V the control
//! volumes): a tridiagonal matrix on the lines, a 5-point stencil on the square.
//!
//! Every edge between nodes i and j = i + 1 (distance h, face area A, mean drift F along i -> j,
//! diffusion D) carries the flux J = (A D / h) (B(-x) P_i - B(x) P_j), x = F h / D. It is exact
//! for the 1D problem along the edge with a constant drift: the zero-flux profile exp(F s / D) has
//! P_j / P_i = e^x = B(-x) / B(x). Every flux leaves one cell and enters its neighbour, so the
//! columns of K sum to zero (mass is conserved) and -K has non-negative off-diagonals (an
//! M-matrix generator, whence positivity). The zero-flux boundary is the absence of outer edges.

use super::bernoulli::bernoulli_pair;
use super::drift::FpModel;
use super::grid::{out_of_range, sphere_surface, Grid};
use crate::LangevinError;

/// A tridiagonal matrix: `lower[i] = K[i][i-1]` (`lower[0] = 0`), `upper[i] = K[i][i+1]`
/// (upper[n-1] = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Tridiag {
    pub lower: Vec<f64>,
    pub diag: Vec<f64>,
    pub upper: Vec<f64>,
}

/// A 5-point stencil on an m x m node square, row-major (k = i + m j); the coefficient towards a
/// missing neighbour is 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Stencil5 {
    pub m: usize,
    pub diag: Vec<f64>,
    pub west: Vec<f64>,
    pub east: Vec<f64>,
    pub south: Vec<f64>,
    pub north: Vec<f64>,
}

/// The generator in the storage of its grid.
#[derive(Clone, Debug, PartialEq)]
pub enum Generator {
    Line(Tridiag),
    Square(Stencil5),
}

/// The assembled problem: grid, control volumes, generator K and the edge Peclet numbers.
#[derive(Clone, Debug)]
pub struct Operator {
    pub grid: Grid,
    /// Control volumes V_i.
    pub volumes: Vec<f64>,
    /// K, with V dP/dt = -K P.
    pub generator: Generator,
    /// On the lines, x_e = F h / D of edge i -> i + 1 (the steady state has P_{i+1} / P_i = e^x).
    pub peclet: Vec<f64>,
    /// The largest |x| over all edges.
    pub max_peclet: f64,
    /// On the lines, ln(P_{i+1} / P_i) in the zero-flux state: the Peclet number, plus
    /// ln(D_i / D_{i+1}) with a speed-dependent noise.
    pub log_ratios: Vec<f64>,
}

/// Assembles K for `model` on `grid`.
///
/// The radial grid needs an isotropic model: no external drift, D_x = D_y, and a user field that
/// is radial (it is sampled on the positive u_x axis). Its first edge [0, h] has the drift
/// -gamma, constant up to the origin, where u/|u| is undefined but never evaluated: SG is exact
/// there too, and the face at r = 0 has zero area for d >= 2 (and zero flux by symmetry for d = 1).
///
/// ```
/// use granvdf_langevin::fp::{assemble, FpModel, Generator, Grid};
/// let op = assemble(Grid::Line { cells: 4, extent: 1.0 }, &FpModel::coulomb(1.0, 1.0).unwrap()).unwrap();
/// let Generator::Line(t) = &op.generator else { unreachable!() };
/// // columns sum to zero: mass is conserved
/// for j in 0..5 {
///     let up = if j > 0 { t.upper[j - 1] } else { 0.0 };
///     let lo = if j < 4 { t.lower[j + 1] } else { 0.0 };
///     assert!((t.diag[j] + up + lo).abs() < 1e-15);
/// }
/// ```
pub fn assemble(grid: Grid, model: &FpModel) -> Result<Operator, LangevinError> {
    grid.validate()?;
    model.validate()?;
    if let Grid::Radial { .. } = grid {
        if model.external != [0.0, 0.0] {
            let v = model.external[0].hypot(model.external[1]);
            return Err(out_of_range(
                "external",
                v,
                "0 on the radial grid (use the Cartesian grid)",
            ));
        }
        if model.diffusion[0] != model.diffusion[1] {
            return Err(out_of_range(
                "diffusion_y",
                model.diffusion[1],
                "equal to diffusion_x on the radial grid",
            ));
        }
    }
    if let (Some(_), Grid::Cartesian { .. }) = (&model.speed_noise, grid) {
        return Err(LangevinError::Incompatible(
            "a speed-dependent noise (speed_noise) is solved on the line and radial grids only"
                .into(),
        ));
    }
    let volumes = grid.control_volumes();
    match grid {
        Grid::Cartesian { .. } => {
            let (st, max_peclet) = assemble_square(grid, model);
            Ok(Operator {
                grid,
                volumes,
                generator: Generator::Square(st),
                peclet: Vec::new(),
                max_peclet,
                log_ratios: Vec::new(),
            })
        }
        _ => {
            let (t, peclet, log_ratios) = assemble_line(grid, model)?;
            let max_peclet = peclet.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            Ok(Operator {
                grid,
                volumes,
                generator: Generator::Line(t),
                peclet,
                max_peclet,
                log_ratios,
            })
        }
    }
}

/// The line's generator, its edge Peclet numbers and zero-flux log ratios. Node i carries the
/// noise D_i (the constant D, or D(|u_i|) with a speed-dependent noise), and the edge flux is
/// (A / h) (B(-x) D_i P_i - B(x) D_j P_j), x = F h / D for a constant noise and the integral of
/// a/D over the edge otherwise: zero exactly when D_j P_j / D_i P_i = e^x, the continuum's
/// zero-flux law at the nodes.
fn assemble_line(
    grid: Grid,
    model: &FpModel,
) -> Result<(Tridiag, Vec<f64>, Vec<f64>), LangevinError> {
    let s = grid.axis();
    let n = s.len();
    let d = model.diffusion[0];
    let dn: Vec<f64> = match &model.speed_noise {
        Some(noise) => s.iter().map(|&x| noise(x.abs())).collect(),
        None => vec![d; n],
    };
    if let Some(i) = dn.iter().position(|d| !(*d > 0.0 && d.is_finite())) {
        return Err(out_of_range(
            "speed_noise",
            dn[i],
            &format!("finite and > 0 at every node (node {i}, u = {})", s[i]),
        ));
    }
    let mut t = Tridiag {
        lower: vec![0.0; n],
        diag: vec![0.0; n],
        upper: vec![0.0; n],
    };
    let (mut peclet, mut log_ratios) = (Vec::with_capacity(n - 1), Vec::with_capacity(n - 1));
    for i in 0..n - 1 {
        let h = s[i + 1] - s[i];
        let area = match grid {
            Grid::Radial { dim, .. } => {
                sphere_surface(dim) * (0.5 * (s[i] + s[i + 1])).powi(dim as i32 - 1)
            }
            _ => 1.0,
        };
        let x = match model.speed_noise {
            Some(_) => model.edge_weight(s[i], s[i + 1]),
            None => model.edge_drift([s[i], 0.0], [s[i + 1], 0.0], 0) * h / d,
        };
        let (wi, wj) = (area * dn[i] / h, area * dn[i + 1] / h);
        let (b, bm) = bernoulli_pair(x);
        t.diag[i] += wi * bm;
        t.upper[i] -= wj * b;
        t.lower[i + 1] -= wi * bm;
        t.diag[i + 1] += wj * b;
        peclet.push(x);
        log_ratios.push(match model.speed_noise {
            Some(_) => x + (dn[i] / dn[i + 1]).ln(),
            None => x,
        });
    }
    Ok((t, peclet, log_ratios))
}

fn assemble_square(grid: Grid, model: &FpModel) -> (Stencil5, f64) {
    let u = grid.axis();
    let m = u.len();
    let n = m - 1;
    let z = vec![0.0; m * m];
    let mut st = Stencil5 {
        m,
        diag: z.clone(),
        west: z.clone(),
        east: z.clone(),
        south: z.clone(),
        north: z,
    };
    let mut max_peclet = 0.0f64;
    for j in 0..m {
        // boundary rows and columns have half faces
        let face = if j == 0 || j == n { 0.5 } else { 1.0 };
        for i in 0..n {
            // horizontal edge (i, j) -> (i + 1, j)
            let (h, d) = (u[i + 1] - u[i], model.diffusion[0]);
            let x = model.edge_drift([u[i], u[j]], [u[i + 1], u[j]], 0) * h / d;
            let (b, bm) = bernoulli_pair(x);
            let w = face * d;
            let (k, l) = (i + m * j, i + 1 + m * j);
            st.diag[k] += w * bm;
            st.east[k] -= w * b;
            st.west[l] -= w * bm;
            st.diag[l] += w * b;
            // vertical edge (j, i) -> (j, i + 1) in (x, y) = (u[j], u[i])
            let (h, d) = (u[i + 1] - u[i], model.diffusion[1]);
            let y = model.edge_drift([u[j], u[i]], [u[j], u[i + 1]], 1) * h / d;
            let (b, bm) = bernoulli_pair(y);
            let w = face * d;
            let (k, l) = (j + m * i, j + m * (i + 1));
            st.diag[k] += w * bm;
            st.north[k] -= w * b;
            st.south[l] -= w * bm;
            st.diag[l] += w * b;
            max_peclet = max_peclet.max(x.abs()).max(y.abs());
        }
    }
    (st, max_peclet)
}
