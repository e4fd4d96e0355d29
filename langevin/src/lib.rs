//! granvdf-langevin: the Coulomb-friction Langevin equation du/dt = -gamma u/|u| - grad Phi/m + eta
//! (SDE schemes, ensembles, exact results) and its velocity-space Fokker-Planck solver.
//!
//! The library never prints; errors are typed ([`LangevinError`]).

pub mod error;
pub mod fp;

pub use error::LangevinError;
