//! The steady state K P = 0, normalised to 1. K is singular (its columns sum to zero): the null
//! space is fixed by pinning one node to a value and dropping its equation, which leaves a
//! non-singular M-matrix; the density is normalised afterwards.
//!
//! - Lines, [`LineMethod::Recursion`] (default): in 1D with zero-flux walls the total flux is
//!   constant and zero, so every edge flux vanishes and P_{i+1} / P_i = B(-x) / B(x) = e^x
//!   exactly; the log-density is the compensated running sum of the edge Peclet numbers.
//! - Lines, [`LineMethod::Thomas`]: the pinned tridiagonal system, solved directly (the check).
//! - Square: the pinned 5-point system in the variable rho = P / pi, pi = exp(-V / D) of the
//!   model's potential part (friction and external drift; 1 for [`Guess::Flat`]), by BiCGSTAB
//!   from rho = 1, preconditioned by a multigrid V-cycle on the SG rediscretisations of the
//!   model on the nested grids (cells, cells/2, ..., >= 8; or by ILU(0) alone). With the rows also divided by pi the residual
//!   is relative node by node, so the tails are as accurate as the peak.
//!
//! What the scheme is exact for: with [`EdgeRule::EdgeMean`](super::EdgeRule) a gradient drift
//! a = -grad V gives each edge the constant drift -(V_j - V_i)/h, and the SG flux of that edge
//! vanishes iff P_j / P_i = exp(-(V_j - V_i)/D). So P_i = exp(-V_i/D) makes every flux zero: it is
//! the discrete steady state on the line, the radial line (any face areas) and the square, even
//! though u/|u| is discontinuous at the origin (the origin is a node; only differences of
//! V = gamma |u| enter). What remains is the normalisation: exact on the lines (exponential
//! interpolant), a lattice sum on the square (O((a h)^3) from the cusp at the origin). With
//! [`EdgeRule::Midpoint`](super::EdgeRule) the square's edges that miss the axes see a . t at
//! one point, the discrete drift is no longer a discrete gradient, and there is a truncation error.

use super::assemble::{assemble, Generator, Operator, Stencil5, Tridiag};
use super::density::Density;
use super::drift::FpModel;
use super::grid::{out_of_range, Grid};
use super::linalg::{bicgstab, Ilu0, ThomasLu};
use super::mg::Multigrid;
use crate::LangevinError;

/// How the steady state is found on the 1D and radial lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LineMethod {
    /// The zero-flux recursion P_{i+1} = P_i e^{x_i} (exact for SG, O(n)).
    #[default]
    Recursion,
    /// The pinned tridiagonal system by the Thomas algorithm.
    Thomas,
}

/// The starting point (and scaling) of the iterative solve on the square.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Guess {
    /// pi = exp(-V/D) of the model's potential part.
    #[default]
    Gibbs,
    /// pi = 1: no prior knowledge (the honest benchmark).
    Flat,
}

/// Settings of [`steady_state`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyOptions {
    pub line_method: LineMethod,
    pub guess: Guess,
    /// Relative residual of the scaled system on the square.
    pub tol: f64,
    /// BiCGSTAB iteration cap on the square.
    pub max_iter: usize,
    /// Multigrid V-cycle preconditioning on the square (else ILU(0)).
    pub multigrid: bool,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        SteadyOptions {
            line_method: LineMethod::Recursion,
            guess: Guess::Gibbs,
            tol: 1e-12,
            max_iter: 5000,
            multigrid: true,
        }
    }
}

/// A normalised steady state and how it was obtained.
#[derive(Clone, Debug)]
pub struct SteadyState {
    pub density: Density,
    /// BiCGSTAB iterations (0 on the lines).
    pub iterations: usize,
    /// Final relative residual of the scaled system (0 on the lines).
    pub relative_residual: f64,
    /// The largest cell Peclet number |F h / D| of the grid.
    pub max_peclet: f64,
    /// The pinned node.
    pub pinned: usize,
}

/// Steady state of `model` on `grid`, normalised to 1.
///
/// ```
/// use granvdf_langevin::fp::{steady_state, stationary_density, truncated_mass, FpModel, Grid, SteadyOptions};
/// let grid = Grid::Radial { dim: 3, cells: 200, extent: 10.0 };
/// let st = steady_state(grid, &FpModel::coulomb(2.0, 1.0).unwrap(), &SteadyOptions::default()).unwrap();
/// let exact = |r: f64| stationary_density(3, 2.0, r) / truncated_mass(3, 2.0, 10.0);
/// let r = grid.axis();
/// for i in [0, 50, 200] {
///     assert!((st.density.values[i] / exact(r[i]) - 1.0).abs() < 1e-13);
/// }
/// ```
pub fn steady_state(
    grid: Grid,
    model: &FpModel,
    opts: &SteadyOptions,
) -> Result<SteadyState, LangevinError> {
    let op = assemble(grid, model)?;
    steady_state_of(&op, model, opts)
}

/// [`steady_state`] for an assembled operator (`model` supplies the potential of the guess).
pub fn steady_state_of(
    op: &Operator,
    model: &FpModel,
    opts: &SteadyOptions,
) -> Result<SteadyState, LangevinError> {
    let (values, iterations, relative_residual, pinned) = match (&op.generator, opts.line_method) {
        (Generator::Line(_), LineMethod::Recursion) => (recursion(&op.log_ratios), 0, 0.0, 0),
        (Generator::Line(t), LineMethod::Thomas) => {
            let mut pin = potential_minimum(op.grid, model, opts.guess);
            let mut v = pinned_thomas(t, pin)?;
            let top = argmax(&v);
            if v[top] > 1e6 * v[pin] {
                pin = top;
                v = pinned_thomas(t, pin)?;
            }
            (v, 0, 0.0, pin)
        }
        (Generator::Square(k), _) => square(op.grid, k, model, opts)?,
    };
    let mut density = Density {
        grid: op.grid,
        values,
    };
    let mass = match (&op.generator, opts.line_method) {
        (Generator::Line(_), LineMethod::Recursion) => density.mass_with_log_ratios(&op.log_ratios),
        _ => density.speed_moment(0),
    };
    density.values.iter_mut().for_each(|p| *p /= mass);
    if !(mass > 0.0 && mass.is_finite()) {
        return Err(out_of_range(
            "mass",
            mass,
            "finite and > 0 before normalisation",
        ));
    }
    Ok(SteadyState {
        density,
        iterations,
        relative_residual,
        max_peclet: op.max_peclet,
        pinned,
    })
}

/// ln P by the compensated (Neumaier) running sum of the zero-flux log ratios, then P / max P.
fn recursion(log_ratios: &[f64]) -> Vec<f64> {
    let mut l = Vec::with_capacity(log_ratios.len() + 1);
    let (mut sum, mut comp) = (0.0f64, 0.0f64);
    l.push(0.0);
    for &x in log_ratios {
        let t = sum + x;
        comp += if sum.abs() >= x.abs() {
            (sum - t) + x
        } else {
            (x - t) + sum
        };
        sum = t;
        l.push(sum + comp);
    }
    let top = l.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    l.iter().map(|v| (v - top).exp()).collect()
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |b, i| if v[i] > v[b] { i } else { b })
}

/// The node of least potential (the density peak of the guess), or the centre for a flat guess.
fn potential_minimum(grid: Grid, model: &FpModel, guess: Guess) -> usize {
    let axis = grid.axis();
    let centre = match grid {
        Grid::Radial { .. } => 0,
        Grid::Line { .. } => grid.len() / 2,
        Grid::Cartesian { .. } => grid.len() / 2,
    };
    let no_potential =
        model.friction == super::drift::Friction::None && model.external == [0.0, 0.0];
    if guess == Guess::Flat || no_potential {
        return centre;
    }
    let v: Vec<f64> = (0..grid.len())
        .map(|k| -model.potential(grid.point(&axis, k)))
        .collect();
    argmax(&v)
}

/// Solves K P = 0 with P_pin = 1 (row `pin` replaced by the identity, its column moved right).
fn pinned_thomas(t: &Tridiag, pin: usize) -> Result<Vec<f64>, LangevinError> {
    let n = t.diag.len();
    let mut a = t.clone();
    let mut rhs = vec![0.0; n];
    a.diag[pin] = 1.0;
    a.lower[pin] = 0.0;
    a.upper[pin] = 0.0;
    rhs[pin] = 1.0;
    if pin > 0 {
        rhs[pin - 1] = -a.upper[pin - 1];
        a.upper[pin - 1] = 0.0;
    }
    if pin + 1 < n {
        rhs[pin + 1] = -a.lower[pin + 1];
        a.lower[pin + 1] = 0.0;
    }
    ThomasLu::new(&a)?.solve(&mut rhs);
    Ok(rhs)
}

type SquareSolve = (Vec<f64>, usize, f64, usize);

/// Exponents of pi = exp(-V/D), max 0 (pi underflows to 0 in far tails, where P is then 0).
fn gibbs_exponents(grid: Grid, model: &FpModel, guess: Guess) -> Vec<f64> {
    if guess == Guess::Flat {
        return vec![0.0; grid.len()];
    }
    let axis = grid.axis();
    let dmean = 0.5 * (model.diffusion[0] + model.diffusion[1]);
    let v: Vec<f64> = (0..grid.len())
        .map(|i| -model.potential(grid.point(&axis, i)) / dmean)
        .collect();
    let top = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    v.iter().map(|e| e - top).collect()
}

/// The coarse levels below the fine one: every grid with cells/2^l even-halvable, >= 8 cells, on
/// which the pinned node is a node; each the pinned, scaled SG system of the same model.
fn coarse_levels(
    grid: Grid,
    model: &FpModel,
    guess: Guess,
    pin: usize,
) -> Result<Vec<(Stencil5, Option<usize>)>, LangevinError> {
    let (mut cells, extent) = (grid.cells(), grid.extent());
    let (mut pi, mut pj) = (pin % (cells + 1), pin / (cells + 1));
    let mut out = Vec::new();
    while cells % 2 == 0 && cells / 2 >= 8 && pi % 2 == 0 && pj % 2 == 0 {
        cells /= 2;
        pi /= 2;
        pj /= 2;
        let g = Grid::Cartesian { cells, extent };
        let Generator::Square(k) = assemble(g, model)?.generator else {
            unreachable!("square grid")
        };
        let p = pi + (cells + 1) * pj;
        let (a, _) = pinned_scaled(&k, &gibbs_exponents(g, model, guess), p);
        out.push((a, Some(p)));
    }
    Ok(out)
}

fn square(
    grid: Grid,
    k: &Stencil5,
    model: &FpModel,
    opts: &SteadyOptions,
) -> Result<SquareSolve, LangevinError> {
    let expo = gibbs_exponents(grid, model, opts.guess);
    let mut pin = potential_minimum(grid, model, opts.guess);
    let mut total = 0;
    for _attempt in 0..2 {
        let (a, b) = pinned_scaled(k, &expo, pin);
        let mut rho = vec![1.0; b.len()];
        let coarse = if opts.multigrid {
            coarse_levels(grid, model, opts.guess, pin)?
        } else {
            Vec::new()
        };
        let stats = if coarse.is_empty() {
            let pre = Ilu0::new(&a)?;
            bicgstab(
                &a,
                |r, z| pre.solve(&a, r, z),
                &b,
                &mut rho,
                opts.tol,
                opts.max_iter,
            )?
        } else {
            let mut systems = vec![(a.clone(), Some(pin))];
            systems.extend(coarse);
            let mg = Multigrid::new(systems)?;
            bicgstab(
                &a,
                |r, z| mg.apply(r, z),
                &b,
                &mut rho,
                opts.tol,
                opts.max_iter,
            )?
        };
        total += stats.iterations;
        let p: Vec<f64> = rho
            .iter()
            .zip(&expo)
            .map(|(r, e)| if *e < -745.0 { 0.0 } else { r * e.exp() })
            .collect();
        let top = argmax(&p);
        if p[top] <= 1e6 * p[pin] {
            return Ok((p, total, stats.relative_residual, pin));
        }
        pin = top;
    }
    Err(out_of_range(
        "pinned_node_density",
        0.0,
        "the density peak (no converged pin found)",
    ))
}

/// diag(1/pi) K~ diag(pi) and its right-hand side, K~ the stencil with row `pin` the identity and
/// column `pin` moved to the right-hand side (pinning rho_pin = 1).
fn pinned_scaled(k: &Stencil5, expo: &[f64], pin: usize) -> (Stencil5, Vec<f64>) {
    let m = k.m;
    let n = k.diag.len();
    // K_ik pi_k / pi_i as -exp(ln(-K_ik) + e_k - e_i): no overflow where pi_k / pi_i would
    let scaled = |kik: f64, from: usize, to: usize| {
        if kik == 0.0 {
            0.0
        } else {
            -((-kik).ln() + expo[from] - expo[to]).exp()
        }
    };
    let mut a = k.clone();
    for i in 0..n {
        if i % m > 0 {
            a.west[i] = scaled(k.west[i], i - 1, i);
        }
        if i % m + 1 < m {
            a.east[i] = scaled(k.east[i], i + 1, i);
        }
        if i >= m {
            a.south[i] = scaled(k.south[i], i - m, i);
        }
        if i + m < n {
            a.north[i] = scaled(k.north[i], i + m, i);
        }
    }
    let mut b = vec![0.0; n];
    b[pin] = 1.0;
    a.diag[pin] = 1.0;
    a.west[pin] = 0.0;
    a.east[pin] = 0.0;
    a.south[pin] = 0.0;
    a.north[pin] = 0.0;
    if !pin.is_multiple_of(m) {
        b[pin - 1] = -a.east[pin - 1];
        a.east[pin - 1] = 0.0;
    }
    if pin % m + 1 < m {
        b[pin + 1] = -a.west[pin + 1];
        a.west[pin + 1] = 0.0;
    }
    if pin >= m {
        b[pin - m] = -a.north[pin - m];
        a.north[pin - m] = 0.0;
    }
    if pin + m < n {
        b[pin + m] = -a.south[pin + m];
        a.south[pin + m] = 0.0;
    }
    (a, b)
}
