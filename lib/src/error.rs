//! The library's typed error: what went wrong, from the engine, the Langevin crate, a file, a
//! table, a figure or the user's input; every message names the key, flag or file and the fix.
//!
//! ```
//! fn positive(x: f64) -> granvdf::Result<f64> {
//!     if !(x > 0.0) {
//!         return Err(format!("x = {x} is out of range: must be > 0").into());
//!     }
//!     Ok(x)
//! }
//! assert_eq!(positive(-1.0).unwrap_err().to_string(), "x = -1 is out of range: must be > 0");
//! ```

/// Everything a granvdf library function can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The DEM engine (scene values, time step, overlaps, checkpoints, blow-ups, its files).
    #[error(transparent)]
    Dem(#[from] granvdf_dem::DemError),
    /// The Langevin and Fokker-Planck crate (parameter ranges, solver failures).
    #[error(transparent)]
    Langevin(#[from] granvdf_langevin::LangevinError),
    /// A bad argument or input value, or a combination the command refuses; the message names it.
    #[error("{0}")]
    Input(String),
    /// An output folder that another process writes, or that cannot be locked.
    #[error(transparent)]
    Lock(#[from] crate::output::LockError),
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A JSON file that does not parse as expected.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A TOML file (scene or sweep) that does not parse.
    #[error("TOML: {0}")]
    TomlRead(#[from] toml::de::Error),
    /// A value that cannot be written as TOML.
    #[error("TOML: {0}")]
    TomlWrite(#[from] toml::ser::Error),
    /// A CSV file.
    #[error("CSV: {0}")]
    Csv(#[from] csv::Error),
    /// A figure that cannot be drawn.
    #[error(transparent)]
    Figure(#[from] crate::plot::figures::FigureError),
    /// A D(T) table that cannot be read.
    #[error(transparent)]
    Table(#[from] crate::fit::table::TableError),
    /// A fit that cannot be made.
    #[error(transparent)]
    Fit(#[from] crate::fit::FitError),
    /// A scene that LAMMPS cannot run as granvdf does.
    #[error(transparent)]
    Export(#[from] crate::interop::export::ExportError),
    /// A LAMMPS dump that cannot be read.
    #[error(transparent)]
    Dump(#[from] crate::interop::dump::DumpError),
    /// Writing text into a string.
    #[error("formatting: {0}")]
    Fmt(#[from] std::fmt::Error),
}

impl From<String> for Error {
    fn from(s: String) -> Error {
        Error::Input(s)
    }
}

impl From<&str> for Error {
    fn from(s: &str) -> Error {
        Error::Input(s.to_string())
    }
}

/// The result of a granvdf library function.
pub type Result<T = (), E = Error> = std::result::Result<T, E>;
