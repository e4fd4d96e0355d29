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
    /// [`Scheme::advance`] starting from what the last step left in `carry` (see [`Carry`]).
    /// Default: a plain advance, and nothing carried.
    #[inline(always)]
    fn advance_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        self.advance(s, xi, c, pot);
        carry.clear();
    }
    /// [`Scheme::finish`], leaving in `carry` what the observers and the next step can reuse.
    /// Default: a plain finish, and nothing carried.
    #[inline(always)]
    fn finish_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        self.finish(s, c, pot);
        carry.clear();
    }
    /// A whole step through `carry`: [`Scheme::advance_carry`], then [`Scheme::finish_carry`].
    #[inline(always)]
    fn step_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        self.advance_carry(s, xi, c, pot, carry);
        self.finish_carry(s, c, pot, carry);
    }
}

/// What a step leaves for the observers of the same group and for the next step: each lane's
/// speed |u| after the step, and (for [`Strang`]) the factor of the next step's first
/// half-shrink. Valid only while nothing else changes the velocities: clear it when something
/// does.
#[derive(Clone, Debug)]
pub struct Carry {
    speed: Lane,
    next: Lane,
    has_speed: bool,
    has_next: bool,
}

impl Default for Carry {
    fn default() -> Self {
        Self {
            speed: [0.0; LANES],
            next: [0.0; LANES],
            has_speed: false,
            has_next: false,
        }
    }
}

impl Carry {
    /// Forgets everything (a new group, or velocities changed outside the scheme).
    #[inline(always)]
    pub fn clear(&mut self) {
        self.has_speed = false;
        self.has_next = false;
    }

    /// The speeds |u| the last step left, if it left them.
    #[inline(always)]
    pub fn speed(&self) -> Option<&Lane> {
        self.has_speed.then_some(&self.speed)
    }
}

/// |u|^2 of every lane. Component-major loops: each is one vector operation over the lanes.
#[inline(always)]
pub(crate) fn norm2<const D: usize>(u: &[Lane; D]) -> Lane {
    let mut r2 = [0.0; LANES];
    for c in u.iter() {
        for k in 0..LANES {
            r2[k] += c[k] * c[k];
        }
    }
    r2
}

/// u <- u f, lane by lane.
#[inline(always)]
fn scale<const D: usize>(u: &mut [Lane; D], f: &Lane) {
    for c in u.iter_mut() {
        for k in 0..LANES {
            c[k] *= f[k];
        }
    }
}

/// [`shrink`] by `h`, leaving the new speeds max(|u| - h, 0) in `carry` (no second square root).
#[inline(always)]
fn shrink_leaving_speed<const D: usize>(u: &mut [Lane; D], h: f64, carry: &mut Carry) {
    let r2 = norm2(u);
    let mut f = [0.0; LANES];
    for k in 0..LANES {
        let r = r2[k].sqrt();
        let t = 1.0 - h / r;
        f[k] = if t > 0.0 { t } else { 0.0 };
        let e = r - h;
        carry.speed[k] = if e > 0.0 { e } else { 0.0 };
    }
    scale(u, &f);
    carry.has_speed = true;
    carry.has_next = false;
}

/// Two half-shrinks by `h` with an observation between them, for one division and one square
/// root: u <- u max(0, 1 - h/r) now (r = |u|), and the next step's first half-shrink of the
/// result, max(0, 1 - h/(r - h)), kept in `carry` with the speed max(r - h, 0). Both factors
/// come from q = 1/(r (r - h)): (r - h)/r = (r - h)^2 q and (r - 2h)/(r - h) = (r - 2h) r q
/// (for h > 0 only: at h = 0 the products round where 1 - 0/r is 1 exactly).
#[inline(always)]
fn shrink_twice<const D: usize>(u: &mut [Lane; D], h: f64, carry: &mut Carry) {
    let r2 = norm2(u);
    let mut f = [0.0; LANES];
    for k in 0..LANES {
        let r = r2[k].sqrt();
        let e = r - h;
        let q = 1.0 / (r * e);
        let g = (e - h) * r * q;
        // e <= 0 (also r = 0, where q is infinite): the lane stops, and stays stopped.
        f[k] = if e > 0.0 { e * e * q } else { 0.0 };
        carry.speed[k] = if e > 0.0 { e } else { 0.0 };
        carry.next[k] = if e > h { g } else { 0.0 };
    }
    scale(u, &f);
    carry.has_speed = true;
    carry.has_next = true;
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
    let r2 = norm2(u);
    let mut f = [0.0; LANES];
    for k in 0..LANES {
        let t = 1.0 - h / r2[k].sqrt();
        // NaN (0/0) and negative both give 0: a select, which vectorises to a max.
        f[k] = if t > 0.0 { t } else { 0.0 };
    }
    scale(u, &f);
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

    #[inline(always)]
    fn advance_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        kick(s, pot, c.dt);
        add_noise(s, xi, c.sigma);
        shrink_leaving_speed(&mut s.u, c.gamma_dt, carry);
        drift(s, c.dt);
    }

    /// Nothing to do, and the speeds of [`Scheme::advance_carry`] stay valid.
    #[inline(always)]
    fn finish_carry<const D: usize, P: Potential<D>>(
        &self,
        _s: &mut Lanes<D>,
        _c: &StepConsts,
        _pot: &P,
        _carry: &mut Carry,
    ) {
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
        // the carried advance from an empty carry: the same operations
        self.advance_carry(s, xi, c, pot, &mut Carry::default());
    }

    #[inline(always)]
    fn finish<const D: usize, P: Potential<D>>(&self, s: &mut Lanes<D>, c: &StepConsts, pot: &P) {
        kick(s, pot, 0.5 * c.dt);
        shrink(&mut s.u, 0.5 * c.gamma_dt);
    }

    /// Starts with the factor the last step's [`Scheme::finish_carry`] left: the two
    /// half-shrinks between two steps cost one square root and one division together
    /// (`shrink_twice`) where [`Scheme::step`] takes two of each and the moments a third root;
    /// the results differ from [`Scheme::step`]'s in the last bits.
    #[inline(always)]
    fn advance_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        xi: &[Lane; D],
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        if carry.has_next {
            scale(&mut s.u, &carry.next);
        } else {
            shrink(&mut s.u, 0.5 * c.gamma_dt);
        }
        carry.clear();
        let h = 0.5 * c.dt;
        kick(s, pot, h);
        drift(s, h);
        add_noise(s, xi, c.sigma);
        drift(s, h);
    }

    #[inline(always)]
    fn finish_carry<const D: usize, P: Potential<D>>(
        &self,
        s: &mut Lanes<D>,
        c: &StepConsts,
        pot: &P,
        carry: &mut Carry,
    ) {
        kick(s, pot, 0.5 * c.dt);
        let hs = 0.5 * c.gamma_dt;
        if hs > 0.0 {
            shrink_twice(&mut s.u, hs, carry);
        } else {
            // no friction, nothing to shrink. (A second shrink here, in place of none, made the
            // step 10 % slower: two copies of the loop.)
            carry.clear();
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::potential::Free;
    use crate::rng::Xoshiro256pp;

    /// Speeds on both sides of h and 2h, and zero: the lanes stop where they must.
    fn lanes(h: f64) -> [Lane; 2] {
        let r = [0.0, 0.3 * h, h, 1.5 * h, 2.0 * h, 2.5 * h, 7.0 * h, 1e3 * h];
        let mut u = [[0.0; LANES]; 2];
        for k in 0..LANES {
            let a = 0.37 + k as f64;
            u[0][k] = r[k % r.len()] * a.cos();
            u[1][k] = r[k % r.len()] * a.sin();
        }
        u
    }

    fn speed(u: &[Lane; 2], k: usize) -> f64 {
        (u[0][k] * u[0][k] + u[1][k] * u[1][k]).sqrt()
    }

    /// The fused pair of half-shrinks is two [`shrink`]s, to rounding: the observed state after
    /// the first, the carried speed, and the state after the second.
    #[test]
    fn shrink_twice_is_two_shrinks_and_carries_the_speed() {
        let h = 0.01;
        let u0 = lanes(h);
        let (mut once, mut fused) = (u0, u0);
        shrink(&mut once, h);
        let mut carry = Carry::default();
        shrink_twice(&mut fused, h, &mut carry);
        let mut twice = once;
        shrink(&mut twice, h);
        let sp = carry.speed().expect("a speed is carried");
        for k in 0..LANES {
            for c in 0..2 {
                assert!((fused[c][k] - once[c][k]).abs() <= 4e-16 * speed(&u0, k));
                let next = fused[c][k] * carry.next[k];
                assert!((next - twice[c][k]).abs() <= 4e-16 * speed(&u0, k));
            }
            assert!((sp[k] - speed(&once, k)).abs() <= 4e-16 * speed(&u0, k));
            // a lane below h stops now, below 2h at the next half-shrink (0.3 h, and the lanes at rest)
            if speed(&u0, k) < h * (1.0 - 1e-12) {
                assert_eq!((sp[k], fused[0][k], fused[1][k]), (0.0, 0.0, 0.0));
            }
            if speed(&u0, k) < 2.0 * h * (1.0 - 1e-12) {
                assert_eq!(carry.next[k], 0.0);
            }
        }
    }

    /// Many carried Strang steps stay on the plain scheme's trajectory to rounding, and the
    /// exact-friction scheme's carried steps are its plain steps bit for bit.
    #[test]
    fn carried_steps_follow_the_plain_steps() {
        let c = StepConsts::new(1.0, 1.0, 0.01);
        let mut rng = Xoshiro256pp::stream(7, 0);
        let mut plain = Lanes::<2>::zero();
        let (mut strang, mut exact_plain, mut exact) =
            (plain.clone(), plain.clone(), plain.clone());
        let (mut cs, mut ce) = (Carry::default(), Carry::default());
        for _ in 0..2000 {
            let xi: [Lane; 2] = std::array::from_fn(|_| {
                std::array::from_fn(|_| crate::normal::standard_normal(&mut rng))
            });
            Strang.step(&mut plain, &xi, &c, &Free);
            Strang.step_carry(&mut strang, &xi, &c, &Free, &mut cs);
            ExactFriction.step(&mut exact_plain, &xi, &c, &Free);
            ExactFriction.step_carry(&mut exact, &xi, &c, &Free, &mut ce);
            for k in 0..LANES {
                for d in 0..2 {
                    assert!((strang.u[d][k] - plain.u[d][k]).abs() < 1e-12);
                }
                let sp = cs.speed().unwrap()[k];
                let r = (strang.u[0][k].powi(2) + strang.u[1][k].powi(2)).sqrt();
                assert!((sp - r).abs() < 1e-14);
            }
            assert_eq!(exact.u, exact_plain.u);
            assert_eq!(exact.x, exact_plain.x);
        }
    }
}
