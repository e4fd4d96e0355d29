//! Velocity-space Fokker-Planck equation dP/dt = div(gamma u/|u| P + D grad P) (+ an external or
//! user drift) of the Coulomb-friction Langevin model, by Scharfetter-Gummel finite volumes:
//! steady state by a direct or preconditioned solve, relaxation by implicit time stepping.
//!
//! - [`bernoulli`](mod@bernoulli): B(x) = x / (e^x - 1) without overflow or cancellation.
//! - [`grid`]: the 1D line, the radial line (d = 1, 2, 3), the 2D square.
//! - [`drift`]: Coulomb, smoothed and user drifts, and the edge drift the SG flux needs.
//! - [`assemble`](mod@assemble): the generator K (V dP/dt = -K P).
//! - [`linalg`]: Thomas, ILU(0), BiCGSTAB.
//! - [`mg`]: the multigrid V-cycle preconditioner on the square.
//! - [`steady`]: K P = 0 with the null space pinned, normalised.
//! - [`relax`]: backward Euler and Crank-Nicolson, observers, the fitted decay rate.
//! - [`density`]: mass, moments, flatness, L1 distances.
//! - [`reference`](mod@reference): P_st and its moments.

pub mod assemble;
pub mod bernoulli;
pub mod density;
pub mod drift;
pub mod grid;
pub mod linalg;
pub mod mg;
pub mod reference;
pub mod relax;
pub mod steady;

pub use assemble::{assemble, Generator, Operator, Stencil5, Tridiag};
pub use bernoulli::{bernoulli, bernoulli_pair};
pub use density::{edge_integral, edge_integral_rate, Density, Moments};
pub use drift::{DriftFn, EdgeRule, FpModel, Friction, SpeedFn};
pub use grid::{sphere_surface, Grid};
pub use linalg::{bicgstab, Ilu0, KrylovStats, ThomasLu};
pub use mg::Multigrid;
pub use reference::{
    box_relaxation_rate, stationary_density, stationary_flatness, stationary_speed_moment,
    stationary_var_component, truncated_mass,
};
pub use relax::{fit_decay_rate, DecayFit, Relaxation, TimeScheme};
pub use steady::{steady_state, steady_state_of, Guess, LineMethod, SteadyOptions, SteadyState};
