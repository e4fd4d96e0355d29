//! Memory the speed bins cannot see: the velocity autocorrelation C(t) = <v(0) . v(t)>/d (per
//! component) of the bed against that of the model read off it, and the Green-Kubo diffusion
//! coefficient D_GK = integral_0^t_max C(t) dt of each. An isotropic velocity whose drift along
//! -v and noise depend on the speed alone (the letter's model, the inferred one) keeps
//! E[v(t) | v(0)] along v(0), so its C(t) decays without changing sign; a bed whose spheres bounce
//! back from their neighbours' cage shows a negative C(t) and a D_GK below the model's, which no
//! such model gives, however its a(s) and D(s) are chosen.
//!
//! C(t) is summed over each particle's own series and over every start frame; its error, and
//! that of D_GK, is the spread over disjoint particle sets (particle p in set p mod groups).
//!
//! ```
//! use granvdf::infer::vacf::vacf;
//! // one 1D particle whose velocity flips sign every frame: C = 1, -1, 1, ...
//! let v: Vec<f64> = (0..12).map(|f| if f % 2 == 0 { 1.0 } else { -1.0 }).collect();
//! let c = vacf(&v, 12, 1, 1, 0.5, 2, 1)?;
//! assert_eq!(c.c, vec![1.0, -1.0, 1.0]);
//! assert!((c.green_kubo - 0.0).abs() < 1e-12); // trapezoid: 0.5 (1/2 - 1 + 1/2)
//! # Ok::<(), granvdf::Error>(())
//! ```

use super::km::sem;
use crate::Result;
use rayon::prelude::*;
use serde::Serialize;

/// The autocorrelation at lags 0, dt, ..., max_lag dt, and its integral.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Vacf {
    /// Sampling interval, \[t\].
    pub dt: f64,
    /// C(l dt) per component, \[u\]^2, and its error (NaN with one particle set).
    pub c: Vec<f64>,
    pub c_err: Vec<f64>,
    /// The trapezoid integral of C over [0, max_lag dt], \[u\]^2 \[t\] (per component: the D of
    /// <x^2> = 2 D t), and its error.
    pub green_kubo: f64,
    pub green_kubo_err: f64,
}

/// The autocorrelation of `v` (frames x particles x dim, row-major) sampled every `dt`, at lags
/// 0 to `max_lag` frames, errors over `groups` particle sets.
pub fn vacf(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    max_lag: usize,
    groups: usize,
) -> Result<Vacf> {
    if v.len() != frames * particles * dim || dim == 0 || particles == 0 {
        return Err(format!(
            "velocities: {} numbers for {frames} frames x {particles} particles x {dim} components",
            v.len()
        )
        .into());
    }
    if max_lag >= frames {
        return Err(format!(
            "VACF: max lag {max_lag} is out of range: must be below the {frames} frames"
        )
        .into());
    }
    if groups == 0 || groups > particles {
        return Err(format!(
            "VACF: groups = {groups} is out of range: 1 to the {particles} particles"
        )
        .into());
    }
    // per set: sums of v(f) . v(f + l) and their counts, for l = 0..=max_lag
    let per_set: Vec<Vec<f64>> = (0..groups)
        .into_par_iter()
        .map(|g| {
            let mut sum = vec![0.0; max_lag + 1];
            let mut series = vec![0.0; frames * dim];
            for p in (g..particles).step_by(groups) {
                for f in 0..frames {
                    let o = (f * particles + p) * dim;
                    series[f * dim..(f + 1) * dim].copy_from_slice(&v[o..o + dim]);
                }
                for (l, s) in sum.iter_mut().enumerate() {
                    let n = (frames - l) * dim;
                    *s += series[..n]
                        .iter()
                        .zip(&series[l * dim..l * dim + n])
                        .map(|(a, b)| a * b)
                        .sum::<f64>();
                }
            }
            // per component and per start: the set's C(l)
            let members = (g..particles).step_by(groups).count() as f64;
            sum.iter()
                .enumerate()
                .map(|(l, s)| s / (members * (frames - l) as f64 * dim as f64))
                .collect()
        })
        .collect();
    let sizes: Vec<f64> = (0..groups)
        .map(|g| (g..particles).step_by(groups).count() as f64)
        .collect();
    let total: f64 = sizes.iter().sum();
    let c: Vec<f64> = (0..=max_lag)
        .map(|l| {
            per_set
                .iter()
                .zip(&sizes)
                .map(|(s, n)| s[l] * n)
                .sum::<f64>()
                / total
        })
        .collect();
    let c_err = (0..=max_lag)
        .map(|l| sem(&per_set.iter().map(|s| s[l]).collect::<Vec<_>>()))
        .collect();
    let integral = |c: &[f64]| dt * (c.iter().sum::<f64>() - 0.5 * (c[0] + c[c.len() - 1]));
    Ok(Vacf {
        dt,
        green_kubo: integral(&c),
        green_kubo_err: sem(&per_set.iter().map(|s| integral(s)).collect::<Vec<_>>()),
        c,
        c_err,
    })
}

/// The bed's autocorrelation against the model's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VacfTest {
    pub bed: Vacf,
    /// The model's, from an ensemble of it sampled at the bed's interval.
    pub model: Vacf,
    /// The most negative C(t)/C(0) of the bed (0 if it never changes sign), with the error of
    /// C there over C(0): an isotropic speed-only model has none.
    pub bed_dip: f64,
    pub bed_dip_err: f64,
    /// The model's Green-Kubo D over the bed's, and the largest |C_bed - C_model| / C_bed(0).
    pub green_kubo_ratio: f64,
    pub max_diff: f64,
    /// Whether the model holds the bed's memory: its D_GK within [`VACF_TOLERANCE`] of the
    /// bed's and no dip of the bed more than 3 errors below zero.
    pub holds: bool,
}

/// The relative miss of D_GK within which the model holds the bed's memory (the 10 % of the
/// verdicts on T and K).
pub const VACF_TOLERANCE: f64 = 0.10;

/// The lags of the test: a quarter of the frames, at most 200.
pub fn max_lag(frames: usize) -> usize {
    (frames / 4).clamp(1, 200)
}

/// Sets the bed's autocorrelation against the model's (both at lags 0..=max_lag).
pub fn test(bed: Vacf, model: Vacf) -> VacfTest {
    let c0 = bed.c[0];
    let (mut dip, mut dip_err) = (0.0, 0.0);
    for (c, e) in bed.c.iter().zip(&bed.c_err) {
        if c / c0 < dip {
            dip = c / c0;
            dip_err = e / c0;
        }
    }
    let max_diff = bed
        .c
        .iter()
        .zip(&model.c)
        .map(|(b, m)| (b - m).abs() / c0)
        .fold(0.0, f64::max);
    let green_kubo_ratio = model.green_kubo / bed.green_kubo;
    let deep = dip < 0.0 && !(dip + 3.0 * dip_err >= 0.0);
    VacfTest {
        holds: (green_kubo_ratio - 1.0).abs() <= VACF_TOLERANCE && !deep,
        bed_dip: dip,
        bed_dip_err: dip_err,
        green_kubo_ratio,
        max_diff,
        bed,
        model,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exact Ornstein-Uhlenbeck velocity (rate k, noise D): C(t) = (D/k) exp(-k t) at every
    /// lag within 5 errors (20 sets: Student's t with 19 degrees of freedom), and D_GK the
    /// trapezoid of that exponential; it has no dip.
    #[test]
    fn an_ornstein_uhlenbeck_velocity_has_its_exponential_autocorrelation() {
        let (k, d, dt, frames, particles) = (1.0, 0.5, 0.02, 1000, 400);
        let v = crate::infer::bench::ornstein_uhlenbeck(k, d, dt, frames, particles, 2, 3);
        let got = vacf(&v, frames, particles, 2, dt, 150, 20).unwrap();
        let exact: Vec<f64> = (0..=150)
            .map(|l| d / k * (-k * l as f64 * dt).exp())
            .collect();
        for (l, ((c, e), x)) in got.c.iter().zip(&got.c_err).zip(&exact).enumerate() {
            assert!((c - x).abs() < 5.0 * e, "lag {l}: {c} ± {e}, exact {x}");
        }
        let gk = dt * (exact.iter().sum::<f64>() - 0.5 * (exact[0] + exact[150]));
        assert!(
            (got.green_kubo - gk).abs() < 5.0 * got.green_kubo_err,
            "{} ± {}, exact {gk}",
            got.green_kubo,
            got.green_kubo_err
        );
        let t = test(got.clone(), got);
        assert!(t.holds && t.bed_dip >= -3.0 * t.bed_dip_err, "{t:?}");
    }

    /// Particles in a harmonic cage (dx = v dt, dv = -w^2 x dt - k v dt + sqrt(2 D) dW, w = 3,
    /// k = 1) bounce back: C(t) = (D/k) e^(-k t/2) (cos w1 t + (k / 2 w1) sin w1 t) dips to
    /// about -0.55 C(0), and D_GK falls to ~0 while an OU velocity with the same relaxation of
    /// its speed diffuses; the test says the model does not hold the memory.
    #[test]
    fn a_caged_velocity_dips_below_zero_and_fails_the_test() {
        let (w, k, d, dt, frames, particles, sub) = (3.0f64, 1.0f64, 0.5f64, 0.05, 400, 400, 50);
        let mut rng = granvdf_langevin::rng::Xoshiro256pp::stream(5, 0);
        let h = dt / sub as f64;
        let (mut x, mut u) = (vec![0.0; particles], vec![0.0; particles]);
        for (xi, ui) in x.iter_mut().zip(u.iter_mut()) {
            *ui = (d / k).sqrt() * granvdf_langevin::normal::standard_normal(&mut rng);
            *xi = (d / k).sqrt() / w * granvdf_langevin::normal::standard_normal(&mut rng);
        }
        let mut v = Vec::with_capacity(frames * particles);
        for _ in 0..frames {
            v.extend_from_slice(&u);
            for _ in 0..sub {
                for (xi, ui) in x.iter_mut().zip(u.iter_mut()) {
                    let noise =
                        (2.0 * d * h).sqrt() * granvdf_langevin::normal::standard_normal(&mut rng);
                    *ui += (-w * w * *xi - k * *ui) * h + noise;
                    *xi += *ui * h;
                }
            }
        }
        let bed = vacf(&v, frames, particles, 1, dt, 100, 20).unwrap();
        let ou = crate::infer::bench::ornstein_uhlenbeck(k, d, dt, frames, particles, 1, 7);
        let model = vacf(&ou, frames, particles, 1, dt, 100, 20).unwrap();
        let w1 = (w * w - k * k / 4.0).sqrt();
        let exact =
            |t: f64| (-k * t / 2.0).exp() * ((w1 * t).cos() + k / (2.0 * w1) * (w1 * t).sin());
        let (lmin, _) = (0..=100)
            .map(|l| (l, exact(l as f64 * dt)))
            .fold((0, 1.0), |a, b| if b.1 < a.1 { b } else { a });
        let got = bed.c[lmin] / bed.c[0];
        assert!(
            (got - exact(lmin as f64 * dt)).abs() < 0.05,
            "{got} at lag {lmin}"
        );
        let t = test(bed, model);
        assert!(t.bed_dip < -0.4 && !t.holds, "{t:?}");
        assert!(t.green_kubo_ratio > 5.0, "{t:?}");
    }
}
