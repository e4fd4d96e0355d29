//! The jobs that run into a folder: a DEM scene ([`dem`]), a Langevin ensemble ([`ensemble`]),
//! a Fokker-Planck steady state or relaxation ([`fokker_planck`]) and the scheme study
//! ([`scheme_study`]). Each checks its input before it writes, takes the folder's lock and
//! writes summary.json last.
//!
//! ```
//! # fn main() -> granvdf::Result {
//! let scene = granvdf::jobs::dem::load_scene("paper/steady-1000-40")?;
//! assert_eq!(scene.particles.as_ref().map(|p| p.count), Some(1000));
//! # Ok(())
//! # }
//! ```

pub mod dem;
pub mod ensemble;
pub mod fokker_planck;
pub mod scheme_study;
