//! Typed errors of the Langevin and Fokker-Planck code.

/// What can go wrong when setting up or running a Langevin ensemble or a Fokker-Planck solve.
#[derive(Debug, thiserror::Error)]
pub enum LangevinError {
    /// A parameter outside its allowed range; names the field and the range.
    #[error("{field} = {value} is out of range: {allowed}")]
    OutOfRange {
        field: &'static str,
        value: f64,
        allowed: String,
    },
    /// Two settings that cannot be used together; says which and how to fix it.
    #[error("invalid combination: {0}")]
    Incompatible(String),
}

/// Checks `lo <= value <= hi` (either bound may be infinite) and names `field` otherwise.
pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> Result<(), LangevinError> {
    if value.is_nan() || value < lo || value > hi {
        return Err(LangevinError::OutOfRange {
            field,
            value,
            allowed: allowed.to_string(),
        });
    }
    Ok(())
}

/// Checks `value > 0` and finite.
pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), LangevinError> {
    if !(value > 0.0 && value.is_finite()) {
        return Err(LangevinError::OutOfRange {
            field,
            value,
            allowed: "must be finite and > 0".into(),
        });
    }
    Ok(())
}

/// Checks that the dimension is 1, 2 or 3.
pub(crate) fn check_dim(dim: usize) -> Result<(), LangevinError> {
    if !(1..=3).contains(&dim) {
        return Err(LangevinError::OutOfRange {
            field: "dim",
            value: dim as f64,
            allowed: "dim in 1..=3".into(),
        });
    }
    Ok(())
}
