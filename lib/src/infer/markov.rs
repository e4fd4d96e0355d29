//! Is the speed Markov? The Chapman-Kolmogorov test: the transition probabilities between speed
//! bins over 2 tau against the ones over tau applied twice, P(j, 2 tau | i) =
//! sum_m P(m, tau | i) P(j, tau | m) for a Markov process whose law does not change in time. For
//! an isotropic velocity process whose drift and noise depend on the speed alone (the letter's
//! model and the inferred one) the speed is itself Markov, so a failure here rules out every such
//! model. Each difference carries the error of its spread over disjoint particle sets
//! (increments that overlap in time are correlated, so counting them as independent would
//! inflate a Pearson chi^2); a row's chi^2 sums its cells.
//!
//! The intermediate speed m runs over bins [`FINE`] times finer than the start and end bins:
//! binning a Markov process makes it non-Markov (the speed within a bin remembers where it came
//! from), and with the coarse bins in the middle an exact Ornstein-Uhlenbeck velocity fails the
//! test at short lags (measured: p = 1e-30 at tau = 0.1 with bins of 0.25).
//!
//! Calibration, measured on an exact 2D OU velocity (relaxation rate k = 1, D = 0.5, 400
//! particles, 1500 frames every 0.01, 8 bins of 0.25, 20 sets, four seeds): chi^2/dof is 0.9-1.4
//! at tau = 0.2 and 0.5, 1.0-1.6 at tau = 0.1, and 1.7-2.8 at tau = 0.05 (finer intermediate
//! bins do not change it); the same velocity driven by a noise of correlation time 0.3 gives
//! 9-1500. So the verdict calls a bed Markov at tau when chi^2/dof < [`MARKOV_RATIO`], and tau
//! should be a tenth of the relaxation time or more; the p-value is reported beside it.
//!
//! ```
//! use granvdf::infer::markov::chapman_kolmogorov;
//! // two particles that keep their speeds: T is the identity, exactly Markov
//! let v: Vec<f64> = (0..40).flat_map(|_| [0.2, 0.0, 0.0, 0.7]).collect();
//! let ck = chapman_kolmogorov(&v, 40, 2, 2, &[0.0, 0.5, 1.0], 2, 1)?;
//! assert_eq!(ck.chi2, 0.0);
//! # Ok::<(), granvdf::Error>(())
//! ```

use super::km::sem;
use crate::Result;
use granvdf_langevin::stats::chi_square_p_value;
use serde::Serialize;

/// One starting speed bin of the test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CkRow {
    pub s_lo: f64,
    pub s_hi: f64,
    /// Transitions over 2 tau that start in the bin.
    pub count: u64,
    /// sum over target bins of ((T(2 tau) - T(tau)^2) / error)^2, the cells used, and P(chi^2 >= it).
    pub chi2: f64,
    pub dof: usize,
    pub p_value: f64,
    /// The largest |T(2 tau) - T(tau)^2| in the row.
    pub max_diff: f64,
}

/// The test at one lag.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CkTest {
    /// tau in sampling intervals.
    pub lag_steps: usize,
    pub rows: Vec<CkRow>,
    pub chi2: f64,
    pub dof: usize,
    pub p_value: f64,
}

/// How many times finer the intermediate speed bins are.
pub const FINE: usize = 8;

/// chi^2/dof below which the verdict calls the speed Markov at the lag tried.
pub const MARKOV_RATIO: f64 = 3.0;

/// Cells whose mean transition probability is below this are left out (their errors are noise).
pub const MIN_CELL: f64 = 1e-3;

/// Transition counts of one set at one lag from states `from` (`nf` of them) to states `to`
/// (`nt`), row-major nf x nt (the last state of each: at or above the top edge).
#[allow(clippy::too_many_arguments)] // two state arrays and their sizes, the set and the lag
fn counts(
    from: &[usize],
    nf: usize,
    to: &[usize],
    nt: usize,
    frames: usize,
    particles: usize,
    (set, groups): (usize, usize),
    lag: usize,
) -> Vec<f64> {
    let mut c = vec![0.0; nf * nt];
    for p in (set..particles).step_by(groups) {
        for f in 0..frames - lag {
            c[from[f * particles + p] * nt + to[(f + lag) * particles + p]] += 1.0;
        }
    }
    c
}

/// Row-normalised transition matrix with rows of `n` (rows with no count stay 0).
fn normalise(c: &[f64], n: usize) -> Vec<f64> {
    let mut t = c.to_vec();
    for r in t.chunks_exact_mut(n) {
        let sum: f64 = r.iter().sum();
        if sum > 0.0 {
            r.iter_mut().for_each(|x| *x /= sum);
        }
    }
    t
}

/// The product of `a` (n x m) and `b` (m x n).
fn product(a: &[f64], b: &[f64], n: usize, m: usize) -> Vec<f64> {
    let mut q = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..m {
            let x = a[i * m + k];
            if x != 0.0 {
                for j in 0..n {
                    q[i * n + j] += x * b[k * n + j];
                }
            }
        }
    }
    q
}

/// Refuses velocities whose length is not frames x particles x dim, a lag whose double does not
/// fit in the frames, fewer than 2 edges or groups out of [2, particles].
fn check_input(
    len: usize,
    (frames, particles, dim): (usize, usize, usize),
    edges: usize,
    groups: usize,
    lag: usize,
) -> Result {
    if len != frames * particles * dim || dim == 0 {
        return Err(format!(
            "velocities: {} numbers for {frames} frames x {particles} particles x {dim} components",
            len
        )
        .into());
    }
    if lag == 0 || 2 * lag >= frames {
        return Err(format!(
            "Chapman-Kolmogorov lag {lag} is out of range: 2 x lag must be below the {frames} frames"
        )
        .into());
    }
    if edges < 2 || groups < 2 || groups > particles {
        return Err(format!(
            "{} bin edges and groups = {groups}: need 2 edges or more and 2 <= groups <= particles ({particles})",
            edges
        )
        .into());
    }
    Ok(())
}

/// The test's row of speed bin `i`: chi^2 of the two-lag transition probabilities `t2` against
/// the one-lag product `sq` (with `n` = bins + 1 states), errors from the sets' `diffs`; cells
/// below [`MIN_CELL`] and rows a set never visits are left out.
fn ck_row(
    i: usize,
    edges: &[f64],
    (t2, sq): (&[f64], &[f64]),
    c2: &[f64],
    diffs: &[Vec<f64>],
    row_ok: bool,
) -> CkRow {
    let n = edges.len();
    let count = c2[i * n..(i + 1) * n].iter().sum::<f64>() as u64;
    let (mut chi2, mut dof, mut max_diff) = (0.0, 0usize, 0.0f64);
    if row_ok {
        for j in 0..n {
            let k = i * n + j;
            if 0.5 * (t2[k] + sq[k]) < MIN_CELL {
                continue;
            }
            let err = sem(&diffs.iter().map(|x| x[k]).collect::<Vec<f64>>());
            if err > 0.0 {
                chi2 += ((t2[k] - sq[k]) / err).powi(2);
                dof += 1;
                max_diff = max_diff.max((t2[k] - sq[k]).abs());
            }
        }
    }
    CkRow {
        s_lo: edges[i],
        s_hi: edges[i + 1],
        count,
        chi2,
        dof,
        p_value: chi_square_p_value(chi2, dof),
        max_diff,
    }
}

/// The Chapman-Kolmogorov test of velocities `v` (frames x particles x dim) over speed bins with
/// `edges`, at lags `lag` and 2 `lag` sampling intervals, errors from `groups` particle sets.
pub fn chapman_kolmogorov(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    edges: &[f64],
    groups: usize,
    lag: usize,
) -> Result<CkTest> {
    check_input(v.len(), (frames, particles, dim), edges.len(), groups, lag)?;
    let bins = edges.len() - 1;
    let (n, nm) = (bins + 1, FINE * bins + 1);
    let width = (edges[bins] - edges[0]) / bins as f64;
    let state_of = |w: f64, top: usize| -> Vec<usize> {
        v.chunks_exact(dim)
            .map(|u| {
                let s = u.iter().map(|x| x * x).sum::<f64>().sqrt();
                (((s - edges[0]).max(0.0) / w) as usize).min(top)
            })
            .collect()
    };
    let (coarse, fine) = (state_of(width, bins), state_of(width / FINE as f64, nm - 1));
    // per set: the prediction sum_m P(m | i) P(j | m) and P(j, 2 tau | i); overall from the
    // summed counts
    let (mut ca, mut cb, mut c2) = (vec![0.0; n * nm], vec![0.0; nm * n], vec![0.0; n * n]);
    let mut diffs = Vec::with_capacity(groups);
    let mut rows_ok = vec![true; n];
    for g in 0..groups {
        let set = (g, groups);
        let a = counts(&coarse, n, &fine, nm, frames, particles, set, lag);
        let b = counts(&fine, nm, &coarse, n, frames, particles, set, lag);
        let c = counts(&coarse, n, &coarse, n, frames, particles, set, 2 * lag);
        for i in 0..n {
            rows_ok[i] &= a[i * nm..(i + 1) * nm].iter().sum::<f64>() > 0.0
                && c[i * n..(i + 1) * n].iter().sum::<f64>() > 0.0;
        }
        ca.iter_mut().zip(&a).for_each(|(x, y)| *x += y);
        cb.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
        c2.iter_mut().zip(&c).for_each(|(x, y)| *x += y);
        let pred = product(&normalise(&a, nm), &normalise(&b, n), n, nm);
        let got = normalise(&c, n);
        diffs.push(
            got.iter()
                .zip(&pred)
                .map(|(x, y)| x - y)
                .collect::<Vec<f64>>(),
        );
    }
    let t2 = normalise(&c2, n);
    let sq = product(&normalise(&ca, nm), &normalise(&cb, n), n, nm);
    let rows: Vec<CkRow> = (0..bins)
        .map(|i| ck_row(i, edges, (&t2, &sq), &c2, &diffs, rows_ok[i]))
        .collect();
    let chi2 = rows.iter().map(|r| r.chi2).sum();
    let dof = rows.iter().map(|r| r.dof).sum();
    Ok(CkTest {
        lag_steps: lag,
        rows,
        chi2,
        dof,
        p_value: chi_square_p_value(chi2, dof),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A 2D velocity du = -k u dt + eta dt with eta an Ornstein-Uhlenbeck noise of correlation
    /// time `tc` (tc = 0: white noise, an exact OU velocity), strength D, sampled every `every`
    /// steps of dt.
    fn coloured(tc: f64, frames: usize, particles: usize, seed: u64) -> Vec<f64> {
        let (k, d, dt, every): (f64, f64, f64, usize) = (1.0, 0.5, 0.002, 5);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
        let z = Normal::new(0.0, 1.0).unwrap();
        let n = 2 * particles;
        let mut u: Vec<f64> = (0..n)
            .map(|_| (d / k).sqrt() * z.sample(&mut rng))
            .collect();
        let mut eta: Vec<f64> = (0..n)
            .map(|_| {
                if tc > 0.0 {
                    (d / tc).sqrt() * z.sample(&mut rng)
                } else {
                    0.0
                }
            })
            .collect();
        let mut out = Vec::with_capacity(frames * n);
        for f in 0..frames + 200 {
            if f >= 200 {
                out.extend_from_slice(&u);
            }
            for _ in 0..every {
                for (x, e) in u.iter_mut().zip(eta.iter_mut()) {
                    if tc > 0.0 {
                        // <eta(0) eta(t)> = (D / tc) exp(-|t| / tc): integral 2 D, as white noise
                        *e +=
                            -*e / tc * dt + (2.0 * d / (tc * tc) * dt).sqrt() * z.sample(&mut rng);
                        *x += (-k * *x + *e) * dt;
                    } else {
                        *x += -k * *x * dt + (2.0 * d * dt).sqrt() * z.sample(&mut rng);
                    }
                }
            }
        }
        out
    }

    fn edges() -> Vec<f64> {
        (0..=8).map(|i| i as f64 * 0.25).collect()
    }

    #[test]
    fn an_ornstein_uhlenbeck_velocity_passes_and_a_coloured_noise_fails() {
        let (frames, particles) = (1500, 400);
        let white = coloured(0.0, frames, particles, 3);
        let ck = chapman_kolmogorov(&white, frames, particles, 2, &edges(), 20, 20).unwrap();
        // tau = 0.2 k^-1: calibrated (chi^2/dof 0.9-1.4 measured over four seeds)
        let ratio = |ck: &CkTest| ck.chi2 / ck.dof as f64;
        assert!(
            ratio(&ck) < 2.0,
            "white noise: chi2 {} for {}",
            ck.chi2,
            ck.dof
        );
        let col = coloured(0.3, frames, particles, 4);
        let ck = chapman_kolmogorov(&col, frames, particles, 2, &edges(), 20, 20).unwrap();
        assert!(
            ratio(&ck) > 10.0 * MARKOV_RATIO,
            "coloured noise: chi2 {} for {}",
            ck.chi2,
            ck.dof
        );
    }
}
