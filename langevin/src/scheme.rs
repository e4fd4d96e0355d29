//! Integration schemes for du = (-gamma u/|u| + a(x)) dt + sqrt(2D) dW, dx = u dt, behind one
//! trait [`Scheme`]: Euler-Maruyama, the exact-friction (Lie / backward Euler) step and its Strang
//! form. A user adds a scheme by implementing [`Scheme::advance`] (and [`Scheme::finish`] for a
//! split scheme with a closing kick).

use crate::potential::Potential;
use crate::state::{Lane, Lanes, StepConsts, LANES};

/// One step of an SDE scheme over a group of trajectories, in two parts around the one force
/// evaluation per step: [`Scheme::advance`] moves the positions (using the accelerations at the
/// start of the step), then, once the accelerations at the new positions are known,
/// [`Scheme::finish`] ends the step with them. One-stage schemes do all in `advance`; a split
/// scheme puts its closing kick in `finish`, which is what keeps it second order when the force
/// is an array evaluated by the caller (pair forces) rather than a closed-form potential.
///
/// `xi[c][k]` holds one standard normal (or three-point, see `NoiseLaw`) variate per component and
/// lane, drawn fresh for this step; the noise increment is `c.sigma * xi`.
pub trait Scheme: Sync {
    /// Short name used in files and on the command line.
    fn name(&self) -> &'static str;
    /// The step up to the force evaluation: `pot` gives the accelerations at the current
    /// positions; every position update of the step happens here.
    fn advance<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
    );
    /// The rest of the step, with `pot` giving the accelerations at the positions `advance`
    /// left (velocities only). Default: nothing.
    #[inline(always)]
    fn finish<const D: usize, P: Potential<D>>(
        &self,
        _s: &mut Lanes<D>,
        _c: &StepConsts,
        _pot: &P,
    ) {
    }
    /// A whole step of size `c.dt` in a closed-form potential `pot`.
    #[inline(always)]
    fn step<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
    ) {
        self.advance(s, xi, c, pot);
        self.finish(s, c, pot);
    }
}

/// The exact flow of du/dt = -gamma u/|u| over a time h/gamma: shrink |u| by `h`, stop at 0.
///
/// u <- u max(0, 1 - h/|u|); u = 0 stays 0 (also for h = 0).
///
/// ```
/// use granvdf_langevin::scheme::shrink;
/// let mut u = [[3.0; granvdf_langevin::state::LANES], [4.0; granvdf_langevin::state::LANES]];
/// shrink(&mut u, 2.5);
/// assert_eq!((u[0][0], u[1][0]), (1.5, 2.0));
/// shrink(&mut u, 10.0);
/// assert_eq!((u[0][0], u[1][0]), (0.0, 0.0));
/// ```
#[inline(always)]
pub fn shrink<const D: usize>(u: &mut [Lane; D], h: f64) {
    // Component-major loops: each is one vector operation over the lanes.
    let mut r2 = [0.0; LANES];
    for c in u.iter() {
        for k in 0..LANES {
            r2[k] += c[k] * c[k];
        }
    }
    let mut f = [0.0; LANES];
    for k in 0..LANES {
        let t = 1.0 - h / r2[k].sqrt();
        // NaN (0/0) and negative both give 0: a select, which vectorises to a max.
        f[k] = if t > 0.0 { t } else { 0.0 };
    }
    for c in u.iter_mut() {
        for k in 0..LANES {
            c[k] *= f[k];
        }
    }
}

#[inline(always)]
fn kick<const D: usize, P: Potential<D>>(s: &mut Lanes<D>, pot: &P, h: f64) {
    if P::FREE {
        return;
    }
    for k in 0..LANES {
        let a = pot.accel_lane(s, k);
        for c in 0..D {
            s.u[c][k] += h * a[c];
        }
    }
}

#[inline(always)]
fn drift<const D: usize>(s: &mut Lanes<D>, h: f64) {
    for c in 0..D {
        for k in 0..LANES {
            s.x[c][k] += h * s.u[c][k];
        }
    }
}

#[inline(always)]
fn add_noise<const D: usize>(s: &mut Lanes<D>, xi: &[Lane; D], sigma: f64) {
    for c in 0..D {
        for k in 0..LANES {
            s.u[c][k] += sigma * xi[c][k];
        }
    }
}

/// Euler-Maruyama: u' = u + (-gamma u/|u| + a(x)) dt + sigma xi, x' = x + u dt, with u/|u| = 0 at
/// u = 0. Chatters around u = 0 with amplitude gamma dt. Weak order observed on <u_x^2>: 1.
#[derive(Clone, Copy, Debug, Default)]
pub struct EulerMaruyama;

impl Scheme for EulerMaruyama {
    fn name(&self) -> &'static str {
        "em"
    }

    #[inline(always)]
    fn advance<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
    ) {
        let old = s.u;
        let mut fr = [0.0; LANES];
        for (k, f) in fr.iter_mut().enumerate() {
            let mut r2 = 0.0;
            for comp in old.iter() {
                r2 += comp[k] * comp[k];
            }
            *f = if r2 > 0.0 {
                c.gamma_dt / r2.sqrt()
            } else {
                0.0
            };
        }
        kick(s, pot, c.dt);
        for comp in 0..D {
            for k in 0..LANES {
                s.u[comp][k] += c.sigma * xi[comp][k] - fr[k] * old[comp][k];
                s.x[comp][k] += c.dt * old[comp][k];
            }
        }
    }
}

/// The exact-friction step (Lie splitting, equivalently backward Euler in the friction):
/// y = u + a(x) dt + sigma xi, u' = y max(0, 1 - gamma dt/|y|), x' = x + u' dt.
/// Leaves an O(dt) probability mass at u = 0; never chatters. Weak order 1.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExactFriction;

impl Scheme for ExactFriction {
    fn name(&self) -> &'static str {
        "exact"
    }

    #[inline(always)]
    fn advance<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
    ) {
        kick(s, pot, c.dt);
        add_noise(s, xi, c.sigma);
        shrink(&mut s.u, c.gamma_dt);
        drift(s, c.dt);
    }
}

/// Strang splitting, symmetric: half friction, half kick, half drift, noise, half drift, half
/// kick, half friction. Same cost as [`ExactFriction`] for free particles; smaller bias.
#[derive(Clone, Copy, Debug, Default)]
pub struct Strang;

impl Scheme for Strang {
    fn name(&self) -> &'static str {
        "strang"
    }

    #[inline(always)]
    fn advance<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
    ) {
        let h = 0.5 * c.dt;
        shrink(&mut s.u, 0.5 * c.gamma_dt);
        kick(s, pot, h);
        drift(s, h);
        add_noise(s, xi, c.sigma);
        drift(s, h);
    }

    #[inline(always)]
    fn finish<const D: usize, P: Potential<D>>(&self, s: &mut Lanes<D>, c: &StepConsts, pot: &P) {
        kick(s, pot, 0.5 * c.dt);
        shrink(&mut s.u, 0.5 * c.gamma_dt);
    }
}

/// The built-in schemes, for choosing at run time (matched once, outside the loops).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SchemeKind {
    /// [`EulerMaruyama`].
    Em,
    /// [`ExactFriction`].
    Exact,
    /// [`Strang`].
    Strang,
}

impl SchemeKind {
    /// All built-in schemes.
    pub const ALL: [SchemeKind; 3] = [SchemeKind::Em, SchemeKind::Exact, SchemeKind::Strang];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Em => "em",
            SchemeKind::Exact => "exact",
            SchemeKind::Strang => "strang",
        }
    }
}

impl std::str::FromStr for SchemeKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "em" => Ok(SchemeKind::Em),
            "exact" => Ok(SchemeKind::Exact),
            "strang" => Ok(SchemeKind::Strang),
            _ => Err(format!("unknown scheme '{s}': use em, exact or strang")),
        }
    }
}
