//! A Langevin model whose drift and noise depend on the speed alone, as a bed's measured
//! Kramers-Moyal coefficients give it: du = a(|u|) u/|u| dt + sqrt(2 D(|u|) dt) xi (Ito), with
//! a(s) and D(s) tabulated at increasing speeds and interpolated linearly. Below the first speed
//! both are constant; above the last, D is constant and a continues along the slope of the last
//! three speeds when that slope is negative, constant otherwise, so that a drift that grows with
//! the speed keeps its Gaussian-like tail (a constant drift would give an exponential one, and a
//! K too high: the exact Ornstein-Uhlenbeck law tabulated to its 99th percentile came out with K
//! 3.22 against 3 that way). Coulomb friction is a(s) = -gamma, D(s) = D; a linear drift a = -k s
//! is the Ornstein-Uhlenbeck process.
//!
//! Its stationary speed density, with zero flux (the only stationary state of a speed process
//! reflected at 0), is p(s) = s^(d-1) exp(Phi(s)) / D(s) / Z with Phi(s) = integral_0^s a/D:
//! [`SpeedModel::stationary`] integrates it, the Fokker-Planck solver meets it on its radial and
//! 1D grids ([`SpeedModel::fp_model`]), and [`SpeedModel::simulate`] samples it by
//! Euler-Maruyama, whose step bias is first order in dt: for a(s) = -0.7 - 0.9 s,
//! D(s) = 0.6 (1 + 0.8 s) in 2D (relaxation time about 1) <s^2> is 2.7 % high at dt = 0.02 and
//! 1.3 % at 0.01, and the Richardson pair 2 m(dt/2) - m(dt) meets the law within its errors
//! (tests/speed_model.rs). Take dt under a hundredth of the relaxation time, or extrapolate.
//!
//! ```
//! use granvdf_langevin::speed_model::SpeedModel;
//! // Coulomb friction gamma = 1, D = 1 in 2D: <s^2> = 6 D^2 / gamma^2
//! let m = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
//! let law = m.stationary(40.0, 40_000);
//! assert!((law.mean_s2 - 6.0).abs() < 1e-6);
//! ```

use crate::error::{check_dim, check_positive, check_range, LangevinError};
use crate::fp::drift::GAUSS5;
use crate::fp::{DriftFn, FpModel, Friction, SpeedFn};
use crate::normal::standard_normal;
use crate::rng::Xoshiro256pp;
use rayon::prelude::*;
use std::sync::Arc;

/// The column `col` of a table at increasing speeds `x`, linear between them and constant
/// beyond the ends, at speed s.
pub(crate) fn interp(x: &[f64], col: &[f64], s: f64) -> f64 {
    let i = x.partition_point(|&v| v <= s);
    if i == 0 {
        return col[0];
    }
    if i >= x.len() {
        return col[x.len() - 1];
    }
    let t = (s - x[i - 1]) / (x[i] - x[i - 1]);
    col[i - 1] + t * (col[i] - col[i - 1])
}

/// Drift and noise tabulated against speed.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedModel {
    /// Dimension d in 1..=3.
    pub dim: usize,
    /// Table speeds, strictly increasing, >= 0, in \[u\].
    pub speeds: Vec<f64>,
    /// Drift along the velocity a(s) (negative: slowing down), in \[u\]/\[t\].
    pub drift: Vec<f64>,
    /// Noise strength D(s) > 0 (per component), in \[u\]^2/\[t\].
    pub noise: Vec<f64>,
}

/// The stationary speed law of a model on a fine grid.
#[derive(Clone, Debug, PartialEq)]
pub struct StationaryLaw {
    /// Grid speeds from 0 to the extent, \[u\].
    pub s: Vec<f64>,
    /// Normalised speed density p(s) (integral over the grid 1), 1/\[u\].
    pub p: Vec<f64>,
    /// Cumulative probability at each grid speed.
    pub cdf: Vec<f64>,
    /// <s^2> and <s^4>.
    pub mean_s2: f64,
    pub mean_s4: f64,
}

impl StationaryLaw {
    /// The probability of the speed interval [lo, hi] (linear in the cumulative between nodes).
    pub fn probability(&self, lo: f64, hi: f64) -> f64 {
        self.cdf_at(hi) - self.cdf_at(lo)
    }

    fn cdf_at(&self, x: f64) -> f64 {
        let i = self.s.partition_point(|&s| s <= x);
        if i == 0 {
            return 0.0;
        }
        if i >= self.s.len() {
            return 1.0;
        }
        let t = (x - self.s[i - 1]) / (self.s[i] - self.s[i - 1]);
        self.cdf[i - 1] + t * (self.cdf[i] - self.cdf[i - 1])
    }

    /// The temperature <s^2>/d and the component flatness <u_x^4>/<u_x^2>^2 of an isotropic
    /// law in d dimensions (3 d <s^4> / ((d + 2) <s^2>^2); 1.5 <s^4>/<s^2>^2 in 2D).
    pub fn temperature_and_flatness(&self, dim: usize) -> (f64, f64) {
        let d = dim as f64;
        (
            self.mean_s2 / d,
            3.0 * d * self.mean_s4 / ((d + 2.0) * self.mean_s2 * self.mean_s2),
        )
    }
}

/// Settings of an Euler-Maruyama ensemble of a [`SpeedModel`].
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedRun {
    /// Time step, \[t\].
    pub dt: f64,
    /// Independent trajectories (in chunks of [`CHUNK`]; at least two chunks for errors).
    pub particles: usize,
    /// Steps before measuring, and measured steps.
    pub burn_in: usize,
    pub steps: usize,
    /// Steps between samples.
    pub sample_every: usize,
    /// Speed histogram: bins on [0, s_max].
    pub bins: usize,
    pub s_max: f64,
    /// Trajectory i uses stream (seed, i): the same result for any number of threads.
    pub seed: u64,
}

/// Trajectories per chunk: the unit of the thread split and of the error bars.
pub const CHUNK: usize = 256;

/// What an ensemble measured; errors from the spread over chunks of trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedSample {
    /// Fraction of samples per speed bin, and its error.
    pub hist: Vec<f64>,
    pub hist_err: Vec<f64>,
    /// <s^2> and <s^4> with errors.
    pub mean_s2: (f64, f64),
    pub mean_s4: (f64, f64),
    /// Samples taken.
    pub samples: u64,
}

/// Sums of one chunk.
#[derive(Clone)]
struct Sums {
    n: f64,
    s2: f64,
    s4: f64,
    hist: Vec<f64>,
}

impl SpeedModel {
    /// A model from its table; every value is checked (the error names the field and index).
    ///
    /// ```
    /// use granvdf_langevin::speed_model::SpeedModel;
    /// let e = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![1.0, 0.0]).unwrap_err();
    /// assert!(e.to_string().contains("noise"));
    /// ```
    pub fn new(
        dim: usize,
        speeds: Vec<f64>,
        drift: Vec<f64>,
        noise: Vec<f64>,
    ) -> Result<Self, LangevinError> {
        check_dim(dim)?;
        if speeds.len() < 2 || drift.len() != speeds.len() || noise.len() != speeds.len() {
            return Err(LangevinError::Incompatible(format!(
                "a speed table needs at least 2 rows and as many drifts and noises as speeds ({} speeds, {} drifts, {} noises)",
                speeds.len(),
                drift.len(),
                noise.len()
            )));
        }
        for (i, w) in speeds.windows(2).enumerate() {
            if !(w[1] > w[0]) {
                return Err(LangevinError::Incompatible(format!(
                    "speeds must increase strictly: row {} has {} after {}",
                    i + 1,
                    w[1],
                    w[0]
                )));
            }
        }
        check_range("speeds", speeds[0], 0.0, f64::MAX, "speeds >= 0 and finite")?;
        check_range(
            "speeds",
            speeds[speeds.len() - 1],
            0.0,
            f64::MAX,
            "speeds >= 0 and finite",
        )?;
        for &a in &drift {
            check_range("drift", a, f64::MIN, f64::MAX, "finite")?;
        }
        for &d in &noise {
            check_positive("noise", d)?;
        }
        Ok(SpeedModel {
            dim,
            speeds,
            drift,
            noise,
        })
    }

    /// Linear interpolation of a table column at speed s (constant beyond the ends).
    fn interp(&self, col: &[f64], s: f64) -> f64 {
        interp(&self.speeds, col, s)
    }

    /// The drift along the velocity a(s), \[u\]/\[t\].
    pub fn drift_at(&self, s: f64) -> f64 {
        let (x, a) = (&self.speeds, &self.drift);
        let n = x.len();
        if n >= 2 && s > x[n - 1] {
            return a[n - 1] + self.tail_slope() * (s - x[n - 1]);
        }
        self.interp(a, s)
    }

    /// The drift's slope beyond the last speed: the least-squares slope of the last three table
    /// points (two, for a table of two), or 0 where it is positive (a drift that weakens with
    /// the speed is not continued: it would leave no stationary law).
    fn tail_slope(&self) -> f64 {
        let n = self.speeds.len();
        let k = n.min(3);
        let (x, a) = (&self.speeds[n - k..], &self.drift[n - k..]);
        let (mx, ma) = (
            x.iter().sum::<f64>() / k as f64,
            a.iter().sum::<f64>() / k as f64,
        );
        let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
        let sxa: f64 = x.iter().zip(a).map(|(v, b)| (v - mx) * (b - ma)).sum();
        (sxa / sxx).min(0.0)
    }

    /// The noise strength D(s), \[u\]^2/\[t\].
    pub fn noise_at(&self, s: f64) -> f64 {
        self.interp(&self.noise, s)
    }

    /// integral_a^b a(s)/D(s) ds by 5-point Gauss-Legendre on each table interval it crosses
    /// (exact to round-off for the smooth pieces between table speeds).
    pub fn log_weight_between(&self, a: f64, b: f64) -> f64 {
        let mut cuts = vec![a];
        cuts.extend(self.speeds.iter().copied().filter(|&s| s > a && s < b));
        cuts.push(b);
        cuts.windows(2)
            .map(|w| {
                let h = w[1] - w[0];
                GAUSS5
                    .iter()
                    .map(|&(t, wt)| {
                        let s = w[0] + t * h;
                        wt * self.drift_at(s) / self.noise_at(s)
                    })
                    .sum::<f64>()
                    * h
            })
            .sum()
    }

    /// The stationary speed law on `cells` equal cells of [0, extent] (trapezoidal moments).
    pub fn stationary(&self, extent: f64, cells: usize) -> StationaryLaw {
        let h = extent / cells as f64;
        let s: Vec<f64> = (0..=cells).map(|i| i as f64 * h).collect();
        let mut phi = vec![0.0; s.len()];
        for i in 1..s.len() {
            phi[i] = phi[i - 1] + self.log_weight_between(s[i - 1], s[i]);
        }
        let top = phi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut p: Vec<f64> = s
            .iter()
            .zip(&phi)
            .map(|(&x, &f)| x.powi(self.dim as i32 - 1) * (f - top).exp() / self.noise_at(x))
            .collect();
        let trap = |f: &dyn Fn(usize) -> f64| -> f64 {
            (1..s.len()).map(|i| 0.5 * h * (f(i - 1) + f(i))).sum()
        };
        let z = trap(&|i| p[i]);
        p.iter_mut().for_each(|x| *x /= z);
        let mut cdf = vec![0.0; s.len()];
        for i in 1..s.len() {
            cdf[i] = cdf[i - 1] + 0.5 * h * (p[i - 1] + p[i]);
        }
        let mean_s2 = trap(&|i| p[i] * s[i].powi(2));
        let mean_s4 = trap(&|i| p[i] * s[i].powi(4));
        StationaryLaw {
            s,
            p,
            cdf,
            mean_s2,
            mean_s4,
        }
    }

    /// The model for the Fokker-Planck solver: the radial drift a(|u|) u/|u| as a user field,
    /// D(|u|) as the speed-dependent noise (line and radial grids).
    pub fn fp_model(&self) -> FpModel {
        let (m1, m2) = (Arc::new(self.clone()), Arc::new(self.clone()));
        let field: DriftFn = Arc::new(move |u: [f64; 2]| {
            let s = u[0].hypot(u[1]);
            if s > 0.0 {
                let f = m1.drift_at(s) / s;
                [f * u[0], f * u[1]]
            } else {
                [0.0, 0.0]
            }
        });
        let noise: SpeedFn = Arc::new(move |s: f64| m2.noise_at(s));
        FpModel {
            friction: Friction::None,
            external: [0.0; 2],
            field: Some(field),
            diffusion: [self.noise[0]; 2],
            speed_noise: Some(noise),
            rule: Default::default(),
        }
    }

    /// Paths of `particles` trajectories sampled every `every` Euler-Maruyama steps of `dt`,
    /// `frames` frames from the stationary law: velocities laid out frames x particles x dim,
    /// as [`SpeedModel`]'s estimators read them. The same result for any number of threads.
    ///
    /// ```
    /// use granvdf_langevin::speed_model::SpeedModel;
    /// let m = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    /// let v = m.sample(0.01, 5, 10, 3, 7).unwrap();
    /// assert_eq!(v.len(), 10 * 3 * 2);
    /// ```
    pub fn sample(
        &self,
        dt: f64,
        every: usize,
        frames: usize,
        particles: usize,
        seed: u64,
    ) -> Result<Vec<f64>, LangevinError> {
        check_positive("dt", dt)?;
        check_range("every", every as f64, 1.0, f64::INFINITY, "every >= 1")?;
        check_range("frames", frames as f64, 1.0, f64::INFINITY, "frames >= 1")?;
        check_range(
            "particles",
            particles as f64,
            1.0,
            f64::INFINITY,
            "particles >= 1",
        )?;
        let d = self.dim;
        let law = self.start_law();
        let chunks = particles.div_ceil(CHUNK);
        // chunk-major: chunk c holds frames x (its particles) x dim
        let parts: Vec<Vec<f64>> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let ids = c * CHUNK..((c + 1) * CHUNK).min(particles);
                let n = ids.len();
                let mut out = vec![0.0; frames * n * d];
                for (k, i) in ids.enumerate() {
                    let mut rng = Xoshiro256pp::stream(seed, i as u64);
                    let mut u = self.start(&law, &mut rng);
                    for f in 0..frames {
                        let o = (f * n + k) * d;
                        out[o..o + d].copy_from_slice(&u[..d]);
                        for _ in 0..every {
                            self.step(&mut u, dt, &mut rng);
                        }
                    }
                }
                out
            })
            .collect();
        let mut v = vec![0.0; frames * particles * d];
        for (c, part) in parts.iter().enumerate() {
            let first = c * CHUNK;
            let n = part.len() / (frames * d);
            for f in 0..frames {
                let dst = (f * particles + first) * d;
                v[dst..dst + n * d].copy_from_slice(&part[f * n * d..(f + 1) * n * d]);
            }
        }
        Ok(v)
    }

    /// The stationary law the trajectories start from: out to four times the last table speed.
    pub(crate) fn start_law(&self) -> StationaryLaw {
        self.stationary(self.speeds[self.speeds.len() - 1] * 4.0, 20_000)
    }

    /// A start from the stationary law: a speed by its cumulative, a uniform direction.
    pub(crate) fn start(&self, law: &StationaryLaw, rng: &mut Xoshiro256pp) -> [f64; 3] {
        let d = self.dim;
        let q = rng.uniform();
        let k = law
            .cdf
            .partition_point(|&x| x < q)
            .clamp(1, law.s.len() - 1);
        let t = (q - law.cdf[k - 1]) / (law.cdf[k] - law.cdf[k - 1]).max(f64::MIN_POSITIVE);
        let s0 = law.s[k - 1] + t.clamp(0.0, 1.0) * (law.s[k] - law.s[k - 1]);
        let (mut u, norm) = crate::normal::gaussian_direction(d, rng);
        u.iter_mut().take(d).for_each(|x| *x *= s0 / norm);
        u
    }

    /// One Euler-Maruyama step: u += a(s) e dt + sqrt(2 D(s) dt) xi.
    #[inline]
    pub(crate) fn step(&self, u: &mut [f64; 3], dt: f64, rng: &mut Xoshiro256pp) {
        let d = self.dim;
        let s = u[..d].iter().map(|x| x * x).sum::<f64>().sqrt();
        let f = if s > 0.0 {
            self.drift_at(s) * dt / s
        } else {
            0.0
        };
        let sigma = (2.0 * self.noise_at(s) * dt).sqrt();
        for x in u.iter_mut().take(d) {
            *x += f * *x + sigma * standard_normal(rng);
        }
    }

    /// Euler-Maruyama ensemble from the stationary law: u += a(s) e dt + sqrt(2 D(s) dt) xi.
    /// The result does not depend on the number of threads.
    pub fn simulate(&self, r: &SpeedRun) -> Result<SpeedSample, LangevinError> {
        check_positive("dt", r.dt)?;
        check_positive("s_max", r.s_max)?;
        check_range(
            "particles",
            r.particles as f64,
            2.0 * CHUNK as f64,
            f64::INFINITY,
            &format!("particles >= {} (two chunks, for the errors)", 2 * CHUNK),
        )?;
        check_range("bins", r.bins as f64, 1.0, 1e7, "bins in 1..=1e7")?;
        check_range(
            "sample_every",
            r.sample_every as f64,
            1.0,
            f64::INFINITY,
            "sample_every >= 1",
        )?;
        let law = self.start_law();
        let chunks = r.particles.div_ceil(CHUNK);
        let sums: Vec<Sums> = (0..chunks)
            .into_par_iter()
            .map(|c| self.chunk(r, &law, c))
            .collect();
        let n: f64 = sums.iter().map(|x| x.n).sum();
        let spread = |f: &dyn Fn(&Sums) -> f64| -> (f64, f64) {
            let total = sums.iter().map(f).sum::<f64>() / n;
            let means: Vec<f64> = sums.iter().map(|x| f(x) / x.n).collect();
            let k = means.len() as f64;
            let m = means.iter().sum::<f64>() / k;
            let var = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
            (total, (var / k).sqrt())
        };
        let (hist, hist_err) = (0..r.bins).map(|b| spread(&|x| x.hist[b])).unzip();
        Ok(SpeedSample {
            hist,
            hist_err,
            mean_s2: spread(&|x| x.s2),
            mean_s4: spread(&|x| x.s4),
            samples: n as u64,
        })
    }

    /// One chunk of trajectories.
    fn chunk(&self, r: &SpeedRun, law: &StationaryLaw, c: usize) -> Sums {
        let d = self.dim;
        let mut out = Sums {
            n: 0.0,
            s2: 0.0,
            s4: 0.0,
            hist: vec![0.0; r.bins],
        };
        let width = r.s_max / r.bins as f64;
        for i in c * CHUNK..((c + 1) * CHUNK).min(r.particles) {
            let mut rng = Xoshiro256pp::stream(r.seed, i as u64);
            let mut u = self.start(law, &mut rng);
            for step in 0..r.burn_in + r.steps {
                self.step(&mut u, r.dt, &mut rng);
                if step >= r.burn_in && (step - r.burn_in + 1).is_multiple_of(r.sample_every) {
                    let s2: f64 = u[..d].iter().map(|x| x * x).sum();
                    out.n += 1.0;
                    out.s2 += s2;
                    out.s4 += s2 * s2;
                    let b = (s2.sqrt() / width) as usize;
                    if b < r.bins {
                        out.hist[b] += 1.0;
                    }
                }
            }
        }
        out
    }
}
