//! Linear algebra of the solver: the Thomas algorithm for tridiagonal systems, the 5-point
//! stencil product, its ILU(0) preconditioner, and preconditioned BiCGSTAB.
//!
//! For an M-matrix (positive diagonal, non-positive off-diagonals, non-singular) and a
//! non-negative right-hand side, the Thomas algorithm only ever adds non-negative numbers in its
//! substitutions, so its solution is non-negative in floating point, not just in exact arithmetic.

use super::assemble::{Stencil5, Tridiag};
use super::grid::out_of_range;
use crate::LangevinError;

/// An LU factorisation of a tridiagonal matrix without pivoting (valid for the diagonally
/// dominant M-matrices of this crate), reusable for many right-hand sides.
#[derive(Clone, Debug)]
pub struct ThomasLu {
    lower: Vec<f64>,
    inv_pivot: Vec<f64>,
    upper_scaled: Vec<f64>,
}

impl ThomasLu {
    /// Factorises `t`; fails if a pivot is zero or not finite.
    ///
    /// ```
    /// use granvdf_langevin::fp::{ThomasLu, Tridiag};
    /// let t = Tridiag { lower: vec![0.0, -1.0, -1.0], diag: vec![2.0, 2.0, 2.0], upper: vec![-1.0, -1.0, 0.0] };
    /// let mut x = vec![1.0, 0.0, 1.0];
    /// ThomasLu::new(&t).unwrap().solve(&mut x);
    /// assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-15));
    /// ```
    pub fn new(t: &Tridiag) -> Result<Self, LangevinError> {
        let n = t.diag.len();
        let mut inv_pivot = vec![0.0; n];
        let mut upper_scaled = vec![0.0; n];
        for i in 0..n {
            let pivot = if i == 0 {
                t.diag[0]
            } else {
                t.diag[i] - t.lower[i] * upper_scaled[i - 1]
            };
            if pivot == 0.0 || !pivot.is_finite() {
                return Err(out_of_range(
                    "pivot",
                    pivot,
                    "non-zero and finite (singular system)",
                ));
            }
            inv_pivot[i] = 1.0 / pivot;
            upper_scaled[i] = t.upper[i] * inv_pivot[i];
        }
        Ok(ThomasLu {
            lower: t.lower.clone(),
            inv_pivot,
            upper_scaled,
        })
    }

    /// Solves in place: `rhs` becomes the solution.
    pub fn solve(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        rhs[0] *= self.inv_pivot[0];
        for i in 1..n {
            rhs[i] = (rhs[i] - self.lower[i] * rhs[i - 1]) * self.inv_pivot[i];
        }
        for i in (0..n - 1).rev() {
            rhs[i] -= self.upper_scaled[i] * rhs[i + 1];
        }
    }
}

impl Stencil5 {
    /// y = A x.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        let m = self.m;
        let n = x.len();
        for k in 0..n {
            y[k] = self.diag[k] * x[k];
        }
        for k in 1..n {
            // west[k] is 0 at the start of a row, east[k - 1] at its end
            y[k] += self.west[k] * x[k - 1];
            y[k - 1] += self.east[k - 1] * x[k];
        }
        for k in m..n {
            y[k] += self.south[k] * x[k - m];
            y[k - m] += self.north[k - m] * x[k];
        }
    }
}

/// ILU(0) of a 5-point stencil. For this pattern it only modifies the diagonal:
/// M = (D + L) D^-1 (D + U) with L, U the stencil's own off-diagonals and
/// d_k = a_kk - w_k e_{k-1} / d_{k-1} - s_k n_{k-m} / d_{k-m}.
#[derive(Clone, Debug)]
pub struct Ilu0 {
    inv_d: Vec<f64>,
}

impl Ilu0 {
    /// Factorises; fails on a zero or non-finite pivot.
    pub fn new(a: &Stencil5) -> Result<Self, LangevinError> {
        let m = a.m;
        let mut d = a.diag.clone();
        for k in 0..d.len() {
            if k % m > 0 {
                d[k] -= a.west[k] * a.east[k - 1] / d[k - 1];
            }
            if k >= m {
                d[k] -= a.south[k] * a.north[k - m] / d[k - m];
            }
            if d[k] == 0.0 || !d[k].is_finite() {
                return Err(out_of_range("ilu_pivot", d[k], "non-zero and finite"));
            }
        }
        Ok(Ilu0 {
            inv_d: d.iter().map(|v| 1.0 / v).collect(),
        })
    }

    /// z = M^-1 r.
    pub fn solve(&self, a: &Stencil5, r: &[f64], z: &mut [f64]) {
        let m = a.m;
        let n = r.len();
        // west[k] = 0 at row starts and east[k] = 0 at row ends, so no index tests are needed
        z[0] = r[0] * self.inv_d[0];
        for k in 1..m.min(n) {
            z[k] = (r[k] - a.west[k] * z[k - 1]) * self.inv_d[k];
        }
        for k in m..n {
            z[k] = (r[k] - a.west[k] * z[k - 1] - a.south[k] * z[k - m]) * self.inv_d[k];
        }
        for k in (n - m..n - 1).rev() {
            z[k] -= a.east[k] * z[k + 1] * self.inv_d[k];
        }
        for k in (0..n - m).rev() {
            z[k] -= (a.east[k] * z[k + 1] + a.north[k] * z[k + m]) * self.inv_d[k];
        }
    }
}

/// Outcome of an iterative solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KrylovStats {
    /// BiCGSTAB iterations (each two products and two preconditioner solves).
    pub iterations: usize,
    /// Final ||b - A x||_2 / ||b||_2.
    pub relative_residual: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Right-preconditioned BiCGSTAB (van der Vorst 1992) for A x = b from the guess in `x`, with
/// `pre(r, z)` setting z ~ A^-1 r (a fixed linear map), to
/// ||b - A x|| <= tol ||b||; fails after `max_iter` iterations or on breakdown.
pub fn bicgstab(
    a: &Stencil5,
    pre: impl Fn(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> Result<KrylovStats, LangevinError> {
    let n = b.len();
    let bnorm = dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Ok(KrylovStats {
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let mut r = vec![0.0; n];
    a.apply(x, &mut r);
    r.iter_mut().zip(b).for_each(|(ri, bi)| *ri = bi - *ri);
    let r0 = r.clone();
    let (mut p, mut v, mut y, mut s, mut z, mut t) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    let mut res = dot(&r, &r).sqrt() / bnorm;
    for it in 0..max_iter {
        if res <= tol {
            return Ok(KrylovStats {
                iterations: it,
                relative_residual: res,
            });
        }
        let rho_new = dot(&r0, &r);
        if rho_new == 0.0 || omega == 0.0 {
            break;
        }
        let beta = rho_new / rho * alpha / omega;
        rho = rho_new;
        for k in 0..n {
            p[k] = r[k] + beta * (p[k] - omega * v[k]);
        }
        pre(&p, &mut y);
        a.apply(&y, &mut v);
        alpha = rho / dot(&r0, &v);
        for k in 0..n {
            s[k] = r[k] - alpha * v[k];
        }
        pre(&s, &mut z);
        a.apply(&z, &mut t);
        let tt = dot(&t, &t);
        omega = if tt > 0.0 { dot(&t, &s) / tt } else { 0.0 };
        for k in 0..n {
            x[k] += alpha * y[k] + omega * z[k];
            r[k] = s[k] - omega * t[k];
        }
        res = dot(&r, &r).sqrt() / bnorm;
        if !res.is_finite() {
            break;
        }
    }
    if res <= tol {
        return Ok(KrylovStats {
            iterations: max_iter,
            relative_residual: res,
        });
    }
    Err(out_of_range(
        "relative_residual",
        res,
        &format!("<= tol = {tol:e} within max_iter = {max_iter} (raise max_iter or tol)"),
    ))
}
