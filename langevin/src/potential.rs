//! External potentials Phi(x): the acceleration -grad Phi / m that enters the velocity equation.

use crate::state::{Lane, Lanes};

/// An external potential, through the acceleration it gives, a = -grad Phi(x) / m, in \[u\]/\[t\].
pub trait Potential<const D: usize>: Sync {
    /// True when the acceleration is identically zero (the schemes then skip it).
    const FREE: bool = false;
    /// The acceleration -grad Phi(x)/m at position `x`.
    fn accel(&self, x: &[f64; D]) -> [f64; D];
    /// The acceleration of lane `k` of the group `s`, what the schemes call. By default
    /// [`Potential::accel`] at the lane's position; a per-lane field (the pair forces of an
    /// interacting ensemble, [`LaneField`]) overrides it.
    #[inline(always)]
    fn accel_lane(&self, s: &Lanes<D>, k: usize) -> [f64; D] {
        self.accel(&s.position(k))
    }
    /// The potential per unit mass Phi(x)/m, in \[u\]^2, for energy checks; NaN when only the
    /// force is known (a closure: a force field in d > 1 need not even have a potential).
    fn potential(&self, _x: &[f64; D]) -> f64 {
        f64::NAN
    }
}

/// Accelerations given per lane, evaluated by the caller: how the pair forces of
/// [`crate::interact`] enter the schemes (the forces at the start of the step for
/// [`crate::scheme::Scheme::advance`], at the new positions for
/// [`crate::scheme::Scheme::finish`]). [`Potential::accel`] of a position alone is not defined
/// for it and returns zero.
///
/// ```
/// use granvdf_langevin::potential::{LaneField, Potential};
/// use granvdf_langevin::state::Lanes;
/// let a = [std::array::from_fn(|k| k as f64 + 1.0)];
/// assert_eq!(LaneField(&a).accel_lane(&Lanes::<1>::zero(), 2), [3.0]);
/// ```
#[derive(Clone, Copy, Debug)]
pub struct LaneField<'a, const D: usize>(pub &'a [Lane; D]);

impl<const D: usize> Potential<D> for LaneField<'_, D> {
    #[inline(always)]
    fn accel(&self, _x: &[f64; D]) -> [f64; D] {
        [0.0; D]
    }
    #[inline(always)]
    fn accel_lane(&self, _s: &Lanes<D>, k: usize) -> [f64; D] {
        std::array::from_fn(|c| self.0[c][k])
    }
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
    fn potential(&self, _x: &[f64; D]) -> f64 {
        0.0
    }
}

/// Harmonic trap Phi = m omega^2 |x|^2 / 2: acceleration -omega^2 x.
///
/// ```
/// use granvdf_langevin::potential::{Harmonic, Potential};
/// let h = Harmonic { omega2: 4.0 };
/// assert_eq!(Potential::<2>::accel(&h, &[1.0, -0.5]), [-4.0, 2.0]);
/// assert_eq!(Potential::<2>::potential(&h, &[1.0, -0.5]), 2.5);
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
    fn potential(&self, x: &[f64; D]) -> f64 {
        0.5 * self.omega2 * x.iter().map(|v| v * v).sum::<f64>()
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
