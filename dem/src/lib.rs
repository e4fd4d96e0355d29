//! granvdf-dem: a compact DEM for vibrated granular beds (the letter's contact model): spheres with translation
//! and rotation, linear spring-dashpot contacts with Coulomb slip, flat walls and fixed spheres
//! moving with a prescribed container drive, AB2 or velocity-Verlet integration.
//!
//! Units: diameter d = 1, mass m = 1, gravity g = 1. The library never prints; errors are typed.
//!
//! # Build a preset's bed and step it
//!
//! ```
//! use granvdf_dem::{presets, System};
//! let mut scene = presets::preset("paper/steady-1000-20").unwrap();
//! scene.particles.as_mut().unwrap().count = 40; // a small box at the same area fraction
//! let b = scene.build().unwrap();
//! let mut sys = System::new(b.config, &b.spheres, &b.fixed).unwrap();
//! let e0 = sys.energies();
//! sys.run(2000); // 0.2 time units: the spheres fall onto the rising plate
//! assert_eq!(sys.steps(), 2000);
//! assert!(sys.energies().translational > e0.translational);
//! ```

pub mod bed;
pub mod checkpoint;
pub mod contact;
pub mod container;
pub mod defaults;
pub mod energy;
pub mod error;
pub(crate) mod forces;
pub mod grid;
pub mod health;
mod integrate;
pub mod lid;
pub mod math;
mod order;
pub mod presets;
pub mod run;
pub mod scene;
pub mod state;
pub mod system;
mod team;
pub mod traffic;
mod wide;

pub use contact::{ContactParams, DampingMass, TangentialLaw};
pub use container::{Container, Drive, DriveForm};
pub use energy::Energies;
pub use error::DemError;
pub use math::{Real, V3};
pub use system::{Counters, Families, FixedSphere, Scheme, Sphere, System, SystemConfig};

/// The vector unit the AB2 blocks run on: "avx512", "avx2" or "baseline" (the widest this CPU
/// has, capped by `GRANVDF_SIMD`); every unit gives the same bytes, only the speed differs.
pub fn vector_unit() -> &'static str {
    wide::unit().name()
}
