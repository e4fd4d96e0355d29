//! A speed model with a resting state: a moving particle follows a [`SpeedModel`] (drift a(s),
//! noise D(s)) and stops (u = 0) at a rate kappa(s) that depends on its speed; a resting one is
//! launched at a rate lambda to a speed drawn from a given law, in a uniform direction. This is
//! the two-state picture of a bed whose spheres come to rest on the floor and are kicked back
//! into motion by collisions or the lid: rest is an atom at u = 0 that no diffusion in u holds.
//!
//! Exact checks (tests below): with a constant kappa the share of time at rest is
//! kappa / (kappa + lambda) whatever the moving dynamics; and when the launch speeds are drawn
//! from the moving model's own stationary law, stopping at a constant rate removes particles
//! independently of their speed and puts them back with that law, so the moving ones keep it.
//!
//! ```
//! use granvdf_langevin::markov_paths::VelocityModel;
//! use granvdf_langevin::speed_model::SpeedModel;
//! use granvdf_langevin::rest_model::RestingModel;
//! let moving = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.5, 0.5]).unwrap();
//! let m = RestingModel::new(moving, vec![0.0, 1.0], vec![0.5, 0.5], 1.5, vec![1.0]).unwrap();
//! let got = m.moments(0.01, 2048, 2000, 4000, 10, 0.0, 3).unwrap();
//! // 0.5 / (0.5 + 1.5) as dt -> 0; 0.2509 for the chain of steps of 0.01
//! assert!((got.at_rest.0 - 0.2509).abs() < 5.0 * got.at_rest.1);
//! ```

use crate::error::{check_positive, check_range, LangevinError};
use crate::rng::Xoshiro256pp;
use crate::speed_model::SpeedModel;

/// The moving model, the stopping rate by speed, and the launches.
#[derive(Clone, Debug, PartialEq)]
pub struct RestingModel {
    pub moving: SpeedModel,
    /// kappa(s) >= 0 tabulated at increasing speeds (linear between, constant beyond), 1/\[t\].
    pub stop_speeds: Vec<f64>,
    pub stop_rate: Vec<f64>,
    /// lambda > 0, launches per unit time at rest, 1/\[t\].
    pub launch_rate: f64,
    /// The launch speeds, a sample drawn from uniformly (\[u\], > 0).
    pub launch_speeds: Vec<f64>,
}

/// What an ensemble of the model measured: the share of samples at or below `rest_speed` (the
/// resting ones and the moving ones passing by), <s^2>, <s^4>, and <s^2>, <s^4> of the samples
/// above it; each with its error over chunks of trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct RestingSample {
    pub at_rest: (f64, f64),
    pub mean_s2: (f64, f64),
    pub mean_s4: (f64, f64),
    pub moving_s2: (f64, f64),
    pub moving_s4: (f64, f64),
    pub samples: u64,
}

impl RestingSample {
    /// Temperature <s^2>/d and component flatness 3 d <s^4> / ((d + 2) <s^2>^2) of all samples
    /// and of the moving ones (an isotropic law stays isotropic when its speed is cut).
    pub fn temperature_and_flatness(&self, dim: usize) -> [f64; 3] {
        let d = dim as f64;
        let k = |s2: f64, s4: f64| 3.0 * d * s4 / ((d + 2.0) * s2 * s2);
        [
            self.mean_s2.0 / d,
            k(self.mean_s2.0, self.mean_s4.0),
            k(self.moving_s2.0, self.moving_s4.0),
        ]
    }
}

impl RestingModel {
    /// A model from its parts, each checked (the error names the field).
    pub fn new(
        moving: SpeedModel,
        stop_speeds: Vec<f64>,
        stop_rate: Vec<f64>,
        launch_rate: f64,
        launch_speeds: Vec<f64>,
    ) -> Result<Self, LangevinError> {
        if stop_speeds.is_empty() || stop_speeds.len() != stop_rate.len() {
            return Err(LangevinError::Incompatible(format!(
                "a stopping-rate table needs at least one row and as many rates as speeds ({} speeds, {} rates)",
                stop_speeds.len(),
                stop_rate.len()
            )));
        }
        if stop_speeds.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(LangevinError::Incompatible(
                "stop_speeds must increase strictly".into(),
            ));
        }
        for &k in &stop_rate {
            check_range("stop_rate", k, 0.0, f64::MAX, "finite and >= 0")?;
        }
        check_positive("launch_rate", launch_rate)?;
        if launch_speeds.is_empty() {
            return Err(LangevinError::Incompatible(
                "launch_speeds: at least one launch speed is needed".into(),
            ));
        }
        for &s in &launch_speeds {
            check_positive("launch_speeds", s)?;
        }
        Ok(RestingModel {
            moving,
            stop_speeds,
            stop_rate,
            launch_rate,
            launch_speeds,
        })
    }

    /// kappa(s), linear between the table's speeds, constant beyond its ends.
    pub fn stop_rate_at(&self, s: f64) -> f64 {
        crate::speed_model::interp(&self.stop_speeds, &self.stop_rate, s)
    }

    /// One step of `dt`: a resting particle is launched with probability 1 - exp(-lambda dt);
    /// a moving one takes the moving model's Euler-Maruyama step, then stops with probability
    /// 1 - exp(-kappa(s) dt).
    fn advance(&self, u: &mut [f64; 3], resting: &mut bool, dt: f64, rng: &mut Xoshiro256pp) {
        let d = self.moving.dim;
        if *resting {
            if rng.uniform() < 1.0 - (-self.launch_rate * dt).exp() {
                let i = ((rng.uniform() * self.launch_speeds.len() as f64) as usize)
                    .min(self.launch_speeds.len() - 1);
                let s0 = self.launch_speeds[i];
                let (g, norm) = crate::normal::gaussian_direction(d, rng);
                *u = g;
                u.iter_mut().take(d).for_each(|x| *x *= s0 / norm);
                *resting = false;
            }
            return;
        }
        self.moving.step(u, dt, rng);
        let s = u[..d].iter().map(|x| x * x).sum::<f64>().sqrt();
        if rng.uniform() < 1.0 - (-self.stop_rate_at(s) * dt).exp() {
            *u = [0.0; 3];
            *resting = true;
        }
    }
}

impl crate::markov_paths::VelocityModel for RestingModel {
    /// The velocity and whether the particle rests.
    type State = ([f64; 3], bool);
    fn speed_model(&self) -> &SpeedModel {
        &self.moving
    }
    fn begin(&self, u: [f64; 3]) -> Self::State {
        (u, false)
    }
    fn step(&self, (u, resting): &mut Self::State, dt: f64, rng: &mut Xoshiro256pp) {
        self.advance(u, resting, dt, rng)
    }
    fn velocity(s: &Self::State) -> [f64; 3] {
        s.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::markov_paths::VelocityModel;

    /// Constant stopping rate kappa: the share at rest (speed 0 exactly, rest_speed 0) is that
    /// of the two-state chain the steps make, p_s / (p_s + p_l) with p_s = 1 - exp(-kappa dt),
    /// p_l = 1 - exp(-lambda dt) (kappa / (kappa + lambda) as dt -> 0), within 4 errors, whatever
    /// the moving dynamics and launches.
    #[test]
    fn a_constant_stopping_rate_rests_its_share_of_the_time() {
        let moving = SpeedModel::new(2, vec![0.0, 2.0], vec![-0.5, -2.0], vec![0.4, 0.8]).unwrap();
        for (kappa, lambda) in [(0.3, 1.0), (2.0, 0.5)] {
            let m = RestingModel::new(
                moving.clone(),
                vec![0.0],
                vec![kappa],
                lambda,
                vec![0.3, 1.2],
            )
            .unwrap();
            let dt = 0.01;
            let got = m.moments(dt, 2048, 3000, 20_000, 20, 0.0, 5).unwrap();
            let (ps, pl) = (1.0 - (-kappa * dt).exp(), 1.0 - (-lambda * dt).exp());
            let want = ps / (ps + pl);
            assert!(
                (got.at_rest.0 - want).abs() < 4.0 * got.at_rest.1,
                "kappa {kappa}, lambda {lambda}: {:?}, want {want}",
                got.at_rest
            );
        }
    }

    /// Launches drawn from the moving model's own stationary law and a constant kappa: the
    /// moving particles keep that law, so their <s^2> and <s^4> meet those of the moving model's
    /// own ensemble at the same dt (the same Euler step bias) within 4 combined errors.
    #[test]
    fn launches_from_the_moving_law_keep_the_moving_law() {
        let moving = SpeedModel::new(2, vec![0.0, 1.0], vec![-1.0, -1.0], vec![0.5, 0.5]).unwrap();
        let law = moving.stationary(30.0, 30_000);
        // 4000 launch speeds at the law's quantiles
        let launch: Vec<f64> = (0..4000)
            .map(|i| {
                let q = (i as f64 + 0.5) / 4000.0;
                let k = law
                    .cdf
                    .partition_point(|&c| c < q)
                    .clamp(1, law.s.len() - 1);
                law.s[k]
            })
            .collect();
        let dt = 0.005;
        let m = RestingModel::new(moving.clone(), vec![0.0], vec![0.7], 1.3, launch).unwrap();
        let got = m.moments(dt, 2048, 2000, 20_000, 20, 0.0, 9).unwrap();
        let plain = moving
            .simulate(&crate::speed_model::SpeedRun {
                dt,
                particles: 2048,
                burn_in: 2000,
                steps: 20_000,
                sample_every: 20,
                bins: 10,
                s_max: 5.0,
                seed: 4,
            })
            .unwrap();
        let near = |x: (f64, f64), y: (f64, f64)| (x.0 - y.0).abs() < 4.0 * x.1.hypot(y.1);
        assert!(
            near(got.moving_s2, plain.mean_s2),
            "{:?} against {:?}",
            got.moving_s2,
            plain.mean_s2
        );
        assert!(
            near(got.moving_s4, plain.mean_s4),
            "{:?} against {:?}",
            got.moving_s4,
            plain.mean_s4
        );
        // and the share at rest is the chain's p_s / (p_s + p_l) (0.35 as dt -> 0)
        let (ps, pl) = (1.0 - (-0.7 * dt).exp(), 1.0 - (-1.3 * dt).exp());
        let want = ps / (ps + pl);
        assert!(
            (got.at_rest.0 - want).abs() < 4.0 * got.at_rest.1,
            "{:?}",
            got.at_rest
        );
    }
}
