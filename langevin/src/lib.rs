//! granvdf-langevin: the Coulomb-friction Langevin equation du/dt = -gamma u/|u| - grad Phi/m + eta
//! (SDE schemes, ensembles, exact results) and its velocity-space Fokker-Planck solver.
//!
//! The library never prints; errors are typed ([`LangevinError`]).
//!
//! # Which scheme to pick
//!
//! Use [`scheme::ExactFriction`] (`exact`) or its symmetric form [`scheme::Strang`] (`strang`):
//! they solve the friction exactly (shrink |u| by gamma dt, stop at 0), never chatter, stay stable
//! for any gamma dt, and cost the same per step as Euler-Maruyama. See the crate's study
//! (`granvdf langevin study`) for the measured bias against dt; Euler-Maruyama (`em`) is kept as
//! the baseline only.
//!
//! # Layout
//! - [`exact`]: stationary law, moments, flatness, marginals, T-D-gamma relation, D_x.
//! - [`bessel`]: K_1 and friends.
//! - [`rng`], [`normal`]: per-trajectory streams and the ziggurat.
//! - [`state`], [`scheme`], [`potential`]: the step.
//! - [`ensemble`], [`observe`], [`summary`], [`stats`]: the loop, its measurements and error bars.

pub mod bessel;
pub mod ensemble;
pub mod error;
pub mod exact;
pub mod fp;
pub mod normal;
pub mod observe;
pub mod potential;
pub mod rng;
pub mod scheme;
pub mod state;
pub mod stats;
pub mod study;
pub mod summary;

pub use error::LangevinError;
