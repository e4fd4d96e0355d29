//! Energies of the system (units m g d): kinetic (translation, rotation), gravitational, and the
//! elastic energy stored in the normal and tangential springs; the horizontal temperature.

use crate::container::Wall;
use crate::math::{Real, V3};
use crate::system::System;

/// Energy budget at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// Sum of m v^2 / 2.
    pub translational: Real,
    /// Sum of I w^2 / 2.
    pub rotational: Real,
    /// Sum of m g z (lab frame).
    pub gravitational: Real,
    /// Sum of k_n delta^2 / 2 + k_t |xi|^2 / 2 over open contacts.
    pub elastic: Real,
    /// Horizontal granular temperature T = m <v_x^2>, pooled over x and y.
    pub temperature_h: Real,
}

impl Energies {
    /// Everything but the temperature: conserved without damping and slip.
    pub fn total(&self) -> Real {
        self.translational + self.rotational + self.gravitational + self.elastic
    }
}

impl System {
    /// The energy budget now.
    pub fn energies(&self) -> Energies {
        let mut e = Energies::default();
        let g = self.cfg.gravity;
        let mut th = 0.0;
        for (b, p) in self.bodies.iter().zip(self.props.iter()) {
            e.translational += 0.5 * p.m * b.v.norm2();
            e.rotational += 0.5 * b.w.norm2() / p.inv_i;
            e.gravitational += p.m * g * b.x.z;
            th += p.m * b.v.h2();
        }
        e.temperature_h = th / (2.0 * self.bodies.len() as Real);
        e.elastic = self.elastic_energy();
        e
    }

    fn elastic_energy(&self) -> Real {
        let f = &self.cfg.families;
        let mut el = 0.0;
        for k in 0..self.pairs.i.len() {
            let (i, j) = (self.pairs.i[k] as usize, self.pairs.j[k] as usize);
            let delta =
                self.props[i].r + self.props[j].r - (self.bodies[i].x - self.bodies[j].x).norm();
            if delta > 0.0 {
                el += 0.5 * f.pair.kn * delta * delta + 0.5 * f.pair.kt * self.pairs.xi[k].norm2();
            }
        }
        let (zc, _) = self.cfg.container.drive.at(self.time);
        let c = &self.cfg.container;
        for (i, (b, p)) in self.bodies.iter().zip(self.props.iter()).enumerate() {
            let zb = b.x.z - zc;
            let r = p.r;
            let deltas = c.wall_overlaps(b.x.x, b.x.y, zb, r);
            for (k, &delta) in deltas.iter().enumerate() {
                let pp = match k {
                    k if k == Wall::Bottom as usize => &f.bottom,
                    k if k == Wall::Top as usize => &f.top,
                    _ => &f.side,
                };
                if delta > 0.0 {
                    el += 0.5 * pp.kn * delta * delta
                        + 0.5 * pp.kt * self.slabs[i].wall_xi[k].norm2();
                }
            }
            if let Some(g) = &self.sgrid {
                let pb = V3::new(b.x.x, b.x.y, zb);
                g.for_candidates(pb, r, |e| {
                    let delta = r + e.r - (pb - V3::new(e.x, e.y, e.z)).norm();
                    if delta > 0.0 {
                        let slab = &self.slabs[i];
                        let xi = (0..slab.fix_id.len())
                            .find(|&q| slab.fix_id[q] == e.id)
                            .map_or(V3::ZERO, |q| slab.fix_xi[q]);
                        el += 0.5 * f.fixed.kn * delta * delta + 0.5 * f.fixed.kt * xi.norm2();
                    }
                });
            }
        }
        el
    }
}
