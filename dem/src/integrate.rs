//! Time integration: one step of second-order Adams-Bashforth (first step Euler) or velocity
//! Verlet, each as stages over the dense arrays (pair forces, then one pass per particle).

use crate::forces::{pair_stage, particle_forces, ParticleCtx, PAR_MIN};
use crate::math::{Real, V3};
use crate::state::{Body, Props, Slab};
use crate::system::{Scheme, System};
use rayon::prelude::*;

/// What the per-particle pass does after computing the forces.
#[derive(Clone, Copy)]
enum Update {
    /// AB2 (Euler when `first`).
    Ab2 { first: bool },
    /// Verlet closing half kick: v += a dt/2, and store a.
    VerletKick,
    /// Only store a (Verlet start-up).
    StoreOnly,
}

#[inline(always)]
fn apply(u: Update, b: &mut Body, a: V3, al: V3, dt: Real, rot: bool) {
    match u {
        Update::Ab2 { first } => {
            let v_old = b.v;
            if first {
                b.x += v_old * dt;
                b.v += a * dt;
                if rot {
                    b.w += al * dt;
                }
            } else {
                b.x += (v_old * 1.5 - b.v_prev * 0.5) * dt;
                b.v += (a * 1.5 - b.a_prev * 0.5) * dt;
                if rot {
                    b.w += (al * 1.5 - b.alpha_prev * 0.5) * dt;
                }
            }
            b.v_prev = v_old;
            b.a_prev = a;
            b.alpha_prev = al;
        }
        Update::VerletKick => {
            b.v += a * (0.5 * dt);
            if rot {
                b.w += al * (0.5 * dt);
            }
            b.a_prev = a;
            b.alpha_prev = al;
        }
        Update::StoreOnly => {
            b.a_prev = a;
            b.alpha_prev = al;
        }
    }
}

impl System {
    /// Advances the system by one time step dt.
    pub fn step(&mut self) {
        let dt = self.cfg.dt;
        match self.cfg.scheme {
            Scheme::Ab2 => {
                self.maybe_rebuild(self.time);
                let first = !self.started;
                self.force_pass(self.time, dt, Update::Ab2 { first });
            }
            Scheme::Verlet => {
                if !self.started {
                    self.maybe_rebuild(self.time);
                    self.force_pass(self.time, 0.0, Update::StoreOnly);
                }
                self.drift_pass();
                // the lists must hold for the positions the forces are computed at
                self.maybe_rebuild(self.time + dt);
                self.force_pass(self.time + dt, dt, Update::VerletKick);
            }
        }
        self.started = true;
        self.steps += 1;
        self.time = self.steps as Real * dt;
        if self.rotation {
            self.counters.rotation_updates += self.bodies.len() as u64;
        }
    }

    /// Advances by `n` steps.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Rebuilds the lists when some sphere moved more than half the skin (box frame at time `t`)
    /// since the last build.
    fn maybe_rebuild(&mut self, t: Real) {
        let lim = 0.25 * self.cfg.skin * self.cfg.skin;
        let (zc, _) = self.cfg.container.drive.at(t);
        let moved = self.bodies.iter().zip(&self.pairs.x_ref).any(|(b, r)| (b.x - V3::new(r.x, r.y, r.z + zc)).norm2() > lim);
        if moved {
            self.rebuild_pairs_at(t);
        }
    }

    /// Verlet opening: v += a dt/2 (spin likewise), x += v dt.
    fn drift_pass(&mut self) {
        let dt = self.cfg.dt;
        let rot = self.rotation;
        let work = |b: &mut Body| {
            b.v += b.a_prev * (0.5 * dt);
            if rot {
                b.w += b.alpha_prev * (0.5 * dt);
            }
            b.x += b.v * dt;
        };
        if self.bodies.len() >= PAR_MIN {
            self.bodies.par_iter_mut().with_min_len(128).for_each(work);
        } else {
            self.bodies.iter_mut().for_each(work);
        }
    }

    /// Forces at time `t` from the current state, then the update `u` of every particle.
    fn force_pass(&mut self, t: Real, dt_hist: Real, u: Update) {
        let rot = self.rotation;
        pair_stage(&self.cfg.families.pair, &self.bodies, &self.props, &mut self.pairs, &mut self.pair_out, dt_hist, rot);
        let (zc, vc) = self.cfg.container.drive.at(t);
        let dt = self.cfg.dt;
        let ctx = ParticleCtx::new(&self.cfg, zc, vc, self.sgrid.as_ref().map(|_| &self.fixed_list), &self.pairs, &self.pair_out, dt_hist, rot);
        let work = |(i, ((b, pr), slab)): (usize, ((&mut Body, &Props), &mut Slab))| -> u64 {
            let (f, tq, over) = particle_forces(&ctx, i, b, pr, slab);
            apply(u, b, f * pr.inv_m, tq * pr.inv_i, dt, rot);
            over
        };
        let over: u64 = if self.bodies.len() >= PAR_MIN {
            self.bodies
                .par_iter_mut()
                .zip(self.props.par_iter())
                .zip(self.slabs.par_iter_mut())
                .enumerate()
                .with_min_len(128)
                .map(work)
                .sum()
        } else {
            self.bodies.iter_mut().zip(self.props.iter()).zip(self.slabs.iter_mut()).enumerate().map(work).sum()
        };
        self.counters.fixed_slot_overflows += over;
    }
}
