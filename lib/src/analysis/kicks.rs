//! The horizontal kicks of the DEM spheres: velocity jumps |dv_h|
//! between frames a lag apart above a threshold, their rate per sphere lambda (with a jackknife
//! error over blocks) and their size law, at several thresholds, since a kick is only defined
//! up to one (friction alone changes v_h by gamma tau per lag; several hits may fall in one lag).
//! The kicked Coulomb model of [`granvdf_langevin::kicks`] driven by what is measured here, with
//! the measured gamma_eff, predicts K, K_moving, the moving fraction and <v_x^2> of the bed.

use granvdf_dem::V3;
use granvdf_langevin::ensemble::{run_free, EnsembleConfig, Init};
use granvdf_langevin::kicks::{KickSize, Kicks};
use granvdf_langevin::observe::ObserveConfig;
use granvdf_langevin::scheme::SchemeKind;
use serde::{Deserialize, Serialize};

/// Thresholds of |dv_h| (sqrt(g d)) at which kicks are counted. A threshold must stand above the
/// friction of one lag, gamma_eff tau (0.05 to 0.075 in the letter's beds at tau = 0.05): the
/// lowest one counts sliding frames too there, and is kept to show it.
pub const KICK_THRESHOLDS: [f64; 4] = [0.05, 0.1, 0.2, 0.4];

/// At most this many kick sizes are kept per threshold by default (a uniform random sample of
/// all of them beyond, by reservoir sampling with a fixed seed: the same run keeps the same).
pub const MAX_SIZES: usize = 1 << 20;

/// Kick counts per block and the sizes, for each threshold.
#[derive(Clone, Debug, Default)]
pub struct KickCounter {
    tau: Option<f64>,
    /// Sphere-lags per block.
    exposure: Vec<f64>,
    /// counts[threshold][block].
    counts: Vec<Vec<f64>>,
    sizes: Vec<Vec<f64>>,
    /// Kicks seen per threshold (for the reservoir), its capacity and its random state.
    seen: Vec<u64>,
    cap: usize,
    rng: u64,
}

/// The kicks at one threshold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickReport {
    #[serde(with = "crate::analysis::nan_null")]
    pub threshold: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub lag: f64,
    pub kicks: u64,
    /// lambda, kicks per sphere per unit time (1/sqrt(d/g)), jackknife error over blocks.
    #[serde(with = "crate::analysis::nan_null")]
    pub rate: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub rate_err: f64,
    /// Mean, <J^2>, and the 10, 50 and 90 % quantiles of the kick sizes, sqrt(g d).
    #[serde(with = "crate::analysis::nan_null")]
    pub size_mean: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub size_sq_mean: f64,
    pub size_quantiles: [f64; 3],
    /// The kicked Coulomb model at the measured gamma_eff, rate and sizes (None if not run).
    pub predicted: Option<KickedPrediction>,
}

/// What the kicked model predicts, measured on its final velocities as the DEM's are (moving:
/// speed above `moving_speed`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickedPrediction {
    #[serde(with = "crate::analysis::nan_null")]
    pub gamma: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub flatness: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub flatness_moving: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub moving_fraction: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub var_component: f64,
    pub samples: usize,
}

impl KickCounter {
    pub fn new() -> KickCounter {
        KickCounter::with_capacity(MAX_SIZES)
    }

    /// A counter keeping at most `cap` sizes per threshold.
    pub fn with_capacity(cap: usize) -> KickCounter {
        KickCounter {
            counts: vec![Vec::new(); KICK_THRESHOLDS.len()],
            sizes: vec![Vec::new(); KICK_THRESHOLDS.len()],
            seen: vec![0; KICK_THRESHOLDS.len()],
            cap: cap.max(1),
            rng: 0x9e37_79b9_7f4a_7c15,
            ..Default::default()
        }
    }

    /// Appends the state for a checkpoint.
    pub fn save(&self, w: &mut granvdf_dem::checkpoint::Writer) {
        w.f64(self.tau.unwrap_or(f64::NAN));
        w.u64(self.cap as u64);
        w.u64(self.rng);
        let vec = |w: &mut granvdf_dem::checkpoint::Writer, v: &[f64]| {
            w.u64(v.len() as u64);
            v.iter().for_each(|x| w.f64(*x));
        };
        vec(w, &self.exposure);
        for q in 0..KICK_THRESHOLDS.len() {
            vec(w, &self.counts[q]);
            vec(w, &self.sizes[q]);
            w.u64(self.seen[q]);
        }
    }

    /// Restores the state of [`KickCounter::save`].
    pub fn restore(
        &mut self,
        r: &mut granvdf_dem::checkpoint::Reader,
    ) -> Result<(), granvdf_dem::DemError> {
        let tau = r.f64()?;
        self.tau = (!tau.is_nan()).then_some(tau);
        self.cap = r.u64()? as usize;
        self.rng = r.u64()?;
        let vec =
            |r: &mut granvdf_dem::checkpoint::Reader| -> Result<Vec<f64>, granvdf_dem::DemError> {
                r.f64_vec()
            };
        self.exposure = vec(r)?;
        for q in 0..KICK_THRESHOLDS.len() {
            self.counts[q] = vec(r)?;
            self.sizes[q] = vec(r)?;
            self.seen[q] = r.u64()?;
        }
        Ok(())
    }

    /// The lag of the jumps so far (None before the first).
    pub fn lag(&self) -> Option<f64> {
        self.tau
    }

    /// Adds the jumps from `v0` to `v1` (same spheres, `lag` apart) to block `block`.
    pub fn add(&mut self, block: usize, v0: &[V3], v1: &[V3], lag: f64) -> crate::Result {
        let tau = *self.tau.get_or_insert(lag);
        if (lag - tau).abs() > 1e-9 * tau || v0.len() != v1.len() {
            return Err("kick counting needs frames at one interval with the same spheres".into());
        }
        if self.exposure.len() <= block {
            self.exposure.resize(block + 1, 0.0);
            for c in &mut self.counts {
                c.resize(block + 1, 0.0);
            }
        }
        self.exposure[block] += v0.len() as f64;
        for (a, b) in v0.iter().zip(v1) {
            let j = (b.x - a.x).hypot(b.y - a.y);
            for (q, &th) in KICK_THRESHOLDS.iter().enumerate() {
                if j > th {
                    self.counts[q][block] += 1.0;
                    self.seen[q] += 1;
                    if self.sizes[q].len() < self.cap {
                        self.sizes[q].push(j);
                    } else {
                        // reservoir: keep the new one with probability cap / seen
                        let u = granvdf_langevin::rng::splitmix64(&mut self.rng);
                        let k = (u % self.seen[q]) as usize;
                        if k < self.cap {
                            self.sizes[q][k] = j;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// The reports, one per threshold with kicks.
    pub fn reports(&self) -> Vec<KickReport> {
        let Some(tau) = self.tau else {
            return Vec::new();
        };
        let total_exp: f64 = self.exposure.iter().sum();
        let mut out = Vec::new();
        for (q, &th) in KICK_THRESHOLDS.iter().enumerate() {
            let total: f64 = self.counts[q].iter().sum();
            if total == 0.0 {
                continue;
            }
            let rate = |c: f64, e: f64| c / (e * tau);
            let used: Vec<usize> = (0..self.exposure.len())
                .filter(|&b| self.exposure[b] > 0.0)
                .collect();
            let loo: Vec<f64> = used
                .iter()
                .map(|&b| rate(total - self.counts[q][b], total_exp - self.exposure[b]))
                .collect();
            let mut s = self.sizes[q].clone();
            s.sort_by(f64::total_cmp);
            let quant = |p: f64| s[((p * s.len() as f64) as usize).min(s.len() - 1)];
            out.push(KickReport {
                threshold: th,
                lag: tau,
                kicks: total as u64,
                rate: rate(total, total_exp),
                rate_err: if loo.len() > 1 {
                    granvdf_langevin::stats::jackknife_se(&loo)
                } else {
                    f64::NAN
                },
                size_mean: s.iter().sum::<f64>() / s.len() as f64,
                size_sq_mean: s.iter().map(|x| x * x).sum::<f64>() / s.len() as f64,
                size_quantiles: [quant(0.1), quant(0.5), quant(0.9)],
                predicted: None,
            });
        }
        out
    }

    /// The kick sizes kept at threshold index `q`.
    pub fn sizes(&self, q: usize) -> &[f64] {
        &self.sizes[q]
    }
}

/// Runs the 2D kicked Coulomb model at friction `gamma`, kick `rate` and the kick-size sample,
/// for about `relaxations` times the time a kick of mean size takes to stop, and measures its
/// final velocities as the DEM's are measured.
pub fn predict(
    gamma: f64,
    rate: f64,
    sizes: &[f64],
    moving_speed: f64,
    seed: u64,
) -> crate::Result<KickedPrediction> {
    Ok(predict_with_samples(gamma, rate, sizes, moving_speed, seed)?.0)
}

/// [`predict`], with the model's final velocities (x, y per trajectory).
pub fn predict_with_samples(
    gamma: f64,
    rate: f64,
    sizes: &[f64],
    moving_speed: f64,
    seed: u64,
) -> crate::Result<(KickedPrediction, Vec<f64>)> {
    let n = sizes.len().max(1) as f64;
    let mean = sizes.iter().sum::<f64>() / n;
    let sq = sizes.iter().map(|x| x * x).sum::<f64>() / n;
    // the longest of a stop time, a kick interval and the Gaussian-limit relaxation time
    // D / gamma^2 (D = lambda <J^2> / 4 in 2D) sets the relaxation; 20 of them are run
    let t_relax = (mean / gamma)
        .max(1.0 / rate)
        .max(rate * sq / (4.0 * gamma * gamma));
    let dt = t_relax / 20.0;
    let particles = 40_000;
    let cfg = EnsembleConfig {
        dim: 2,
        gamma,
        noise: 0.0,
        dt,
        particles,
        steps: 1,
        burn_in: 400,
        seed,
        init: Init::Fixed([0.0; 3]),
        kicks: Some(Kicks {
            rate,
            size: KickSize::Empirical(sizes.to_vec()),
        }),
        observe: ObserveConfig {
            keep_final: true,
            hist_bins: 8,
            hist_every: 1000,
            ..Default::default()
        },
        ..Default::default()
    };
    let out = run_free(&cfg, SchemeKind::Exact, &|_| {})?;
    let v = &out.final_velocities;
    let (mut n, mut m2, mut m4, mut nm, mut mm2, mut mm4) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for u in v.chunks(2) {
        let moving = u[0].hypot(u[1]) > moving_speed;
        for &c in u {
            n += 1.0;
            m2 += c * c;
            m4 += c.powi(4);
            if moving {
                nm += 1.0;
                mm2 += c * c;
                mm4 += c.powi(4);
            }
        }
    }
    let p = KickedPrediction {
        gamma,
        flatness: m4 / n / (m2 / n).powi(2),
        flatness_moving: mm4 / nm / (mm2 / nm).powi(2),
        moving_fraction: nm / n,
        var_component: m2 / n,
        samples: v.len() / 2,
    };
    Ok((p, out.final_velocities))
}

/// The kicks of the window's increments.
impl crate::analysis::FrameObserver for KickCounter {
    fn increment(&mut self, i: &crate::analysis::Increment) {
        // the measurement pairs frames at one lag with the same spheres: nothing to refuse
        let _ = self.add(i.block, i.v0, i.v1, i.lag);
    }
    fn save(
        &mut self,
        w: &mut granvdf_dem::checkpoint::Writer,
    ) -> Result<(), granvdf_dem::DemError> {
        KickCounter::save(self, w);
        Ok(())
    }
    fn restore(
        &mut self,
        r: &mut granvdf_dem::checkpoint::Reader,
    ) -> Result<(), granvdf_dem::DemError> {
        KickCounter::restore(self, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Jumps put in by hand are counted at the thresholds below their size, with the rate they
    /// were given.
    #[test]
    fn planted_kicks_are_counted_with_their_rate() {
        let mut k = KickCounter::new();
        let zero = vec![V3::ZERO; 100];
        for frame in 0..200 {
            let mut v1 = zero.clone();
            // 5 spheres kicked by 0.3 per frame
            for s in 0..5 {
                v1[(frame * 7 + s * 13) % 100] = V3::new(0.3, 0.0, 0.0);
            }
            k.add(frame / 20, &zero, &v1, 0.05).unwrap();
        }
        let r = k.reports();
        assert_eq!(r.len(), 3, "0.4 sees nothing");
        for rep in &r {
            assert_eq!(rep.kicks, 1000);
            // 5 kicks among 100 spheres per 0.05: 1 per sphere per unit time
            assert!((rep.rate - 1.0).abs() < 1e-12, "{rep:?}");
            assert!((rep.size_mean - 0.3).abs() < 1e-12);
        }
    }

    /// Rare kicks in 2D leave an atom and a flatness above the Gaussian-noise model's 5, and the
    /// mixture identity K = K_moving / phi_moving holds on the prediction's own samples.
    #[test]
    fn the_kicked_prediction_has_the_limits_of_the_model() {
        let rare = predict(1.0, 0.3, &[0.5, 1.0, 1.5], 0.02, 1).unwrap();
        assert!(
            rare.moving_fraction < 0.7 && rare.flatness > 6.0,
            "{rare:?}"
        );
        // the mixture identity K = K_moving / phi_moving, up to the few slow movers below 0.02
        let mix = rare.flatness_moving / rare.moving_fraction;
        assert!((mix / rare.flatness - 1.0).abs() < 0.05, "{rare:?}");
    }

    /// A kicked Coulomb process of granvdf-langevin (rate 0.5, kicks of size 1, gamma 1), its
    /// paths read as DEM frames 0.05 apart: the counter recovers the rate of frames with a kick,
    /// (1 - exp(-lambda tau)) / tau, within 4 standard errors, and the size law (a kick of 1
    /// give or take the friction of one lag, gamma tau = 0.05).
    #[test]
    fn a_kicked_process_gives_back_its_rate_and_kick_size() {
        let (rate, tau) = (0.5, 0.05);
        let cfg = EnsembleConfig {
            dim: 2,
            gamma: 1.0,
            noise: 0.0,
            dt: tau,
            particles: 400,
            steps: 4000,
            burn_in: 0,
            seed: 3,
            init: Init::Fixed([0.0; 3]),
            kicks: Some(Kicks {
                rate,
                size: KickSize::Fixed { size: 1.0 },
            }),
            observe: ObserveConfig {
                paths: 400,
                path_every: 1,
                hist_bins: 8,
                ..Default::default()
            },
            ..Default::default()
        };
        let out = run_free(&cfg, SchemeKind::Exact, &|_| {}).unwrap();
        let frame = |k: usize| -> Vec<V3> {
            out.paths
                .iter()
                .map(|p| V3::new(p.u[k][0], p.u[k][1], 0.0))
                .collect()
        };
        let mut c = KickCounter::new();
        for k in 1..=cfg.steps {
            c.add(k / 200, &frame(k - 1), &frame(k), tau).unwrap();
        }
        let r = c.reports();
        let at = |th: f64| r.iter().find(|x| x.threshold == th).unwrap();
        let want = (1.0 - (-rate * tau).exp()) / tau;
        let k = at(0.2);
        assert!(
            (k.rate - want).abs() < 4.0 * k.rate_err,
            "{} ± {} against {want}",
            k.rate,
            k.rate_err
        );
        assert!((k.size_quantiles[1] - 1.0).abs() <= 0.05 + 1e-9, "{k:?}");
        // thresholds above gamma tau agree; one at gamma tau (0.05 here) counts every frame of
        // sliding as a kick: a threshold must stand above the friction of one lag
        assert!(
            (at(0.1).rate - at(0.4).rate).abs() < 4.0 * k.rate_err,
            "{r:?}"
        );
        assert!(at(0.05).rate > 5.0 * k.rate, "{r:?}");
    }
}
