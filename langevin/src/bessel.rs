//! Modified Bessel functions I_0, I_1, K_0, K_1 of real positive argument, by the polynomial
//! approximations of Abramowitz and Stegun (1964), formulas 9.8.1 to 9.8.8.
//!
//! Accuracy (A&S): K_1 relative error below 3e-8 for x <= 2 and below 2e-7 for x >= 2; the tests
//! check this against values from mpmath at 17 digits.

/// Evaluates a polynomial with coefficients `c[0] + c[1] t + c[2] t^2 + ...` (Horner).
#[inline]
fn poly(c: &[f64], t: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * t + ci)
}

/// I_0(x) (A&S 9.8.1 for |x| <= 3.75, 9.8.2 beyond). Dimensionless.
///
/// ```
/// assert!((granvdf_langevin::bessel::i0(1.0) - 1.266_065_877_752_008).abs() < 1e-6);
/// ```
pub fn i0(x: f64) -> f64 {
    let ax = x.abs();
    if ax <= 3.75 {
        let t = (x / 3.75).powi(2);
        poly(
            &[
                1.0,
                3.515_622_9,
                3.089_942_4,
                1.206_749_2,
                0.265_973_2,
                0.036_076_8,
                0.004_581_3,
            ],
            t,
        )
    } else {
        let t = 3.75 / ax;
        let p = poly(
            &[
                0.398_942_28,
                0.013_285_92,
                0.002_253_19,
                -0.001_575_65,
                0.009_162_81,
                -0.020_577_06,
                0.026_355_37,
                -0.016_476_33,
                0.003_923_77,
            ],
            t,
        );
        p * ax.exp() / ax.sqrt()
    }
}

/// I_1(x) (A&S 9.8.3 for |x| <= 3.75, 9.8.4 beyond). Dimensionless, odd in x.
///
/// ```
/// assert!((granvdf_langevin::bessel::i1(1.0) - 0.565_159_103_992_485).abs() < 1e-7);
/// ```
pub fn i1(x: f64) -> f64 {
    let ax = x.abs();
    let v = if ax <= 3.75 {
        let t = (x / 3.75).powi(2);
        ax * poly(
            &[
                0.5,
                0.878_905_94,
                0.514_988_69,
                0.150_849_34,
                0.026_587_33,
                0.003_015_32,
                0.000_324_11,
            ],
            t,
        )
    } else {
        let t = 3.75 / ax;
        let p = poly(
            &[
                0.398_942_28,
                -0.039_880_24,
                -0.003_620_18,
                0.001_638_01,
                -0.010_315_55,
                0.022_829_67,
                -0.028_953_12,
                0.017_876_54,
                -0.004_200_59,
            ],
            t,
        );
        p * ax.exp() / ax.sqrt()
    };
    if x < 0.0 {
        -v
    } else {
        v
    }
}

/// K_0(x) for x > 0 (A&S 9.8.5 for x <= 2, 9.8.6 beyond); `+inf` at 0, NaN for x < 0.
///
/// ```
/// assert!((granvdf_langevin::bessel::k0(1.0) - 0.421_024_438_240_708_3).abs() < 1e-7);
/// ```
pub fn k0(x: f64) -> f64 {
    if x < 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x == 0.0 {
        return f64::INFINITY;
    }
    if x <= 2.0 {
        let t = (x / 2.0).powi(2);
        -(x / 2.0).ln() * i0(x)
            + poly(
                &[
                    -0.577_215_66,
                    0.422_784_20,
                    0.230_697_56,
                    0.034_885_90,
                    0.002_626_98,
                    0.000_107_50,
                    0.000_007_40,
                ],
                t,
            )
    } else {
        k0_scaled(x) * (-x).exp()
    }
}

/// e^x K_0(x) for x >= 2 (A&S 9.8.6), safe from underflow.
fn k0_scaled(x: f64) -> f64 {
    let t = 2.0 / x;
    poly(
        &[
            1.253_314_14,
            -0.078_323_58,
            0.021_895_68,
            -0.010_624_46,
            0.005_878_72,
            -0.002_515_40,
            0.000_532_08,
        ],
        t,
    ) / x.sqrt()
}

/// K_1(x) for x > 0 (A&S 9.8.7 for x <= 2, 9.8.8 beyond); `+inf` at 0, NaN for x < 0.
///
/// ```
/// use granvdf_langevin::bessel::k1;
/// assert!((k1(1.0) / 0.601_907_230_197_234_6 - 1.0).abs() < 3e-7);
/// assert!((k1(10.0) / 1.864_877_345_382_558_5e-5 - 1.0).abs() < 3e-7);
/// ```
pub fn k1(x: f64) -> f64 {
    if x < 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x == 0.0 {
        return f64::INFINITY;
    }
    if x <= 2.0 {
        x_k1(x) / x
    } else {
        k1_scaled(x) * (-x).exp()
    }
}

/// x K_1(x) for x >= 0: a smooth function, 1 at x = 0 (the integrand of the 2D x-marginal).
///
/// ```
/// assert_eq!(granvdf_langevin::bessel::x_k1(0.0), 1.0);
/// ```
pub fn x_k1(x: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    if x <= 2.0 {
        let t = (x / 2.0).powi(2);
        x * (x / 2.0).ln() * i1(x)
            + poly(
                &[
                    1.0,
                    0.154_431_44,
                    -0.672_785_79,
                    -0.181_568_97,
                    -0.019_194_02,
                    -0.001_104_04,
                    -0.000_046_86,
                ],
                t,
            )
    } else {
        x * k1_scaled(x) * (-x).exp()
    }
}

/// e^x K_1(x) for x >= 2 (A&S 9.8.8), safe from underflow.
pub fn k1_scaled(x: f64) -> f64 {
    let t = 2.0 / x;
    poly(
        &[
            1.253_314_14,
            0.234_986_19,
            -0.036_556_20,
            0.015_042_68,
            -0.007_803_53,
            0.003_256_14,
            -0.000_682_45,
        ],
        t,
    ) / x.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// K_1 from mpmath (`mpmath.besselk(1, x)`, 20 digits).
    const K1_TABLE: [(f64, f64); 13] = [
        (0.001, 999.996_238_156_085_5),
        (0.01, 99.973_894_118_296_24),
        (0.1, 9.853_844_780_870_606),
        (0.5, 1.656_441_120_003_301),
        (1.0, 0.601_907_230_197_234_6),
        (1.5, 0.277_387_800_456_843_8),
        (2.0, 0.139_865_881_816_522_43),
        (2.5, 0.073_890_816_347_747_07),
        (3.0, 0.040_156_431_128_194_184),
        (5.0, 0.004_044_613_445_452_165),
        (10.0, 1.864_877_345_382_558_5e-5),
        (20.0, 5.883_057_969_557_038e-10),
        (50.0, 3.444_102_226_717_555_6e-23),
    ];

    #[test]
    fn k1_matches_mpmath_to_the_abramowitz_stegun_accuracy() {
        for (x, k) in K1_TABLE {
            let tol = if x <= 2.0 { 3e-8 } else { 2.2e-7 };
            let rel = (k1(x) / k - 1.0).abs();
            assert!(rel < tol, "K1({x}) = {} vs {k}: rel {rel:e}", k1(x));
        }
    }

    #[test]
    fn k1_is_continuous_across_the_branch_at_two() {
        let below = k1(2.0 - 1e-12);
        let above = k1(2.0 + 1e-12);
        assert!((below / above - 1.0).abs() < 3e-7);
    }

    #[test]
    fn k1_edges_are_infinite_at_zero_and_nan_for_negative_arguments() {
        assert_eq!(k1(0.0), f64::INFINITY);
        assert!(k1(-1.0).is_nan());
        assert_eq!(k1(800.0), 0.0);
    }
}
