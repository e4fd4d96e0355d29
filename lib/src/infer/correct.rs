//! The finite-lag correction by the model itself: coefficients estimated at a lag tau are biased
//! wherever the velocity changes over tau (near s = 0 a Coulomb drift turns the velocity round
//! within the lag, and the measured drift there is far below gamma). Extrapolating the lags to
//! zero removes the bias only to first order. Here the speed model a(s), D(s) is simulated at the
//! data's own sampling (the Langevin crate's Euler-Maruyama, `substeps` steps per frame),
//! estimated in the same way, and corrected until its estimates at the shortest lag meet the
//! measured ones: a <- a + (measured - simulated), D <- D measured / simulated, per speed bin.
//! Every simulation uses the same random numbers, so the steps follow the model's change and not
//! the simulation's noise, which enters the result once (the simulated error beside the measured
//! one). Near s = 0 the estimate moves by about half the model's change, so the lowest bins
//! converge geometrically (a factor of about 0.6 per step); the residuals say where it stands.
//! The residual (largest |measured - simulated| / error over the bins) is reported per iteration;
//! the other lags are the check: a Markov model of this form that meets the shortest lag meets
//! them all, so a residual left at 2 tau .. 8 tau says the data obey no such model.
//!
//! ```
//! use granvdf::infer::correct::{correct, CorrectionRun};
//! use granvdf::infer::km::{estimate, KmSettings};
//! use granvdf_langevin::speed_model::SpeedModel;
//! // data from a known model: Coulomb gamma = 1, D = 1 in 2D, sampled every 0.1
//! let truth = SpeedModel::new(2, vec![0.0, 4.0], vec![-1.0; 2], vec![1.0; 2]).unwrap();
//! let v = truth.sample(0.01, 10, 200, 512, 1).unwrap();
//! let k = KmSettings { lags: vec![1, 2], bins: 6, groups: 4, s_max: Some(4.0), ..Default::default() };
//! let est = estimate(&v, 200, 512, 2, 0.1, &k)?;
//! let run = CorrectionRun { particles: 1024, frames: 200, substeps: 10, iterations: 2, seed: 2 };
//! let c = correct(&est, &k, &run)?;
//! assert_eq!(c.iterations.len(), 3); // the raw model and two corrections
//! # Ok::<(), granvdf::Error>(())
//! ```

use super::km::{estimate, KmBin, KmEstimate, KmSettings};
use crate::Result;
use granvdf_langevin::speed_model::SpeedModel;
use serde::Serialize;

/// How to simulate the model for the correction.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionRun {
    /// Trajectories and frames of each simulation (the data's sampling interval).
    pub particles: usize,
    pub frames: usize,
    /// Euler-Maruyama steps per frame (its bias is first order in the step).
    pub substeps: usize,
    /// Correction steps.
    pub iterations: usize,
    pub seed: u64,
}

impl Default for CorrectionRun {
    fn default() -> Self {
        CorrectionRun {
            particles: 4096,
            frames: 400,
            substeps: 20,
            iterations: 6,
            seed: 1,
        }
    }
}

/// The residuals of one model (the raw one first, then after each correction step), per lag.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Iteration {
    /// Largest |measured - simulated| / error of the drift and of the noise, at each lag.
    pub drift_residual: Vec<f64>,
    pub noise_residual: Vec<f64>,
}

/// The corrected model and how it got there.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correction {
    /// The speeds of the table, the corrected drift a(s) and noise D(s).
    pub speeds: Vec<f64>,
    pub drift: Vec<f64>,
    pub noise: Vec<f64>,
    /// The measured shortest-lag values the correction started from.
    pub raw_drift: Vec<f64>,
    pub raw_noise: Vec<f64>,
    pub iterations: Vec<Iteration>,
}

/// The bins (by index) with data enough to correct: every lag finite with positive errors.
fn usable(est: &KmEstimate, min: u64) -> Vec<usize> {
    (0..est.lags[0].bins.len())
        .filter(|&b| {
            est.lags.iter().all(|l| {
                let x = &l.bins[b];
                let n = x.noise(est.dim);
                x.count >= min && x.d1_par_err > 0.0 && n.1 > 0.0 && n.0 > 0.0
            })
        })
        .collect()
}

/// A (1/4, 1/2, 1/4) running mean, the ends weighted (2/3, 1/3).
fn smooth(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| match (i, n) {
            (_, 1) => x[0],
            (0, _) => (2.0 * x[0] + x[1]) / 3.0,
            (i, n) if i == n - 1 => (2.0 * x[i] + x[i - 1]) / 3.0,
            _ => 0.25 * x[i - 1] + 0.5 * x[i] + 0.25 * x[i + 1],
        })
        .collect()
}

/// Corrects the coefficients of `est` (measured with `k`) by simulating the model at its lag.
pub fn correct(est: &KmEstimate, k: &KmSettings, run: &CorrectionRun) -> Result<Correction> {
    let bins = usable(est, 200);
    if bins.len() < 3 {
        return Err(format!(
            "{} speed bins have data at every lag; the correction needs 3",
            bins.len()
        )
        .into());
    }
    let dim = est.dim;
    let first = &est.lags[0].bins;
    let speeds: Vec<f64> = bins.iter().map(|&b| first[b].s_mean).collect();
    let raw_drift: Vec<f64> = bins.iter().map(|&b| first[b].d1_par).collect();
    let raw_noise: Vec<f64> = bins.iter().map(|&b| first[b].noise(dim).0).collect();
    let (mut drift, mut noise) = (raw_drift.clone(), raw_noise.clone());
    // the correction matches the bins: the simulated model needs no kernel estimate
    let sim_k = KmSettings {
        s_max: Some(est.s_max),
        kernel: None,
        starts: None,
        phase_bin: None,
        ..k.clone()
    };
    // iteration 0 measures the raw model; each later one the model after a correction step
    let mut iterations = Vec::with_capacity(run.iterations + 1);
    for it in 0..=run.iterations {
        let model = SpeedModel::new(dim, speeds.clone(), drift.clone(), noise.clone())?;
        let v = model.sample(
            est.dt / run.substeps as f64,
            run.substeps,
            run.frames,
            run.particles,
            run.seed,
        )?;
        let sim = estimate(&v, run.frames, run.particles, dim, est.dt, &sim_k)?;
        let residual = |get: &dyn Fn(&KmBin) -> (f64, f64)| -> Vec<f64> {
            est.lags
                .iter()
                .zip(&sim.lags)
                .map(|(m, s)| {
                    bins.iter()
                        .map(|&b| {
                            let (x, e) = get(&m.bins[b]);
                            let (y, f) = get(&s.bins[b]);
                            (x - y).abs() / e.hypot(f)
                        })
                        .filter(|r| r.is_finite())
                        .fold(0.0, f64::max)
                })
                .collect()
        };
        iterations.push(Iteration {
            drift_residual: residual(&|b| (b.d1_par, b.d1_par_err)),
            noise_residual: residual(&|b| b.noise(dim)),
        });
        if it == run.iterations {
            break;
        }
        // the steps per bin, smoothed (1/4, 1/2, 1/4): the estimate of a bin depends on the model
        // in its neighbours too, and a bin-by-bin inverse would amplify the noise between bins
        let (mut da, mut dn) = (vec![0.0; bins.len()], vec![0.0; bins.len()]);
        for (i, &b) in bins.iter().enumerate() {
            let (m, s) = (&first[b], &sim.lags[0].bins[b]);
            let (nm, ns) = (m.noise(dim).0, s.noise(dim).0);
            if s.count > 0 && s.d1_par.is_finite() && ns > 0.0 && ns.is_finite() {
                da[i] = m.d1_par - s.d1_par;
                dn[i] = (nm / ns).ln();
            }
        }
        let (da, dn) = (smooth(&da), smooth(&dn));
        for i in 0..bins.len() {
            drift[i] += da[i];
            noise[i] *= dn[i].exp();
        }
    }
    Ok(Correction {
        speeds,
        drift,
        noise,
        raw_drift,
        raw_noise,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Data of the `dim`-dimensional Coulomb-Langevin model (gamma = D = 1, tau_model = D/gamma^2 = 1) sampled
    /// every `lag`, by Euler-Maruyama steps of 0.002 (bias on <u^2> about 0.1 %).
    fn coulomb(dim: usize, lag: f64, frames: usize, particles: usize, seed: u64) -> Vec<f64> {
        let m = SpeedModel::new(dim, vec![0.0, 10.0], vec![-1.0; 2], vec![1.0; 2]).unwrap();
        let every = (lag / 0.005).round().max(1.0) as usize;
        m.sample(lag / every as f64, every, frames, particles, seed)
            .unwrap()
    }

    /// At tau/tau_model = 0.2 the raw drift of the slowest bin is less than half of gamma; the
    /// correction brings every other bin's drift and noise to the truth within 4 errors of the
    /// measured-minus-simulated difference (errors of data and simulation alike, so sqrt 2 times
    /// the measured one) and at least halves the slowest bin's bias. At 0.02 every bin meets it.
    #[test]
    fn the_correction_removes_the_lag_bias_of_a_coulomb_model() {
        check_correction(2, &[(0.2, 1, 0.5), (0.02, 0, 0.5)]);
    }

    /// The same in 1D, where the velocity crosses 0 instead of turning: at tau/tau_model = 0.2
    /// the two slowest bins keep a bias, cut to 0.7 of the raw one or less (measured: the
    /// slowest from 0.62 gamma to 0.26, the next from 0.15 to 0.10, overshooting: the correction's
    /// steps are smoothed over neighbouring bins and the slowest one's large step leaks into it);
    /// every other bin meets the truth, and at 0.02 every bin does.
    #[test]
    fn the_correction_removes_the_lag_bias_of_a_1d_coulomb_model() {
        check_correction(1, &[(0.02, 0, 0.7), (0.2, 2, 0.7)]);
    }

    /// The correction test at each (lag, exempt slowest bins, the share of their raw bias they
    /// may keep) of `cases`, in `dim` dimensions.
    fn check_correction(dim: usize, cases: &[(f64, usize, f64)]) {
        for &(lag, exempt, keep) in cases {
            let (frames, particles) = (400, 2048);
            let v = coulomb(dim, lag, frames, particles, 5);
            let k = KmSettings {
                lags: vec![1, 2, 4, 8],
                bins: 10,
                groups: 16,
                s_max: Some(5.0),
                ..Default::default()
            };
            let est = estimate(&v, frames, particles, dim, lag, &k).unwrap();
            let run = CorrectionRun {
                particles: 2048,
                frames: 400,
                substeps: 20,
                iterations: 8,
                seed: 9,
            };
            let c = correct(&est, &k, &run).unwrap();
            let raw = &est.lags[0].bins;
            let tol = |e: f64| 4.0 * std::f64::consts::SQRT_2 * e;
            for (i, s) in c.speeds.iter().enumerate() {
                let b = raw.iter().find(|b| b.s_mean == *s).unwrap();
                let (d_err, n_err) = (b.d1_par_err, b.noise(dim).1);
                if i < exempt {
                    assert!(
                        (b.d1_par + 1.0).abs() > 10.0 * d_err,
                        "no lag bias seen: {}",
                        b.d1_par
                    );
                    assert!(
                        (c.drift[i] + 1.0).abs() < keep * (b.d1_par + 1.0).abs(),
                        "dim {dim}, lag {lag}, s {s}: corrected {} from {}",
                        c.drift[i],
                        b.d1_par
                    );
                    continue;
                }
                assert!(
                    (c.drift[i] + 1.0).abs() < tol(d_err),
                    "dim {dim}, lag {lag}, s {s}: drift {} ± {d_err}, raw {}",
                    c.drift[i],
                    b.d1_par
                );
                assert!(
                    (c.noise[i] - 1.0).abs() < tol(n_err),
                    "dim {dim}, lag {lag}, s {s}: noise {} ± {n_err}",
                    c.noise[i]
                );
            }
            let end = c.iterations.last().unwrap();
            assert!(
                end.drift_residual[0] < 3.0,
                "dim {dim}, lag {lag}: residual left {:?}",
                end.drift_residual
            );
        }
    }
}
