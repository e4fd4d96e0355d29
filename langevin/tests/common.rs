//! Shared helpers of the statistical tests: configurations and assertions in standard errors.
#![allow(dead_code)]

use granvdf_langevin::ensemble::{EnsembleConfig, Init};
use granvdf_langevin::observe::ObserveConfig;
use granvdf_langevin::stats::Estimate;

/// A free-particle ensemble with gamma = D = 1 (a = 1, relaxation time 1).
pub fn config(dim: usize, dt: f64, particles: usize, duration: f64, seed: u64) -> EnsembleConfig {
    EnsembleConfig {
        dim,
        gamma: 1.0,
        noise: 1.0,
        dt,
        particles,
        steps: (duration / dt).round() as usize,
        burn_in: (10.0 / dt).round() as usize,
        seed,
        init: Init::Stationary,
        observe: ObserveConfig::default(),
        ..Default::default()
    }
}

/// Asserts that `e` is within `k` standard errors of `exact`.
pub fn assert_within(what: &str, e: Estimate, exact: f64, k: f64) {
    let z = e.z(exact);
    assert!(
        e.se.is_finite() && e.se > 0.0,
        "{what}: no standard error ({e:?})"
    );
    assert!(
        z.abs() < k,
        "{what}: {} +- {} vs exact {exact}: {z:.2} SE",
        e.value,
        e.se
    );
}
