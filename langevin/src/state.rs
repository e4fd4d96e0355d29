//! The solver's storage: a group of `LANES` trajectories in structure-of-arrays form, advanced
//! together so that the per-step arithmetic vectorises and independent dependency chains overlap.

/// Trajectories advanced together (one SIMD-friendly group). A step of one group is a chain of
/// dependent operations (a square root and a division among them), so the group must be wide
/// enough to hide their latency: measured on the 2D exact-friction bench, 8 lanes give 1.0e8
/// particle-steps/s, 16 give 1.5e8, 32 give 1.2e8 (register spills; measured with the 256-layer
/// ziggurat, before the 1024-layer one brought 16 lanes to 1.7e8). At most 32 (lane masks are
/// `u32`).
pub const LANES: usize = 16;
const _: () = assert!(LANES <= 32);

/// One component of a group: the value of each lane.
pub type Lane = [f64; LANES];

/// Velocities `u[c][k]` and positions `x[c][k]` (component c, lane k) of a group of trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct Lanes<const D: usize> {
    /// Velocity components, in \[u\].
    pub u: [Lane; D],
    /// Position components, in \[u\]\[t\].
    pub x: [Lane; D],
}

impl<const D: usize> Lanes<D> {
    /// All lanes at rest at the origin.
    pub fn zero() -> Self {
        Self {
            u: [[0.0; LANES]; D],
            x: [[0.0; LANES]; D],
        }
    }

    /// The velocity of lane `k` as a vector.
    #[inline(always)]
    pub fn velocity(&self, k: usize) -> [f64; D] {
        std::array::from_fn(|c| self.u[c][k])
    }

    /// The position of lane `k` as a vector.
    #[inline(always)]
    pub fn position(&self, k: usize) -> [f64; D] {
        std::array::from_fn(|c| self.x[c][k])
    }
}

/// Per-step constants, computed once per run from the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepConsts {
    /// Time step dt, in \[t\].
    pub dt: f64,
    /// Friction gamma, in \[u\]/\[t\].
    pub gamma: f64,
    /// Velocity removed by the friction in one step, gamma dt, in \[u\].
    pub gamma_dt: f64,
    /// Standard deviation of the noise increment per component, sqrt(2 D dt), in \[u\].
    pub sigma: f64,
}

impl StepConsts {
    /// Constants for friction `gamma`, noise strength `noise` (D) and step `dt`.
    ///
    /// ```
    /// let c = granvdf_langevin::state::StepConsts::new(2.0, 0.5, 0.01);
    /// assert_eq!(c.gamma_dt, 0.02);
    /// assert!((c.sigma - 0.1).abs() < 1e-15);
    /// ```
    pub fn new(gamma: f64, noise: f64, dt: f64) -> Self {
        Self {
            dt,
            gamma,
            gamma_dt: gamma * dt,
            sigma: (2.0 * noise * dt).sqrt(),
        }
    }
}
