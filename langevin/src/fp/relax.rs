//! Relaxation toward the steady state by implicit time stepping of V dP/dt = -K P:
//! backward Euler (V + dt K) P' = V P, and Crank-Nicolson (V + dt K / 2) P' = (V - dt K / 2) P.
//!
//! Both conserve the mass sum V_i P_i exactly in exact arithmetic (1^T K = 0); on the lines the
//! direct tridiagonal solve keeps it to round-off, on the square to the BiCGSTAB tolerance. Backward
//! Euler keeps the density non-negative at any dt (V + dt K is an M-matrix); Crank-Nicolson does
//! not for dt beyond the explicit limit and leaves stiff modes undamped, hence its backward-Euler
//! startup steps (Rannacher smoothing) for a rough initial density.

use super::assemble::{assemble, Generator, Operator, Stencil5, Tridiag};
use super::density::Density;
use super::drift::FpModel;
use super::grid::{out_of_range, Grid};
use super::linalg::{bicgstab, Ilu0, ThomasLu};
use crate::LangevinError;

/// The implicit scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScheme {
    /// First order, L-stable, positivity preserving.
    BackwardEuler,
    /// Second order; the first `startup` steps are backward Euler.
    CrankNicolson { startup: usize },
}

#[allow(clippy::large_enum_variant)] // one per relaxation: boxing the large variant buys nothing
enum Stepper {
    Line {
        k: Tridiag,
        lu: ThomasLu,
        lu_be: Option<ThomasLu>,
    },
    Square {
        k: Stencil5,
        a: Stencil5,
        pre: Ilu0,
        be: Option<(Stencil5, Ilu0)>,
    },
}

/// A density being relaxed: the one loop owner calls [`Relaxation::step`] or
/// [`Relaxation::run_until`]; observers see the state between steps.
pub struct Relaxation {
    grid: Grid,
    volumes: Vec<f64>,
    scheme: TimeScheme,
    dt: f64,
    stepper: Stepper,
    state: Vec<f64>,
    /// Time reached, in sqrt(d/g).
    pub time: f64,
    /// Steps taken.
    pub steps: usize,
    /// Total BiCGSTAB iterations (square only).
    pub iterations: usize,
    /// Relative residual tolerance of the solves on the square.
    pub tol: f64,
}

fn shifted_line(k: &Tridiag, v: &[f64], c: f64) -> Tridiag {
    Tridiag {
        lower: k.lower.iter().map(|x| c * x).collect(),
        diag: k.diag.iter().zip(v).map(|(x, vi)| vi + c * x).collect(),
        upper: k.upper.iter().map(|x| c * x).collect(),
    }
}

fn shifted_square(k: &Stencil5, v: &[f64], c: f64) -> Stencil5 {
    let s = |x: &Vec<f64>| x.iter().map(|y| c * y).collect();
    Stencil5 {
        m: k.m,
        diag: k.diag.iter().zip(v).map(|(x, vi)| vi + c * x).collect(),
        west: s(&k.west),
        east: s(&k.east),
        south: s(&k.south),
        north: s(&k.north),
    }
}

fn tridiag_apply(k: &Tridiag, x: &[f64], y: &mut [f64]) {
    let n = x.len();
    for i in 0..n {
        let mut s = k.diag[i] * x[i];
        if i > 0 {
            s += k.lower[i] * x[i - 1];
        }
        if i + 1 < n {
            s += k.upper[i] * x[i + 1];
        }
        y[i] = s;
    }
}

impl Relaxation {
    /// Starts from `initial` (nodal values; not renormalised) with time step `dt` in sqrt(d/g).
    ///
    /// ```
    /// use granvdf_langevin::fp::{FpModel, Grid, Relaxation, TimeScheme};
    /// let grid = Grid::Line { cells: 100, extent: 5.0 };
    /// let p0: Vec<f64> = grid.axis().iter().map(|u| (-u * u).exp()).collect();
    /// let mut r = Relaxation::new(grid, &FpModel::coulomb(1.0, 1.0).unwrap(), p0, TimeScheme::BackwardEuler, 0.1).unwrap();
    /// let m0 = r.density().fv_mass();
    /// for _ in 0..50 { r.step().unwrap(); }
    /// assert!((r.density().fv_mass() / m0 - 1.0).abs() < 1e-12);
    /// ```
    pub fn new(
        grid: Grid,
        model: &FpModel,
        initial: Vec<f64>,
        scheme: TimeScheme,
        dt: f64,
    ) -> Result<Self, LangevinError> {
        Self::from_operator(&assemble(grid, model)?, initial, scheme, dt)
    }

    /// [`Relaxation::new`] for an assembled operator.
    pub fn from_operator(
        op: &Operator,
        initial: Vec<f64>,
        scheme: TimeScheme,
        dt: f64,
    ) -> Result<Self, LangevinError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(out_of_range("dt", dt, "finite and > 0"));
        }
        if initial.len() != op.grid.len() {
            return Err(out_of_range(
                "initial_len",
                initial.len() as f64,
                &format!("the grid's {} nodes", op.grid.len()),
            ));
        }
        if let Some(bad) = initial.iter().find(|p| !(p.is_finite() && **p >= 0.0)) {
            return Err(out_of_range("initial_value", *bad, "finite and >= 0"));
        }
        let (theta, startup) = match scheme {
            TimeScheme::BackwardEuler => (1.0, false),
            TimeScheme::CrankNicolson { startup } => (0.5, startup > 0),
        };
        let v = &op.volumes;
        let stepper = match &op.generator {
            Generator::Line(k) => Stepper::Line {
                k: k.clone(),
                lu: ThomasLu::new(&shifted_line(k, v, theta * dt))?,
                lu_be: if startup {
                    Some(ThomasLu::new(&shifted_line(k, v, dt))?)
                } else {
                    None
                },
            },
            Generator::Square(k) => {
                let a = shifted_square(k, v, theta * dt);
                let pre = Ilu0::new(&a)?;
                let be = if startup {
                    let b = shifted_square(k, v, dt);
                    let p = Ilu0::new(&b)?;
                    Some((b, p))
                } else {
                    None
                };
                Stepper::Square {
                    k: k.clone(),
                    a,
                    pre,
                    be,
                }
            }
        };
        Ok(Relaxation {
            grid: op.grid,
            volumes: op.volumes.clone(),
            scheme,
            dt,
            stepper,
            state: initial,
            time: 0.0,
            steps: 0,
            iterations: 0,
            tol: 1e-14,
        })
    }

    /// The current nodal values.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// The current density (a copy).
    pub fn density(&self) -> Density {
        Density {
            grid: self.grid,
            values: self.state.clone(),
        }
    }

    /// Time step in sqrt(d/g).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One time step.
    pub fn step(&mut self) -> Result<(), LangevinError> {
        let euler = match self.scheme {
            TimeScheme::BackwardEuler => true,
            TimeScheme::CrankNicolson { startup } => self.steps < startup,
        };
        let n = self.state.len();
        let mut rhs = vec![0.0; n];
        // rhs = V P (Euler) or V P - dt/2 K P (CN)
        if euler {
            rhs.iter_mut()
                .zip(&self.volumes)
                .zip(&self.state)
                .for_each(|((r, v), p)| *r = v * p);
        } else {
            let mut kp = vec![0.0; n];
            match &self.stepper {
                Stepper::Line { k, .. } => tridiag_apply(k, &self.state, &mut kp),
                Stepper::Square { k, .. } => k.apply(&self.state, &mut kp),
            }
            for i in 0..n {
                rhs[i] = self.volumes[i] * self.state[i] - 0.5 * self.dt * kp[i];
            }
        }
        match &self.stepper {
            Stepper::Line { lu, lu_be, .. } => {
                let f = if euler {
                    lu_be.as_ref().unwrap_or(lu)
                } else {
                    lu
                };
                f.solve(&mut rhs);
                self.state = rhs;
            }
            Stepper::Square { a, pre, be, .. } => {
                let (a, pre) = match (euler, be) {
                    (true, Some((b, p))) => (b, p),
                    _ => (a, pre),
                };
                let stats = bicgstab(
                    a,
                    |r, z| pre.solve(a, r, z),
                    &rhs,
                    &mut self.state,
                    self.tol,
                    1000,
                )?;
                self.iterations += stats.iterations;
            }
        }
        self.time += self.dt;
        self.steps += 1;
        Ok(())
    }

    /// Steps until `t_end` (the last step lands within dt/2 of it), calling `observe` at the start
    /// and every `every` steps.
    pub fn run_until(
        &mut self,
        t_end: f64,
        every: usize,
        mut observe: impl FnMut(&Self),
    ) -> Result<(), LangevinError> {
        let every = every.max(1);
        observe(self);
        while self.time + 0.5 * self.dt < t_end {
            self.step()?;
            if self.steps.is_multiple_of(every) {
                observe(self);
            }
        }
        Ok(())
    }
}

/// An exponential fitted to the tail of a decaying series: y ~ A e^{-rate t}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecayFit {
    /// Decay rate in (sqrt(d/g))^-1.
    pub rate: f64,
    pub amplitude: f64,
    /// The window that was fitted.
    pub t_start: f64,
    pub t_end: f64,
    pub points: usize,
}

/// Least-squares fit of ln y = ln A - rate t over the later half (in time) of the last stretch
/// where y > `floor`; `None` with fewer than 3 points there.
///
/// ```
/// use granvdf_langevin::fp::fit_decay_rate;
/// let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
/// let y: Vec<f64> = t.iter().map(|t| 3.0 * (-0.7 * t).exp()).collect();
/// let fit = fit_decay_rate(&t, &y, 1e-300).unwrap();
/// assert!((fit.rate - 0.7).abs() < 1e-12);
/// ```
pub fn fit_decay_rate(t: &[f64], y: &[f64], floor: f64) -> Option<DecayFit> {
    let last = (0..y.len()).rev().find(|&i| y[i] > floor)?;
    let first = (0..=last).rev().take_while(|&i| y[i] > floor).last()?;
    let t_mid = 0.5 * (t[first] + t[last]);
    let idx: Vec<usize> = (first..=last).filter(|&i| t[i] >= t_mid).collect();
    if idx.len() < 3 {
        return None;
    }
    let n = idx.len() as f64;
    let (mt, ml) = idx
        .iter()
        .fold((0.0, 0.0), |(a, b), &i| (a + t[i] / n, b + y[i].ln() / n));
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &i in &idx {
        sxy += (t[i] - mt) * (y[i].ln() - ml);
        sxx += (t[i] - mt) * (t[i] - mt);
    }
    let slope = sxy / sxx;
    Some(DecayFit {
        rate: -slope,
        amplitude: (ml - slope * mt).exp(),
        t_start: t[idx[0]],
        t_end: t[*idx.last().unwrap()],
        points: idx.len(),
    })
}
