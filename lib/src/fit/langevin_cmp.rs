//! The letter's reading of the fit and what the Coulomb-Langevin model itself predicts.
//!
//! The letter fits D = a sqrt(T) + b to the SPATIAL diffusion coefficient from the MSD, then reads
//! a as the coefficient of the VELOCITY noise of the Langevin model in 2D, D_v = gamma sqrt(T / 3m)
//!, so gamma = a sqrt(3m) (0.0744 sqrt(3) = 0.129 g). A spatial diffusion
//! coefficient ([x]^2/[t]) and a velocity-space noise strength ([u]^2/[t]) are different
//! quantities; the model's own spatial diffusion at that gamma is, for the free particle in d = 2,
//! D_x = (d+1)(2d+3)/2 D_v^3 / gamma^4 = 10.5 (T/3m)^(3/2) / gamma
//! ([`granvdf_langevin::exact::diffusion_x`]), which this module sets beside the measured D.

use granvdf_langevin::exact::{diffusion_x, noise_for_temperature, Stationary};
use serde::Serialize;

/// The x-marginal of the 2D Coulomb-Langevin P_st in scaled units c = u_x / sqrt(T/m):
/// (a^2/pi) |c| K_1(a |c|) with a = sqrt(3), since <u_x^2> = (d+1)/a^2 = 3/a^2 must be 1.
pub fn k1_marginal_scaled(c: f64) -> f64 {
    Stationary::new(2, 3f64.sqrt(), 1.0)
        .expect("a = sqrt(3) > 0")
        .component_pdf(c)
}

/// Dimension of the horizontal motion.
const DIM: usize = 2;

/// gamma from the letter's reading, with its 1-sigma error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GammaReading {
    /// The fitted coefficient a of D = a sqrt(T) (+ b), in d^(3/2) g^(1/2) / sqrt(m g d).
    pub a: f64,
    /// Its 1-sigma error.
    pub a_err: f64,
    /// gamma = a sqrt(3m) (the letter: 0.129), in g.
    pub gamma: f64,
    /// Its 1-sigma error, sqrt(3m) a_err, in g.
    pub gamma_err: f64,
}

/// The letter's reading D = gamma sqrt(T / 3m) of the coefficient `a` (+- `a_err`) for particles of
/// mass `mass` (m = 1 in granvdf's units): gamma = a sqrt(3m), in g.
///
/// ```ignore
/// let g = gamma_from_sqrt_coefficient(0.0744, 0.001, 1.0);
/// assert!((g.gamma - 0.129).abs() < 5e-4);
/// ```
pub fn gamma_from_sqrt_coefficient(a: f64, a_err: f64, mass: f64) -> GammaReading {
    let k = (3.0 * mass).sqrt();
    GammaReading {
        a,
        a_err,
        gamma: a * k,
        gamma_err: a_err * k,
    }
}

/// The Langevin model's spatial diffusion coefficient at temperature `t` (m g d) for friction
/// `gamma` (g) and mass `mass` (m): the velocity noise D_v = gamma sqrt(T/3m) that gives T, then
/// D_x(D_v, gamma) of the free particle in 2D, in d^2 / sqrt(d/g) = d^(3/2) g^(1/2).
///
/// ```ignore
/// // D_x = 10.5 (T/3)^(3/2) / gamma at m = 1.
/// assert!((langevin_spatial_diffusion(3.0, 0.5, 1.0) - 21.0).abs() < 1e-12);
/// ```
pub fn langevin_spatial_diffusion(t: f64, gamma: f64, mass: f64) -> f64 {
    diffusion_x(DIM, gamma, noise_for_temperature(mass, DIM, t, gamma))
}

/// One row of the comparison of the measured D with the Langevin prediction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComparisonRow {
    /// Temperature, m g d.
    pub t: f64,
    /// Measured D (MSD), d^(3/2) g^(1/2), and its error.
    pub d_measured: f64,
    pub d_measured_err: f64,
    /// Langevin D_x at the fitted gamma, and its error from gamma's (D_x is proportional to 1/gamma).
    pub d_langevin: f64,
    pub d_langevin_err: f64,
    /// d_measured / d_langevin (1 if the letter's reading were consistent).
    pub ratio: f64,
    /// The gamma at which the Langevin D_x would equal the measured D at this T (None if D <= 0), g.
    pub gamma_matching: Option<f64>,
    /// Group label of the point.
    pub group: String,
}

/// The table (T, D_measured, D_langevin, ratio) for the points at the given gamma reading.
pub fn langevin_comparison(
    pts: &[super::Point],
    g: &GammaReading,
    mass: f64,
) -> Vec<ComparisonRow> {
    pts.iter()
        .map(|p| {
            let dl = langevin_spatial_diffusion(p.t, g.gamma, mass);
            let unit = langevin_spatial_diffusion(p.t, 1.0, mass);
            ComparisonRow {
                t: p.t,
                d_measured: p.d,
                d_measured_err: p.d_err,
                d_langevin: dl,
                d_langevin_err: dl * g.gamma_err / g.gamma,
                ratio: p.d / dl,
                gamma_matching: (p.d > 0.0).then(|| unit / p.d),
                group: p.group.clone(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::Point;

    #[test]
    fn the_letters_coefficient_gives_its_gamma() {
        let g = gamma_from_sqrt_coefficient(0.0744, 0.002, 1.0);
        assert!((g.gamma - 0.129).abs() < 5e-4, "{}", g.gamma);
        assert!((g.gamma_err - 0.002 * 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn the_langevin_spatial_diffusion_is_ten_and_a_half_d_cubed_over_gamma_to_the_fourth() {
        let (t, gamma) = (1.7, 0.129);
        let dv = gamma * (t / 3.0f64).sqrt();
        let dx = langevin_spatial_diffusion(t, gamma, 1.0);
        assert!((dx - 10.5 * dv.powi(3) / gamma.powi(4)).abs() < 1e-12 * dx);
        assert!((dx - 10.5 * (t / 3.0f64).powf(1.5) / gamma).abs() < 1e-12 * dx);
    }

    #[test]
    fn the_comparison_shows_the_letters_reading_is_off_by_orders_of_magnitude() {
        let pts: Vec<Point> = [0.5, 1.0, 2.0]
            .iter()
            .map(|&t| Point::new(t, 0.0, 0.0744 * f64::sqrt(t) - 0.0054, 0.002))
            .collect();
        let g = gamma_from_sqrt_coefficient(0.0744, 0.002, 1.0);
        let rows = langevin_comparison(&pts, &g, 1.0);
        for r in &rows {
            assert!(r.ratio < 0.05, "ratio {}", r.ratio);
            let back = langevin_spatial_diffusion(r.t, r.gamma_matching.unwrap(), 1.0);
            assert!((back - r.d_measured).abs() < 1e-12);
        }
    }
}
