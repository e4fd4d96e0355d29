//! The fitting stage (the letter's fit of D(T)): the diffusion coefficient D measured by the DEM (from the
//! mean-squared displacement) against the granular temperature T (from the VDF), fitted as
//! D = a sqrt(T) + b (weighted linear least squares) and D = a T^b + c (nonlinear, argmin), with
//! parameter errors and goodness of fit; gamma from the letter's reading of the coefficient a; the
//! Coulomb-Langevin model's own spatial diffusion at that gamma beside the measured D.
//!
//! Units: d = m = g = 1 (sphere diameter, mass and gravity), so T is in m g d and D in d^(3/2) g^(1/2) (an MSD slope, d^2 per
//! sqrt(d/g); the letter scales D by d^(1/2) g^(3/2), the unit of a velocity-space diffusion, though
//! it measures D from the MSD).
//!
//! Everything here takes plain data ([`Point`]) and returns typed errors ([`FitError`]); nothing
//! prints. The usual entry is [`report::fit_all`], which runs every fit of one table.
//!
//! ```
//! use granvdf::fit::{fit_sqrt, FitOptions, Point};
//! // the letter's D = 0.0744 sqrt(T) - 0.0054, sampled without noise, comes back exactly
//! let pts: Vec<Point> = [0.2, 0.5, 1.0, 2.0, 4.0]
//!     .iter()
//!     .map(|&t| Point::new(t, 0.0, 0.0744 * f64::sqrt(t) - 0.0054, 0.001))
//!     .collect();
//! let f = fit_sqrt(&pts, &FitOptions::default()).unwrap();
//! assert!((f.params[0] - 0.0744).abs() < 1e-9 && (f.params[1] + 0.0054).abs() < 1e-9);
//! ```
// Library API for `granvdf reproduce`; the `fit` command uses only part of it.

pub mod compare;
pub mod job;
mod langevin_cmp;
mod linear;
mod lm;
mod power;
pub mod report;
pub mod table;

pub use langevin_cmp::{
    gamma_from_sqrt_coefficient, k1_marginal_scaled, langevin_comparison,
    langevin_spatial_diffusion, ComparisonRow, GammaReading,
};
pub use linear::{fit_line, fit_sqrt};
pub use power::fit_power;

use serde::Serialize;

/// One measurement: a temperature and a diffusion coefficient, each with a 1-sigma error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    /// Granular temperature T = m <v_x^2>, in m g d (> 0).
    pub t: f64,
    /// 1-sigma error of T, in m g d (>= 0; 0 if unknown).
    pub t_err: f64,
    /// Diffusion coefficient D from <(r - r0)^2> = 4 D t, in d^(3/2) g^(1/2).
    pub d: f64,
    /// 1-sigma error of D, in d^(3/2) g^(1/2) (> 0).
    pub d_err: f64,
    /// Group label, e.g. "N=1000" (free text, may be empty).
    pub group: String,
}

impl Point {
    /// A point without a group label.
    pub fn new(t: f64, t_err: f64, d: f64, d_err: f64) -> Self {
        Self {
            t,
            t_err,
            d,
            d_err,
            group: String::new(),
        }
    }
}

/// Errors of the fitting stage; each message names the fix.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    #[error("{model}: {n} points for {p} parameters; give at least {p} points")]
    TooFewPoints {
        model: &'static str,
        n: usize,
        p: usize,
    },
    #[error("point {index}: {what} = {value} is not a finite number; fix or remove that row")]
    NotFinite {
        index: usize,
        what: &'static str,
        value: f64,
    },
    #[error("point {index}: {what} = {value} must be {bound}; fix that row (an error bar of 0 would give it infinite weight)")]
    OutOfRange {
        index: usize,
        what: &'static str,
        value: f64,
        bound: &'static str,
    },
    #[error("{model}: the normal equations are singular (are all temperatures equal?); use points at several temperatures")]
    Singular { model: &'static str },
    #[error("{model}: no convergence after {iterations} iterations; check the data or give a starting point")]
    NoConvergence {
        model: &'static str,
        iterations: u64,
    },
    #[error("{model}: solver failed: {message}")]
    Solver {
        model: &'static str,
        message: String,
    },
}

/// How the parameter covariance is scaled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorScale {
    /// (J^T W J)^-1: the error bars are taken as true 1-sigma errors.
    #[default]
    Absolute,
    /// s^2 (J^T W J)^-1 with s^2 = chi^2 / dof: the error bars give relative weights only.
    ReducedChi2,
}

/// Options shared by the fits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FitOptions {
    /// Effective variance: add the error of T through the model's slope,
    /// sigma_eff^2 = sigma_D^2 + (dD/dT sigma_T)^2, iterated to convergence.
    pub effective_variance: bool,
    /// How the covariance is scaled.
    pub error_scale: ErrorScale,
}

/// The result of one fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitResult {
    /// The model, e.g. "D = a sqrt(T) + b".
    pub model: String,
    /// Parameter names, in the order of `params`.
    pub names: Vec<String>,
    /// Best-fit parameters.
    pub params: Vec<f64>,
    /// Parameter covariance (scaled as `error_scale` says).
    pub cov: Vec<Vec<f64>>,
    /// Standard errors, sqrt of the diagonal of `cov`.
    pub stderr: Vec<f64>,
    /// chi^2 = sum of squared weighted residuals (with the final effective variances).
    pub chi2: f64,
    /// Degrees of freedom n - p.
    pub dof: usize,
    /// chi^2 / dof (None if dof = 0).
    pub reduced_chi2: Option<f64>,
    /// P(chi^2_dof > chi^2), the probability of a worse fit by chance (None if dof = 0).
    pub p_value: Option<f64>,
    /// How `cov` was scaled.
    pub error_scale: ErrorScale,
    /// Iterations (effective-variance passes for the linear fit, solver steps for the power law).
    pub iterations: u64,
}

impl FitResult {
    /// The value and standard error of the parameter called `name`.
    pub fn param(&self, name: &str) -> Option<(f64, f64)> {
        let i = self.names.iter().position(|n| n == name)?;
        Some((self.params[i], self.stderr[i]))
    }
}

/// Checks the points: finite values, T > 0, sigma_T >= 0, sigma_D > 0, at least `p` points.
pub fn validate(model: &'static str, pts: &[Point], p: usize) -> Result<(), FitError> {
    if pts.len() < p {
        return Err(FitError::TooFewPoints {
            model,
            n: pts.len(),
            p,
        });
    }
    for (index, q) in pts.iter().enumerate() {
        for (what, value) in [
            ("T", q.t),
            ("T_err", q.t_err),
            ("D", q.d),
            ("D_err", q.d_err),
        ] {
            if !value.is_finite() {
                return Err(FitError::NotFinite { index, what, value });
            }
        }
        if q.t <= 0.0 {
            return Err(FitError::OutOfRange {
                index,
                what: "T",
                value: q.t,
                bound: "> 0",
            });
        }
        if q.t_err < 0.0 {
            return Err(FitError::OutOfRange {
                index,
                what: "T_err",
                value: q.t_err,
                bound: ">= 0",
            });
        }
        if q.d_err <= 0.0 {
            return Err(FitError::OutOfRange {
                index,
                what: "D_err",
                value: q.d_err,
                bound: "> 0",
            });
        }
    }
    Ok(())
}

/// chi^2, dof, reduced chi^2 and p-value for `n` points and `p` parameters.
pub(crate) fn goodness(chi2: f64, n: usize, p: usize) -> (usize, Option<f64>, Option<f64>) {
    let dof = n.saturating_sub(p);
    if dof == 0 {
        return (0, None, None);
    }
    let pv = granvdf_langevin::stats::chi_square_p_value(chi2, dof);
    (dof, Some(chi2 / dof as f64), (!pv.is_nan()).then_some(pv))
}

/// Scales a covariance matrix by chi^2 / dof if asked (and dof > 0); returns it with the errors.
pub(crate) fn finish_cov(
    mut cov: Vec<Vec<f64>>,
    chi2: f64,
    dof: usize,
    scale: ErrorScale,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    if scale == ErrorScale::ReducedChi2 && dof > 0 {
        let s2 = chi2 / dof as f64;
        cov.iter_mut().flatten().for_each(|c| *c *= s2);
    }
    let se = (0..cov.len()).map(|i| cov[i][i].max(0.0).sqrt()).collect();
    (cov, se)
}

/// The model D = a sqrt(T) + b at temperature `t`, for `p` = [a, b].
pub fn sqrt_model(p: &[f64], t: f64) -> f64 {
    p[0] * t.sqrt() + p[1]
}

/// The model D = a T^b + c at temperature `t`, for `p` = [a, b, c].
pub fn power_model(p: &[f64], t: f64) -> f64 {
    p[0] * t.powf(p[1]) + p[2]
}

#[cfg(test)]
pub(crate) mod testdata;
