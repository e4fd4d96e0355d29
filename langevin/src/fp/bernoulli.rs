//! The Bernoulli function B(x) = x / (e^x - 1) of the Scharfetter-Gummel flux, evaluated without
//! overflow or cancellation at every real x.

/// Below this |x| the Taylor series is used (its first omitted term, x^6 / 30240, is < 1e-17).
const SERIES_LIMIT: f64 = 1e-2;

/// B(x) = x / (e^x - 1), dimensionless; B(0) = 1, B(x) -> 0 as x -> +inf, B(x) ~ -x as x -> -inf.
///
/// Near 0 the series 1 - x/2 + x^2/12 - x^4/720; elsewhere `x / exp_m1(x)`, which has no
/// cancellation (exp_m1 is accurate for small x) and no overflow (for x > 709, exp_m1 is +inf and
/// the quotient the correct limit 0).
///
/// ```
/// use granvdf_langevin::fp::bernoulli;
/// assert_eq!(bernoulli(0.0), 1.0);
/// assert!((bernoulli(1e-9) - (1.0 - 0.5e-9)).abs() < 1e-16);
/// assert_eq!(bernoulli(1e4), 0.0);
/// assert!((bernoulli(-1e4) - 1e4).abs() < 1e-9);
/// // B(-x) = B(x) + x
/// assert!((bernoulli(-2.5) - bernoulli(2.5) - 2.5).abs() < 1e-15);
/// ```
pub fn bernoulli(x: f64) -> f64 {
    if x.abs() < SERIES_LIMIT {
        let x2 = x * x;
        1.0 - 0.5 * x + x2 / 12.0 * (1.0 - x2 / 60.0)
    } else {
        x / x.exp_m1()
    }
}

/// The pair (B(x), B(-x)) of one Scharfetter-Gummel edge, both non-negative.
///
/// The flux from node i to node j at distance h, drift component F along i -> j and diffusion D,
/// is J = (D / h) (B(-x) P_i - B(x) P_j) with the cell Peclet number x = F h / D.
///
/// ```
/// use granvdf_langevin::fp::bernoulli_pair;
/// let (b, bm) = bernoulli_pair(3.0);
/// // zero flux when P_j / P_i = B(-x) / B(x) = e^x
/// assert!((bm / b - 3.0f64.exp()).abs() < 1e-13);
/// ```
pub fn bernoulli_pair(x: f64) -> (f64, f64) {
    if x.abs() < SERIES_LIMIT {
        (bernoulli(x), bernoulli(-x))
    } else if x > 0.0 {
        let b = bernoulli(x);
        (b, b + x)
    } else {
        let bm = bernoulli(-x);
        (bm - x, bm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_and_closed_form_agree_at_the_switch() {
        for &x in &[SERIES_LIMIT * 0.999, -SERIES_LIMIT * 0.999] {
            let closed = x / f64::exp_m1(x);
            assert!((bernoulli(x) - closed).abs() < 2e-16, "x = {x}");
        }
    }

    #[test]
    fn the_pair_satisfies_the_detailed_balance_identity_at_all_scales() {
        for &x in &[1e-12, 1e-3, 0.3, 5.0, 40.0, 700.0] {
            let (b, bm) = bernoulli_pair(x);
            assert!(((bm - b) - x).abs() <= 1e-15 * x.max(1.0), "x = {x}");
            let (b2, bm2) = bernoulli_pair(-x);
            assert_eq!((b2, bm2), (bm, b));
        }
    }
}
