//! Closed forms of the force-free Coulomb model that the solver is checked
//! against: P_st(u) = C exp(-a |u|), a = gamma / D, C = a^d / (S_d (d-1)!), and its moments.

use crate::exact::factorial;
pub use crate::exact::{stationary_density, stationary_flatness, stationary_var_component};

/// The mass of P_st inside |u| <= R: the regularised lower incomplete gamma P(d, a R).
///
/// ```
/// use granvdf_langevin::fp::truncated_mass;
/// assert!((truncated_mass(1, 1.0, 1.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
/// ```
pub fn truncated_mass(dim: usize, a: f64, radius: f64) -> f64 {
    let x = a * radius;
    if x < 5.0 {
        // e^{-x} sum_{k >= d} x^k / k!: no cancellation for small a R
        let (mut term, mut sum) = (x.powi(dim as i32) / factorial(dim as u32), 0.0);
        for k in dim + 1..200 {
            sum += term;
            term *= x / k as f64;
            if term < 1e-18 * sum {
                break;
            }
        }
        return (sum + term) * (-x).exp();
    }
    let tail: f64 = (0..dim)
        .map(|k| x.powi(k as i32) / factorial(k as u32))
        .sum::<f64>()
        * (-x).exp();
    1.0 - tail
}

/// <|u|^n> = (d + n - 1)! / ((d - 1)! a^n) ([`crate::exact::stationary_speed_moment`]).
///
/// ```
/// use granvdf_langevin::fp::stationary_speed_moment;
/// assert_eq!(stationary_speed_moment(2, 1.0, 2), 6.0);
/// ```
pub fn stationary_speed_moment(dim: usize, a: f64, n: usize) -> f64 {
    crate::exact::stationary_speed_moment(dim, a, n as u32)
}

/// The slowest relaxation rate of the 1D Coulomb Fokker-Planck equation on [-U, U] with zero-flux
/// walls, for even initial data: gamma^2 / (4 D) + D (pi / U)^2, in (sqrt(d/g))^-1.
///
/// In the Schroedinger picture P = e^{-a|u|/2} psi the operator is -D psi'' + (gamma^2/(4D) -
/// gamma delta(u)) psi, with the Robin condition psi' = -(a/2) psi at the walls; the delta holds
/// only the ground state, so on the infinite line the spectrum is {0} and the continuum
/// [gamma^2/(4D), inf). The even box states cos(k u + phi), tan phi = a / (2k), meet both
/// conditions when k U = n pi. Odd states (psi(0) = 0) have tan(k U) = -2k/a, k U in (pi/2, pi):
/// they decay more slowly than the even n = 1 mode but are absent from even data. The box term
/// D (pi/U)^2 vanishes as U grows: the rate tends to the continuum edge from above.
///
/// ```
/// use granvdf_langevin::fp::box_relaxation_rate;
/// assert!((box_relaxation_rate(1.0, 1.0, 1e9) - 0.25).abs() < 1e-15);
/// ```
pub fn box_relaxation_rate(gamma: f64, noise: f64, extent: f64) -> f64 {
    let k = std::f64::consts::PI / extent;
    gamma * gamma / (4.0 * noise) + noise * k * k
}
