//! granvdf: non-Gaussian velocity distributions of a vibrated granular bed (the DEM of
//! [`granvdf_dem`]), the Coulomb-friction Langevin model that explains them
//! ([`granvdf_langevin`]), and what joins them: measurements, fits, figures, sweeps, the
//! reproduction of the letter, and LAMMPS interoperability. It returns typed errors and prints nothing: the command line (the
//! crate `granvdf-cli`, the binary `granvdf`) is a thin layer over these modules.
//!
//! # Run a preset and read its flatness
//!
//! ```
//! use granvdf::jobs::dem::{apply_overrides, load_scene, run_scene, RunOptions};
//! # fn main() -> granvdf::Result {
//! let mut scene = load_scene("paper/steady-1000-20")?;
//! // 30 spheres (the box shrinks to keep 20 % area fraction), half a drive cycle
//! apply_overrides(&mut scene, Some(30), Some(0.5), None)?;
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-{}", std::process::id()));
//! let _ = std::fs::remove_dir_all(&dir);
//! let opts = RunOptions { threads: Some(1), ..Default::default() };
//! let s = run_scene(&dir, &scene, true, opts, &mut |_| {}, &mut |_, _| {})?;
//! assert_eq!(s.steps, 10_000);
//! assert!(s.measure.flatness > 1.0 && s.measure.temperature > 0.0);
//! println!("K = {:.2} ± {:.2}, T = {:.3}", s.measure.flatness, s.measure.flatness_err, s.measure.temperature);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```
//!
//! # A Langevin ensemble against the exact 2D marginal
//!
//! ```
//! use granvdf::jobs::ensemble::{run_ensemble, EnsembleSettings};
//! # fn main() -> granvdf::Result {
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-lv-{}", std::process::id()));
//! let settings = EnsembleSettings { particles: 20_000, steps: 500, threads: 1, ..Default::default() };
//! let (s, _histogram) = run_ensemble(settings.job(None, dir.clone()), &|_| {})?;
//! // the 2D Coulomb-Langevin flatness is 5 (not the 6 of a 1D Laplace law)
//! assert!((s.flatness - 5.0).abs() < 5.0 * s.flatness_err + 0.05, "{} ± {}", s.flatness, s.flatness_err);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

pub mod analysis;
pub mod error;
pub mod fit;
pub mod infer;
pub mod interop;
pub mod jobs;
pub mod output;
pub mod plot;
pub mod progress;
pub mod study;

pub use error::{Error, Result};
