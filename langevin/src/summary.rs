//! Estimators over an [`Outcome`]: moments, flatness, speed moments, zero mass, correlations and
//! the spatial diffusion coefficient, each with a jackknife standard error over the chunks (over
//! blocks in time: the error of a blocking analysis, which merges the blocks until they are
//! independent).

use crate::ensemble::Outcome;
use crate::observe::idx;
use crate::stats::{blocking, jackknife, Blocked, Estimate};

/// <u_x^2> pooled over the d components, from the summed accumulators.
fn var_of(d: f64) -> impl Fn(&[f64]) -> f64 {
    move |s| (0..3).map(|c| s[idx::U2 + c]).sum::<f64>() / (d * s[idx::N])
}

/// <u_x^4> / <u_x^2>^2 pooled over the d components, from the summed accumulators.
fn flatness_of(d: f64) -> impl Fn(&[f64]) -> f64 {
    move |s| {
        let n = d * s[idx::N];
        let m2 = (0..3).map(|c| s[idx::U2 + c]).sum::<f64>() / n;
        s[idx::U4] / n / (m2 * m2)
    }
}

impl Outcome {
    fn sums(&self) -> Vec<Vec<f64>> {
        self.chunks.iter().map(|c| c.sums.clone()).collect()
    }

    /// Estimate of any function of the summed accumulators: the jackknife over chunks of
    /// trajectories, or over blocks in time the error of their blocking analysis ([`blocking`]),
    /// since neighbouring blocks are correlated.
    pub fn estimate(&self, f: impl Fn(&[f64]) -> f64) -> Estimate {
        if self.config.time_blocks > 1 {
            self.blocking(f).estimate
        } else {
            jackknife(&self.sums(), &self.total.sums, f)
        }
    }

    /// The blocking analysis of `f` over the chunks in their order (meaningful for blocks in
    /// time: whether the error reached its plateau, and at which merging).
    pub fn blocking(&self, f: impl Fn(&[f64]) -> f64) -> Blocked {
        blocking(&self.sums(), &self.total.sums, f)
    }

    fn d(&self) -> f64 {
        self.config.dim as f64
    }

    /// Per-component variance <u_x^2>, pooled over components, in \[u\]^2.
    pub fn var_component(&self) -> Estimate {
        self.estimate(var_of(self.d()))
    }

    /// For blocks in time: the first of <u_x^2> and K whose blocking analysis found no plateau
    /// (its error bar is then a lower bound), with that analysis; None when both converged or
    /// the errors come from chunks of trajectories.
    pub fn unconverged_errors(&self) -> Option<(&'static str, Blocked)> {
        if self.config.time_blocks <= 1 {
            return None;
        }
        let var = self.var_component_blocked();
        if var.plateau.is_none() {
            return Some(("<u_x^2>", var));
        }
        let k = self.blocking(flatness_of(self.d()));
        k.plateau.is_none().then_some(("K", k))
    }

    /// The blocking analysis of <u_x^2> over the chunks in their order (see [`Self::blocking`]).
    pub fn var_component_blocked(&self) -> Blocked {
        self.blocking(var_of(self.d()))
    }

    /// Variance of component `c` alone, in \[u\]^2.
    pub fn var_of_component(&self, c: usize) -> Estimate {
        self.estimate(|s| s[idx::U2 + c] / s[idx::N])
    }

    /// Per-component flatness <u_x^4> / <u_x^2>^2, pooled over components.
    pub fn flatness(&self) -> Estimate {
        self.estimate(flatness_of(self.d()))
    }

    /// Speed moment <|u|^n>, n in 1..=4, in \[u\]^n.
    pub fn speed_moment(&self, n: usize) -> Estimate {
        assert!((1..=4).contains(&n), "speed moments are kept for n = 1..=4");
        self.estimate(move |s| s[idx::SPEED + n - 1] / s[idx::N])
    }

    /// Fraction of samples with u = 0 exactly (the exact-friction step's O(dt) mass at rest).
    pub fn zero_fraction(&self) -> Estimate {
        self.estimate(|s| s[idx::ZERO] / s[idx::N])
    }

    /// Mean of the components, pooled (0 by symmetry), in \[u\].
    pub fn mean_component(&self) -> Estimate {
        let d = self.d();
        self.estimate(move |s| s[idx::U1] / (d * s[idx::N]))
    }

    /// Time between two correlation samples, in \[t\].
    pub fn corr_tau(&self) -> f64 {
        self.config.observe.corr_every as f64 * self.config.dt
    }

    fn corr(&self, s: &[f64], which: usize, lag: usize) -> f64 {
        let l = self.total.lags;
        s[idx::CORR + which * l + lag] / (self.d() * s[idx::CORR + 2 * l + lag])
    }

    /// The velocity autocorrelation per component, (lag time, <u_x(t) u_x(t + lag)>), in \[u\]^2.
    pub fn vacf(&self) -> Vec<(f64, f64)> {
        (0..self.total.lags)
            .map(|k| {
                (
                    k as f64 * self.corr_tau(),
                    self.corr(&self.total.sums, 0, k),
                )
            })
            .collect()
    }

    /// The mean square displacement per component, (lag time, <(x(t + lag) - x(t))^2>), in \[x\]^2.
    pub fn msd(&self) -> Vec<(f64, f64)> {
        (0..self.total.lags)
            .map(|k| {
                (
                    k as f64 * self.corr_tau(),
                    self.corr(&self.total.sums, 1, k),
                )
            })
            .collect()
    }

    /// Spatial diffusion coefficient from the MSD slope between lags L/2 and L-1:
    /// D_x = (MSD(t2) - MSD(t1)) / (2 (t2 - t1)), in \[x\]^2/\[t\]. Exact for the sampled process
    /// once the lags exceed the velocity correlation time; NaN without correlations (lags < 4).
    pub fn diffusion_x(&self) -> Estimate {
        let l = self.total.lags;
        if l < 4 {
            return Estimate {
                value: f64::NAN,
                se: f64::NAN,
            };
        }
        let (k1, k2) = (l / 2, l - 1);
        let dt = (k2 - k1) as f64 * self.corr_tau();
        self.estimate(|s| (self.corr(s, 1, k2) - self.corr(s, 1, k1)) / (2.0 * dt))
    }

    /// Spatial diffusion coefficient by Green-Kubo, the trapezoid integral of the VACF over the
    /// lags, in \[x\]^2/\[t\].
    pub fn diffusion_x_green_kubo(&self) -> Estimate {
        let l = self.total.lags;
        if l < 2 {
            return Estimate {
                value: f64::NAN,
                se: f64::NAN,
            };
        }
        let tau = self.corr_tau();
        self.estimate(|s| {
            let v: Vec<f64> = (0..l).map(|k| self.corr(s, 0, k)).collect();
            tau * (v.iter().sum::<f64>() - 0.5 * (v[0] + v[l - 1]))
        })
    }

    /// Histogram of components: (bin centre in \[u\], count), the `hist_bins` bins over
    /// [-range, range] only; the counts outside are [`Outcome::component_outside`].
    pub fn component_histogram(&self) -> Vec<(f64, u64)> {
        let r = self.config.observe.hist_range;
        let h = &self.total.hist_component;
        let nb = h.len() - 2;
        let w = 2.0 * r / nb as f64;
        h[1..=nb]
            .iter()
            .enumerate()
            .map(|(i, &n)| (-r + (i as f64 + 0.5) * w, n))
            .collect()
    }

    /// Component counts below -range and above +range.
    pub fn component_outside(&self) -> [u64; 2] {
        let h = &self.total.hist_component;
        [h[0], h[h.len() - 1]]
    }

    /// The component histogram with the counts outside added to the edge bins (for tests of
    /// the law: the edge bins then run to -inf and +inf).
    pub fn component_histogram_clamped(&self) -> Vec<u64> {
        let h = &self.total.hist_component;
        let mut c = h[1..h.len() - 1].to_vec();
        let nb = c.len();
        c[0] += h[0];
        c[nb - 1] += h[h.len() - 1];
        c
    }

    /// Histogram of the speed: (bin centre in \[u\], count), the bins over [0, range] only; the
    /// count beyond is [`Outcome::speed_outside`].
    pub fn speed_histogram(&self) -> Vec<(f64, u64)> {
        let r = self.config.observe.hist_range;
        let h = &self.total.hist_speed;
        let nb = h.len() - 1;
        let w = r / nb as f64;
        h[..nb]
            .iter()
            .enumerate()
            .map(|(i, &n)| ((i as f64 + 0.5) * w, n))
            .collect()
    }

    /// The speed histogram with the count beyond the range added to the last bin (for tests).
    pub fn speed_histogram_clamped(&self) -> Vec<u64> {
        let h = &self.total.hist_speed;
        let mut c = h[..h.len() - 1].to_vec();
        let nb = c.len();
        c[nb - 1] += h[h.len() - 1];
        c
    }

    /// Speed samples beyond the range.
    pub fn speed_outside(&self) -> u64 {
        self.total.hist_speed[self.total.hist_speed.len() - 1]
    }
}
