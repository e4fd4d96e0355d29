//! A speed model with kicks by speed: between kicks a particle follows a [`SpeedModel`] (drift
//! a(s), noise D(s)); it is kicked at a rate lambda(s) of its speed bin, by a jump whose size is
//! drawn from the sizes measured in that bin, in a direction whose mean cosine with the velocity
//! is the bin's `along` (a share |along| of the kicks exactly along sign(along) u/|u|, the rest in
//! a uniform direction). This is the jump kernel a bed's kicks by speed give
//! (`granvdf::infer::jumps`), in place of isotropic kicks of one rate and one size.
//!
//! Its first two Kramers-Moyal coefficients are the continuous part's plus the kicks': along the
//! velocity a(s) + lambda <|J|> along, and lambda <|J|^2> on top of the 2 d D(s) of |du|^2 per
//! unit time. Exact checks (tests below): one step from a given velocity has the mean push along
//! it and the mean |du|^2 of those sums with the step's kick probability 1 - exp(-lambda dt); and
//! kicks small and frequent enough are the diffusion they add, lambda <|J|^2> / (2 d) per
//! component, so the stationary law is the speed model's with that noise. The step's bias is
//! first order in dt: an Ornstein-Uhlenbeck velocity with isotropic kicks (exact <s^2> 1.025)
//! gives 1.0413 ± 0.0032 at dt = 0.04 (a relaxation time of 1) and 1.0365 ± 0.0024 at 0.02, and
//! the Richardson pair 2 m(dt/2) - m(dt) 1.032 ± 0.006; `infer` steps it at a twentieth of the
//! dump interval (0.0025), a bias near 0.1 %.
//!
//! ```
//! use granvdf_langevin::jump_model::JumpModel;
//! use granvdf_langevin::markov_paths::VelocityModel;
//! use granvdf_langevin::speed_model::SpeedModel;
//! let between = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.3, 0.3]).unwrap();
//! // one bin: kicks at rate 2 of size 0.5, three in five braking along -u/|u|
//! let m = JumpModel::new(between, vec![0.0, 10.0], vec![2.0], vec![vec![0.5]], vec![-0.6]).unwrap();
//! let got = m.moments(0.005, 1024, 2000, 4000, 10, 0.0, 1).unwrap();
//! assert!(got.mean_s2.0 > 0.0);
//! ```

use crate::error::{check_range, LangevinError};
use crate::rng::Xoshiro256pp;
use crate::speed_model::SpeedModel;

/// The bin of speed s among the bins of `edges` (at least 2, increasing): the nearest bin
/// outside them.
pub fn bin_of(edges: &[f64], s: f64) -> usize {
    edges
        .partition_point(|&e| e <= s)
        .saturating_sub(1)
        .min(edges.len() - 2)
}

/// The motion between kicks and the kick kernel by speed bin.
#[derive(Clone, Debug, PartialEq)]
pub struct JumpModel {
    pub between: SpeedModel,
    /// Speed bin edges, increasing, >= 0, \[u\]; below the first and above the last the nearest
    /// bin holds.
    pub edges: Vec<f64>,
    /// lambda per bin, >= 0, 1/\[t\].
    pub rate: Vec<f64>,
    /// The kick sizes |J| of each bin, drawn from uniformly (> 0; at least one where the rate
    /// is not 0), \[u\].
    pub sizes: Vec<Vec<f64>>,
    /// The mean cosine of the kick with the velocity per bin, in [-1, 1].
    pub along: Vec<f64>,
}

impl JumpModel {
    /// A model from its parts, each checked (the error names the field and the bin).
    ///
    /// ```
    /// use granvdf_langevin::jump_model::JumpModel;
    /// use granvdf_langevin::speed_model::SpeedModel;
    /// let between = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.3, 0.3]).unwrap();
    /// let e = JumpModel::new(between, vec![0.0, 1.0], vec![1.0], vec![vec![0.2]], vec![1.5]);
    /// assert!(e.unwrap_err().to_string().contains("along"));
    /// ```
    pub fn new(
        between: SpeedModel,
        edges: Vec<f64>,
        rate: Vec<f64>,
        sizes: Vec<Vec<f64>>,
        along: Vec<f64>,
    ) -> Result<Self, LangevinError> {
        let nb = edges.len().saturating_sub(1);
        if nb == 0 || rate.len() != nb || sizes.len() != nb || along.len() != nb {
            return Err(LangevinError::Incompatible(format!(
                "a kick kernel needs at least 2 edges and one rate, size list and along per bin ({} edges, {} rates, {} size lists, {} alongs)",
                edges.len(),
                rate.len(),
                sizes.len(),
                along.len()
            )));
        }
        if edges.windows(2).any(|w| !(w[1] > w[0])) || !(edges[0] >= 0.0) {
            return Err(LangevinError::Incompatible(
                "kick edges must be >= 0 and increase strictly".into(),
            ));
        }
        for b in 0..nb {
            check_range("kick rate", rate[b], 0.0, f64::MAX, "finite and >= 0")?;
            check_range("kick along", along[b], -1.0, 1.0, "in [-1, 1]")?;
            if rate[b] > 0.0 && sizes[b].is_empty() {
                return Err(LangevinError::Incompatible(format!(
                    "kick sizes: bin {b} has rate {} but no sizes to draw from",
                    rate[b]
                )));
            }
            for &x in &sizes[b] {
                check_range(
                    "kick sizes",
                    x,
                    f64::MIN_POSITIVE,
                    f64::MAX,
                    "> 0 and finite",
                )?;
            }
        }
        Ok(JumpModel {
            between,
            edges,
            rate,
            sizes,
            along,
        })
    }

    /// The kick bin of speed s (the nearest bin outside the edges).
    fn bin(&self, s: f64) -> usize {
        bin_of(&self.edges, s)
    }
}

impl crate::markov_paths::VelocityModel for JumpModel {
    type State = [f64; 3];
    fn speed_model(&self) -> &SpeedModel {
        &self.between
    }
    fn begin(&self, u: [f64; 3]) -> Self::State {
        u
    }
    /// One step of `dt`: the motion between kicks (Euler-Maruyama), then a kick with probability
    /// 1 - exp(-lambda dt), lambda, its size and direction those of the speed at the step's start.
    fn step(&self, u: &mut [f64; 3], dt: f64, rng: &mut Xoshiro256pp) {
        let d = self.between.dim;
        let s0 = u[..d].iter().map(|x| x * x).sum::<f64>().sqrt();
        let e = if s0 > 0.0 {
            [u[0] / s0, u[1] / s0, u[2] / s0]
        } else {
            [0.0; 3]
        };
        let b = self.bin(s0);
        self.between.step(u, dt, rng);
        let lambda = self.rate[b];
        if lambda <= 0.0 || rng.uniform() >= 1.0 - (-lambda * dt).exp() {
            return;
        }
        let sizes = &self.sizes[b];
        let size = sizes[((rng.uniform() * sizes.len() as f64) as usize).min(sizes.len() - 1)];
        let along = self.along[b];
        let mut dir = [0.0f64; 3];
        if s0 > 0.0 && rng.uniform() < along.abs() {
            let sign = along.signum();
            dir.iter_mut().zip(&e).for_each(|(x, y)| *x = sign * y);
        } else {
            let (g, norm) = crate::normal::gaussian_direction(d, rng);
            dir = g;
            dir.iter_mut().take(d).for_each(|x| *x /= norm);
        }
        for (x, y) in u.iter_mut().zip(&dir).take(d) {
            *x += size * y;
        }
    }
    fn velocity(s: &Self::State) -> [f64; 3] {
        *s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::markov_paths::{paths, Schedule, VelocityModel};

    /// One step of dt from u0 = (s0, 0) in 2D with no drift: du = sqrt(2 D dt) xi + J, so
    /// <du . e> = p along <|J|> and <|du|^2> = 4 D dt + p <|J|^2>, p = 1 - exp(-lambda dt), the
    /// kernel being that of the bin s0 falls in; both within 4 standard errors of the sample.
    #[test]
    fn one_step_has_the_push_and_the_spread_of_its_kicks() {
        let between = SpeedModel::new(2, vec![0.0, 5.0], vec![0.0, 0.0], vec![0.1, 0.1]).unwrap();
        let sizes = vec![vec![0.2, 0.5, 1.1], vec![0.3, 0.9]];
        let m = JumpModel::new(
            between,
            vec![0.0, 1.0, 3.0],
            vec![0.5, 2.5],
            sizes.clone(),
            vec![0.2, -0.7],
        )
        .unwrap();
        let (dt, n, d_noise) = (0.1, 200_000, 0.1);
        for (s0, b) in [(0.6, 0), (2.0, 1)] {
            let at = Schedule {
                burn_in: 0,
                every: 1,
                frames: 2,
                particles: n,
                seed: 11 + b as u64,
            };
            let v = paths(
                2,
                &at,
                |_| [s0, 0.0, 0.0],
                |u, rng| m.step(u, dt, rng),
                |u| *u,
                dt,
            )
            .unwrap();
            let (mut push, mut spread) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for i in 0..n {
                let (dx, dy) = (v[(n + i) * 2] - v[i * 2], v[(n + i) * 2 + 1] - v[i * 2 + 1]);
                push.push(dx);
                spread.push(dx * dx + dy * dy);
            }
            let mean_se = |x: &[f64]| {
                let m = x.iter().sum::<f64>() / x.len() as f64;
                let var = x.iter().map(|y| (y - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64;
                (m, (var / x.len() as f64).sqrt())
            };
            let p = 1.0 - (-m.rate[b] * dt).exp();
            let k = sizes[b].len() as f64;
            let (j1, j2) = (
                sizes[b].iter().sum::<f64>() / k,
                sizes[b].iter().map(|x| x * x).sum::<f64>() / k,
            );
            let (got, se) = mean_se(&push);
            let want = p * m.along[b] * j1;
            assert!(
                (got - want).abs() < 4.0 * se,
                "bin {b}: push {got} ± {se}, want {want}"
            );
            let (got, se) = mean_se(&spread);
            let want = 4.0 * d_noise * dt + p * j2;
            assert!(
                (got - want).abs() < 4.0 * se,
                "bin {b}: |du|^2 {got} ± {se}, want {want}"
            );
        }
    }

    /// Kicks of 0.02 at rate 500 in every direction add lambda <J^2> / (2 d) = 0.05 to the
    /// noise: with Coulomb friction gamma = 1 and D = 0.45 between kicks, the stationary <s^2>
    /// and <s^4> are those of the speed model with D = 0.5 at the same step (its Euler bias
    /// shared), within 4 combined errors.
    #[test]
    fn small_frequent_kicks_are_the_diffusion_they_add() {
        let between =
            SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.45, 0.45]).unwrap();
        let kicked = JumpModel::new(
            between,
            vec![0.0, 1.0],
            vec![500.0],
            vec![vec![0.02]],
            vec![0.0],
        )
        .unwrap();
        let plain = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.5, 0.5]).unwrap();
        let dt = 0.001;
        let got = kicked.moments(dt, 2048, 4000, 16_000, 40, 0.0, 3).unwrap();
        let want = plain
            .simulate(&crate::speed_model::SpeedRun {
                dt,
                particles: 2048,
                burn_in: 4000,
                steps: 16_000,
                sample_every: 40,
                bins: 10,
                s_max: 5.0,
                seed: 8,
            })
            .unwrap();
        let near = |x: (f64, f64), y: (f64, f64)| (x.0 - y.0).abs() < 4.0 * x.1.hypot(y.1);
        assert!(
            near(got.mean_s2, want.mean_s2),
            "{:?} against {:?}",
            got.mean_s2,
            want.mean_s2
        );
        assert!(
            near(got.mean_s4, want.mean_s4),
            "{:?} against {:?}",
            got.mean_s4,
            want.mean_s4
        );
        // and the law is not that of the noise between kicks alone (6 D^2 = 1.215 against 1.5)
        assert!(got.mean_s2.0 > 1.4, "{:?}", got.mean_s2);
    }

    /// The step bias: an Ornstein-Uhlenbeck velocity (a(s) = -s, D = 0.2) kicked at rate 0.5 by
    /// 1 or 2 in every direction has the exact stationary <s^2> = d (D + lambda <J^2> / (2 d)) / k
    /// = 1.025 in 2D, whatever the kicks' sizes. The steps give (2 d D + p <J^2> / dt) /
    /// (2 k - k^2 dt) with p = 1 - exp(-lambda dt): 1.4 % high at dt = 0.04 and 0.7 % at 0.02, first
    /// order; the pair is measured, its ratio is about a half, and the Richardson value
    /// 2 m(dt/2) - m(dt) meets the exact one within 4 errors.
    #[test]
    fn the_step_bias_is_first_order_and_richardson_removes_it() {
        let between = SpeedModel::new(2, vec![0.0, 4.0], vec![0.0, -4.0], vec![0.2, 0.2]).unwrap();
        let m = JumpModel::new(
            between,
            vec![0.0, 10.0],
            vec![0.5],
            vec![vec![1.0, 2.0]],
            vec![0.0],
        )
        .unwrap();
        let exact = 2.0 * (0.2 + 0.5 * 2.5 / 4.0);
        let at = |dt: f64| {
            let every = (0.1 / dt).round() as usize;
            m.moments(
                dt,
                4096,
                (10.0 / dt) as usize,
                (40.0 / dt) as usize,
                every,
                0.0,
                21,
            )
            .unwrap()
            .mean_s2
        };
        let (coarse, fine) = (at(0.04), at(0.02));
        let (bc, bf) = (coarse.0 - exact, fine.0 - exact);
        assert!(bc > 4.0 * coarse.1, "a bias to measure at 0.04: {coarse:?}");
        assert!(
            (bf - 0.5 * bc).abs() < 4.0 * fine.1.hypot(0.5 * coarse.1),
            "first order: {bc} at 0.04, {bf} at 0.02"
        );
        let rich = 2.0 * fine.0 - coarse.0;
        let err = (4.0 * fine.1 * fine.1 + coarse.1 * coarse.1).sqrt();
        assert!(
            (rich - exact).abs() < 4.0 * err,
            "Richardson {rich} ± {err}, exact {exact}"
        );
    }
}
