//! Typed errors of the DEM: every one names the field and the allowed range or the fix.

/// What can go wrong building or running a DEM system.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A parameter outside its allowed range.
    #[error("{field} = {value} is out of range: {allowed}")]
    OutOfRange {
        field: String,
        value: f64,
        allowed: String,
    },
    /// The time step is too large for the stiffest contact.
    #[error("dt = {dt:e} is too large for the contact stiffness: the shortest collision time ({family}: k_n = {kn}, eta_n = {eta_n}, smallest mass {mass}) is {t_c:.4e}, so dt must be at most t_c/10 = {limit:.4e}")]
    TimeStepTooLarge {
        dt: f64,
        family: String,
        kn: f64,
        eta_n: f64,
        mass: f64,
        t_c: f64,
        limit: f64,
    },
    /// Two initial spheres overlap.
    #[error("initial spheres {i} and {j} overlap by {overlap:.3e} (centres {dist:.6} apart, radii sum {rsum:.6}); move them apart")]
    Overlap {
        i: usize,
        j: usize,
        overlap: f64,
        dist: f64,
        rsum: f64,
    },
    /// A sphere starts outside the container.
    #[error("sphere {i} at ({x:.4}, {y:.4}, {z:.4}) with radius {r} is outside the container or overlaps a wall by more than 1 % of its radius")]
    OutsideBox {
        i: usize,
        x: f64,
        y: f64,
        z: f64,
        r: f64,
    },
    /// An invalid combination of options.
    #[error("{0}")]
    Invalid(String),
    /// A scene file that does not parse.
    #[error("scene file: {0}")]
    Scene(String),
    /// A checkpoint that cannot be read or does not match the scene.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// The run went wrong (non-finite state, a sphere through a wall, energy from nowhere).
    #[error("the run went wrong at step {step}{}: {what}. Likely cause: {hint}. The last checkpoint holds the last good state", sphere.map_or(String::new(), |s| format!(", sphere {s}")))]
    Blowup {
        step: u64,
        sphere: Option<usize>,
        what: String,
        hint: String,
    },
    /// The run was asked to stop (Ctrl-C); a checkpoint at `step` holds its state.
    #[error("interrupted at step {step}; a checkpoint of that step was written")]
    Interrupted { step: u64 },
    /// File input/output.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

impl DemError {
    /// Shorthand for [`DemError::OutOfRange`].
    pub fn range(field: impl Into<String>, value: f64, allowed: impl Into<String>) -> DemError {
        DemError::OutOfRange {
            field: field.into(),
            value,
            allowed: allowed.into(),
        }
    }
}
