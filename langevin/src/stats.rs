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
    if batches.len() < 2 {
        return Estimate {
            value,
            se: f64::NAN,
        };
    }
    Estimate {
        value,
        se: jackknife_se(&leave_one_out(batches, total, &f)),
    }
}

/// f of the total less each batch in turn.
fn leave_one_out(batches: &[Vec<f64>], total: &[f64], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut tmp = total.to_vec();
    batches
        .iter()
        .map(|b| {
            for ((t, &s), &bi) in tmp.iter_mut().zip(total).zip(b) {
                *t = s - bi;
            }
            f(&tmp)
        })
        .collect()
}

/// Fewest batches a blocking level keeps: below this its jackknife error is too noisy to read.
pub const BLOCKING_MIN_BATCHES: usize = 8;

/// One level of a blocking analysis: adjacent batches merged into `batches` of `merged` each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockLevel {
    pub batches: usize,
    pub merged: usize,
    /// The jackknife standard error at this level.
    pub se: f64,
    /// Lag-1 autocorrelation of the level's jackknife pseudo-values (the batches' contributions
    /// to the estimate): about -1/n within 1/sqrt(n) when the batches are independent.
    pub lag1: f64,
}

/// A blocking analysis (Flyvbjerg and Petersen) of batches in time order: the estimate with the
/// error of its plateau level, every level, and which level is the plateau (None: the error
/// was still growing at the coarsest level, so it is a lower bound).
#[derive(Clone, Debug, PartialEq)]
pub struct Blocked {
    pub estimate: Estimate,
    pub levels: Vec<BlockLevel>,
    pub plateau: Option<usize>,
}

/// Blocking analysis of `f` over batches of additive sums in time order: adjacent batches are
/// merged pairwise (an odd last batch joins its neighbour) while at least
/// [`BLOCKING_MIN_BATCHES`] remain, with a jackknife error at each level. Correlated batches
/// give errors that grow with the merging until the merged batches are longer than the
/// correlation time. The plateau is the finest level whose batches look independent (the lag-1
/// autocorrelation of its jackknife pseudo-values within 2/sqrt(n) of -1/n, its value for
/// independent batches) and whose error the next coarser level does not exceed by more than
/// twice their combined uncertainty (about se / sqrt(2 (n - 1)) each). Without such a level
/// the coarsest level's error is returned (a lower bound) and `plateau` is None.
///
/// ```
/// use granvdf_langevin::{rng::Xoshiro256pp, stats::blocking};
/// // 256 independent batches of one uniform sample each: the plateau is the finest level
/// let mut rng = Xoshiro256pp::stream(1, 0);
/// let b: Vec<Vec<f64>> = (0..256).map(|_| vec![1.0, rng.uniform()]).collect();
/// let total = b.iter().fold(vec![0.0, 0.0], |t, v| vec![t[0] + v[0], t[1] + v[1]]);
/// let r = blocking(&b, &total, |s| s[1] / s[0]);
/// assert_eq!(r.levels.iter().map(|l| l.batches).collect::<Vec<_>>(), [256, 128, 64, 32, 16, 8]);
/// assert_eq!(r.plateau, Some(0));
/// // the error of a mean of 256 uniforms, sqrt(1/12/256) = 0.018, within its uncertainty
/// assert!((r.estimate.se - 0.018).abs() < 0.003);
/// ```
pub fn blocking(batches: &[Vec<f64>], total: &[f64], f: impl Fn(&[f64]) -> f64) -> Blocked {
    let value = f(total);
    let mut levels = Vec::new();
    let mut cur: Vec<Vec<f64>> = batches.to_vec();
    let mut merged = 1;
    loop {
        let n = cur.len();
        let (se, lag1) = if n < 2 {
            (f64::NAN, f64::NAN)
        } else {
            let leave = leave_one_out(&cur, total, &f);
            let nf = n as f64;
            let pseudo: Vec<f64> = leave.iter().map(|l| nf * value - (nf - 1.0) * l).collect();
            (jackknife_se(&leave), lag1_autocorrelation(&pseudo))
        };
        levels.push(BlockLevel {
            batches: n,
            merged,
            se,
            lag1,
        });
        if n / 2 < BLOCKING_MIN_BATCHES {
            break;
        }
        let mut next: Vec<Vec<f64>> = cur
            .chunks_exact(2)
            .map(|p| p[0].iter().zip(&p[1]).map(|(a, b)| a + b).collect())
            .collect();
        if n % 2 == 1 {
            let last = cur.last().unwrap();
            for (t, x) in next.last_mut().unwrap().iter_mut().zip(last) {
                *t += x;
            }
        }
        cur = next;
        merged *= 2;
    }
    let independent = |l: &BlockLevel| {
        let n = l.batches as f64;
        (l.lag1 + 1.0 / n).abs() < 2.0 / n.sqrt()
    };
    // a jackknife error from n batches is uncertain by about se / sqrt(2 (n - 1))
    let spread = |l: &BlockLevel| l.se / (2.0 * (l.batches as f64 - 1.0)).sqrt();
    let flat = |a: &BlockLevel, b: &BlockLevel| {
        b.se <= a.se + 2.0 * (spread(a).powi(2) + spread(b).powi(2)).sqrt()
    };
    let plateau = (0..levels.len().saturating_sub(1))
        .find(|&j| independent(&levels[j]) && levels[j + 1..].iter().all(|k| flat(&levels[j], k)));
    let se = match plateau {
        Some(j) => levels[j].se,
        None => levels.last().map_or(f64::NAN, |l| l.se),
    };
    Blocked {
        estimate: Estimate { value, se },
        levels,
        plateau,
    }
}

/// Lag-1 autocorrelation of a series (NaN for fewer than three values or no variance).
fn lag1_autocorrelation(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 3 {
        return f64::NAN;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    let cov: f64 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum();
    if var > 0.0 {
        cov / var
    } else {
        f64::NAN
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

#[cfg(test)]
mod blocking_tests {
    use super::*;
    use crate::normal::standard_normal;
    use crate::rng::Xoshiro256pp;

    /// An AR(1) series x_t = phi x_{t-1} + sqrt(1 - phi^2) e_t (unit variance), one sample per
    /// batch as (count, sum).
    fn ar1(phi: f64, n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rng = Xoshiro256pp::stream(seed, 0);
        let mut x = standard_normal(&mut rng);
        let b: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                let e = standard_normal(&mut rng);
                x = phi * x + (1.0 - phi * phi).sqrt() * e;
                vec![1.0, x]
            })
            .collect();
        let total = vec![n as f64, b_sum(&b)];
        (b, total)
    }

    fn b_sum(b: &[Vec<f64>]) -> f64 {
        b.iter().map(|v| v[1]).sum()
    }

    /// The error of the mean of an AR(1) series of n samples is sqrt((1 + phi) / (1 - phi) / n)
    /// (integrated correlation time 2 tau_int = (1 + phi)/(1 - phi)): the blocking analysis finds
    /// it within the uncertainty of its plateau level, where the unmerged jackknife is smaller by
    /// the square root of that factor.
    #[test]
    fn the_plateau_of_an_ar1_series_is_its_true_error_of_the_mean() {
        let (phi, n) = (0.9, 1 << 16);
        let truth = ((1.0 + phi) / (1.0 - phi) / n as f64).sqrt();
        for seed in 1..=3 {
            let (b, total) = ar1(phi, n, seed);
            let r = blocking(&b, &total, |s| s[1] / s[0]);
            let j = r.plateau.expect("a plateau");
            let l = r.levels[j];
            let tol = 3.0 * truth / (2.0 * (l.batches as f64 - 1.0)).sqrt();
            assert!(
                (r.estimate.se - truth).abs() < tol + 0.1 * truth,
                "seed {seed}: {} against {truth} (level {j}, {} batches)",
                r.estimate.se,
                l.batches
            );
            // the blocks merged at the plateau are longer than the correlation time
            assert!(l.merged >= 16, "{:?}", r.levels);
            assert!(r.levels[0].se < 0.35 * truth, "{:?}", r.levels);
        }
    }

    /// Batches far shorter than the correlation time leave the error growing at the coarsest
    /// level: no plateau, and the error returned is the coarsest one (a lower bound).
    #[test]
    fn too_few_batches_for_the_correlation_give_no_plateau() {
        let (b, total) = ar1(0.999, 256, 7);
        let r = blocking(&b, &total, |s| s[1] / s[0]);
        assert_eq!(r.plateau, None, "{:?}", r.levels);
        assert_eq!(r.estimate.se, r.levels.last().unwrap().se);
        // two levels cannot confirm a plateau either
        let r = blocking(&b[..20], &[20.0, b_sum(&b[..20])], |s| s[1] / s[0]);
        assert_eq!(r.levels.len(), 2);
        assert_eq!(r.plateau, None);
    }
}
