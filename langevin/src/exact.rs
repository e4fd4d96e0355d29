//! Exact results for the free Coulomb-friction Langevin particle du/dt = -gamma u/|u| + eta,
//! <eta_a(t) eta_b(s)> = 2 D delta_ab delta(t - s), in d = 1, 2, 3.
//!
//! Units: velocities in \[u\], time in \[t\]; gamma in \[u\]/\[t\], the noise strength D in \[u\]^2/\[t\],
//! so a = gamma / D is in 1/\[u\].

use crate::bessel;
use crate::error::{check_dim, check_positive, LangevinError};

/// The stationary velocity density P_st(u) = C exp(-a |u|), a = gamma / D, in `dim` dimensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stationary {
    dim: usize,
    a: f64,
}

/// n! as a float.
pub fn factorial(n: u32) -> f64 {
    (1..=n).map(f64::from).product()
}

/// P_st(|u|) = a^d / (S_d (d-1)!) exp(-a |u|) in d dimensions, in 1/\[u\]^d (the one formula
/// behind [`Stationary::density`] and the Fokker-Planck checks).
///
/// ```
/// use granvdf_langevin::exact::stationary_density;
/// assert_eq!(stationary_density(1, 2.0, 0.0), 1.0);
/// ```
pub fn stationary_density(dim: usize, a: f64, speed: f64) -> f64 {
    a.powi(dim as i32) / (sphere_surface(dim) * factorial(dim as u32 - 1))
        * (-a * speed.abs()).exp()
}

/// <|u|^n> = (d+n-1)! / ((d-1)! a^n), in \[u\]^n.
pub fn stationary_speed_moment(dim: usize, a: f64, n: u32) -> f64 {
    let d = dim as u32;
    factorial(d + n - 1) / (factorial(d - 1) * a.powi(n as i32))
}

/// <u_x^2> = (d+1) / a^2, in \[u\]^2.
pub fn stationary_var_component(dim: usize, a: f64) -> f64 {
    (dim as f64 + 1.0) / (a * a)
}

/// Per-component flatness 3 (d+3) / (d+1): 6, 5, 4.5 for d = 1, 2, 3.
///
/// ```
/// use granvdf_langevin::fp::stationary_flatness;
/// assert_eq!(stationary_flatness(2), 5.0);
/// ```
pub fn stationary_flatness(dim: usize) -> f64 {
    3.0 * (dim as f64 + 3.0) / (dim as f64 + 1.0)
}

/// Surface of the unit sphere in R^d: S_1 = 2, S_2 = 2 pi, S_3 = 4 pi (NaN for other d).
///
/// ```
/// use granvdf_langevin::exact::sphere_surface;
/// assert_eq!(sphere_surface(1), 2.0);
/// assert!((sphere_surface(3) - 4.0 * std::f64::consts::PI).abs() < 1e-15);
/// ```
pub fn sphere_surface(dim: usize) -> f64 {
    match dim {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI,
        3 => 4.0 * std::f64::consts::PI,
        _ => f64::NAN,
    }
}

impl Stationary {
    /// The stationary law for friction `gamma` > 0 and noise strength `noise` = D > 0.
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(2, 1.0, 0.5).unwrap();
    /// assert_eq!(p.a(), 2.0);
    /// assert!(granvdf_langevin::exact::Stationary::new(4, 1.0, 1.0).is_err());
    /// ```
    pub fn new(dim: usize, gamma: f64, noise: f64) -> Result<Self, LangevinError> {
        check_dim(dim)?;
        check_positive("gamma", gamma)?;
        check_positive("noise", noise)?;
        Ok(Self {
            dim,
            a: gamma / noise,
        })
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// a = gamma / D, in 1/\[u\].
    pub fn a(&self) -> f64 {
        self.a
    }

    /// The normalisation C = a^d / (S_d (d-1)!), in 1/\[u\]^d.
    pub fn normalisation(&self) -> f64 {
        stationary_density(self.dim, self.a, 0.0)
    }

    /// P_st(u) at a velocity of modulus `speed` (the density in R^d), in 1/\[u\]^d.
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(1, 1.0, 1.0).unwrap();
    /// assert!((p.density(0.0) - 0.5).abs() < 1e-15);
    /// ```
    pub fn density(&self, speed: f64) -> f64 {
        stationary_density(self.dim, self.a, speed)
    }

    /// Density of the speed |u|: a Gamma(d, a) law, a^d s^(d-1) e^(-a s) / (d-1)!, in 1/\[u\].
    pub fn speed_pdf(&self, s: f64) -> f64 {
        if s < 0.0 {
            return 0.0;
        }
        let d = self.dim as i32;
        self.a.powi(d) * s.powi(d - 1) * (-self.a * s).exp() / factorial(self.dim as u32 - 1)
    }

    /// CDF of the speed: 1 - e^(-a s) sum_{k<d} (a s)^k / k!.
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(3, 2.0, 1.0).unwrap();
    /// assert_eq!(p.speed_cdf(0.0), 0.0);
    /// assert!((p.speed_cdf(100.0) - 1.0).abs() < 1e-15);
    /// ```
    pub fn speed_cdf(&self, s: f64) -> f64 {
        if s <= 0.0 {
            return 0.0;
        }
        let z = self.a * s;
        let sum: f64 = (0..self.dim as u32)
            .map(|k| z.powi(k as i32) / factorial(k))
            .sum();
        1.0 - (-z).exp() * sum
    }

    /// The speed moment <|u|^n> = (d+n-1)! / ((d-1)! a^n), in \[u\]^n.
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(2, 1.0, 1.0).unwrap();
    /// assert_eq!(p.speed_moment(2), 6.0);
    /// ```
    pub fn speed_moment(&self, n: u32) -> f64 {
        stationary_speed_moment(self.dim, self.a, n)
    }

    /// The even component moment <u_x^(2k)> = (2k-1)!! <|u|^(2k)> / (d (d+2) ... (d+2k-2)).
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(1, 1.0, 1.0).unwrap();
    /// assert_eq!(p.component_moment(4), 24.0);
    /// ```
    pub fn component_moment(&self, n: u32) -> f64 {
        if n % 2 == 1 {
            return 0.0;
        }
        let k = n / 2;
        let d = self.dim as f64;
        let dfact: f64 = (1..=k).map(|j| (2 * j - 1) as f64).product();
        let denom: f64 = (0..k).map(|j| d + 2.0 * j as f64).product();
        dfact * self.speed_moment(n) / denom
    }

    /// Per-component variance <u_x^2> = (d+1) / a^2, in \[u\]^2.
    pub fn component_variance(&self) -> f64 {
        stationary_var_component(self.dim, self.a)
    }

    /// Per-component flatness <u_x^4> / <u_x^2>^2 = 3 (d+3) / (d+1): 6, 5, 4.5 for d = 1, 2, 3.
    ///
    /// ```
    /// let f = |d| granvdf_langevin::exact::Stationary::new(d, 1.0, 1.0).unwrap().flatness();
    /// assert_eq!((f(1), f(2), f(3)), (6.0, 5.0, 4.5));
    /// ```
    pub fn flatness(&self) -> f64 {
        stationary_flatness(self.dim)
    }

    /// Asymptotic variance of the one-sample flatness estimator, Var(F_hat) * n for n independent
    /// samples (delta method with the exact moments up to order 8), dimensionless.
    pub fn flatness_sample_variance(&self) -> f64 {
        let m2 = self.component_moment(2);
        let m4 = self.component_moment(4);
        let m6 = self.component_moment(6);
        let m8 = self.component_moment(8);
        // F = m4 / m2^2; grad = (dF/dm2, dF/dm4) = (-2 m4 / m2^3, 1 / m2^2).
        let g2 = -2.0 * m4 / m2.powi(3);
        let g4 = 1.0 / (m2 * m2);
        let v22 = m4 - m2 * m2;
        let v44 = m8 - m4 * m4;
        let v24 = m6 - m2 * m4;
        g2 * g2 * v22 + g4 * g4 * v44 + 2.0 * g2 * g4 * v24
    }

    /// Density of one component u_x, in 1/\[u\]:
    /// d = 1: (a/2) e^(-a|u|); d = 2: (a^2/pi) |u| K_1(a|u|); d = 3: (a^2/4)(|u| + 1/a) e^(-a|u|).
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(2, 1.0, 1.0).unwrap();
    /// assert!((p.component_pdf(0.0) - 1.0 / std::f64::consts::PI).abs() < 1e-12);
    /// ```
    pub fn component_pdf(&self, ux: f64) -> f64 {
        let a = self.a;
        let s = ux.abs();
        match self.dim {
            1 => 0.5 * a * (-a * s).exp(),
            2 => a / std::f64::consts::PI * bessel::x_k1(a * s),
            _ => 0.25 * a * a * (s + 1.0 / a) * (-a * s).exp(),
        }
    }

    /// CDF of one component u_x (closed form for d = 1, 3; Gauss-Legendre quadrature of the K_1
    /// form for d = 2, absolute error below 1e-7).
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(2, 1.0, 1.0).unwrap();
    /// assert!((p.component_cdf(0.0) - 0.5).abs() < 1e-12);
    /// assert!((p.component_cdf(50.0) - 1.0).abs() < 1e-6);
    /// ```
    pub fn component_cdf(&self, ux: f64) -> f64 {
        let z = self.a * ux.abs();
        let tail = match self.dim {
            1 => 0.5 * (-z).exp(),
            2 => 0.5 - x_k1_integral(z) / std::f64::consts::PI,
            _ => 0.25 * (-z).exp() * (z + 2.0),
        };
        if ux >= 0.0 {
            1.0 - tail
        } else {
            tail
        }
    }

    /// The velocity relaxation time D / gamma^2 = 1 / (a gamma), in \[t\]: the time for the friction
    /// to remove a typical speed D / gamma.
    ///
    /// ```
    /// let p = granvdf_langevin::exact::Stationary::new(1, 2.0, 1.0).unwrap();
    /// assert_eq!(p.relaxation_time(2.0), 0.25);
    /// ```
    pub fn relaxation_time(&self, gamma: f64) -> f64 {
        1.0 / (self.a * gamma)
    }
}

/// The spatial diffusion coefficient D_x = (d+1)(2d+3)/2 D^3/gamma^4 of the free Coulomb-Langevin
/// particle, in \[x\]^2/\[t\] (5, 10.5, 18 times D^3/gamma^4 for d = 1, 2, 3).
///
/// Derivation (this crate; checked against simulation in the tests, no published closed form was
/// found for d > 1): by Green-Kubo, D_x = int_0^inf <u_x(0) u_x(t)> dt = <u_x g(u)>_st, where g
/// solves L g = -u_x for the backward generator L = D Laplacian - gamma (u/|u|) . grad. The ansatz
/// g = u_x (alpha |u| + beta) solves it with alpha = 1/(2 gamma), beta = (d+1) D / (2 gamma^2)
/// (g is C^1 at u = 0), and the stationary moments <u_x^2 |u|> = (d+2)(d+1)/a^3,
/// <u_x^2> = (d+1)/a^2 give D_x = <u_x^2 |u|>/(2 gamma) + (d+1) D <u_x^2>/(2 gamma^2).
///
/// ```
/// assert_eq!(granvdf_langevin::exact::diffusion_x(2, 1.0, 1.0), 10.5);
/// ```
pub fn diffusion_x(dim: usize, gamma: f64, noise: f64) -> f64 {
    let d = dim as f64;
    (d + 1.0) * (2.0 * d + 3.0) / 2.0 * noise.powi(3) / gamma.powi(4)
}

/// The granular temperature T = m <u_x^2> = m (d+1) (D/gamma)^2, in \[m\]\[u\]^2.
///
/// ```
/// // d = 2: D = gamma sqrt(T / 3m).
/// let (m, g, t) = (2.0f64, 3.0f64, 5.0f64);
/// let d_noise = g * (t / (3.0 * m)).sqrt();
/// assert!((granvdf_langevin::exact::temperature(m, 2, d_noise, g) - t).abs() < 1e-12);
/// ```
pub fn temperature(mass: f64, dim: usize, noise: f64, gamma: f64) -> f64 {
    mass * (dim as f64 + 1.0) * (noise / gamma).powi(2)
}

/// The noise strength D = gamma sqrt(T / (m (d+1))) that gives temperature `t`.
///
/// ```
/// let d = granvdf_langevin::exact::noise_for_temperature(1.0, 2, 3.0, 2.0);
/// assert!((d - 2.0).abs() < 1e-15);
/// ```
pub fn noise_for_temperature(mass: f64, dim: usize, t: f64, gamma: f64) -> f64 {
    gamma * (t / (mass * (dim as f64 + 1.0))).sqrt()
}

/// int_0^z t K_1(t) dt, by 8-point Gauss-Legendre on panels of width 0.25 up to min(z, 60)
/// (the integral to infinity is pi/2).
pub fn x_k1_integral(z: f64) -> f64 {
    const NODES: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const WEIGHTS: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let z = z.min(60.0);
    if z <= 0.0 {
        return 0.0;
    }
    let panels = (z / 0.25).ceil().max(1.0) as usize;
    let h = z / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for (x, w) in NODES.iter().zip(WEIGHTS) {
            let dx = 0.5 * h * x;
            sum += w * (bessel::x_k1(mid - dx) + bessel::x_k1(mid + dx));
        }
    }
    sum * 0.5 * h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trapezoid(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        let h = (hi - lo) / n as f64;
        (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n { 0.5 } else { 1.0 };
                w * f(lo + i as f64 * h)
            })
            .sum::<f64>()
            * h
    }

    #[test]
    fn stationary_density_is_normalised_in_every_dimension() {
        for d in 1..=3 {
            let p = Stationary::new(d, 1.3, 0.7).unwrap();
            let s = sphere_surface(d);
            let total = trapezoid(
                |r| s * r.powi(d as i32 - 1) * p.density(r),
                0.0,
                60.0,
                200_000,
            );
            assert!((total - 1.0).abs() < 1e-6, "d = {d}: {total}");
        }
    }

    #[test]
    fn component_marginals_are_normalised_and_have_the_exact_variance() {
        for d in 1..=3 {
            let p = Stationary::new(d, 1.0, 1.0).unwrap();
            let norm = trapezoid(|u| p.component_pdf(u), -60.0, 60.0, 400_000);
            let var = trapezoid(|u| u * u * p.component_pdf(u), -60.0, 60.0, 400_000);
            assert!((norm - 1.0).abs() < 2e-6, "d = {d}: {norm}");
            assert!(
                (var / p.component_variance() - 1.0).abs() < 2e-6,
                "d = {d}: {var}"
            );
        }
    }

    #[test]
    fn the_two_dimensional_cdf_integrates_to_one_and_matches_the_density() {
        assert!((x_k1_integral(60.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-7);
        let p = Stationary::new(2, 1.0, 1.0).unwrap();
        // Central difference: truncation h^2 f'''/6 ~ 1e-6 at h = 0.01, quadrature error ~1e-8 / h.
        let h = 1e-2;
        let deriv = (p.component_cdf(1.0 + h) - p.component_cdf(1.0 - h)) / (2.0 * h);
        assert!((deriv - p.component_pdf(1.0)).abs() < 5e-6);
    }

    #[test]
    fn flatness_from_moments_agrees_with_the_closed_form() {
        for d in 1..=3 {
            let p = Stationary::new(d, 2.0, 3.0).unwrap();
            let f = p.component_moment(4) / p.component_moment(2).powi(2);
            assert!((f - p.flatness()).abs() < 1e-12);
            assert!(p.flatness_sample_variance() > 0.0);
        }
    }
}
