//! Ensembles of a one-particle Markov model in velocity (the resting and the kicked speed
//! models, [`VelocityModel`]): paths laid out frames x particles x dim, as the bed's estimators
//! read them, and the moments of the samples with the share at rest. Trajectory i draws from
//! stream (seed, i), so the result does not depend on the number of threads.

use crate::error::{check_positive, check_range, LangevinError};
use crate::rest_model::RestingSample;
use crate::rng::Xoshiro256pp;
use crate::speed_model::{SpeedModel, CHUNK};
use rayon::prelude::*;

/// A speed model with more to its state (a resting flag, kicks): its paths start from the
/// stationary law of the speed model it moves by, and its ensembles are [`VelocityModel::sample`]
/// and [`VelocityModel::moments`].
pub trait VelocityModel: Sync {
    /// What a trajectory carries besides its velocity.
    type State: Send;
    /// The speed model whose stationary law the trajectories start from.
    fn speed_model(&self) -> &SpeedModel;
    /// The state of a trajectory that starts at velocity `u`.
    fn begin(&self, u: [f64; 3]) -> Self::State;
    /// One step of `dt`.
    fn step(&self, s: &mut Self::State, dt: f64, rng: &mut Xoshiro256pp);
    /// The velocity of a state.
    fn velocity(s: &Self::State) -> [f64; 3];

    /// Paths of `particles` trajectories, `frames` frames every `every` steps of `dt` after
    /// `burn_in` steps from the speed model's law: velocities laid out frames x particles x dim
    /// (a resting particle at u = 0). The same result for any number of threads.
    #[allow(clippy::too_many_arguments)] // an ensemble's settings
    fn sample(
        &self,
        dt: f64,
        every: usize,
        burn_in: usize,
        frames: usize,
        particles: usize,
        seed: u64,
    ) -> Result<Vec<f64>, LangevinError> {
        let m = self.speed_model();
        let law = m.start_law();
        paths(
            m.dim,
            &Schedule {
                burn_in,
                every,
                frames,
                particles,
                seed,
            },
            |rng| self.begin(m.start(&law, rng)),
            |s, rng| self.step(s, dt, rng),
            Self::velocity,
            dt,
        )
    }

    /// An ensemble of `particles` (at least two chunks of [`CHUNK`]) from the speed model's
    /// law, `burn_in` steps of `dt`, then `steps` steps sampled every `sample_every`: <s^2>,
    /// <s^4>, the share at or below `rest_speed` and the moments above it. The same result for
    /// any number of threads.
    #[allow(clippy::too_many_arguments)] // an ensemble's settings
    fn moments(
        &self,
        dt: f64,
        particles: usize,
        burn_in: usize,
        steps: usize,
        sample_every: usize,
        rest_speed: f64,
        seed: u64,
    ) -> Result<RestingSample, LangevinError> {
        let m = self.speed_model();
        let law = m.start_law();
        moments(
            m.dim,
            &Schedule {
                burn_in,
                every: sample_every,
                frames: steps / sample_every.max(1),
                particles,
                seed,
            },
            rest_speed,
            |rng| self.begin(m.start(&law, rng)),
            |s, rng| self.step(s, dt, rng),
            Self::velocity,
            dt,
        )
    }
}

/// When to sample: `burn_in` steps, then `frames` samples `every` steps apart, of `particles`
/// trajectories from stream `seed`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    pub burn_in: usize,
    pub every: usize,
    pub frames: usize,
    pub particles: usize,
    pub seed: u64,
}

/// The paths of a model whose state `S` starts by `start`, takes a step of `dt` by `step` and
/// shows its velocity by `velocity`: a frame before each `every` steps, frames x particles x dim.
pub fn paths<S>(
    dim: usize,
    at: &Schedule,
    start: impl Fn(&mut Xoshiro256pp) -> S + Sync,
    step: impl Fn(&mut S, &mut Xoshiro256pp) + Sync,
    velocity: impl Fn(&S) -> [f64; 3] + Sync,
    dt: f64,
) -> Result<Vec<f64>, LangevinError> {
    check_positive("dt", dt)?;
    check_range("every", at.every as f64, 1.0, f64::INFINITY, "every >= 1")?;
    check_range(
        "frames",
        at.frames as f64,
        1.0,
        f64::INFINITY,
        "frames >= 1",
    )?;
    let d = dim;
    let paths: Vec<Vec<f64>> = (0..at.particles)
        .into_par_iter()
        .map(|i| {
            let mut rng = Xoshiro256pp::stream(at.seed, i as u64);
            let mut s = start(&mut rng);
            for _ in 0..at.burn_in {
                step(&mut s, &mut rng);
            }
            let mut out = Vec::with_capacity(at.frames * d);
            for _ in 0..at.frames {
                out.extend_from_slice(&velocity(&s)[..d]);
                for _ in 0..at.every {
                    step(&mut s, &mut rng);
                }
            }
            out
        })
        .collect();
    let mut v = vec![0.0; at.frames * at.particles * d];
    for (i, p) in paths.iter().enumerate() {
        for f in 0..at.frames {
            let o = (f * at.particles + i) * d;
            v[o..o + d].copy_from_slice(&p[f * d..(f + 1) * d]);
        }
    }
    Ok(v)
}

/// The moments of a model's samples (a sample after each `every` steps past the burn-in, at
/// least two chunks of [`CHUNK`] trajectories): <s^2>, <s^4>, the share at or below
/// `rest_speed` and the moments above it, each with its error over chunks.
#[allow(clippy::too_many_arguments)] // the model's three parts and the ensemble's settings
pub fn moments<S>(
    dim: usize,
    at: &Schedule,
    rest_speed: f64,
    start: impl Fn(&mut Xoshiro256pp) -> S + Sync,
    step: impl Fn(&mut S, &mut Xoshiro256pp) + Sync,
    velocity: impl Fn(&S) -> [f64; 3] + Sync,
    dt: f64,
) -> Result<RestingSample, LangevinError> {
    check_positive("dt", dt)?;
    check_range(
        "particles",
        at.particles as f64,
        2.0 * CHUNK as f64,
        f64::INFINITY,
        &format!("particles >= {} (two chunks, for the errors)", 2 * CHUNK),
    )?;
    check_range(
        "sample_every",
        at.every as f64,
        1.0,
        f64::INFINITY,
        "sample_every >= 1",
    )?;
    let chunks = at.particles.div_ceil(CHUNK);
    // per chunk: samples, at rest, s^2, s^4, moving samples, their s^2 and s^4
    let sums: Vec<[f64; 7]> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut a = [0.0; 7];
            for i in c * CHUNK..((c + 1) * CHUNK).min(at.particles) {
                let mut rng = Xoshiro256pp::stream(at.seed, i as u64);
                let mut s = start(&mut rng);
                for _ in 0..at.burn_in {
                    step(&mut s, &mut rng);
                }
                for _ in 0..at.frames {
                    for _ in 0..at.every {
                        step(&mut s, &mut rng);
                    }
                    let u = velocity(&s);
                    let s2: f64 = u[..dim].iter().map(|x| x * x).sum();
                    a[0] += 1.0;
                    a[2] += s2;
                    a[3] += s2 * s2;
                    if s2.sqrt() <= rest_speed {
                        a[1] += 1.0;
                    } else {
                        a[4] += 1.0;
                        a[5] += s2;
                        a[6] += s2 * s2;
                    }
                }
            }
            a
        })
        .collect();
    // ratio estimates: the pooled ratio, its error from the spread of the chunks' ratios
    let ratio = |num: usize, den: usize| -> (f64, f64) {
        let total =
            sums.iter().map(|a| a[num]).sum::<f64>() / sums.iter().map(|a| a[den]).sum::<f64>();
        let per: Vec<f64> = sums.iter().map(|a| a[num] / a[den]).collect();
        let k = per.len() as f64;
        let m = per.iter().sum::<f64>() / k;
        let var = per.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
        (total, (var / k).sqrt())
    };
    Ok(RestingSample {
        at_rest: ratio(1, 0),
        mean_s2: ratio(2, 0),
        mean_s4: ratio(3, 0),
        moving_s2: ratio(5, 4),
        moving_s4: ratio(6, 4),
        samples: sums.iter().map(|a| a[0]).sum::<f64>() as u64,
    })
}
