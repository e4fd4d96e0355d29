//! Synthetic D(T) tables for the tests: a known law, Gaussian noise of known size, fixed seeds.

use super::Point;
use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// The letter's linear reading D = 0.0744 sqrt(T) - 0.0054.
pub fn letter_sqrt(t: f64) -> f64 {
    0.0744 * t.sqrt() - 0.0054
}

/// The letter's power law D = 0.0735 T^0.452 - 0.0078.
pub fn letter_power(t: f64) -> f64 {
    0.0735 * t.powf(0.452) - 0.0078
}

/// `n` points at T evenly spaced in [0.2, 3] (m g d): D = law(T) + N(0, sigma_d^2), the reported
/// T = T_true + N(0, (rel_t T_true)^2) with T_err = rel_t T_true; seeded by `seed`.
pub fn synthetic(seed: u64, n: usize, sigma_d: f64, rel_t: f64, law: fn(f64) -> f64) -> Vec<Point> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let z = Normal::new(0.0, 1.0).unwrap();
    (0..n)
        .map(|i| {
            let t = 0.2 + 2.8 * i as f64 / (n - 1).max(1) as f64;
            let d = law(t) + sigma_d * z.sample(&mut rng);
            let t_obs = t + rel_t * t * z.sample(&mut rng);
            Point {
                t: t_obs,
                t_err: rel_t * t,
                d,
                d_err: sigma_d,
                group: if i % 2 == 0 { "N=1000" } else { "N=3000" }.into(),
            }
        })
        .collect()
}
