//! Spatial sorting: the spheres are kept in memory in the order of the floor cells they lie in,
//! so that a pass over them walks the grids and the pair list nearly in order (LAMMPS' atom sort).

use crate::math::{Real, V3};
use crate::state::{Body, Slab};
use crate::system::System;
use crate::team::{map_sphere_chunks, sphere_chunk};
use std::sync::Mutex;

/// Edge of the sorting cells (d).
const CELL: Real = 2.0;

impl System {
    /// Reorders every per-sphere array by (z-layer, row, column) of a coarse grid, ties by identity;
    /// the pair springs follow their spheres.
    pub(crate) fn spatial_sort(&mut self) {
        let n = self.bodies.len();
        let c = &self.cfg.container;
        let nx = ((c.lx / CELL).ceil() as u64).max(1);
        let ny = ((c.ly / CELL).ceil() as u64).max(1);
        let (zc, _) = c.drive.at(self.time);
        let key = |b: &Body| -> u64 {
            let ix = ((b.x.x / CELL).max(0.0) as u64).min(nx - 1);
            let iy = ((b.x.y / CELL).max(0.0) as u64).min(ny - 1);
            let iz = (((b.x.z - zc) / CELL).max(0.0) as u64).min(1 << 20);
            (iz * ny + iy) * nx + ix
        };
        let mut order: Vec<(u64, u32, u32)> = (0..n)
            .map(|s| (key(&self.bodies[s]), self.ids[s], s as u32))
            .collect();
        // the last rebuild's order is nearly sorted: the run-merging stable sort takes 11 us for
        // 1000 spheres where the unstable one took 18; the slot makes every key unique, so both
        // give the same order
        order.sort();
        if order.iter().enumerate().all(|(k, o)| o.2 as usize == k) {
            return;
        }
        let mut new_of_old = vec![0u32; n];
        for (k, o) in order.iter().enumerate() {
            new_of_old[o.2 as usize] = k as u32;
        }
        let take = |k: usize| order[k].2 as usize;
        // bodies and slabs gathered by the team, chunk by chunk, into the spare arrays
        let (mut bodies, mut slabs) = std::mem::take(&mut self.spare);
        bodies.resize(n, Body::default());
        slabs.resize(n, Slab::default());
        {
            let chunk = sphere_chunk(n);
            let dst: Vec<Mutex<(&mut [Body], &mut [Slab])>> = bodies
                .chunks_mut(chunk)
                .zip(slabs.chunks_mut(chunk))
                .map(Mutex::new)
                .collect();
            let (old_b, old_s) = (&self.bodies, &self.slabs);
            map_sphere_chunks(n, |r| {
                let mut d = dst[r.start / chunk].lock().expect("chunk lock");
                let (b, s) = &mut *d;
                for ((db, ds), k) in b.iter_mut().zip(s.iter_mut()).zip(r) {
                    *db = old_b[take(k)];
                    *ds = old_s[take(k)];
                }
            });
        }
        self.spare = (
            std::mem::replace(&mut self.bodies, bodies),
            std::mem::replace(&mut self.slabs, slabs),
        );
        self.props = self.props.permuted(take);
        self.wall_touch = (0..n).map(|k| self.wall_touch[take(k)]).collect();
        self.ids = order.iter().map(|o| o.1).collect();
        for (s, &id) in self.ids.iter().enumerate() {
            self.slot_of[id as usize] = s as u32;
        }
        // springs of the listed pairs, renamed (xi_ji = -xi_ij) and re-sorted
        let mut kept: Vec<(u32, u32, V3)> = Vec::new();
        for k in 0..self.pairs.i.len() {
            let xi = self.pairs.xi[k];
            if xi == V3::ZERO {
                continue;
            }
            let (a, b) = (
                new_of_old[self.pairs.i[k] as usize],
                new_of_old[self.pairs.j[k] as usize],
            );
            kept.push(if a < b { (a, b, xi) } else { (b, a, -xi) });
        }
        kept.sort_unstable_by_key(|t| (t.0, t.1));
        self.pairs.i = kept.iter().map(|t| t.0).collect();
        self.pairs.j = kept.iter().map(|t| t.1).collect();
        self.pairs.xi = kept.iter().map(|t| t.2).collect();
    }
}
