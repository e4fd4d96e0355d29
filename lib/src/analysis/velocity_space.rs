//! The Coulomb-Langevin model's coefficients measured where they live, in velocity space (issue
//! 13), from velocity increments between frames a lag tau apart: the friction
//! gamma_eff = -<dv . v/|v|>/tau and the noise D_v = <dv_perp^2>/(2 tau) (the part of the
//! increment across the velocity, where the friction does not act) of the moving spheres, with
//! errors over blocks, and the model's prediction of T and K from them. The increments measure
//! the model's drift and diffusion to O(tau): frames must be close (tau well below D/gamma^2).

use granvdf_dem::V3;
use serde::{Deserialize, Serialize};

/// Sums of one block.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    n: f64,
    par: f64,
    perp2: f64,
    /// Horizontal <v_x^2> sums of the moving spheres (x and y pooled), for the T they have.
    v2: f64,
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.n += o.n;
        self.par += o.par;
        self.perp2 += o.perp2;
        self.v2 += o.v2;
    }
    fn sub(&self, o: &Sums) -> Sums {
        Sums {
            n: self.n - o.n,
            par: self.par - o.par,
            perp2: self.perp2 - o.perp2,
            v2: self.v2 - o.v2,
        }
    }
}

/// Velocity increments of the moving spheres (|v_h| above `threshold`), in blocks.
#[derive(Clone, Debug)]
pub struct VelocitySpace {
    threshold: f64,
    blocks: Vec<Sums>,
    tau: Option<f64>,
}

/// What the estimators give, with jackknife errors over the blocks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocitySpaceReport {
    /// The lag between the frames, sqrt(d/g), and the increments used.
    #[serde(with = "crate::analysis::nan_null")]
    pub lag: f64,
    pub increments: u64,
    /// Speed above which a sphere counts as moving, sqrt(g d).
    #[serde(with = "crate::analysis::nan_null")]
    pub threshold: f64,
    /// gamma_eff = -<dv . v/|v|>/tau, g.
    #[serde(with = "crate::analysis::nan_null")]
    pub gamma_eff: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub gamma_eff_err: f64,
    /// D_v = <dv_perp^2>/(2 tau), g^2 d / sqrt(d/g).
    #[serde(with = "crate::analysis::nan_null")]
    pub noise_v: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub noise_v_err: f64,
    /// The 2D model's stationary <v_x^2> = 3 (D_v/gamma_eff)^2 against the moving spheres' own,
    /// m = 1 (the model holds where their ratio is 1).
    #[serde(with = "crate::analysis::nan_null")]
    pub var_predicted: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub var_predicted_err: f64,
    #[serde(with = "crate::analysis::nan_null")]
    pub var_measured: f64,
    /// lag / (D_v / gamma_eff^2): the increments resolve the model's relaxation when small.
    #[serde(with = "crate::analysis::nan_null")]
    pub lag_over_tau_model: f64,
}

impl VelocitySpace {
    pub fn new(threshold: f64) -> VelocitySpace {
        VelocitySpace {
            threshold,
            blocks: Vec::new(),
            tau: None,
        }
    }

    /// Adds the increments from `v0` to `v1` (the same spheres in the same order, `lag` apart)
    /// to block `block`. A lag unlike the first is refused (the estimators assume one lag).
    pub fn add(&mut self, block: usize, v0: &[V3], v1: &[V3], lag: f64) -> crate::Result {
        let tau = *self.tau.get_or_insert(lag);
        if (lag - tau).abs() > 1e-9 * tau {
            return Err(format!("frames {lag} apart after frames {tau} apart: the velocity-space estimators need one lag (dump at a fixed interval)").into());
        }
        if v0.len() != v1.len() {
            return Err("frames with different sphere counts".into());
        }
        if self.blocks.len() <= block {
            self.blocks.resize(block + 1, Sums::default());
        }
        let b = &mut self.blocks[block];
        for (a, c) in v0.iter().zip(v1) {
            let s = a.x.hypot(a.y);
            if s <= self.threshold {
                continue;
            }
            let (ex, ey) = (a.x / s, a.y / s);
            let (dx, dy) = (c.x - a.x, c.y - a.y);
            let par = dx * ex + dy * ey;
            let perp = -dx * ey + dy * ex;
            b.n += 1.0;
            b.par += par;
            b.perp2 += perp * perp;
            b.v2 += 0.5 * (a.x * a.x + a.y * a.y);
        }
        Ok(())
    }

    /// The lag of the increments so far (None before the first).
    pub fn lag(&self) -> Option<f64> {
        self.tau
    }

    /// Appends the state for a checkpoint.
    pub fn save(&self, w: &mut granvdf_dem::checkpoint::Writer) {
        w.f64(self.threshold);
        w.f64(self.tau.unwrap_or(f64::NAN));
        w.u64(self.blocks.len() as u64);
        for b in &self.blocks {
            for x in [b.n, b.par, b.perp2, b.v2] {
                w.f64(x);
            }
        }
    }

    /// Restores the state of [`VelocitySpace::save`].
    pub fn restore(
        &mut self,
        r: &mut granvdf_dem::checkpoint::Reader,
    ) -> Result<(), granvdf_dem::DemError> {
        self.threshold = r.f64()?;
        let tau = r.f64()?;
        self.tau = (!tau.is_nan()).then_some(tau);
        let n = r.count(32)?;
        self.blocks = (0..n)
            .map(|_| {
                Ok(Sums {
                    n: r.f64()?,
                    par: r.f64()?,
                    perp2: r.f64()?,
                    v2: r.f64()?,
                })
            })
            .collect::<Result<_, granvdf_dem::DemError>>()?;
        Ok(())
    }

    /// The estimates (None before any increment).
    pub fn report(&self) -> Option<VelocitySpaceReport> {
        let tau = self.tau?;
        let mut tot = Sums::default();
        self.blocks.iter().for_each(|b| tot.add(b));
        if tot.n == 0.0 {
            return None;
        }
        let gamma = |s: &Sums| -s.par / s.n / tau;
        let noise = |s: &Sums| s.perp2 / s.n / (2.0 * tau);
        let var = |s: &Sums| 3.0 * (noise(s) / gamma(s)).powi(2);
        let used: Vec<&Sums> = self.blocks.iter().filter(|b| b.n > 0.0).collect();
        let se = |f: &dyn Fn(&Sums) -> f64| -> f64 {
            if used.len() < 2 {
                return f64::NAN;
            }
            let loo: Vec<f64> = used.iter().map(|b| f(&tot.sub(b))).collect();
            granvdf_langevin::stats::jackknife_se(&loo)
        };
        let (g, d) = (gamma(&tot), noise(&tot));
        Some(VelocitySpaceReport {
            lag: tau,
            increments: tot.n as u64,
            threshold: self.threshold,
            gamma_eff: g,
            gamma_eff_err: se(&gamma),
            noise_v: d,
            noise_v_err: se(&noise),
            var_predicted: var(&tot),
            var_predicted_err: se(&var),
            var_measured: tot.v2 / tot.n,
            lag_over_tau_model: tau / (d / (g * g)),
        })
    }
}

/// The estimators over the window's increments, and by the drive phase at each increment's start
/// (with `output.phase_bins`, for phase.csv).
pub struct PhasedVelocitySpace {
    all: VelocitySpace,
    by_phase: Vec<VelocitySpace>,
}

impl PhasedVelocitySpace {
    /// Spheres above `threshold` count as moving; `phase_bins` bins of the drive phase (0: none).
    pub fn new(threshold: f64, phase_bins: usize) -> PhasedVelocitySpace {
        PhasedVelocitySpace {
            all: VelocitySpace::new(threshold),
            by_phase: (0..phase_bins)
                .map(|_| VelocitySpace::new(threshold))
                .collect(),
        }
    }

    /// The lag of the increments so far (None before the first).
    pub fn lag(&self) -> Option<f64> {
        self.all.lag()
    }

    /// The estimates over every increment (None before any).
    pub fn report(&self) -> Option<VelocitySpaceReport> {
        self.all.report()
    }

    /// The estimates of each phase bin.
    pub fn reports_by_phase(&self) -> Vec<Option<VelocitySpaceReport>> {
        self.by_phase.iter().map(|v| v.report()).collect()
    }
}

impl crate::analysis::FrameObserver for PhasedVelocitySpace {
    fn increment(&mut self, i: &crate::analysis::Increment) {
        // the measurement pairs frames at this one lag with the same spheres: nothing to refuse
        let _ = self.all.add(i.block, i.v0, i.v1, i.lag);
        if let (false, Some(ph)) = (self.by_phase.is_empty(), i.phase) {
            let k = crate::analysis::phase_bin(ph, self.by_phase.len());
            let _ = self.by_phase[k].add(i.block, i.v0, i.v1, i.lag);
        }
    }
    fn save(
        &mut self,
        w: &mut granvdf_dem::checkpoint::Writer,
    ) -> Result<(), granvdf_dem::DemError> {
        self.all.save(w);
        w.u64(self.by_phase.len() as u64);
        self.by_phase.iter().for_each(|v| v.save(w));
        Ok(())
    }
    fn restore(
        &mut self,
        r: &mut granvdf_dem::checkpoint::Reader,
    ) -> Result<(), granvdf_dem::DemError> {
        self.all.restore(r)?;
        // as many phase bins as were saved (another count is refused by the plan tag, which
        // names the settings)
        let np = r.count(24)?;
        let threshold = self.all.threshold;
        self.by_phase = (0..np)
            .map(|_| {
                let mut v = VelocitySpace::new(threshold);
                v.restore(r).map(|_| v)
            })
            .collect::<Result<_, _>>()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use granvdf_langevin::ensemble::{run_free, EnsembleConfig, Init};
    use granvdf_langevin::observe::ObserveConfig;
    use granvdf_langevin::scheme::SchemeKind;

    /// A 2D Coulomb-Langevin ensemble with known gamma and D, its paths recorded every `every`
    /// steps, fed through the estimators in 20 blocks of trajectories.
    fn measure(gamma: f64, noise: f64, dt: f64, every: usize) -> VelocitySpaceReport {
        let particles = 400;
        let cfg = EnsembleConfig {
            dim: 2,
            gamma,
            noise,
            dt,
            particles,
            steps: 20 * every * 100,
            burn_in: 0,
            seed: 3,
            init: Init::Stationary,
            observe: ObserveConfig {
                paths: particles,
                path_every: every,
                hist_bins: 8,
                ..Default::default()
            },
            ..Default::default()
        };
        let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
        let mut vs = VelocitySpace::new(0.0);
        for p in &out.paths {
            let v: Vec<V3> = p.u.iter().map(|u| V3::new(u[0], u[1], 0.0)).collect();
            for k in 1..v.len() {
                vs.add(
                    p.index % 20,
                    &v[k - 1..k],
                    &v[k..k + 1],
                    p.t[k] - p.t[k - 1],
                )
                .unwrap();
            }
        }
        vs.report().unwrap()
    }

    #[test]
    fn a_coulomb_langevin_ensemble_gives_back_its_gamma_and_noise() {
        // lag 0.01 tau: the increments' bias is O(lag) (a 1 % level), far below 4 SE here
        let (gamma, noise) = (1.5, 0.8);
        let tau_model = noise / (gamma * gamma);
        let r = measure(gamma, noise, 0.001 * tau_model, 10);
        assert!(
            (r.lag_over_tau_model - 0.01).abs() < 0.002,
            "{}",
            r.lag_over_tau_model
        );
        assert!(
            (r.gamma_eff - gamma).abs() < 4.0 * r.gamma_eff_err + 0.02 * gamma,
            "gamma_eff {} ± {}",
            r.gamma_eff,
            r.gamma_eff_err
        );
        assert!(
            (r.noise_v - noise).abs() < 4.0 * r.noise_v_err + 0.02 * noise,
            "D_v {} ± {}",
            r.noise_v,
            r.noise_v_err
        );
        // the model's own <v_x^2> = 3 (D/gamma)^2 from the estimates, against the ensemble's
        let exact = 3.0 * (noise / gamma).powi(2);
        assert!(
            (r.var_measured / exact - 1.0).abs() < 0.05,
            "{} vs {exact}",
            r.var_measured
        );
        assert!(
            (r.var_predicted / r.var_measured - 1.0).abs()
                < 4.0 * r.var_predicted_err / r.var_measured + 0.05
        );
    }

    #[test]
    fn frames_at_another_lag_are_refused() {
        let mut vs = VelocitySpace::new(0.0);
        let v = [V3::new(1.0, 0.0, 0.0)];
        vs.add(0, &v, &v, 0.1).unwrap();
        assert!(vs.add(0, &v, &v, 0.2).is_err());
    }
}
