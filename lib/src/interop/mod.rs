//! Other engines and file formats: the LAMMPS export (data file and deck), the LAMMPS dump format
//! (one module writes and reads it), CSV tables, and NumPy's `.npy` arrays (read).
//!
//! ```
//! # fn main() -> granvdf::Result {
//! let b = granvdf::jobs::dem::load_scene("paper/steady-1000-40")?.build()?;
//! let deck = granvdf::interop::export::deck(&b)?;
//! assert!(deck.contains("pair_style granular"));
//! # Ok(())
//! # }
//! ```

pub mod analyze;
pub mod bench;
pub mod dump;
pub mod export;
pub mod npy;

use crate::analysis::MeasureReport;
use serde::{Deserialize, Serialize};

/// What `granvdf analyze` writes to summary.json for a dump of another engine: where the frames
/// came from, then the same measurements as a granvdf run (flattened into the same object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DumpAnalysis {
    /// "lammps".
    pub source: String,
    /// The dump file.
    pub dump: String,
    /// The scene that ran, when given.
    pub scene: Option<String>,
    pub frames: usize,
    pub first_step: u64,
    pub last_step: u64,
    /// Time step (sqrt(d/g)) and the step at granvdf's t = 0.
    pub dt: f64,
    pub time_zero_step: u64,
    pub particles: Option<usize>,
    pub simulated_time: f64,
    #[serde(flatten)]
    pub measure: MeasureReport,
}
