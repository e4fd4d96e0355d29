//! granvdf: non-Gaussian velocity distributions of a vibrated granular bed (the DEM of
//! [`granvdf_dem`]), the Coulomb-friction Langevin model that explains them
//! ([`granvdf_langevin`]), and what joins them: measurements, fits, figures, sweeps, the
//! reproduction of the letter, and LAMMPS interoperability. The command line ([`cli`]) is a thin
//! layer over these modules.

pub mod analysis;
pub mod cli;
pub mod dem;
pub mod ensemble;
pub mod error;
pub mod fit;
pub mod fokker_planck;
pub mod interop;
pub mod output;
pub mod plot;
pub mod reproduce;
pub mod sweep;

pub use error::{Error, Result};
