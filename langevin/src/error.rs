//! Typed errors of the Langevin and Fokker-Planck code.

/// What can go wrong when setting up or running a Langevin ensemble or a Fokker-Planck solve.
#[derive(Debug, thiserror::Error)]
pub enum LangevinError {
    /// A parameter outside its allowed range; names the field and the range.
    #[error("{field} = {value} is out of range: {allowed}")]
    OutOfRange { field: &'static str, value: f64, allowed: String },
}
