//! The estimator's speed (`granvdf bench infer`): the binned moments of an exact 2D
//! Ornstein-Uhlenbeck bed at four lags, timed over repeats; increments per second in all and per
//! thread, with the machine's core count.
//!
//! ```
//! use granvdf::infer::bench::{bench, InferBench};
//! let r = bench(&InferBench { particles: 64, frames: 100, repeat: 1, ..Default::default() })?;
//! assert_eq!(r.increments, 64 * (99 + 98 + 96 + 92));
//! assert!(r.increments_per_second > 0.0);
//! # Ok::<(), granvdf::Error>(())
//! ```

use super::km::{estimate, KmSettings};
use crate::Result;
use granvdf_langevin::normal::standard_normal;
use granvdf_langevin::rng::Xoshiro256pp;
use serde::Serialize;
use std::time::Instant;

/// What to time.
#[derive(Clone, Debug, PartialEq)]
pub struct InferBench {
    pub particles: usize,
    pub frames: usize,
    pub dim: usize,
    /// Lags in sampling intervals, and the speed bins.
    pub lags: Vec<usize>,
    pub bins: usize,
    /// Worker threads (None: every core).
    pub threads: Option<usize>,
    /// Timed estimates; the median is reported.
    pub repeat: usize,
}

impl Default for InferBench {
    fn default() -> Self {
        InferBench {
            particles: 1000,
            frames: 4000,
            dim: 2,
            lags: vec![1, 2, 4, 8],
            bins: 16,
            threads: None,
            repeat: 5,
        }
    }
}

/// The measured speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InferBenchResult {
    pub bench: String,
    pub dim: usize,
    pub particles: usize,
    pub frames: usize,
    pub lags: Vec<usize>,
    pub bins: usize,
    pub threads: usize,
    pub cores: usize,
    /// Increments per estimate (every lag), and the median wall time of one estimate.
    pub increments: u64,
    pub wall_seconds: f64,
    pub increments_per_second: f64,
    pub increments_per_second_per_thread: f64,
}

/// An exact Ornstein-Uhlenbeck bed, du = -k u dt + sqrt(2 D) dW for `particles` x `dim`
/// independent components sampled every `dt` from the stationary law: frames x particles x dim,
/// as [`estimate`] reads it (the bench's data, and the tests' process with known coefficients).
pub fn ornstein_uhlenbeck(
    k: f64,
    d: f64,
    dt: f64,
    frames: usize,
    particles: usize,
    dim: usize,
    seed: u64,
) -> Vec<f64> {
    let mut rng = Xoshiro256pp::stream(seed, 0);
    let (decay, kick) = (
        (-k * dt).exp(),
        (d / k * (1.0 - (-2.0 * k * dt).exp())).sqrt(),
    );
    let n = particles * dim;
    let mut u: Vec<f64> = (0..n)
        .map(|_| (d / k).sqrt() * standard_normal(&mut rng))
        .collect();
    let mut v = Vec::with_capacity(frames * n);
    for _ in 0..frames {
        v.extend_from_slice(&u);
        for x in u.iter_mut() {
            *x = *x * decay + kick * standard_normal(&mut rng);
        }
    }
    v
}

/// Times [`estimate`] on an exact OU bed (k = 1, D = 0.5, sampled every 0.01).
pub fn bench(b: &InferBench) -> Result<InferBenchResult> {
    let dt = 0.01;
    let v = ornstein_uhlenbeck(1.0, 0.5, dt, b.frames, b.particles, b.dim, 1);
    let set = KmSettings {
        lags: b.lags.clone(),
        bins: b.bins,
        groups: 8.min(b.particles),
        s_max: Some(3.0),
        ..Default::default()
    };
    let (threads, pool) = crate::jobs::dem::thread_pool(b.threads)?;
    let run = || pool.install(|| estimate(&v, b.frames, b.particles, b.dim, dt, &set));
    run()?;
    let mut times: Vec<f64> = (0..b.repeat.max(1))
        .map(|_| {
            let t0 = Instant::now();
            run().map(|_| t0.elapsed().as_secs_f64())
        })
        .collect::<Result<_>>()?;
    times.sort_by(f64::total_cmp);
    let wall = times[times.len() / 2];
    let increments: u64 = b
        .lags
        .iter()
        .map(|&l| (b.frames.saturating_sub(l) * b.particles) as u64)
        .sum();
    let rate = increments as f64 / wall;
    Ok(InferBenchResult {
        bench: "infer".into(),
        dim: b.dim,
        particles: b.particles,
        frames: b.frames,
        lags: b.lags.clone(),
        bins: b.bins,
        threads,
        cores: crate::jobs::dem::cores(),
        increments,
        wall_seconds: wall,
        increments_per_second: rate,
        increments_per_second_per_thread: rate / threads as f64,
    })
}
