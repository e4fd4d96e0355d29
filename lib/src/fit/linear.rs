//! Weighted linear least squares: a straight line y = a x + b, and D = a sqrt(T) + b on top of it
//! (x = sqrt(T)), optionally with the effective variance that carries sigma_T through the slope.

use super::{finish_cov, goodness, validate, FitError, FitOptions, FitResult, Point};

/// A weighted straight-line fit: slope, intercept, their covariance (from the weights alone) and
/// chi^2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Slope a, in \[y\]/\[x\].
    pub slope: f64,
    /// Intercept b, in \[y\].
    pub intercept: f64,
    /// Covariance [[var a, cov ab], [cov ab, var b]] = (X^T W X)^-1.
    pub cov: [[f64; 2]; 2],
    /// sum w_i (y_i - a x_i - b)^2.
    pub chi2: f64,
}

/// Fits y = a x + b with weights w_i = 1 / sigma_i^2 (x centred on its weighted mean, so the sums
/// do not cancel).
///
/// The inputs are assumed validated (finite, sigma > 0); an error comes only from a singular
/// design (all x equal, or fewer than 2 points).
///
/// ```ignore
/// let l = fit_line(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0], &[1.0; 3]).unwrap();
/// assert!((l.slope - 2.0).abs() < 1e-12 && (l.intercept - 1.0).abs() < 1e-12);
/// ```
pub fn fit_line(x: &[f64], y: &[f64], sigma: &[f64]) -> Result<Line, FitError> {
    const MODEL: &str = "straight line";
    if x.len() < 2 {
        return Err(FitError::TooFewPoints {
            model: MODEL,
            n: x.len(),
            p: 2,
        });
    }
    let w: Vec<f64> = sigma.iter().map(|s| 1.0 / (s * s)).collect();
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(&w).map(|(x, w)| w * x).sum::<f64>() / sw;
    let ym = y.iter().zip(&w).map(|(y, w)| w * y).sum::<f64>() / sw;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for i in 0..x.len() {
        let dx = x[i] - xm;
        sxx += w[i] * dx * dx;
        sxy += w[i] * dx * (y[i] - ym);
    }
    let spread = x.iter().map(|v| (v - xm).abs()).fold(0.0, f64::max);
    if sxx.is_nan() || sxx <= 0.0 || spread <= 1e-12 * xm.abs().max(1e-300) {
        return Err(FitError::Singular { model: MODEL });
    }
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    // With centred x the estimates (slope, ym) are uncorrelated: var ym = 1/sw.
    let va = 1.0 / sxx;
    let cov = [[va, -xm * va], [-xm * va, 1.0 / sw + xm * xm * va]];
    let chi2 = (0..x.len())
        .map(|i| w[i] * (y[i] - slope * x[i] - intercept).powi(2))
        .sum();
    Ok(Line {
        slope,
        intercept,
        cov,
        chi2,
    })
}

/// Fits D = a sqrt(T) + b to the points (weights 1 / sigma_D^2, or with
/// `opts.effective_variance` 1 / (sigma_D^2 + (a sigma_T / (2 sqrt T))^2), iterated until a
/// changes by less than 1e-12 relative, at most 100 passes).
///
/// Parameters "a" (d^(3/2) g^(1/2) per sqrt(m g d)) and "b" (d^(3/2) g^(1/2)).
///
/// ```ignore
/// let pts: Vec<Point> = [1.0, 4.0, 9.0].iter().map(|&t| Point::new(t, 0.0, 2.0 * t.sqrt() - 1.0, 0.1)).collect();
/// let f = fit_sqrt(&pts, &FitOptions::default()).unwrap();
/// assert!((f.params[0] - 2.0).abs() < 1e-12);
/// ```
pub fn fit_sqrt(pts: &[Point], opts: &FitOptions) -> Result<FitResult, FitError> {
    const MODEL: &str = "D = a sqrt(T) + b";
    validate(MODEL, pts, 2)?;
    let x: Vec<f64> = pts.iter().map(|p| p.t.sqrt()).collect();
    let sx: Vec<f64> = pts.iter().map(|p| p.t_err / (2.0 * p.t.sqrt())).collect();
    let y: Vec<f64> = pts.iter().map(|p| p.d).collect();
    let sy: Vec<f64> = pts.iter().map(|p| p.d_err).collect();
    let mut line = fit_line(&x, &y, &sy).map_err(|_| FitError::Singular { model: MODEL })?;
    let mut passes = 1;
    if opts.effective_variance && sx.iter().any(|&s| s > 0.0) {
        for _ in 0..100 {
            let a = line.slope;
            let se: Vec<f64> = sy
                .iter()
                .zip(&sx)
                .map(|(s, t)| (s * s + a * a * t * t).sqrt())
                .collect();
            line = fit_line(&x, &y, &se).map_err(|_| FitError::Singular { model: MODEL })?;
            passes += 1;
            if (line.slope - a).abs() <= 1e-12 * a.abs().max(1e-300) {
                break;
            }
        }
    }
    let (dof, reduced_chi2, p_value) = goodness(line.chi2, pts.len(), 2);
    let cov = line.cov.iter().map(|r| r.to_vec()).collect();
    let (cov, stderr) = finish_cov(cov, line.chi2, dof, opts.error_scale);
    Ok(FitResult {
        model: MODEL.into(),
        names: vec!["a".into(), "b".into()],
        params: vec![line.slope, line.intercept],
        cov,
        stderr,
        chi2: line.chi2,
        dof,
        reduced_chi2,
        p_value,
        error_scale: opts.error_scale,
        iterations: passes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::testdata::{letter_sqrt, synthetic};
    use crate::fit::ErrorScale;

    #[test]
    fn a_straight_line_through_exact_points_is_recovered_to_rounding() {
        let l = fit_line(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 5.0, 7.0], &[0.5; 4]).unwrap();
        assert!((l.slope - 2.0).abs() < 1e-13 && (l.intercept - 1.0).abs() < 1e-13);
        assert!(l.chi2 < 1e-24);
        // var a = 1 / sum w (x - xm)^2 = 0.25 / 5.
        assert!((l.cov[0][0] - 0.05).abs() < 1e-15);
    }

    #[test]
    fn the_sqrt_fit_recovers_known_coefficients_from_noisy_data() {
        let pts = synthetic(7, 40, 0.02, 0.0, letter_sqrt);
        let f = fit_sqrt(&pts, &FitOptions::default()).unwrap();
        let (a, sa) = f.param("a").unwrap();
        let (b, sb) = f.param("b").unwrap();
        assert!((a - 0.0744).abs() < 3.0 * sa, "a = {a} +- {sa}");
        assert!((b + 0.0054).abs() < 3.0 * sb, "b = {b} +- {sb}");
        assert!(sa < 0.01 && f.dof == 38);
        assert!(f.p_value.unwrap() > 0.001);
    }

    #[test]
    fn one_sigma_intervals_cover_the_truth_at_the_stated_rate() {
        let n = 400;
        let (mut ca, mut cb, mut chi2) = (0, 0, 0.0);
        for k in 0..n {
            let pts = synthetic(1000 + k, 12, 0.03, 0.0, letter_sqrt);
            let f = fit_sqrt(&pts, &FitOptions::default()).unwrap();
            ca += ((f.params[0] - 0.0744).abs() < f.stderr[0]) as u32;
            cb += ((f.params[1] + 0.0054).abs() < f.stderr[1]) as u32;
            chi2 += f.chi2 / f.dof as f64;
        }
        // Binomial(400, 0.6827): sd 9.3, so +-3.5 sd is [240, 306].
        for c in [ca, cb] {
            assert!((240..=306).contains(&c), "coverage {c}/400");
        }
        assert!(
            (chi2 / n as f64 - 1.0).abs() < 0.05,
            "mean reduced chi2 {}",
            chi2 / n as f64
        );
    }

    #[test]
    fn the_effective_variance_widens_errors_when_temperatures_are_uncertain() {
        let pts = synthetic(3, 20, 0.01, 0.05, letter_sqrt);
        let plain = fit_sqrt(&pts, &FitOptions::default()).unwrap();
        let ev = fit_sqrt(
            &pts,
            &FitOptions {
                effective_variance: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(ev.stderr[0] > plain.stderr[0] && ev.chi2 < plain.chi2 && ev.iterations > 2);
        let sc = fit_sqrt(
            &pts,
            &FitOptions {
                error_scale: ErrorScale::ReducedChi2,
                ..Default::default()
            },
        )
        .unwrap();
        let r = plain.reduced_chi2.unwrap().sqrt();
        assert!((sc.stderr[0] / plain.stderr[0] - r).abs() < 1e-12);
    }

    #[test]
    fn degenerate_input_gives_a_clear_error() {
        let one = vec![Point::new(1.0, 0.0, 0.07, 0.01)];
        assert!(matches!(
            fit_sqrt(&one, &FitOptions::default()),
            Err(FitError::TooFewPoints { n: 1, p: 2, .. })
        ));
        let mut pts = synthetic(1, 5, 0.01, 0.0, letter_sqrt);
        pts[2].d_err = 0.0;
        let e = fit_sqrt(&pts, &FitOptions::default()).unwrap_err();
        assert!(e.to_string().contains("D_err = 0 must be > 0"), "{e}");
        pts[2].d_err = -1.0;
        assert!(matches!(
            fit_sqrt(&pts, &FitOptions::default()),
            Err(FitError::OutOfRange { index: 2, .. })
        ));
        pts[2].d_err = 0.01;
        pts[3].d = f64::NAN;
        assert!(matches!(
            fit_sqrt(&pts, &FitOptions::default()),
            Err(FitError::NotFinite {
                index: 3,
                what: "D",
                ..
            })
        ));
        let same: Vec<Point> = (0..4)
            .map(|i| Point::new(2.0, 0.0, 0.1 + 0.01 * i as f64, 0.01))
            .collect();
        assert!(matches!(
            fit_sqrt(&same, &FitOptions::default()),
            Err(FitError::Singular { .. })
        ));
    }
}
