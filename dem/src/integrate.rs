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
                // the pass also measures how far the spheres will be from their list positions
                // (the box at the next step's time, computed as that step will compute it)
                let t_next = (self.steps + 1) as Real * dt;
                let d2 = self.force_pass(self.time, dt, Update::Ab2 { first }, Some(t_next));
                self.max_disp2 = Some(d2);
            }
            Scheme::Verlet => {
                if !self.started {
                    self.maybe_rebuild(self.time);
                    self.force_pass(self.time, 0.0, Update::StoreOnly, None);
                }
                // the lists must hold for the positions the forces are computed at
                self.max_disp2 = Some(self.drift_pass(self.time + dt));
                self.maybe_rebuild(self.time + dt);
                self.force_pass(self.time + dt, dt, Update::VerletKick, None);
                self.max_disp2 = None;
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
    /// since the last build; uses the displacement the last pass measured when there is one.
    fn maybe_rebuild(&mut self, t: Real) {
        let lim = 0.25 * self.cfg.skin * self.cfg.skin;
        let d2 = match self.max_disp2.take() {
            Some(d2) => d2,
            None => {
                let (zc, _) = self.cfg.container.drive.at(t);
                self.bodies
                    .iter()
                    .zip(&self.pairs.x_ref)
                    .map(|(b, r)| disp2(b, r, zc))
                    .fold(0.0, Real::max)
            }
        };
        if d2 > lim {
            self.rebuild_pairs_at(t);
        }
    }

    /// Verlet opening: v += a dt/2 (spin likewise), x += v dt; returns the largest squared
    /// box-frame displacement from the list positions, with the box at time `t_new`.
    fn drift_pass(&mut self, t_new: Real) -> Real {
        let dt = self.cfg.dt;
        let rot = self.rotation;
        let (zc, _) = self.cfg.container.drive.at(t_new);
        let x_ref = &self.pairs.x_ref;
        let work = |(b, r): (&mut Body, &V3)| -> Real {
            b.v += b.a_prev * (0.5 * dt);
            if rot {
                b.w += b.alpha_prev * (0.5 * dt);
            }
            b.x += b.v * dt;
            disp2(b, r, zc)
        };
        if self.bodies.len() >= PAR_MIN {
            self.bodies
                .par_iter_mut()
                .zip(x_ref.par_iter())
                .with_min_len(128)
                .map(work)
                .reduce(|| 0.0, Real::max)
        } else {
            self.bodies
                .iter_mut()
                .zip(x_ref.iter())
                .map(work)
                .fold(0.0, Real::max)
        }
    }

    /// Forces at time `t` from the current state, then the update `u` of every particle. With
    /// `next` = Some(t'), returns the largest squared box-frame displacement of the updated
    /// positions from the list positions with the box at t' (0 otherwise).
    fn force_pass(&mut self, t: Real, dt_hist: Real, u: Update, next: Option<Real>) -> Real {
        let rot = self.rotation;
        pair_stage(
            &self.cfg.families.pair,
            &self.bodies,
            &self.props,
            &mut self.pairs,
            &mut self.pair_out,
            dt_hist,
            rot,
        );
        let (zc, vc) = self.cfg.container.drive.at(t);
        let zn = next.map(|tn| self.cfg.container.drive.at(tn).0);
        let dt = self.cfg.dt;
        let ctx = ParticleCtx::new(
            &self.cfg,
            zc,
            vc,
            self.sgrid.as_ref().map(|_| &self.fixed_list),
            &self.pairs,
            &self.pair_out,
            dt_hist,
            rot,
        );
        let x_ref = &self.pairs.x_ref;
        let work =
            |(i, ((b, pr), slab)): (usize, ((&mut Body, &Props), &mut Slab))| -> (u64, Real) {
                let (f, tq, over) = particle_forces(&ctx, i, b, pr, slab);
                apply(u, b, f * pr.inv_m, tq * pr.inv_i, dt, rot);
                (over, zn.map_or(0.0, |z| disp2(b, &x_ref[i], z)))
            };
        let merge = |a: (u64, Real), b: (u64, Real)| (a.0 + b.0, a.1.max(b.1));
        let (over, d2) = if self.bodies.len() >= PAR_MIN {
            self.bodies
                .par_iter_mut()
                .zip(self.props.par_iter())
                .zip(self.slabs.par_iter_mut())
                .enumerate()
                .with_min_len(128)
                .map(work)
                .reduce(|| (0, 0.0), merge)
        } else {
            self.bodies
                .iter_mut()
                .zip(self.props.iter())
                .zip(self.slabs.iter_mut())
                .enumerate()
                .map(work)
                .fold((0, 0.0), merge)
        };
        self.counters.fixed_slot_overflows += over;
        d2
    }
}

/// Squared displacement of a sphere from its list position (box frame, box at height `zc`).
#[inline(always)]
fn disp2(b: &Body, r: &V3, zc: Real) -> Real {
    (b.x - V3::new(r.x, r.y, r.z + zc)).norm2()
}
