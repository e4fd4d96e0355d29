//! Horizontal mean-squared displacement from a reference time t0, and the diffusion coefficient
//! from <|r(t) - r(t0)|^2> = 4 D (t - t0): per sphere, the weighted slope through the origin over
//! the later part of the window (weights 1/tau^2, as the variance of |dr|^2 grows like tau^2),
//! then the mean over spheres with its standard error.

use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::DemError;
use granvdf_dem::{Real, V3};

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Msd {
    /// Slopes are fitted for tau >= this (time units).
    pub tau_fit_min: Real,
    pub t0: Option<Real>,
    r0: Vec<(Real, Real)>,
    /// Per sphere: sum over fit samples of |dr|^2 / tau.
    acc: Vec<Real>,
    fit_samples: u64,
    /// (tau, MSD) at every sample.
    pub curve: Vec<(Real, Real)>,
}

/// D and its standard error from the per-sphere slopes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diffusion {
    pub d: Real,
    pub err: Real,
}

impl Msd {
    pub fn new(tau_fit_min: Real) -> Self {
        Msd {
            tau_fit_min,
            ..Default::default()
        }
    }

    /// Records positions `x` (in sphere id order) at time t >= the window start.
    pub fn sample(&mut self, t: Real, x: &[V3]) {
        let Some(t0) = self.t0 else {
            self.t0 = Some(t);
            self.r0 = x.iter().map(|p| (p.x, p.y)).collect();
            self.acc = vec![0.0; x.len()];
            self.curve.push((0.0, 0.0));
            return;
        };
        let tau = t - t0;
        let mut sum = 0.0;
        let fit = tau >= self.tau_fit_min && tau > 0.0;
        for (k, p) in x.iter().enumerate() {
            let d2 = (p.x - self.r0[k].0).powi(2) + (p.y - self.r0[k].1).powi(2);
            sum += d2;
            if fit {
                self.acc[k] += d2 / tau;
            }
        }
        if fit {
            self.fit_samples += 1;
        }
        self.curve.push((tau, sum / x.len() as Real));
    }

    /// D = mean over spheres of their slopes / 4, with the standard error of that mean.
    pub fn diffusion(&self) -> Option<Diffusion> {
        if self.fit_samples == 0 || self.acc.len() < 2 {
            return None;
        }
        let n = self.acc.len() as Real;
        let di: Vec<Real> = self
            .acc
            .iter()
            .map(|a| a / (4.0 * self.fit_samples as Real))
            .collect();
        let d = di.iter().sum::<Real>() / n;
        let var = di.iter().map(|x| (x - d).powi(2)).sum::<Real>() / (n - 1.0);
        Some(Diffusion {
            d,
            err: (var / n).sqrt(),
        })
    }

    pub fn save(&self, w: &mut Writer) {
        w.f64(self.t0.unwrap_or(Real::NAN));
        w.u64(self.r0.len() as u64);
        for (k, r) in self.r0.iter().enumerate() {
            w.f64(r.0);
            w.f64(r.1);
            w.f64(self.acc[k]);
        }
        w.u64(self.fit_samples);
        w.u64(self.curve.len() as u64);
        for &(a, b) in &self.curve {
            w.f64(a);
            w.f64(b);
        }
    }

    pub fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        let t0 = r.f64()?;
        self.t0 = (!t0.is_nan()).then_some(t0);
        let n = r.count(24)?;
        self.r0.clear();
        self.acc.clear();
        for _ in 0..n {
            self.r0.push((r.f64()?, r.f64()?));
            self.acc.push(r.f64()?);
        }
        self.fit_samples = r.u64()?;
        let m = r.count(16)?;
        self.curve.clear();
        for _ in 0..m {
            self.curve.push((r.f64()?, r.f64()?));
        }
        Ok(())
    }
}

impl Msd {
    /// Writes msd.csv into `dir`.
    pub fn write_csv(&self, dir: &std::path::Path) -> Result<(), DemError> {
        use crate::output::run_folder::{write_table, MsdRow};
        let rows: Vec<MsdRow> = self
            .curve
            .iter()
            .map(|&(tau, msd)| MsdRow { tau, msd })
            .collect();
        write_table(dir, &rows)
    }
}

/// The MSD of the window's frames.
impl super::FrameObserver for Msd {
    fn frame(&mut self, f: &super::Frame) -> Result<(), DemError> {
        if f.window_block.is_some() {
            self.sample(f.t, f.x);
        }
        Ok(())
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        Msd::save(self, w);
        Ok(())
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        Msd::restore(self, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn random_walks_give_their_diffusion_coefficient_within_the_standard_error() {
        let (n, d, dt): (usize, f64, f64) = (2000, 0.37, 0.05);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(5);
        let g = Normal::new(0.0, (2.0 * d * dt).sqrt()).unwrap();
        let mut x = vec![V3::ZERO; n];
        let mut m = Msd::new(1.0);
        for k in 0..400 {
            if k > 0 {
                for p in x.iter_mut() {
                    p.x += g.sample(&mut rng);
                    p.y += g.sample(&mut rng);
                }
            }
            m.sample(k as Real * dt, &x);
        }
        let r = m.diffusion().unwrap();
        assert!(
            (r.d - d).abs() < 4.0 * r.err,
            "D = {} +- {} vs {d}",
            r.d,
            r.err
        );
        assert!(r.err < 0.05 * d);
        // MSD grows linearly: 4 D tau at the end within 5 %
        let &(tau, msd) = m.curve.last().unwrap();
        assert!((msd / (4.0 * d * tau) - 1.0).abs() < 0.05);
    }

    #[test]
    fn ballistic_motion_gives_msd_growing_as_tau_squared() {
        let n = 100;
        let v: Vec<(Real, Real)> = (0..n)
            .map(|k| ((k as Real * 0.7).cos(), (k as Real * 0.7).sin()))
            .collect();
        let mut m = Msd::new(0.0);
        for k in 0..50 {
            let t = k as Real * 0.1;
            let x: Vec<V3> = v.iter().map(|&(a, b)| V3::new(a * t, b * t, 0.0)).collect();
            m.sample(t, &x);
        }
        for &(tau, msd) in &m.curve[1..] {
            assert!(
                (msd - tau * tau).abs() < 1e-12 * (1.0 + tau * tau),
                "{tau} {msd}"
            );
        }
    }
}
