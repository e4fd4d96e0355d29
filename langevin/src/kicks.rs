//! Coulomb friction driven by Poisson kicks: du/dt = -gamma u/|u| between kicks
//! that arrive at rate lambda and add an isotropic vector J of a given size law. A sphere of the
//! bed that is hit now and then (a scatterer) and slides to rest in between is this process, not
//! a Gaussian-noise one: its law has an atom at u = 0 (weight 1 - phi_moving) and a moving part
//! of its own shape.
//!
//! The scheme is exact: between kicks the speed falls linearly (and stops exactly at 0), the
//! position follows in closed form, and the kick times are drawn, so a step dt only sets where
//! the state is sampled. Exact results, in any d for isotropic kicks independent of u:
//! - <|u|> = lambda <J^2> / (2 gamma) (from d<u^2>/dt = 0);
//! - <|u|^3> = lambda (<J^4> + (2 + 4/d) <J^2> <u^2>) / (4 gamma) (from d<u^4>/dt = 0);
//! - in d = 1 with exponential kick sizes of mean 1/kappa (Laplace kicks), the whole law
//!   ([`Laplace1d`]): an atom P0 at 0 and a Laplace part exp(-alpha |u|) with
//!   alpha^2 + (lambda/gamma) alpha = kappa^2, moving fraction 1 / (1 + alpha gamma / lambda),
//!   flatness 6 / phi_moving;
//! - many small kicks (lambda -> infinity at fixed lambda <J^2>) give the Gaussian-noise model
//!   with D = lambda <J^2> / (2 d) per component.
//!
//! Gaussian noise of strength D may ride on top (`noise` > 0: a bed kicked by scatterers and
//! shaken by its neighbours). The kick times stay exact; between them each piece of a step is a
//! Strang step of its own length (half friction, half drift, the noise, half drift, half
//! friction), the splitting of [`crate::scheme::Strang`]. The identities above then read
//! <|u|> = (2 d D + lambda <J^2>) / (2 gamma) and
//! <|u|^3> = (lambda (<J^4> + (2 + 4/d) <J^2> <u^2>) + 4 (d + 2) D <u^2>) / (4 gamma), and a rare
//! kick gives back the Gaussian-noise model's exact law.

use crate::ensemble::{EnsembleConfig, Outcome};
use crate::error::{check_range, LangevinError};
use crate::normal;
use crate::observe::{Accum, CorrRing, LaneMoments, Path};
use crate::rng::{LaneRng, Xoshiro256pp};
use crate::state::LANES;
use rayon::prelude::*;

/// The law of the kick sizes |J|, in \[u\].
#[derive(Clone, Debug, PartialEq)]
pub enum KickSize {
    /// Exponential with this mean (in d = 1, Laplace kicks).
    Exponential { mean: f64 },
    /// Every kick of this size.
    Fixed { size: f64 },
    /// Drawn uniformly from a sample of sizes (e.g. the DEM's own velocity jumps).
    Empirical(Vec<f64>),
}

impl KickSize {
    /// <|J|^n>.
    pub fn moment(&self, n: i32) -> f64 {
        match self {
            KickSize::Exponential { mean } => (1..=n).product::<i32>() as f64 * mean.powi(n),
            KickSize::Fixed { size } => size.powi(n),
            KickSize::Empirical(v) => v.iter().map(|s| s.powi(n)).sum::<f64>() / v.len() as f64,
        }
    }

    fn draw(&self, rng: &mut Xoshiro256pp) -> f64 {
        match self {
            KickSize::Exponential { mean } => -mean * rng.uniform_open0().ln(),
            KickSize::Fixed { size } => *size,
            KickSize::Empirical(v) => {
                v[((rng.uniform() * v.len() as f64) as usize).min(v.len() - 1)]
            }
        }
    }
}

impl std::str::FromStr for KickSize {
    type Err = LangevinError;
    /// `exp:MEAN` or `fixed:SIZE` (an empirical law is built from its sample).
    fn from_str(s: &str) -> Result<Self, LangevinError> {
        let bad = || {
            LangevinError::Incompatible(format!(
                "kick size `{s}`: expected exp:MEAN or fixed:SIZE with a number > 0 (or a file of sizes)"
            ))
        };
        let (kind, v) = s.split_once(':').ok_or_else(bad)?;
        let v: f64 = v.trim().parse().map_err(|_| bad())?;
        if !(v > 0.0 && v.is_finite()) {
            return Err(bad());
        }
        match kind.trim() {
            "exp" => Ok(KickSize::Exponential { mean: v }),
            "fixed" => Ok(KickSize::Fixed { size: v }),
            _ => Err(bad()),
        }
    }
}

/// Poisson kicks: rate lambda (per trajectory, in 1/\[t\]) and the size law; directions isotropic.
#[derive(Clone, Debug, PartialEq)]
pub struct Kicks {
    pub rate: f64,
    pub size: KickSize,
}

impl Kicks {
    /// Checks the rate and the size law; the error names the field and its range.
    pub fn validate(&self) -> Result<(), LangevinError> {
        check_range(
            "kick_rate",
            self.rate,
            f64::MIN_POSITIVE,
            f64::MAX,
            "kick_rate > 0 and finite",
        )?;
        match &self.size {
            KickSize::Exponential { mean: v } | KickSize::Fixed { size: v } => check_range(
                "kick_size",
                *v,
                f64::MIN_POSITIVE,
                f64::MAX,
                "kick size > 0 and finite",
            ),
            KickSize::Empirical(s) => {
                if s.is_empty() || s.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                    Err(LangevinError::Incompatible(
                        "kick sizes: the sample must be non-empty, every size >= 0 and finite"
                            .into(),
                    ))
                } else {
                    Ok(())
                }
            }
        }
    }

    /// The exact stationary <|u|> = (2 d D + lambda <J^2>) / (2 gamma) in d dimensions, with
    /// Gaussian noise D on top of the kicks (0: kicks alone).
    pub fn mean_speed(&self, gamma: f64, dim: usize, noise: f64) -> f64 {
        (2.0 * dim as f64 * noise + self.rate * self.size.moment(2)) / (2.0 * gamma)
    }

    /// The exact stationary <|u|^3> given the stationary <u^2>, in d dimensions, with Gaussian
    /// noise D on top (from d<u^4>/dt = 0; the noise adds D Laplacian(u^4) = 4 (d + 2) D u^2).
    pub fn speed_cubed(&self, gamma: f64, dim: usize, noise: f64, u2: f64) -> f64 {
        let (d, j2) = (dim as f64, self.size.moment(2));
        (self.rate * (self.size.moment(4) + (2.0 + 4.0 / d) * j2 * u2)
            + 4.0 * (d + 2.0) * noise * u2)
            / (4.0 * gamma)
    }

    /// The Gaussian-noise strength D (per component) that many small kicks tend to.
    pub fn noise_limit(&self, dim: usize) -> f64 {
        self.rate * self.size.moment(2) / (2.0 * dim as f64)
    }
}

/// The exact stationary law in d = 1 with exponential kick sizes (Laplace kicks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Laplace1d {
    /// Weight of the atom at u = 0.
    pub p0: f64,
    /// Decay rate of the moving part, A exp(-alpha |u|), in 1/\[u\].
    pub alpha: f64,
    /// Its amplitude A.
    pub amplitude: f64,
}

impl Laplace1d {
    /// From gamma, the rate lambda and the mean kick size 1/kappa.
    pub fn new(gamma: f64, rate: f64, mean_size: f64) -> Self {
        let kappa = 1.0 / mean_size;
        let r = rate / gamma;
        let alpha = 0.5 * (-r + (r * r + 4.0 * kappa * kappa).sqrt());
        let amplitude = 1.0 / (2.0 * gamma / rate + 2.0 / alpha);
        Self {
            p0: 2.0 * amplitude * gamma / rate,
            alpha,
            amplitude,
        }
    }
    /// The moving fraction 1 - P0.
    pub fn moving_fraction(&self) -> f64 {
        1.0 - self.p0
    }
    /// <u^n> for even n (the atom adds nothing).
    pub fn moment(&self, n: i32) -> f64 {
        self.moving_fraction() * (1..=n).product::<i32>() as f64 / self.alpha.powi(n)
    }
    /// <u^4>/<u^2>^2 = 6 / phi_moving.
    pub fn flatness(&self) -> f64 {
        6.0 / self.moving_fraction()
    }
    /// The density of the moving part at u.
    pub fn density(&self, u: f64) -> f64 {
        self.amplitude * (-self.alpha * u.abs()).exp()
    }
}

/// Friction alone for a time tau: the speed falls by gamma tau, stopping exactly at 0; the
/// position moves by the integral of the velocity.
#[inline]
fn slide<const D: usize>(u: &mut [f64; D], x: &mut [f64; D], tau: f64, gamma: f64) {
    let s = u.iter().map(|v| v * v).sum::<f64>().sqrt();
    if s == 0.0 {
        return;
    }
    let stop = if gamma > 0.0 {
        s / gamma
    } else {
        f64::INFINITY
    };
    let (travel, left) = if tau >= stop {
        (s * stop - 0.5 * gamma * stop * stop, 0.0)
    } else {
        (s * tau - 0.5 * gamma * tau * tau, s - gamma * tau)
    };
    for c in 0..D {
        let dir = u[c] / s;
        x[c] += dir * travel;
        u[c] = dir * left;
    }
}

/// Friction and Gaussian noise of strength D for a time tau: one Strang step of length tau (half
/// friction, half drift, the noise sqrt(2 D tau) xi, half drift, half friction).
#[inline]
fn slide_noisy<const D: usize>(
    u: &mut [f64; D],
    x: &mut [f64; D],
    tau: f64,
    gamma: f64,
    noise: f64,
    t: &normal::Tables,
    rng: &mut Xoshiro256pp,
) {
    let shrink = |u: &mut [f64; D], h: f64| {
        let s = u.iter().map(|v| v * v).sum::<f64>().sqrt();
        // at rest (0/0) the factor is NaN, and max gives 0
        let f = (1.0 - h / s).max(0.0);
        u.iter_mut().for_each(|v| *v *= f);
    };
    let sigma = (2.0 * noise * tau).sqrt();
    shrink(u, 0.5 * gamma * tau);
    for c in 0..D {
        x[c] += 0.5 * tau * u[c];
    }
    for c in 0..D {
        u[c] += sigma * normal::standard_normal_with(t, rng);
    }
    for c in 0..D {
        x[c] += 0.5 * tau * u[c];
    }
    shrink(u, 0.5 * gamma * tau);
}

/// One isotropic kick of a drawn size.
#[inline]
fn kick<const D: usize>(u: &mut [f64; D], k: &Kicks, t: &normal::Tables, rng: &mut Xoshiro256pp) {
    let size = k.size.draw(rng);
    let dir: [f64; D] = std::array::from_fn(|_| normal::standard_normal_with(t, rng));
    let norm = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm > 0.0 {
        for c in 0..D {
            u[c] += size * dir[c] / norm;
        }
    }
}

/// Advances one trajectory by dt (exactly without noise); `wait` is the time to its next kick.
#[inline]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
fn advance<const D: usize>(
    u: &mut [f64; D],
    x: &mut [f64; D],
    wait: &mut f64,
    dt: f64,
    gamma: f64,
    noise: f64,
    k: &Kicks,
    t: &normal::Tables,
    rng: &mut Xoshiro256pp,
) {
    let piece = |u: &mut [f64; D], x: &mut [f64; D], tau: f64, rng: &mut Xoshiro256pp| {
        if noise > 0.0 {
            slide_noisy(u, x, tau, gamma, noise, t, rng);
        } else {
            slide(u, x, tau, gamma);
        }
    };
    let mut left = dt;
    while *wait <= left {
        piece(u, x, *wait, rng);
        left -= *wait;
        kick(u, k, t, rng);
        *wait = -rng.uniform_open0().ln() / k.rate;
    }
    piece(u, x, left, rng);
    *wait -= left;
}

/// Runs the kicked ensemble of `cfg` (its gamma, Gaussian noise on top of the kicks, dt, sizes,
/// seed and observations) in dimension D, in the chunks of [`crate::ensemble`], so the result is
/// the same for any number of threads.
pub fn run_kicked<const D: usize>(
    cfg: &EnsembleConfig,
    k: &Kicks,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Outcome, LangevinError> {
    cfg.validate()?;
    k.validate()?;
    if cfg.time_blocks > 1 {
        return Err(LangevinError::Incompatible(
            "a kicked ensemble takes its errors from chunks of trajectories: set time_blocks = 1"
                .into(),
        ));
    }
    let chunk = cfg.chunk_size();
    let n_chunks = cfg.particles.div_ceil(chunk);
    let results: Vec<(Accum, Vec<f64>, Vec<Path>)> = (0..n_chunks)
        .into_par_iter()
        .map(|i| {
            let first = i * chunk;
            let count = chunk.min(cfg.particles - first);
            let r = chunk_kicked::<D>(cfg, k, first, count);
            progress(count as u64 * (cfg.steps + cfg.burn_in) as u64);
            r
        })
        .collect();
    let mut total = Accum::new(&cfg.observe);
    let mut chunks = Vec::with_capacity(results.len());
    let mut final_velocities = Vec::new();
    let mut paths = Vec::new();
    for (acc, f, p) in results {
        total.merge(&acc);
        chunks.push(acc);
        final_velocities.extend(f);
        paths.extend(p);
    }
    Ok(Outcome {
        config: cfg.clone(),
        chunks,
        total,
        paths,
        final_velocities,
    })
}

fn chunk_kicked<const D: usize>(
    cfg: &EnsembleConfig,
    k: &Kicks,
    first: usize,
    count: usize,
) -> (Accum, Vec<f64>, Vec<Path>) {
    let t = normal::tables();
    let o = &cfg.observe;
    let mut acc = Accum::new(o);
    let mut ring = CorrRing::<D>::new(o.corr_lags);
    let mut finals = Vec::new();
    let mut paths: Vec<Path> = Vec::new();
    for g in (first..first + count).step_by(LANES) {
        let active = LANES.min(first + count - g);
        let mut rngs = LaneRng::streams(cfg.seed, g as u64);
        let mut s = crate::ensemble::initial::<D>(cfg, t, &mut rngs);
        let mut lanes: Vec<Xoshiro256pp> = (0..LANES).map(|q| rngs.lane(q)).collect();
        let mut wait: [f64; LANES] =
            std::array::from_fn(|q| -lanes[q].uniform_open0().ln() / k.rate);
        let mut moments = LaneMoments::new(active);
        ring.reset();
        let mut group_paths = Path::for_group(g, active, o.paths);
        let record = |paths: &mut Vec<Path>, s: &crate::state::Lanes<D>, step: usize| {
            for p in paths.iter_mut() {
                p.push_lane(s, p.index - g, step as f64 * cfg.dt);
            }
        };
        record(&mut group_paths, &s, 0);
        for step in 1..=cfg.burn_in + cfg.steps {
            for q in 0..LANES {
                let mut u: [f64; D] = std::array::from_fn(|c| s.u[c][q]);
                let mut x: [f64; D] = std::array::from_fn(|c| s.x[c][q]);
                advance(
                    &mut u,
                    &mut x,
                    &mut wait[q],
                    cfg.dt,
                    cfg.gamma,
                    cfg.noise,
                    k,
                    t,
                    &mut lanes[q],
                );
                for c in 0..D {
                    s.u[c][q] = u[c];
                    s.x[c][q] = x[c];
                }
            }
            if !group_paths.is_empty() && step.is_multiple_of(o.path_every) {
                record(&mut group_paths, &s, step);
            }
            if step > cfg.burn_in {
                let m = step - cfg.burn_in;
                if m.is_multiple_of(o.sample_every) {
                    moments.record(&s, None);
                }
                if m.is_multiple_of(o.hist_every) {
                    acc.record_histograms(&s, None, active, o);
                }
                if o.corr_lags > 0 && m.is_multiple_of(o.corr_every) {
                    ring.record(&s, active, &mut acc);
                }
            }
        }
        if cfg.steps > 0 {
            moments.flush(&mut acc);
        }
        if o.keep_final {
            for q in 0..active {
                finals.extend((0..D).map(|c| s.u[c][q]));
            }
        }
        paths.extend(group_paths);
    }
    (acc, finals, paths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ensemble::Init;
    use crate::observe::ObserveConfig;

    fn cfg(dim: usize, particles: usize, steps: usize) -> EnsembleConfig {
        EnsembleConfig {
            dim,
            gamma: 1.0,
            noise: 0.0,
            dt: 0.05,
            particles,
            steps,
            burn_in: 400,
            seed: 7,
            init: Init::Fixed([0.0; 3]),
            observe: ObserveConfig {
                hist_every: 5,
                hist_range: 8.0,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    fn within(got: crate::stats::Estimate, want: f64, what: &str) {
        assert!(
            (got.value - want).abs() < 4.0 * got.se,
            "{what}: {} ± {} against exact {want}",
            got.value,
            got.se
        );
    }

    /// Laplace kicks in d = 1: the atom, the second and fourth moments and the flatness of the
    /// ensemble meet the exact law within 4 standard errors.
    #[test]
    fn laplace_kicks_in_1d_meet_the_exact_law() {
        let k = Kicks {
            rate: 0.8,
            size: KickSize::Exponential { mean: 0.7 },
        };
        let out = run_kicked::<1>(&cfg(1, 20_000, 2000), &k, &|_| {}).unwrap();
        let exact = Laplace1d::new(1.0, 0.8, 0.7);
        within(out.zero_fraction(), exact.p0, "atom at 0");
        within(out.var_component(), exact.moment(2), "<u^2>");
        within(out.flatness(), exact.flatness(), "flatness");
        within(out.speed_moment(1), k.mean_speed(1.0, 1, 0.0), "<|u|>");
        // normalisation of the exact law: P0 + 2A/alpha = 1
        assert!((exact.p0 + 2.0 * exact.amplitude / exact.alpha - 1.0).abs() < 1e-12);
    }

    /// In d = 2 and 3, with fixed and exponential sizes, <|u|> = lambda <J^2> / (2 gamma) and
    /// <|u|^3> = lambda (<J^4> + (2 + 4/d) <J^2> <u^2>) / (4 gamma).
    #[test]
    fn the_moment_identities_hold_in_2d_and_3d() {
        for (dim, size) in [
            (2, KickSize::Fixed { size: 1.0 }),
            (3, KickSize::Exponential { mean: 0.5 }),
            (2, KickSize::Empirical(vec![0.2, 0.5, 1.5])),
        ] {
            let k = Kicks { rate: 1.3, size };
            let run = |d: usize| match d {
                2 => run_kicked::<2>(&cfg(2, 20_000, 2000), &k, &|_| {}).unwrap(),
                _ => run_kicked::<3>(&cfg(3, 20_000, 2000), &k, &|_| {}).unwrap(),
            };
            let out = run(dim);
            within(
                out.speed_moment(1),
                k.mean_speed(1.0, dim, 0.0),
                &format!("<|u|> d={dim}"),
            );
            let u2 = out.speed_moment(2).value;
            within(
                out.speed_moment(3),
                k.speed_cubed(1.0, dim, 0.0, u2),
                &format!("<|u|^3> d={dim}"),
            );
        }
    }

    /// Many small kicks become the Gaussian-noise model: in 2D the flatness tends to 5 and the
    /// atom vanishes.
    #[test]
    fn many_small_kicks_become_the_gaussian_noise_model() {
        // lambda <J^2> = 2 d D with D = 1 in d = 2: rate 1600, fixed size sqrt(4/1600) = 0.05
        // (at rate 400, size 0.1, the finite kicks still show: K = 4.87 +- 0.07)
        let k = Kicks {
            rate: 1600.0,
            size: KickSize::Fixed { size: 0.05 },
        };
        let mut c = cfg(2, 4000, 2000);
        c.dt = 0.02;
        let out = run_kicked::<2>(&c, &k, &|_| {}).unwrap();
        assert!((k.noise_limit(2) - 1.0).abs() < 1e-12);
        let exact = crate::exact::Stationary::new(2, 1.0, 1.0).unwrap();
        within(out.flatness(), exact.flatness(), "flatness");
        within(out.var_component(), exact.component_variance(), "<u_x^2>");
        assert!(out.zero_fraction().value < 1e-3);
    }

    /// Kicks with Gaussian noise on top: a kick so rare that none comes gives back the
    /// Gaussian-noise model's exact law (2D: <u_x^2> = 3 (D/gamma)^2, K = 5).
    #[test]
    fn rare_kicks_on_gaussian_noise_give_the_gaussian_model() {
        let k = Kicks {
            rate: 1e-9,
            size: KickSize::Fixed { size: 1.0 },
        };
        let mut c = cfg(2, 20_000, 2000);
        c.noise = 1.0;
        c.dt = 0.02;
        let out = run_kicked::<2>(&c, &k, &|_| {}).unwrap();
        let exact = crate::exact::Stationary::new(2, 1.0, 1.0).unwrap();
        within(out.var_component(), exact.component_variance(), "<u_x^2>");
        within(out.flatness(), exact.flatness(), "flatness");
        within(out.speed_moment(1), k.mean_speed(1.0, 2, 1.0), "<|u|>");
    }

    /// With noise D on top, <|u|> = (2 d D + lambda <J^2>) / (2 gamma) and
    /// <|u|^3> = (lambda (<J^4> + (2 + 4/d) <J^2> <u^2>) + 4 (d + 2) D <u^2>) / (4 gamma), in 2D
    /// and 3D; the noise moves both away from the kicks-alone values by many errors.
    #[test]
    fn the_moment_identities_hold_with_noise_on_top() {
        let k = Kicks {
            rate: 1.3,
            size: KickSize::Exponential { mean: 0.5 },
        };
        for dim in [2, 3] {
            let mut c = cfg(dim, 20_000, 2000);
            c.noise = 0.3;
            c.dt = 0.02;
            let out = match dim {
                2 => run_kicked::<2>(&c, &k, &|_| {}).unwrap(),
                _ => run_kicked::<3>(&c, &k, &|_| {}).unwrap(),
            };
            let m1 = out.speed_moment(1);
            within(m1, k.mean_speed(1.0, dim, 0.3), &format!("<|u|> d={dim}"));
            assert!(
                (m1.value - k.mean_speed(1.0, dim, 0.0)).abs() > 20.0 * m1.se,
                "the noise must show in <|u|>"
            );
            let u2 = out.speed_moment(2).value;
            within(
                out.speed_moment(3),
                k.speed_cubed(1.0, dim, 0.3, u2),
                &format!("<|u|^3> d={dim}"),
            );
        }
    }

    /// Same seed, same result, whatever the thread count; bad kick laws are refused by name.
    #[test]
    fn threads_do_not_change_the_result_and_bad_laws_are_refused() {
        let k = Kicks {
            rate: 0.5,
            size: KickSize::Exponential { mean: 1.0 },
        };
        let c = cfg(2, 3000, 200);
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let a = one.install(|| run_kicked::<2>(&c, &k, &|_| {}).unwrap());
        let b = two.install(|| run_kicked::<2>(&c, &k, &|_| {}).unwrap());
        assert_eq!(a.total, b.total);
        let e = "exp:-1".parse::<KickSize>().unwrap_err().to_string();
        assert!(e.contains("expected exp:MEAN or fixed:SIZE"), "{e}");
        let bad = Kicks { rate: 0.0, ..k };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("kick_rate"));
        let mut noisy = c.clone();
        noisy.noise = 1.0;
        let e = run_kicked::<2>(&noisy, &bad, &|_| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("kick_rate"), "{e}");
    }
}
