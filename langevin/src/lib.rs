//! granvdf-langevin: the Coulomb-friction Langevin equation du/dt = -gamma u/|u| - grad Phi/m + eta
//! (SDE schemes, ensembles, exact results) and its velocity-space Fokker-Planck solver.
//!
//! The library never prints; errors are typed ([`LangevinError`]).
//!
//! # The Fokker-Planck steady state against P_st
//!
//! ```
//! use granvdf_langevin::fp::{steady_state, stationary_density, FpModel, Friction, Grid, SteadyOptions};
//! let grid = Grid::Line { cells: 400, extent: 40.0 };
//! let model = FpModel::with_friction(Friction::Coulomb { gamma: 1.0 }, 1.0).unwrap();
//! let st = steady_state(grid, &model, &SteadyOptions::default()).unwrap();
//! // Scharfetter-Gummel fluxes are exact for a constant drift per cell: P_st to round-off
//! let l1 = st.density.l1_distance(|u: [f64; 2]| stationary_density(1, 1.0, u[0].abs()));
//! assert!(l1 < 1e-10, "{l1}");
//! ```
//!
//! # Which scheme to pick
//!
//! Pick [`scheme::Strang`] (`strang`). It solves the friction exactly (shrink |u| by gamma dt/2,
//! stop at 0, on both sides of the noise), never chatters, is stable for any gamma dt, costs about
//! as much per step as the others (1.4e8 particle-steps/s on one thread against 1.7e8 for `exact`
//! and 1.2e8 for `em`), and its bias on <u_x^2> is ten times smaller: measured in d = 2
//! (gamma = D = 1, `granvdf langevin study`, tests/convergence.rs) the relative bias of <u_x^2> is
//!
//! | dt (units D/gamma^2) | 0.8    | 0.4    | 0.2    | 0.1    |
//! |----------------------|--------|--------|--------|--------|
//! | `em`                 | +0.32  | +0.15  | +0.072 | +0.036 |
//! | `exact` (Lie)        | -0.22  | -0.12  | -0.062 | -0.030 |
//! | `strang`             | +0.024 | +0.009 | +0.003 | < 0.002|
//!
//! so observed weak orders 1, 1 and about 1.5. For 1 % accuracy on <u_x^2>, Strang at dt = 0.4
//! is enough where Euler-Maruyama needs dt < 0.025. [`scheme::ExactFriction`] (`exact`) is the
//! simplest exact-friction step (and the deterministic stopping time is exact); Euler-Maruyama
//! (`em`) is the baseline only. Every exact-friction step leaves an O(dt) mass at u = 0 (visible in
//! d = 1): compare moments or CDFs, not the bin at 0.
//!
//! The spatial diffusion coefficient of the free particle has the closed form
//! D_x = (d+1)(2d+3)/2 D^3/gamma^4 ([`exact::diffusion_x`], derived there), checked against the
//! MSD and Green-Kubo estimates of the ensembles.
//!
//! # Performance
//!
//! Trajectories run in groups of [`state::LANES`] = 16 (structure of arrays): a step of one group
//! is a chain of dependent operations (a square root and a division among them), and 16
//! independent lanes hide their latency. Each trajectory has its own xoshiro256++ stream; the 16
//! streams of a group advance together in one vectorised update ([`rng::LaneRng`]), and the
//! ziggurat's fast path runs over all lanes at once, the rare rejections (0.43 % of draws)
//! lane by lane, so every lane draws exactly the numbers of its scalar stream. The hot loop
//! allocates nothing. On x86-64 with AVX2 the chunk
//! loop is compiled twice and the AVX2 copy is used (same results bit for bit; set
//! `GRANVDF_NO_AVX2=1` to force the baseline copy). The bounded three-point noise
//! ([`normal::NoiseLaw::ThreePoint`]) is an option for weak-order studies, never the default.
//!
//! Measured (`granvdf bench langevin --dim 2 --particles 1000000 --steps 300 --scheme exact
//! --threads N`, moments every step and histograms every 10, 2-core Xeon VM, medians of 5):
//! 1.7e8 particle-steps/s on one thread, 3.5e8 on two; with sparse sampling
//! (`--sample-every 1000 --hist-every 1000`) 2.7e8 and 5.0e8. One thread, default sampling:
//! strang 1.4e8, em 1.2e8, exact in d = 1 2.8e8 and in d = 3 1.4e8. A vectorised numpy
//! Euler-Maruyama does about 1e7.
//!
//! Interacting particles ([`interact`]): soft pair repulsion (or a user force law, whose energy
//! is the integral of its force) with a cell list, in a periodic, reflecting or soft-walled box,
//! stepped by the same schemes with one force evaluation per step: [`scheme::Scheme::advance`]
//! with the forces at the start of the step, then [`scheme::Scheme::finish`] with the forces at
//! the new positions, so Strang stays second order (velocity Verlet without friction and noise);
//! error bars from blocks in time.
//!
//! # Layout
//! - [`exact`]: stationary law, moments, flatness, marginals, T-D-gamma relation, D_x.
//! - [`bessel`]: K_1 and friends.
//! - [`rng`], [`normal`]: per-trajectory streams and the ziggurat.
//! - [`state`], [`scheme`], [`potential`]: the step.
//! - [`ensemble`], [`observe`], [`summary`], [`stats`]: the loop, its measurements and error bars.
//! - [`study`]: bias and cost per scheme and dt.
//! - [`speed_model`]: drift and noise tabulated by speed (a model measured in a bed), its
//!   stationary law and Euler-Maruyama ensembles.
//! - [`rest_model`], [`jump_model`]: the speed model with a resting state, and with kicks by
//!   speed; their ensembles through [`markov_paths::VelocityModel`].
//! - [`cells`], [`pair`], [`interact`]: the box and cell list, pair laws and forces, the
//!   interacting system and its run loop.

pub mod bessel;
pub mod cells;
pub mod ensemble;
pub mod error;
pub mod exact;
pub mod fp;
pub mod interact;
pub mod jump_model;
pub mod kicks;
pub mod markov_paths;
pub mod normal;
pub mod observe;
pub mod pair;
pub mod potential;
pub mod rest_model;
pub mod rng;
pub mod scheme;
pub mod speed_model;
pub mod state;
pub mod stats;
pub mod step;
pub mod study;
pub mod summary;

pub use error::LangevinError;
