//! Contact laws of the letter's model: the normal spring-dashpot and the tangential sub-models
//! (`history` Cundall-Strack, the letter's `literal` formula, `none`), as pure functions of a
//! [`ContactGeom`] and a [`ContactParams`], so each can be tested against closed forms.

use crate::error::DemError;
use crate::math::{Real, V3};
use serde::{Deserialize, Serialize};

/// The tangential sub-model of a contact family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TangentialLaw {
    /// Cundall-Strack: a spring xi accumulates v_t dt over the contact's life, kept in the tangent
    /// plane, reset to the Coulomb cap at slip, forgotten when the contact opens (default).
    History,
    /// The letter's printed formula read literally: -(k_t delta + m eta_t |v_t|) along v_t/|v_t|,
    /// no history; capped at mu |F_n| when `slip` is on.
    Literal,
    /// No tangential force at all (the letter's "no tangential"): no torque, no rotation.
    None,
}

/// Which mass multiplies eta in the dashpots (the letter writes "m").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DampingMass {
    /// The mass of the mobile particle; the mean of the two masses for two mobile spheres (default).
    Mobile,
    /// The reduced mass m_i m_j / (m_i + m_j); for a wall or a fixed sphere (infinite mass) m_i.
    Reduced,
    /// Half the mobile mass, as if the wall or fixed sphere were an equal free sphere; makes a wall
    /// impact as dissipative as a pair impact (e = 0.638 at the letter's parameters).
    Half,
}

/// Coefficients of one contact family (units m = d = g = 1: k in m g/d, eta in sqrt(g/d)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactParams {
    /// Normal stiffness k_n (m g / d), > 0.
    pub kn: Real,
    /// Tangential stiffness k_t (m g / d), >= 0 (> 0 for `history`).
    pub kt: Real,
    /// Normal damping eta_n (sqrt(g/d)), >= 0.
    pub eta_n: Real,
    /// Tangential damping eta_t (sqrt(g/d)), >= 0.
    pub eta_t: Real,
    /// Coulomb friction coefficient mu, >= 0.
    pub mu: Real,
    /// Tangential sub-model.
    pub tangential: TangentialLaw,
    /// Coulomb cap |F_t| <= mu |F_n| on (true) or off (false: the letter's "no friction", no slip).
    pub slip: bool,
    /// Mass in the dashpots.
    pub damping_mass: DampingMass,
}

impl Default for ContactParams {
    /// The letter's main parameters: k_n = 5e4, k_t = 2.5e4, eta_n = 44.7, eta_t = eta_n/2, mu = 0.8.
    fn default() -> Self {
        ContactParams {
            kn: 5.0e4,
            kt: 2.5e4,
            eta_n: 44.7,
            eta_t: 22.35,
            mu: 0.8,
            tangential: TangentialLaw::History,
            slip: true,
            damping_mass: DampingMass::Mobile,
        }
    }
}

impl ContactParams {
    /// Checks every coefficient; `family` names the family in the message (e.g. "contact.pair").
    pub fn validate(&self, family: &str) -> Result<(), DemError> {
        let f = |k: &str| format!("{family}.{k}");
        if !(self.kn > 0.0 && self.kn.is_finite()) {
            return Err(DemError::range(f("kn"), self.kn, "must be > 0 and finite"));
        }
        if !(self.kt >= 0.0 && self.kt.is_finite()) {
            return Err(DemError::range(f("kt"), self.kt, "must be >= 0 and finite"));
        }
        if self.tangential == TangentialLaw::History && self.kt == 0.0 {
            return Err(DemError::range(f("kt"), self.kt, "must be > 0 with tangential = \"history\" (use tangential = \"none\" for no tangential force)"));
        }
        for (k, v) in [
            ("eta_n", self.eta_n),
            ("eta_t", self.eta_t),
            ("mu", self.mu),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(DemError::range(f(k), v, "must be >= 0 and finite"));
            }
        }
        Ok(())
    }

    /// Damping mass for a contact of mobile mass `mi` with a partner of mass `mj` (None: immobile).
    #[inline(always)]
    pub fn damp_mass(&self, mi: Real, mj: Option<Real>) -> Real {
        match (self.damping_mass, mj) {
            (DampingMass::Mobile, Some(mj)) => 0.5 * (mi + mj),
            (DampingMass::Mobile, None) => mi,
            (DampingMass::Reduced, Some(mj)) => mi * mj / (mi + mj),
            (DampingMass::Reduced, None) => mi,
            (DampingMass::Half, _) => 0.5 * mi,
        }
    }

    /// Duration of a head-on collision (time units sqrt(d/g)) between a mobile sphere of mass `mi` and a
    /// partner of mass `mj` (None: immobile), or None when the dashpot is overdamped (no rebound).
    pub fn collision_time(&self, mi: Real, mj: Option<Real>) -> Option<Real> {
        let mred = match mj {
            Some(mj) => mi * mj / (mi + mj),
            None => mi,
        };
        let beta = self.eta_n * self.damp_mass(mi, mj) / (2.0 * mred);
        let w2 = self.kn / mred - beta * beta;
        (w2 > 0.0).then(|| std::f64::consts::PI / w2.sqrt())
    }

    /// Normal restitution coefficient e = exp(-beta pi / w) of a head-on collision (0 if overdamped).
    pub fn restitution(&self, mi: Real, mj: Option<Real>) -> Real {
        let mred = match mj {
            Some(mj) => mi * mj / (mi + mj),
            None => mi,
        };
        let beta = self.eta_n * self.damp_mass(mi, mj) / (2.0 * mred);
        match self.collision_time(mi, mj) {
            Some(tc) => (-beta * tc).exp(),
            None => 0.0,
        }
    }

    /// Whether the family produces tangential forces (and so torques).
    pub fn has_tangential(&self) -> bool {
        self.tangential != TangentialLaw::None
    }
}

/// Kinematics of one contact, computed once and handed to the force laws.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeom {
    /// Unit normal, from the partner towards the mobile sphere i.
    pub n: V3,
    /// Overlap delta = r_i + r_j - |x_ij| (> 0 in contact), length d.
    pub delta: Real,
    /// Normal relative velocity v_ij . n (negative when approaching).
    pub vn: Real,
    /// Tangential velocity of the contact point of i relative to the partner.
    pub vt: V3,
    /// The dashpot mass m.
    pub m: Real,
}

impl ContactGeom {
    /// Builds the kinematics from the normal, overlap, relative velocity v_ij and the contact-point
    /// rotation term s = r_i w_i + r_j w_j (the contact point moves by -s x n relative).
    #[inline(always)]
    pub fn new(n: V3, delta: Real, vij: V3, s: V3, m: Real) -> ContactGeom {
        let vc = vij - s.cross(n);
        let vn_c = vc.dot(n);
        ContactGeom {
            n,
            delta,
            vn: vij.dot(n),
            vt: vc - n * vn_c,
            m,
        }
    }
}

/// Normal force magnitude along n on i: F_n = k_n delta - m eta_n (v_ij . n), not clamped.
#[inline(always)]
pub fn normal_force(p: &ContactParams, g: &ContactGeom) -> Real {
    p.kn * g.delta - g.m * p.eta_n * g.vn
}

/// Tangential force on i for normal force `fnorm`; updates the history spring `xi` (history law).
/// `dt_hist` is the time the contact point moved since the last call (0 for a repeated evaluation).
#[inline(always)]
pub fn tangential_force(
    p: &ContactParams,
    g: &ContactGeom,
    fnorm: Real,
    xi: &mut V3,
    dt_hist: Real,
) -> V3 {
    match p.tangential {
        TangentialLaw::None => V3::ZERO,
        TangentialLaw::History => history_force(p, g, fnorm, xi, dt_hist),
        TangentialLaw::Literal => literal_force(p, g, fnorm),
    }
}

/// Cundall-Strack: rotate xi into the tangent plane (keeping |xi|), add v_t dt, trial
/// F_t = -k_t xi - m eta_t v_t, and at slip cut to mu |F_n| with xi reset to match.
#[inline(always)]
pub fn history_force(
    p: &ContactParams,
    g: &ContactGeom,
    fnorm: Real,
    xi: &mut V3,
    dt_hist: Real,
) -> V3 {
    let xn = xi.dot(g.n);
    if xn != 0.0 {
        let l0 = xi.norm2();
        let mut r = *xi - g.n * xn;
        let l1 = r.norm2();
        if l1 > 0.0 {
            r = r * (l0 / l1).sqrt();
        }
        *xi = r;
    }
    *xi += g.vt * dt_hist;
    let damp = g.vt * (g.m * p.eta_t);
    let mut ft = -(*xi * p.kt + damp);
    if p.slip {
        let cap = p.mu * fnorm.abs();
        let f2 = ft.norm2();
        if f2 > cap * cap {
            ft = ft * (cap / f2.sqrt());
            *xi = -(ft + damp) / p.kt;
        }
    }
    ft
}

/// The letter's printed tangential force: -(k_t delta + m eta_t |v_t|) v_t/|v_t|, capped at mu |F_n|.
#[inline(always)]
pub fn literal_force(p: &ContactParams, g: &ContactGeom, fnorm: Real) -> V3 {
    let s = g.vt.norm();
    if s == 0.0 {
        return V3::ZERO;
    }
    let mut mag = p.kt * g.delta + g.m * p.eta_t * s;
    if p.slip {
        mag = mag.min(p.mu * fnorm.abs());
    }
    g.vt * (-mag / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(vt: V3, delta: Real) -> ContactGeom {
        ContactGeom {
            n: V3::EZ,
            delta,
            vn: -1.0,
            vt,
            m: 1.0,
        }
    }

    #[test]
    fn letter_parameters_give_the_stated_restitution_and_duration() {
        let p = ContactParams::default();
        // the letter quotes three digits (0.63855 printed as 0.638)
        assert!((p.restitution(1.0, Some(1.0)) - 0.638).abs() < 1e-3);
        assert!((p.collision_time(1.0, Some(1.0)).unwrap() - 0.0100).abs() < 5e-5);
        assert!((p.restitution(1.0, None) - 0.729).abs() < 5e-4);
        assert!((p.collision_time(1.0, None).unwrap() - 0.0141).abs() < 5e-5);
    }

    #[test]
    fn history_force_never_exceeds_the_coulomb_cap_and_resets_the_spring() {
        let p = ContactParams::default();
        let g = geom(V3::new(3.0, -1.0, 0.0), 1e-3);
        let fnorm = normal_force(&p, &g);
        let mut xi = V3::new(0.01, 0.02, 0.0);
        let ft = history_force(&p, &g, fnorm, &mut xi, 1e-4);
        assert!((ft.norm() - p.mu * fnorm.abs()).abs() < 1e-9 * fnorm.abs());
        let back = -(xi * p.kt + g.vt * (g.m * p.eta_t));
        assert!((back - ft).norm() < 1e-9 * ft.norm());
    }

    #[test]
    fn history_spring_is_rotated_into_the_tangent_plane_with_its_length() {
        let p = ContactParams {
            slip: false,
            ..Default::default()
        };
        let g = geom(V3::ZERO, 1e-3);
        let mut xi = V3::new(0.3, 0.0, 0.4);
        history_force(&p, &g, 1.0, &mut xi, 0.0);
        assert!(xi.z.abs() < 1e-15 && (xi.norm() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn no_slip_never_caps() {
        let p = ContactParams {
            slip: false,
            ..Default::default()
        };
        let g = geom(V3::new(100.0, 0.0, 0.0), 1e-4);
        let mut xi = V3::ZERO;
        let ft = history_force(&p, &g, 1.0, &mut xi, 1e-4);
        assert!((ft.x + p.kt * 1e-2 + p.eta_t * 100.0).abs() < 1e-9);
        let fl = literal_force(&p, &g, 1.0);
        assert!((fl.x + p.kt * 1e-4 + p.eta_t * 100.0).abs() < 1e-9);
    }

    #[test]
    fn literal_force_opposes_sliding_with_the_printed_magnitude() {
        let p = ContactParams::default();
        let g = geom(V3::new(0.0, 0.01, 0.0), 2e-3);
        let f = literal_force(&p, &g, 1e6);
        assert!((f.y + (p.kt * 2e-3 + p.eta_t * 0.01)).abs() < 1e-12 && f.x == 0.0);
    }
}
