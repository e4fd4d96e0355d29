//! External potentials Phi(x): the acceleration -grad Phi / m that enters the velocity equation.

/// An external potential, through the acceleration it gives, a = -grad Phi(x) / m, in \[u\]/\[t\].
pub trait Potential<const D: usize>: Sync {
    /// True when the acceleration is identically zero (the schemes then skip it).
    const FREE: bool = false;
    /// The acceleration -grad Phi(x)/m at position `x`.
    fn accel(&self, x: &[f64; D]) -> [f64; D];
}

/// No potential: free particles.
#[derive(Clone, Copy, Debug, Default)]
pub struct Free;

impl<const D: usize> Potential<D> for Free {
    const FREE: bool = true;
    #[inline(always)]
    fn accel(&self, _x: &[f64; D]) -> [f64; D] {
        [0.0; D]
    }
}

/// Harmonic trap Phi = m omega^2 |x|^2 / 2: acceleration -omega^2 x.
///
/// ```
/// use granvdf_langevin::potential::{Harmonic, Potential};
/// let h = Harmonic { omega2: 4.0 };
/// assert_eq!(Potential::<2>::accel(&h, &[1.0, -0.5]), [-4.0, 2.0]);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Harmonic {
    /// omega^2 = k / m, in 1/\[t\]^2.
    pub omega2: f64,
}

impl<const D: usize> Potential<D> for Harmonic {
    #[inline(always)]
    fn accel(&self, x: &[f64; D]) -> [f64; D] {
        std::array::from_fn(|c| -self.omega2 * x[c])
    }
}

/// A user potential given by its acceleration as a closure.
///
/// ```
/// use granvdf_langevin::potential::{Closure, Potential};
/// let g = Closure(|_x: &[f64; 1]| [-9.81]);
/// assert_eq!(g.accel(&[3.0]), [-9.81]);
/// ```
pub struct Closure<F>(pub F);

impl<const D: usize, F> Potential<D> for Closure<F>
where
    F: Fn(&[f64; D]) -> [f64; D] + Sync,
{
    #[inline(always)]
    fn accel(&self, x: &[f64; D]) -> [f64; D] {
        (self.0)(x)
    }
}
