//! The nonlinear fit D = a T^b + c (the letter's best fit, a = 0.0735, b = 0.452, c = -0.0078),
//! by Levenberg-Marquardt ([`LevenbergMarquardt`]) under argmin's executor, started from the
//! linear sqrt fit (b = 1/2) and from a log-log fit (c = 0); the lower chi^2 wins. Errors from the
//! Jacobian at the optimum, covariance (J^T W J)^-1, or s^2 (J^T W J)^-1 if asked.

use super::lm::LevenbergMarquardt;
use super::{
    finish_cov, fit_line, fit_sqrt, goodness, power_model, validate, FitError, FitOptions,
    FitResult, Point,
};
use argmin::core::{Error, Executor, Jacobian, Operator, State, TerminationReason};
use nalgebra::DMatrix;

const MODEL: &str = "D = a T^b + c";
const MAX_ITERS: u64 = 500;

/// Weighted residuals (a T_i^b + c - D_i) / sigma_i of the power law.
struct PowerLaw<'a> {
    t: &'a [f64],
    d: &'a [f64],
    sigma: &'a [f64],
}

impl Operator for PowerLaw<'_> {
    type Param = Vec<f64>;
    type Output = Vec<f64>;
    fn apply(&self, p: &Vec<f64>) -> Result<Vec<f64>, Error> {
        Ok((0..self.t.len())
            .map(|i| (power_model(p, self.t[i]) - self.d[i]) / self.sigma[i])
            .collect())
    }
}

impl Jacobian for PowerLaw<'_> {
    type Param = Vec<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &Vec<f64>) -> Result<DMatrix<f64>, Error> {
        let n = self.t.len();
        Ok(DMatrix::from_fn(n, 3, |i, k| {
            let tb = self.t[i].powf(p[1]);
            let v = match k {
                0 => tb,
                1 => p[0] * tb * self.t[i].ln(),
                _ => 1.0,
            };
            v / self.sigma[i]
        }))
    }
}

/// One Levenberg-Marquardt run from `start`: (parameters, chi^2, iterations).
fn run_lm(
    t: &[f64],
    d: &[f64],
    sigma: &[f64],
    start: Vec<f64>,
) -> Result<(Vec<f64>, f64, u64), FitError> {
    let problem = PowerLaw { t, d, sigma };
    let res = Executor::new(problem, LevenbergMarquardt::default())
        .configure(|s| s.param(start).max_iters(MAX_ITERS))
        .run()
        .map_err(|e| FitError::Solver {
            model: MODEL,
            message: e.to_string(),
        })?;
    let st = res.state();
    if st.get_termination_reason() != Some(&TerminationReason::SolverConverged) {
        return Err(FitError::NoConvergence {
            model: MODEL,
            iterations: st.get_iter(),
        });
    }
    let p = st
        .get_best_param()
        .expect("a converged run has a best point")
        .clone();
    Ok((p, st.get_best_cost(), st.get_iter()))
}

/// Starting points: the sqrt fit (a, 1/2, b) and the log-log line through the points with D > 0.
fn starts(pts: &[Point]) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    if let Ok(f) = fit_sqrt(pts, &FitOptions::default()) {
        out.push(vec![f.params[0], 0.5, f.params[1]]);
    }
    let pos: Vec<&Point> = pts.iter().filter(|p| p.d > 0.0).collect();
    let x: Vec<f64> = pos.iter().map(|p| p.t.ln()).collect();
    let y: Vec<f64> = pos.iter().map(|p| p.d.ln()).collect();
    let s: Vec<f64> = pos.iter().map(|p| p.d_err / p.d).collect();
    if let Ok(l) = fit_line(&x, &y, &s) {
        out.push(vec![l.intercept.exp(), l.slope, 0.0]);
    }
    if out.is_empty() {
        out.push(vec![0.07, 0.5, 0.0]);
    }
    out
}

/// The best of the runs from every start (or from `start` only, if given).
fn best_run(
    t: &[f64],
    d: &[f64],
    sigma: &[f64],
    starts: Vec<Vec<f64>>,
) -> Result<(Vec<f64>, f64, u64), FitError> {
    let mut best: Option<(Vec<f64>, f64, u64)> = None;
    let mut last_err = None;
    for s in starts {
        match run_lm(t, d, sigma, s) {
            Ok(r) if best.as_ref().is_none_or(|b| r.1 < b.1) => best = Some(r),
            Ok(_) => {}
            Err(e) => last_err = Some(e),
        }
    }
    best.ok_or_else(|| last_err.expect("at least one start"))
}

/// Fits D = a T^b + c (parameters "a" in d^(3/2) g^(1/2) per (m g d)^b, "b" dimensionless, "c"
/// in d^(3/2) g^(1/2)); `start` overrides the automatic starting points.
///
/// With `opts.effective_variance` the error of T enters as sigma_eff^2 = sigma_D^2 +
/// (a b T^(b-1) sigma_T)^2, re-fitted until the parameters change by less than 1e-10 relative.
pub fn fit_power(
    pts: &[Point],
    opts: &FitOptions,
    start: Option<[f64; 3]>,
) -> Result<FitResult, FitError> {
    validate(MODEL, pts, 3)?;
    let t: Vec<f64> = pts.iter().map(|p| p.t).collect();
    let d: Vec<f64> = pts.iter().map(|p| p.d).collect();
    let mut sigma: Vec<f64> = pts.iter().map(|p| p.d_err).collect();
    let first = match start {
        Some(s) => vec![s.to_vec()],
        None => starts(pts),
    };
    let (mut p, mut chi2, mut iters) = best_run(&t, &d, &sigma, first)?;
    if opts.effective_variance && pts.iter().any(|q| q.t_err > 0.0) {
        for _ in 0..50 {
            sigma = pts
                .iter()
                .map(|q| {
                    (q.d_err.powi(2) + (p[0] * p[1] * q.t.powf(p[1] - 1.0) * q.t_err).powi(2))
                        .sqrt()
                })
                .collect();
            let (p2, c2, i2) = best_run(&t, &d, &sigma, vec![p.clone()])?;
            let change = p2
                .iter()
                .zip(&p)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1e-300))
                .fold(0.0, f64::max);
            (p, chi2, iters) = (p2, c2, iters + i2);
            if change < 1e-10 {
                break;
            }
        }
    }
    let j = PowerLaw {
        t: &t,
        d: &d,
        sigma: &sigma,
    }
    .jacobian(&p)
    .expect("the Jacobian is infallible");
    let inv = (j.transpose() * &j)
        .try_inverse()
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .ok_or(FitError::Singular { model: MODEL })?;
    let (dof, reduced_chi2, p_value) = goodness(chi2, pts.len(), 3);
    let cov = (0..3)
        .map(|r| (0..3).map(|c| inv[(r, c)]).collect())
        .collect();
    let (cov, stderr) = finish_cov(cov, chi2, dof, opts.error_scale);
    if stderr.iter().any(|s| !s.is_finite()) {
        return Err(FitError::Singular { model: MODEL });
    }
    Ok(FitResult {
        model: MODEL.into(),
        names: vec!["a".into(), "b".into(), "c".into()],
        params: p,
        cov,
        stderr,
        chi2,
        dof,
        reduced_chi2,
        p_value,
        error_scale: opts.error_scale,
        iterations: iters,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::testdata::{letter_power, synthetic};

    #[test]
    fn the_power_law_fit_recovers_the_letters_law_within_its_errors() {
        let pts = synthetic(11, 60, 0.002, 0.0, letter_power);
        let f = fit_power(&pts, &FitOptions::default(), None).unwrap();
        for (name, truth) in [("a", 0.0735), ("b", 0.452), ("c", -0.0078)] {
            let (v, s) = f.param(name).unwrap();
            assert!(
                (v - truth).abs() < 3.0 * s,
                "{name} = {v} +- {s}, truth {truth}"
            );
            assert!(
                s < 0.1 * truth.abs() || (name == "c" && s < 0.01),
                "{name}: error {s} too large"
            );
        }
        assert_eq!(f.dof, 57);
        assert!(f.p_value.unwrap() > 0.001 && (f.reduced_chi2.unwrap() - 1.0).abs() < 0.5);
    }

    #[test]
    fn noise_free_power_law_data_are_fitted_to_rounding_from_a_far_start() {
        let mut pts = synthetic(2, 15, 1e-3, 0.0, letter_power);
        pts.iter_mut().for_each(|p| p.d = letter_power(p.t));
        let f = fit_power(&pts, &FitOptions::default(), Some([1.0, 1.5, 1.0])).unwrap();
        assert!((f.params[1] - 0.452).abs() < 1e-7, "{:?}", f.params);
        assert!(f.chi2 < 1e-12);
    }

    #[test]
    fn power_law_errors_match_the_scatter_over_many_data_sets() {
        let mut b = Vec::new();
        let mut se = 0.0;
        for k in 0..100 {
            let f = fit_power(
                &synthetic(500 + k, 25, 0.002, 0.0, letter_power),
                &FitOptions::default(),
                None,
            )
            .unwrap();
            b.push(f.params[1]);
            se += f.stderr[1] / 100.0;
        }
        let mean = b.iter().sum::<f64>() / 100.0;
        let sd = (b.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 99.0).sqrt();
        assert!(
            (sd / se - 1.0).abs() < 0.25,
            "scatter {sd}, mean error {se}"
        );
        assert!(
            (mean - 0.452).abs() < 3.0 * sd / 10.0 + 0.01,
            "mean b {mean}"
        );
    }

    #[test]
    fn the_effective_variance_power_fit_converges_and_widens_the_errors() {
        let pts = synthetic(4, 30, 0.002, 0.04, letter_power);
        let plain = fit_power(&pts, &FitOptions::default(), None).unwrap();
        let ev = fit_power(
            &pts,
            &FitOptions {
                effective_variance: true,
                ..Default::default()
            },
            None,
        )
        .unwrap();
        assert!(ev.stderr[1] > plain.stderr[1] && ev.chi2 < plain.chi2);
    }

    #[test]
    fn too_few_points_for_three_parameters_are_refused() {
        let pts = synthetic(1, 2, 0.01, 0.0, letter_power);
        let e = fit_power(&pts, &FitOptions::default(), None).unwrap_err();
        assert_eq!(
            e,
            FitError::TooFewPoints {
                model: MODEL,
                n: 2,
                p: 3
            }
        );
        assert!(e.to_string().contains("give at least 3 points"));
    }
}
