//! The drift and diffusion of the Fokker-Planck equation dP/dt = -div(a(u) P) + D lap P, and the
//! mean drift along a grid edge that the Scharfetter-Gummel flux needs.
//!
//! The Coulomb-friction Langevin equation has a(u) = -gamma u/|u| (+ a constant external
//! acceleration -grad Phi / m). Both parts are gradients, a = -grad V with V = gamma |u| - g . u,
//! and the smoothed friction -gamma tanh(|u|/eps) u/|u| has V = gamma eps ln cosh(|u|/eps).

use super::grid::out_of_range;
use crate::LangevinError;
use std::sync::Arc;

/// A user drift field a(u) in the plane, acceleration in g (u in sqrt(g d)).
pub type DriftFn = Arc<dyn Fn([f64; 2]) -> [f64; 2] + Send + Sync>;

/// A noise strength D(s) > 0 that depends on the speed s = |u| (Ito form: the equation is
/// dP/dt = -div(a P) + lap(D P)), in g^2 sqrt(d/g).
pub type SpeedFn = Arc<dyn Fn(f64) -> f64 + Send + Sync>;

/// The friction part of the drift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction {
    /// No friction.
    None,
    /// Coulomb (dry) friction -gamma u/|u|, gamma > 0 in g.
    Coulomb { gamma: f64 },
    /// Smoothed friction -gamma tanh(|u|/eps) u/|u|, eps > 0 in sqrt(g d).
    Smoothed { gamma: f64, eps: f64 },
}

impl Friction {
    /// The friction potential V(|u|) in g sqrt(g d) (zero at u = 0), with a(u) = -grad V.
    ///
    /// ```
    /// use granvdf_langevin::fp::Friction;
    /// assert_eq!(Friction::Coulomb { gamma: 2.0 }.potential(3.0), 6.0);
    /// let s = Friction::Smoothed { gamma: 1.0, eps: 1e-3 };
    /// assert!((s.potential(1e3) - (1e3 - 1e-3 * std::f64::consts::LN_2)).abs() < 1e-9);
    /// ```
    pub fn potential(&self, speed: f64) -> f64 {
        match *self {
            Friction::None => 0.0,
            Friction::Coulomb { gamma } => gamma * speed,
            Friction::Smoothed { gamma, eps } => {
                // ln cosh z = z + ln(1 + e^{-2z}) - ln 2, no overflow at large z
                let z = speed / eps;
                gamma * eps * (z + (-2.0 * z).exp().ln_1p() - std::f64::consts::LN_2)
            }
        }
    }

    /// The magnitude of the friction deceleration at speed |u| (the drift is minus this along u/|u|).
    pub fn magnitude(&self, speed: f64) -> f64 {
        match *self {
            Friction::None => 0.0,
            Friction::Coulomb { gamma } => gamma,
            Friction::Smoothed { gamma, eps } => gamma * (speed / eps).tanh(),
        }
    }
}

/// How the drift component along an edge is reduced to the one constant the SG flux is exact for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum EdgeRule {
    /// The mean of a . t over the edge: -(V(b) - V(a)) / h for the friction and the external parts
    /// (exact), 3-point Gauss-Legendre for a user field. With it the discrete steady state of a
    /// gradient drift is exactly exp(-V/D) at the nodes (discrete detailed balance) on every grid.
    #[default]
    EdgeMean,
    /// a . t at the edge midpoint (the textbook SG choice); second order for a smooth drift.
    Midpoint,
}

/// Drift, diffusion and edge rule of one Fokker-Planck problem.
#[derive(Clone)]
pub struct FpModel {
    /// The friction part of the drift.
    pub friction: Friction,
    /// Constant external acceleration (-grad Phi / m) in g, (x, y).
    pub external: [f64; 2],
    /// An extra user drift field, added to the rest.
    pub field: Option<DriftFn>,
    /// Diffusion coefficient D per axis, (x, y), in g^2 sqrt(d/g) (velocity-space noise strength).
    pub diffusion: [f64; 2],
    /// A noise strength that depends on the speed, D(|u|), replacing `diffusion` (line and
    /// radial grids only): the SG flux then carries D P, exact for a constant a/D per edge.
    pub speed_noise: Option<SpeedFn>,
    /// The reduction of the drift along an edge.
    pub rule: EdgeRule,
}

impl std::fmt::Debug for FpModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FpModel")
            .field("friction", &self.friction)
            .field("external", &self.external)
            .field("field", &self.field.as_ref().map(|_| "closure"))
            .field("diffusion", &self.diffusion)
            .field("speed_noise", &self.speed_noise.as_ref().map(|_| "closure"))
            .field("rule", &self.rule)
            .finish()
    }
}

/// Gauss-Legendre nodes and weights on [0, 1], 5 points (Abramowitz & Stegun 25.4.29).
pub(crate) const GAUSS5: [(f64, f64); 5] = [
    (0.046_910_077_030_668_0, 0.118_463_442_528_094_5),
    (0.230_765_344_947_158_45, 0.239_314_335_249_683_2),
    (0.5, 0.284_444_444_444_444_45),
    (0.769_234_655_052_841_5, 0.239_314_335_249_683_2),
    (0.953_089_922_969_332, 0.118_463_442_528_094_5),
];

/// Gauss-Legendre nodes and weights on [0, 1], 3 points (Abramowitz & Stegun 25.4.29).
const GAUSS3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_31, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

impl FpModel {
    /// The Coulomb-friction model: a = -gamma u/|u|, isotropic D (`noise`).
    ///
    /// ```
    /// use granvdf_langevin::fp::FpModel;
    /// let m = FpModel::coulomb(1.0, 0.5).unwrap();
    /// assert_eq!(m.diffusion, [0.5, 0.5]);
    /// assert!(FpModel::coulomb(-1.0, 0.5).is_err());
    /// ```
    pub fn coulomb(gamma: f64, noise: f64) -> Result<Self, LangevinError> {
        Self::with_friction(Friction::Coulomb { gamma }, noise)
    }

    /// Any friction with isotropic D; validated.
    pub fn with_friction(friction: Friction, noise: f64) -> Result<Self, LangevinError> {
        let m = FpModel {
            friction,
            external: [0.0; 2],
            field: None,
            diffusion: [noise; 2],
            speed_noise: None,
            rule: EdgeRule::default(),
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks gamma > 0, eps > 0, D > 0 and everything finite.
    pub fn validate(&self) -> Result<(), LangevinError> {
        let pos = |field: &'static str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(out_of_range(field, v, "finite and > 0"))
            }
        };
        match self.friction {
            Friction::None => {}
            Friction::Coulomb { gamma } => pos("gamma", gamma)?,
            Friction::Smoothed { gamma, eps } => {
                pos("gamma", gamma)?;
                pos("eps", eps)?;
            }
        }
        pos("diffusion_x", self.diffusion[0])?;
        pos("diffusion_y", self.diffusion[1])?;
        for (field, v) in [
            ("external_x", self.external[0]),
            ("external_y", self.external[1]),
        ] {
            if !v.is_finite() {
                return Err(out_of_range(field, v, "finite"));
            }
        }
        Ok(())
    }

    /// The potential part V(u) = V_friction(|u|) - g . u (the user field has none), in g sqrt(g d).
    pub fn potential(&self, u: [f64; 2]) -> f64 {
        self.friction.potential(u[0].hypot(u[1]))
            - self.external[0] * u[0]
            - self.external[1] * u[1]
    }

    /// The drift a(u) at a point (acceleration in g); at u = 0 the friction part is taken as 0.
    pub fn drift(&self, u: [f64; 2]) -> [f64; 2] {
        let s = u[0].hypot(u[1]);
        let f = if s > 0.0 {
            self.friction.magnitude(s) / s
        } else {
            0.0
        };
        let mut a = [-f * u[0] + self.external[0], -f * u[1] + self.external[1]];
        if let Some(field) = &self.field {
            let b = field(u);
            a[0] += b[0];
            a[1] += b[1];
        }
        a
    }

    /// With a speed-dependent noise, the integral of a(s)/D(|s|) along the line edge [a, b]
    /// (5-point Gauss-Legendre; the drift sampled on the u_x axis): the log of P_b D(b) / P_a D(a)
    /// in the zero-flux state.
    ///
    /// ```
    /// use std::sync::Arc;
    /// use granvdf_langevin::fp::FpModel;
    /// let mut m = FpModel::coulomb(1.0, 1.0).unwrap();
    /// m.speed_noise = Some(Arc::new(|s: f64| 1.0 + s));
    /// // integral_1^2 -1/(1 + s) ds = -ln(3/2)
    /// assert!((m.edge_weight(1.0, 2.0) + 1.5f64.ln()).abs() < 1e-6);
    /// ```
    pub fn edge_weight(&self, a: f64, b: f64) -> f64 {
        let noise = self.speed_noise.as_ref();
        let h = b - a;
        GAUSS5
            .iter()
            .map(|&(t, w)| {
                let s = a + t * h;
                let d = noise.map_or(self.diffusion[0], |f| f(s.abs()));
                w * self.drift([s, 0.0])[0] / d
            })
            .sum::<f64>()
            * h
    }

    /// The constant drift component along the axis-aligned edge from `a` to `b` (axis 0 or 1),
    /// which the SG flux is exact for; in g.
    ///
    /// ```
    /// use granvdf_langevin::fp::FpModel;
    /// let m = FpModel::coulomb(2.0, 1.0).unwrap();
    /// // on the line the Coulomb drift is constant per edge: -gamma sign(u)
    /// assert_eq!(m.edge_drift([0.5, 0.0], [1.0, 0.0], 0), -2.0);
    /// assert_eq!(m.edge_drift([-0.5, 0.0], [0.0, 0.0], 0), 2.0);
    /// ```
    pub fn edge_drift(&self, a: [f64; 2], b: [f64; 2], axis: usize) -> f64 {
        let len = b[axis] - a[axis];
        let at = |t: f64| {
            let mut p = a;
            p[axis] = a[axis] + t * len;
            p
        };
        let mut f = match self.rule {
            EdgeRule::EdgeMean => {
                let speed = |p: [f64; 2]| {
                    if p[1] == 0.0 {
                        p[0].abs()
                    } else if p[0] == 0.0 {
                        p[1].abs()
                    } else {
                        p[0].hypot(p[1])
                    }
                };
                let dv = self.friction.potential(speed(b)) - self.friction.potential(speed(a));
                -dv / len + self.external[axis]
            }
            EdgeRule::Midpoint => {
                let m = at(0.5);
                let s = m[0].hypot(m[1]);
                let fr = if s > 0.0 {
                    self.friction.magnitude(s) * m[axis] / s
                } else {
                    0.0
                };
                -fr + self.external[axis]
            }
        };
        if let Some(field) = &self.field {
            f += match self.rule {
                EdgeRule::EdgeMean => GAUSS3.iter().map(|&(t, w)| w * field(at(t))[axis]).sum(),
                EdgeRule::Midpoint => field(at(0.5))[axis],
            };
        }
        f
    }
}
