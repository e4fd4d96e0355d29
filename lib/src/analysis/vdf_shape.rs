//! The shape of a velocity distribution beyond its flatness: maximum-likelihood fits of a
//! velocity component c (scaled, so that <c^2> = 1) to (a) one stretched exponential
//! f(c) ~ exp(-A |c|^alpha) and (b) a Gaussian core joined to an exponential tail at a crossover
//! |c| = k s, with the density and its slope continuous there (f ~ exp(-c^2 / 2 s^2) inside,
//! exp(k^2 / 2 - k |c| / s) outside), each with its standard errors from the observed
//! information, and Akaike's criterion to say which the samples prefer. The letter says its
//! cooling and undulation VDFs have "a Gaussian part for low-energy particles and an exponential
//! part for high-energy ones"; the experiments report one stretched exponential with alpha near
//! 1.5 (Losert et al. 1999; Rouyer and Menon 2000: 1.55 +- 0.1).

use statrs::function::{erf::erf, gamma::ln_gamma};

/// A fit of two parameters by maximum likelihood: the values, their standard errors (NaN where
/// the information matrix is not positive), the log-likelihood and AIC = 2 * 2 - 2 ln L.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ShapeFit {
    pub params: [f64; 2],
    pub errors: [f64; 2],
    pub log_likelihood: f64,
    pub aic: f64,
    /// A parameter sits at an end of its search range: the form does not fit, and its values
    /// and errors mean nothing (a VDF with an atom of resting spheres at c = 0 drives alpha
    /// to its lower end 0.2 and the core width to its smallest).
    pub at_bound: bool,
}

/// Both fits of one sample, the preferred form and the Sonine coefficient of the component,
/// a2 = <c^4> / (3 <c^2>^2) - 1 (0 for a Gaussian).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct VdfShape {
    pub samples: usize,
    /// (A, alpha) of exp(-A |c|^alpha).
    pub stretched: ShapeFit,
    /// (s, k): the core's width and the crossover in units of it.
    pub core_tail: ShapeFit,
    /// "stretched" or "core-tail": the lower AIC ("neither" when both fits sit at a bound).
    pub preferred: &'static str,
    /// AIC of the other form minus the preferred one's (above 10: decisive).
    pub aic_margin: f64,
    pub sonine_a2: f64,
}

/// Log-density of the stretched exponential at |c| = x.
fn ln_stretched(x: f64, a: f64, alpha: f64) -> f64 {
    alpha.ln() + a.ln() / alpha - std::f64::consts::LN_2 - ln_gamma(1.0 / alpha) - a * x.powf(alpha)
}

/// Log of the normaliser of the core-tail density of unit core width and crossover k:
/// 2 (sqrt(pi/2) erf(k / sqrt 2) + exp(-k^2 / 2) / k).
fn ln_core_tail_norm(k: f64) -> f64 {
    let core = (std::f64::consts::PI / 2.0).sqrt() * erf(k / std::f64::consts::SQRT_2);
    (2.0 * (core + (-0.5 * k * k).exp() / k)).ln()
}

/// Log-density of the core-tail form at |c| = x.
fn ln_core_tail(x: f64, s: f64, k: f64) -> f64 {
    let u = x / s;
    let rho = if u < k {
        0.5 * u * u
    } else {
        k * u - 0.5 * k * k
    };
    -rho - s.ln() - ln_core_tail_norm(k)
}

/// Golden-section maximum of f on [lo, hi] (f unimodal there), to a relative width of 1e-7.
pub(crate) fn golden_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut fa, mut fb) = (f(a), f(b));
    while (hi - lo) > 1e-7 * (lo.abs() + hi.abs()).max(1e-12) {
        if fa < fb {
            lo = a;
            a = b;
            fa = fb;
            b = lo + g * (hi - lo);
            fb = f(b);
        } else {
            hi = b;
            b = a;
            fb = fa;
            a = hi - g * (hi - lo);
            fa = f(a);
        }
    }
    0.5 * (lo + hi)
}

/// Standard errors from the observed information: the inverse of minus the Hessian of ln L at
/// the maximum, by central differences of relative step 1e-4.
fn errors(ll: &dyn Fn(f64, f64) -> f64, p: [f64; 2]) -> [f64; 2] {
    let h = [p[0].abs() * 1e-4, p[1].abs() * 1e-4];
    let at = |d0: f64, d1: f64| ll(p[0] + d0 * h[0], p[1] + d1 * h[1]);
    let f0 = at(0.0, 0.0);
    let h00 = (at(1.0, 0.0) - 2.0 * f0 + at(-1.0, 0.0)) / (h[0] * h[0]);
    let h11 = (at(0.0, 1.0) - 2.0 * f0 + at(0.0, -1.0)) / (h[1] * h[1]);
    let h01 = (at(1.0, 1.0) - at(1.0, -1.0) - at(-1.0, 1.0) + at(-1.0, -1.0)) / (4.0 * h[0] * h[1]);
    // information I = -H; its inverse
    let (i00, i11, i01) = (-h00, -h11, -h01);
    let det = i00 * i11 - i01 * i01;
    if !(det > 0.0 && i00 > 0.0) {
        return [f64::NAN; 2];
    }
    [(i11 / det).sqrt(), (i00 / det).sqrt()]
}

/// The fit at `p`, `at_bound` when a parameter lies within 1e-6 (relative) of an end of its
/// range `ranges`.
fn fit_of(ll: &dyn Fn(f64, f64) -> f64, p: [f64; 2], ranges: [[f64; 2]; 2]) -> ShapeFit {
    let l = ll(p[0], p[1]);
    let near = |x: f64, e: f64| (x - e).abs() <= 1e-6 * e.abs().max(1.0);
    ShapeFit {
        params: p,
        errors: errors(ll, p),
        log_likelihood: l,
        aic: 4.0 - 2.0 * l,
        at_bound: p
            .iter()
            .zip(ranges)
            .any(|(&x, [lo, hi])| near(x, lo) || near(x, hi)),
    }
}

/// The stretched exponential fit of |c|: for each alpha the best A is n / (alpha sum |c|^alpha),
/// so the profile likelihood is maximised over alpha in [0.2, 6] alone.
pub fn fit_stretched(abs_c: &[f64]) -> ShapeFit {
    let n = abs_c.len() as f64;
    let ll = |a: f64, alpha: f64| {
        abs_c
            .iter()
            .map(|&x| ln_stretched(x, a, alpha))
            .sum::<f64>()
    };
    let best_a = |alpha: f64| n / (alpha * abs_c.iter().map(|x| x.powf(alpha)).sum::<f64>());
    let alpha = golden_max(|al| ll(best_a(al), al), 0.2, 6.0);
    // A has no range of its own: it follows alpha
    fit_of(&ll, [best_a(alpha), alpha], [[f64::NAN; 2], [0.2, 6.0]])
}

/// The core-tail fit of |c|: the likelihood maximised over the crossover k in [0.05, 8] with,
/// for each k, the core width s in [0.05, 20] times the rms of the samples.
pub fn fit_core_tail(abs_c: &[f64]) -> ShapeFit {
    let n = abs_c.len() as f64;
    let rms = (abs_c.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let ll = |s: f64, k: f64| abs_c.iter().map(|&x| ln_core_tail(x, s, k)).sum::<f64>();
    let best_s = |k: f64| {
        golden_max(
            |ls: f64| ll(ls.exp(), k),
            (0.05 * rms).ln(),
            (20.0 * rms).ln(),
        )
        .exp()
    };
    let k = golden_max(|k| ll(best_s(k), k), 0.05, 8.0);
    fit_of(&ll, [best_s(k), k], [[0.05 * rms, 20.0 * rms], [0.05, 8.0]])
}

/// Both fits of the components `c` (any scale: they are divided by their rms first) and the
/// verdict; None for fewer than 20 samples.
pub fn vdf_shape(c: &[f64]) -> Option<VdfShape> {
    let n = c.len();
    if n < 20 {
        return None;
    }
    let m2 = c.iter().map(|x| x * x).sum::<f64>() / n as f64;
    let m4 = c.iter().map(|x| x.powi(4)).sum::<f64>() / n as f64;
    let rms = m2.sqrt();
    let abs_c: Vec<f64> = c.iter().map(|x| x.abs() / rms).collect();
    let stretched = fit_stretched(&abs_c);
    let core_tail = fit_core_tail(&abs_c);
    let (preferred, margin) = if stretched.at_bound && core_tail.at_bound {
        ("neither", f64::NAN)
    } else if stretched.aic <= core_tail.aic {
        ("stretched", core_tail.aic - stretched.aic)
    } else {
        ("core-tail", stretched.aic - core_tail.aic)
    };
    Some(VdfShape {
        samples: n,
        stretched,
        core_tail,
        preferred,
        aic_margin: margin,
        sonine_a2: m4 / (3.0 * m2 * m2) - 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Exp, Gamma, StandardNormal};

    fn rng(seed: u64) -> rand::rngs::Xoshiro256PlusPlus {
        rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    /// Signed samples of exp(-A |c|^alpha): |c| = (G / A)^(1/alpha), G ~ Gamma(1/alpha, 1).
    fn stretched(a: f64, alpha: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut r = rng(seed);
        let g = Gamma::new(1.0 / alpha, 1.0).unwrap();
        (0..n)
            .map(|_| {
                let x = (g.sample(&mut r) / a).powf(1.0 / alpha);
                if r.random::<bool>() {
                    x
                } else {
                    -x
                }
            })
            .collect()
    }

    /// Signed samples of the core-tail form: the core with its mass share (a normal of width s
    /// kept inside k s), else k s plus an exponential of rate k / s.
    fn core_tail(s: f64, k: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut r = rng(seed);
        let core = (std::f64::consts::PI / 2.0).sqrt() * erf(k / std::f64::consts::SQRT_2);
        let p_core = core / (core + (-0.5 * k * k).exp() / k);
        let tail = Exp::new(k / s).unwrap();
        (0..n)
            .map(|_| {
                let x = if r.random::<f64>() < p_core {
                    loop {
                        let z: f64 = r.sample(StandardNormal);
                        if z.abs() < k {
                            break z.abs() * s;
                        }
                    }
                } else {
                    k * s + tail.sample(&mut r)
                };
                if r.random::<bool>() {
                    x
                } else {
                    -x
                }
            })
            .collect()
    }

    /// Samples of each form give back their parameters within 4 standard errors (fits of the
    /// unscaled samples, as `fit_*` take them) and `vdf_shape` picks their own form decisively,
    /// where the other form cannot mimic it: both hold the Gaussian (alpha = 2, k large) and the
    /// Laplace law (alpha = 1, k small), so those are not asked to choose.
    #[test]
    fn each_form_recovers_its_parameters_and_is_preferred() {
        for (seed, (a, alpha)) in [
            (1, (1.0, 1.5)),
            (2, (2.0, 0.7)),
            (3, (0.5, 2.0)),
            (9, (1.0, 1.0)),
        ] {
            let c = stretched(a, alpha, 20_000, seed);
            let abs: Vec<f64> = c.iter().map(|x| x.abs()).collect();
            let f = fit_stretched(&abs);
            assert!(!f.at_bound, "{f:?}");
            for (i, want) in [a, alpha].into_iter().enumerate() {
                let z = (f.params[i] - want) / f.errors[i];
                assert!(
                    z.abs() < 4.0,
                    "stretched {a}, {alpha}: param {i} {} ± {} (z {z:.1})",
                    f.params[i],
                    f.errors[i]
                );
            }
            if alpha != 2.0 && alpha != 1.0 {
                let v = vdf_shape(&c).unwrap();
                assert_eq!(v.preferred, "stretched", "{v:?}");
                assert!(v.aic_margin > 10.0, "{v:?}");
            }
        }
        for (seed, (s, k)) in [(4, (1.0, 1.0)), (5, (0.7, 2.0)), (6, (1.3, 0.6))] {
            let c = core_tail(s, k, 20_000, seed);
            let abs: Vec<f64> = c.iter().map(|x| x.abs()).collect();
            let f = fit_core_tail(&abs);
            assert!(!f.at_bound, "{f:?}");
            for (i, want) in [s, k].into_iter().enumerate() {
                let z = (f.params[i] - want) / f.errors[i];
                assert!(
                    z.abs() < 4.0,
                    "core-tail {s}, {k}: param {i} {} ± {} (z {z:.1})",
                    f.params[i],
                    f.errors[i]
                );
            }
            let v = vdf_shape(&c).unwrap();
            assert_eq!(v.preferred, "core-tail", "{v:?}");
            assert!(v.aic_margin > 10.0, "{v:?}");
        }
    }

    /// A bed with a third of its spheres at rest (components 0) beside Laplace movers: neither
    /// form holds an atom, both fits run to an end of their range, and no form is preferred.
    #[test]
    fn an_atom_at_rest_drives_both_fits_to_their_bounds() {
        let mut c = stretched(1.0, 1.0, 20_000, 11);
        c.extend(std::iter::repeat_n(0.0, 10_000));
        let v = vdf_shape(&c).unwrap();
        assert!(v.stretched.at_bound && v.core_tail.at_bound, "{v:?}");
        assert_eq!(v.preferred, "neither");
    }

    /// A Gaussian is the stretched form at alpha = 2 (and the core-tail form with no tail): its
    /// alpha is 2 within 4 errors and its Sonine a2 = K/3 - 1 is 0 within 4 standard errors
    /// (Var(K) = 24/n for normal samples); a Laplace component has alpha 1 and a2 = 1.
    #[test]
    fn a_gaussian_has_alpha_two_and_no_sonine_term_a_laplace_alpha_one() {
        let n = 40_000;
        let g = stretched(0.5, 2.0, n, 7);
        let v = vdf_shape(&g).unwrap();
        let al = v.stretched;
        assert!(((al.params[1] - 2.0) / al.errors[1]).abs() < 4.0, "{v:?}");
        // the standard error of a2 = K/3 - 1 for a normal: sqrt(Var(K))/3, Var(K) = 24/n
        let se = (24.0 / n as f64).sqrt() / 3.0;
        assert!(v.sonine_a2.abs() < 4.0 * se, "{v:?}");
        let l = stretched(1.0, 1.0, n, 8);
        let v = vdf_shape(&l).unwrap();
        assert!(
            ((v.stretched.params[1] - 1.0) / v.stretched.errors[1]).abs() < 4.0,
            "{v:?}"
        );
        // Laplace: K = 6, a2 = 1; Var(K) of a Laplace sample is large (its 8th moment): 10 %
        assert!((v.sonine_a2 - 1.0).abs() < 0.15, "{v:?}");
        assert!(vdf_shape(&l[..10]).is_none());
    }
}
