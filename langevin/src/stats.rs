//! Small statistics helpers: estimates with standard errors, the jackknife over independent
//! batches, and Pearson's chi-square with its p-value.

/// A measured value with its standard error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Its standard error (NaN when it cannot be estimated, e.g. from fewer than 2 batches).
    pub se: f64,
}

impl Estimate {
    /// How many standard errors `value` lies from `target`.
    ///
    /// ```
    /// let e = granvdf_langevin::stats::Estimate { value: 1.1, se: 0.05 };
    /// assert!((e.z(1.0) - 2.0).abs() < 1e-12);
    /// ```
    pub fn z(&self, target: f64) -> f64 {
        (self.value - target) / self.se
    }
}

/// Delete-one jackknife of `f` over batches of additive sums: `batches[i]` are the sums of batch
/// i, `total` their sum. Returns f(total) with the jackknife standard error.
///
/// ```
/// use granvdf_langevin::stats::jackknife;
/// // Mean of batch means: sums = (count, sum).
/// let b = vec![vec![1.0, 1.0], vec![1.0, 2.0], vec![1.0, 3.0]];
/// let total = vec![3.0, 6.0];
/// let e = jackknife(&b, &total, |s| s[1] / s[0]);
/// assert!((e.value - 2.0).abs() < 1e-12);
/// assert!((e.se - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
/// ```
pub fn jackknife(batches: &[Vec<f64>], total: &[f64], f: impl Fn(&[f64]) -> f64) -> Estimate {
    let value = f(total);
    let n = batches.len();
    if n < 2 {
        return Estimate {
            value,
            se: f64::NAN,
        };
    }
    let mut tmp = total.to_vec();
    let leave: Vec<f64> = batches
        .iter()
        .map(|b| {
            for ((t, &s), &bi) in tmp.iter_mut().zip(total).zip(b) {
                *t = s - bi;
            }
            f(&tmp)
        })
        .collect();
    Estimate {
        value,
        se: jackknife_se(&leave),
    }
}

/// The delete-one jackknife standard error from the n leave-one-out estimates:
/// sqrt((n-1)/n sum (x_i - mean)^2); NaN below two. Every jackknife of granvdf ends here.
///
/// ```
/// let se = granvdf_langevin::stats::jackknife_se(&[2.5, 2.0, 1.5]);
/// assert!((se - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
/// ```
pub fn jackknife_se(leave_one_out: &[f64]) -> f64 {
    let n = leave_one_out.len();
    if n < 2 {
        return f64::NAN;
    }
    let mean = leave_one_out.iter().sum::<f64>() / n as f64;
    let var = leave_one_out
        .iter()
        .map(|v| (v - mean).powi(2))
        .sum::<f64>()
        * (n as f64 - 1.0)
        / n as f64;
    var.sqrt()
}

/// Pearson's chi-square of observed counts against expected probabilities, merging neighbouring
/// bins until each has an expected count of at least `min_expected`. Returns (chi2, dof).
///
/// ```
/// let (chi2, dof) = granvdf_langevin::stats::chi_square(&[50, 50], &[0.5, 0.5], 5.0);
/// assert_eq!((chi2, dof), (0.0, 1));
/// ```
pub fn chi_square(observed: &[u64], prob: &[f64], min_expected: f64) -> (f64, usize) {
    let n: u64 = observed.iter().sum();
    let n = n as f64;
    let mut chi2 = 0.0;
    let mut bins = 0usize;
    let (mut o_acc, mut e_acc) = (0.0, 0.0);
    for (&o, &p) in observed.iter().zip(prob) {
        o_acc += o as f64;
        e_acc += n * p;
        if e_acc >= min_expected {
            chi2 += (o_acc - e_acc).powi(2) / e_acc;
            bins += 1;
            o_acc = 0.0;
            e_acc = 0.0;
        }
    }
    if e_acc > 0.0 {
        chi2 += (o_acc - e_acc).powi(2) / e_acc.max(1e-300);
        bins += 1;
    }
    (chi2, bins.saturating_sub(1))
}

/// Upper-tail p-value of a chi-square with `dof` degrees of freedom (NaN for none).
///
/// ```
/// let p = granvdf_langevin::stats::chi_square_p_value(10.0, 10);
/// assert!((p - 0.4405).abs() < 1e-3);
/// assert!(granvdf_langevin::stats::chi_square_p_value(1.0, 0).is_nan());
/// ```
pub fn chi_square_p_value(chi2: f64, dof: usize) -> f64 {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    match ChiSquared::new(dof as f64) {
        Ok(d) => d.sf(chi2),
        Err(_) => f64::NAN,
    }
}

/// Least-squares slope and its standard error of y against x.
///
/// ```
/// let (s, _) = granvdf_langevin::stats::slope(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]);
/// assert!((s - 2.0).abs() < 1e-12);
/// ```
pub fn slope(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let s = sxy / sxx;
    let res: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - my - s * (a - mx)).powi(2))
        .sum();
    let se = if n > 2.0 {
        (res / (n - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    (s, se)
}
