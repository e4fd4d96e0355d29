//! Time integration: one step of second-order Adams-Bashforth (first step Euler) or velocity
//! Verlet, each as stages over the dense arrays (pair forces, then one pass per particle).

use crate::forces::{
    pair_force, pair_stage, pair_sums, particle_forces, scatter_pairs, weight, ParticleCtx, PAR_MIN,
};
use crate::math::{max_fast, Real, V3};
use crate::state::{Body, FixedList, PairList, PropTable, Slab, WALL_BITS};
use crate::system::{Scheme, System, SystemConfig};
use crate::team::{run_team, team_size, SpinBarrier};
use crate::wide::{self, prefetch};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// What the per-particle pass does after computing the forces.
#[derive(Clone, Copy)]
enum Update {
    /// Verlet closing half kick: v += a dt/2, and store a.
    VerletKick,
    /// Only store a (Verlet start-up).
    StoreOnly,
}

#[inline(always)]
fn apply(u: Update, b: &mut Body, a: V3, al: V3, dt: Real, rot: bool) {
    match u {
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

/// One AB2 step of a sphere from its acceleration `a` and angular acceleration `al` (Euler when
/// `FIRST`; the spin only with `ROT`).
#[inline(always)]
fn ab2<const FIRST: bool, const ROT: bool>(b: &mut Body, a: V3, al: V3, dt: Real) {
    let v_old = b.v;
    if FIRST {
        b.x += v_old * dt;
        b.v += a * dt;
        if ROT {
            b.w += al * dt;
        }
    } else {
        b.x += (v_old * 1.5 - b.v_prev * 0.5) * dt;
        b.v += (a * 1.5 - b.a_prev * 0.5) * dt;
        if ROT {
            b.w += (al * 1.5 - b.alpha_prev * 0.5) * dt;
        }
    }
    b.v_prev = v_old;
    b.a_prev = a;
    b.alpha_prev = al;
}

/// The update pass of an AB2 step over a range of spheres: each one's force and torque sums
/// `acc` turned into its step, the sums reset to the weight for the next step. Returns the
/// largest squared box-frame displacement from the list positions `x_ref`, box at height `zn`.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
pub(crate) fn ab2_pass<const FIRST: bool, const ROT: bool>(
    bodies: &mut [Body],
    acc: &mut [[V3; 2]],
    props: &PropTable,
    first_slot: usize,
    x_ref: &[V3],
    gravity: Real,
    dt: Real,
    zn: Real,
) -> Real {
    let mut d2: Real = 0.0;
    for (k, ((b, a), r)) in bodies.iter_mut().zip(acc.iter_mut()).zip(x_ref).enumerate() {
        let pr = &props[first_slot + k];
        let [f, tq] = std::mem::replace(a, [weight(pr, gravity), V3::ZERO]);
        ab2::<FIRST, ROT>(b, f * pr.inv_m, tq * pr.inv_i, dt);
        d2 = max_fast(d2, disp2(b, r, zn));
    }
    d2
}

impl System {
    /// Advances the system by one time step dt.
    pub fn step(&mut self) {
        self.run(1);
    }

    /// Advances by `n` steps: AB2 in blocks of steps run by a team of threads (a block ends where
    /// the lists must be rebuilt), Verlet a step at a time.
    pub fn run(&mut self, n: u64) {
        let mut left = n;
        while left > 0 {
            match self.cfg.scheme {
                Scheme::Ab2 => {
                    self.maybe_rebuild(self.time);
                    left -= self.ab2_block(left);
                }
                Scheme::Verlet => {
                    self.verlet_step();
                    left -= 1;
                }
            }
        }
    }

    /// One velocity-Verlet step.
    fn verlet_step(&mut self) {
        let dt = self.cfg.dt;
        if !self.started {
            self.maybe_rebuild(self.time);
            self.force_pass(self.time, 0.0, Update::StoreOnly, None);
        }
        // the lists must hold for the positions the forces are computed at
        self.max_disp2 = Some(self.drift_pass(self.time + dt));
        self.maybe_rebuild(self.time + dt);
        self.force_pass(self.time + dt, dt, Update::VerletKick, None);
        self.max_disp2 = None;
        self.finish_steps(1);
    }

    /// The bookkeeping after `k` steps.
    fn finish_steps(&mut self, k: u64) {
        self.started = true;
        self.steps += k;
        self.time = self.steps as Real * self.cfg.dt;
        if self.rotation {
            self.counters.rotation_updates += k * self.bodies.len() as u64;
        }
    }

    /// Up to `n` AB2 steps on the current lists, by a team of threads (one parallel region; a
    /// barrier between the pair stage and the particle stage, one after it), or by one thread
    /// when that stepped faster (`TeamChoice`, timed over the blocks); stops after the
    /// first step that moves a sphere more than half the skin from its list position. Returns
    /// the steps done. Each thread computes its own pairs and spheres, always the same ones for a
    /// given team, and every value does not depend on which thread computed it.
    fn ab2_block(&mut self, n: u64) -> u64 {
        let t_block = std::time::Instant::now();
        let nb = self.bodies.len();
        let threads = self.team.size(nb, team_size(nb));
        // the spheres split by their work (contacts listed, fixed candidates), each pair given
        // to the thread of its first sphere, so that a thread mostly reads what it wrote
        let bounds = self.work_split(threads);
        let lim = 0.25 * self.cfg.skin * self.cfg.skin;
        let np = self.pairs.xi.len();
        // each sphere's force and torque sums, from its weight: one thread adds each pair's force
        // to its two spheres as it computes it (in pair order, the order in which a team's sphere
        // gathers the pair outputs: the same sums, bit for bit)
        let mut acc: Vec<[V3; 2]> = self
            .props
            .iter()
            .map(|p| [weight(p, self.cfg.gravity), V3::ZERO])
            .collect();
        let shared = Shared {
            acc: acc.as_mut_ptr(),
            bodies: self.bodies.as_mut_ptr(),
            slabs: self.slabs.as_mut_ptr(),
            touch: self.wall_touch.as_mut_ptr(),
            xi: self.pairs.xi.as_mut_ptr(),
            out: self.pair_out.as_mut_ptr(),
        };
        let (cfg, props, pairs) = (&self.cfg, &self.props, &self.pairs);
        let fixed = self.sgrid.as_ref().map(|_| &self.fixed_list);
        let (rot, dt, steps0, started) = (self.rotation, cfg.dt, self.steps, self.started);
        // the pairs each team thread computes (one thread scatters every pair in order instead)
        let owned: Vec<Vec<u32>> = if threads == 1 {
            Vec::new()
        } else {
            let mut owner = vec![0u8; nb];
            for k in 0..threads {
                owner[bounds[k]..bounds[k + 1]].fill(k as u8);
            }
            let mut v = vec![Vec::with_capacity(np / threads + 16); threads];
            for (q, &i) in self.pairs.i.iter().enumerate() {
                v[owner[i as usize] as usize].push(q as u32);
            }
            v
        };
        let near = &self.near_spheres();
        let barrier = SpinBarrier::new(threads);
        let slots: Vec<Slot> = (0..threads).map(|_| Slot::default()).collect();
        let timed = threads > 1;
        let blk = Block {
            sh: &shared,
            bounds: &bounds,
            n,
            timed,
            steps0,
            dt,
            threads,
            nb,
            np,
            cfg,
            props,
            pairs,
            rot,
            owned: &owned,
            fixed,
            started,
            near,
            barrier: &barrier,
            slots: &slots,
            lim,
        };
        let unit = wide::unit();
        let (done, over, d2) = run_team(threads, |k| team_thread_on(unit, &blk, k));
        if timed {
            let busy: Vec<f64> = slots
                .iter()
                .map(|s| s.busy_ns.load(Ordering::Relaxed) as f64)
                .collect();
            self.rebalance(&busy);
        }
        self.counters.fixed_slot_overflows += over;
        self.max_disp2 = Some(d2);
        self.finish_steps(done);
        self.team
            .record(threads, done, t_block.elapsed().as_secs_f64());
        done
    }

    /// The spheres a wall or a fixed sphere may touch before the lists are next rebuilt: those
    /// touching a wall now (springs to clear), with fixed-sphere candidates, or within r + skin of
    /// a wall at their list position (a sphere moves at most skin/2 from it between rebuilds).
    /// Until then every other sphere feels only its weight and its pairs.
    fn near_spheres(&self) -> Vec<u32> {
        #[cfg(test)]
        if tests::EVERY_SPHERE_NEAR.get() {
            return (0..self.bodies.len() as u32).collect();
        }
        let c = &self.cfg.container;
        let fixed = self.sgrid.as_ref().map(|_| &self.fixed_list);
        (0..self.bodies.len())
            .filter(|&i| {
                let x = &self.pairs.x_ref[i];
                self.wall_touch[i] & WALL_BITS != 0
                    || fixed.is_some_and(|fl| fl.start[i + 1] > fl.start[i])
                    || c.clearance(x.x, x.y, x.z) < self.props[i].r + self.cfg.skin
            })
            .map(|i| i as u32)
            .collect()
    }

    /// Moves the team's shares toward equal busy times: a thread that was busy longer than the
    /// others for its share of the weight gets less of it (halfway to the balance, each block).
    fn rebalance(&mut self, busy: &[f64]) {
        let share = &mut self.team_share;
        if share.len() != busy.len() || busy.iter().any(|&b| b <= 0.0) {
            return;
        }
        // a thread's speed is its share over its busy time; the balanced share follows the speed
        let speed: Vec<f64> = share.iter().zip(busy).map(|(s, b)| s / b).collect();
        let total: f64 = speed.iter().sum();
        for (s, v) in share.iter_mut().zip(&speed) {
            *s = 0.5 * *s + 0.5 * v / total;
        }
    }

    /// Sphere bounds of `threads` contiguous ranges carrying the team's shares of the work (equal
    /// at first): a sphere weighs 4 plus its listed pair contacts plus twice its fixed-sphere
    /// candidates.
    fn work_split(&mut self, threads: usize) -> Vec<usize> {
        let nb = self.bodies.len();
        if threads == 1 {
            return vec![0, nb];
        }
        if self.team_share.len() != threads {
            self.team_share = vec![1.0 / threads as f64; threads];
        }
        let fixed = self.sgrid.as_ref().map(|_| &self.fixed_list);
        let w = |i: usize| -> u64 {
            let p = (self.pairs.start[i + 1] - self.pairs.start[i]) as u64;
            let f = fixed.map_or(0, |fl| (fl.start[i + 1] - fl.start[i]) as u64);
            4 + p + 2 * f
        };
        let total = (0..nb).map(w).sum::<u64>() as f64;
        let mut cut = 0.0;
        let cuts: Vec<f64> = self.team_share[..threads - 1]
            .iter()
            .map(|s| {
                cut += s * total;
                cut
            })
            .collect();
        let mut bounds = vec![0];
        let mut acc = 0u64;
        for i in 0..nb {
            acc += w(i);
            let k = bounds.len();
            if k < threads && acc as f64 >= cuts[k - 1] {
                bounds.push(i + 1);
            }
        }
        bounds.resize(threads, nb);
        bounds.push(nb);
        bounds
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
        let props = &self.props;
        type Item<'a> = (usize, ((&'a mut Body, &'a mut Slab), &'a mut u8));
        let work = |(i, ((b, slab), touch)): Item| -> (u64, Real) {
            let pr = &props[i];
            let (f0, t0) = pair_sums(&ctx, i, weight(pr, ctx.gravity));
            let (f, tq, over) = particle_forces(&ctx, i, b, pr, slab, touch, f0, t0);
            apply(u, b, f * pr.inv_m, tq * pr.inv_i, dt, rot);
            (over, zn.map_or(0.0, |z| disp2(b, &x_ref[i], z)))
        };
        let merge = |a: (u64, Real), b: (u64, Real)| (a.0 + b.0, a.1.max(b.1));
        let (over, d2) = if self.bodies.len() >= PAR_MIN {
            self.bodies
                .par_iter_mut()
                .zip(self.slabs.par_iter_mut())
                .zip(self.wall_touch.par_iter_mut())
                .enumerate()
                .with_min_len(128)
                .map(work)
                .reduce(|| (0, 0.0), merge)
        } else {
            self.bodies
                .iter_mut()
                .zip(self.slabs.iter_mut())
                .zip(self.wall_touch.iter_mut())
                .enumerate()
                .map(work)
                .fold((0, 0.0), merge)
        };
        self.counters.fixed_slot_overflows += over;
        d2
    }
}

/// Near spheres between a slab's prefetch and its use (each takes a few ns, a miss about 100).
const AHEAD: usize = 24;
/// Slabs (bytes, all of a bed's) above which the near stage prefetches them: past the caches'
/// reach at N = 1e5 (31 MB) it buys 5-10 %, at 1e4 (3 MB, served from L2/L3) it costs 2 %.
const PREFETCH_SLABS_ABOVE: usize = 8 << 20;

/// One team thread's share of an AB2 block (see `System::ab2_block`): its pairs, then its
/// spheres, step by step; inlined into each vector unit's build.
#[inline(always)]
fn team_thread(blk: &Block, k: usize) -> (u64, u64, Real) {
    let Block {
        sh,
        bounds,
        n,
        timed,
        steps0,
        dt,
        threads,
        nb,
        np,
        cfg,
        props,
        pairs,
        rot,
        owned,
        fixed,
        started,
        near,
        barrier,
        slots,
        lim,
    } = *blk;
    let br = bounds[k]..bounds[k + 1];
    // whether the near stage prefetches slabs: the bed's size decides, once a block
    let pf = nb * std::mem::size_of::<Slab>() > PREFETCH_SLABS_ABOVE;
    let (mut done, mut over_total, mut d2_all) = (0u64, 0u64, 0.0);
    let mut busy = std::time::Duration::ZERO;
    while done < n {
        let t_pair = timed.then(std::time::Instant::now);
        let step = steps0 + done;
        let t = step as Real * dt;
        // pair stage: this thread's pairs, reading every sphere
        if threads == 1 {
            // SAFETY: one thread: nothing else reads or writes these arrays meanwhile.
            let bodies = unsafe { std::slice::from_raw_parts(sh.bodies, nb) };
            let acc = unsafe { std::slice::from_raw_parts_mut(sh.acc, nb) };
            let xi = unsafe { std::slice::from_raw_parts_mut(sh.xi, np) };
            scatter_pairs(&cfg.families.pair, bodies, props, pairs, xi, acc, dt, rot);
        } else {
            // SAFETY: no sphere is written in this stage; each pair's spring and output
            // are written by the one thread that owns its range (barrier-separated).
            let bodies = unsafe { std::slice::from_raw_parts(sh.bodies, nb) };
            for &q in &owned[k] {
                let q = q as usize;
                let (a, b) = (pairs.i[q] as usize, pairs.j[q] as usize);
                let (xi, o) = unsafe { (&mut *sh.xi.add(q), &mut *sh.out.add(q)) };
                *o = pair_force(
                    &cfg.families.pair,
                    &bodies[a],
                    &bodies[b],
                    &props[a],
                    &props[b],
                    xi,
                    dt,
                    rot,
                );
            }
        }
        if let Some(t0) = t_pair {
            busy += t0.elapsed();
        }
        barrier.wait();
        let t_part = timed.then(std::time::Instant::now);
        // particle stage: this thread's spheres, reading every pair output
        let (zc, vc) = cfg.container.drive.at(t);
        let zn = cfg.container.drive.at((step + 1) as Real * dt).0;
        // SAFETY: the pair outputs are not written in this stage.
        let pair_out = unsafe { std::slice::from_raw_parts(sh.out as *const [V3; 3], np) };
        let ctx = ParticleCtx::new(cfg, zc, vc, fixed, pairs, pair_out, dt, rot);
        let mut over = 0u64;
        // SAFETY: sphere i, its sums, slab and wall mask belong to this thread's range
        // alone (one thread: to it).
        let (bodies, acc, slabs, touch) = unsafe {
            (
                std::slice::from_raw_parts_mut(sh.bodies.add(br.start), br.len()),
                std::slice::from_raw_parts_mut(sh.acc.add(br.start), br.len()),
                std::slice::from_raw_parts_mut(sh.slabs.add(br.start), br.len()),
                std::slice::from_raw_parts_mut(sh.touch.add(br.start), br.len()),
            )
        };
        if threads > 1 {
            for (s, a) in acc.iter_mut().enumerate() {
                let i = br.start + s;
                let (f, tq) = pair_sums(&ctx, i, weight(&props[i], cfg.gravity));
                *a = [f, tq];
            }
        }
        // walls and fixed spheres on the spheres they may touch, added to the pair sums
        // in the order a sphere adds them; then every sphere's update
        let lo = near.partition_point(|&i| (i as usize) < br.start);
        let hi = near.partition_point(|&i| (i as usize) < br.end);
        for (j, &i) in near[lo..hi].iter().enumerate() {
            // a sphere that held a spring last step reads its slab: ask for it ahead
            if pf {
                if let Some(&ia) = near[lo..hi].get(j + AHEAD) {
                    let sa = ia as usize - br.start;
                    if touch[sa] != 0 {
                        prefetch(&slabs[sa]);
                    }
                }
            }
            // sphere i is slot s of this thread's range
            let (i, s) = (i as usize, i as usize - br.start);
            let a = &mut acc[s];
            let (f, tq, o) = particle_forces(
                &ctx,
                i,
                &bodies[s],
                &props[i],
                &mut slabs[s],
                &mut touch[s],
                a[0],
                a[1],
            );
            *a = [f, tq];
            over += o;
        }
        let x_ref = &pairs.x_ref[br.clone()];
        let g = cfg.gravity;
        let d2 = match (!started && done == 0, rot) {
            (true, true) => ab2_pass::<true, true>(bodies, acc, props, br.start, x_ref, g, dt, zn),
            (true, false) => {
                ab2_pass::<true, false>(bodies, acc, props, br.start, x_ref, g, dt, zn)
            }
            (false, true) => {
                ab2_pass::<false, true>(bodies, acc, props, br.start, x_ref, g, dt, zn)
            }
            (false, false) => {
                ab2_pass::<false, false>(bodies, acc, props, br.start, x_ref, g, dt, zn)
            }
        };
        if let Some(t0) = t_part {
            busy += t0.elapsed();
        }
        slots[k].over.store(over, Ordering::Relaxed);
        slots[k].d2.store(d2.to_bits(), Ordering::Relaxed);
        barrier.wait();
        // every thread reduces the same slots the same way, so all stop together
        let mut d2_max: Real = 0.0;
        for s in slots {
            over_total += s.over.load(Ordering::Relaxed);
            d2_max = d2_max.max(Real::from_bits(s.d2.load(Ordering::Relaxed)));
        }
        d2_all = d2_max;
        done += 1;
        if d2_max > lim {
            break;
        }
    }
    slots[k]
        .busy_ns
        .store(busy.as_nanos() as u64, Ordering::Relaxed);
    (done, over_total, d2_all)
}

wide::dispatch!(team_thread_on, team_thread, (blk: &Block, k: usize) -> (u64, u64, Real));

/// What a team thread reads in an AB2 block.
#[derive(Clone, Copy)]
struct Block<'a> {
    sh: &'a Shared,
    /// Sphere range of each thread.
    bounds: &'a [usize],
    /// Most steps to take.
    n: u64,
    timed: bool,
    steps0: u64,
    dt: Real,
    threads: usize,
    nb: usize,
    np: usize,
    cfg: &'a SystemConfig,
    props: &'a PropTable,
    pairs: &'a PairList,
    rot: bool,
    /// The pairs each thread computes (team only).
    owned: &'a [Vec<u32>],
    fixed: Option<&'a FixedList>,
    started: bool,
    /// The spheres walls or fixed spheres may touch (see `System::near_spheres`).
    near: &'a [u32],
    barrier: &'a SpinBarrier,
    slots: &'a [Slot],
    /// The squared displacement (skin/2)^2 that ends the block.
    lim: Real,
}

/// Squared displacement of a sphere from its list position (box frame, box at height `zc`).
#[inline(always)]
fn disp2(b: &Body, r: &V3, zc: Real) -> Real {
    (b.x - V3::new(r.x, r.y, r.z + zc)).norm2()
}

/// What a team thread reports after a step (the reduction) and after its block (its busy time),
/// alone on its cache lines.
#[derive(Default)]
#[repr(align(128))]
struct Slot {
    over: AtomicU64,
    d2: AtomicU64,
    busy_ns: AtomicU64,
}

/// The arrays the team writes, each element by one thread in a stage (see `ab2_block`).
struct Shared {
    acc: *mut [V3; 2],
    bodies: *mut Body,
    slabs: *mut Slab,
    touch: *mut u8,
    xi: *mut V3,
    out: *mut [V3; 3],
}

// SAFETY: the team's stages are separated by barriers and each element is written by one thread
// per stage; the pointers outlive the scoped team.
unsafe impl Sync for Shared {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::preset;
    use crate::state::{FIXED_HELD, NO_FIXED};
    use std::cell::Cell;

    thread_local! {
        /// Makes every sphere check its walls and fixed spheres every step (the reference).
        pub(super) static EVERY_SPHERE_NEAR: Cell<bool> = const { Cell::new(false) };
    }

    fn bed(name: &str, n: usize) -> System {
        let mut scene = preset(name).unwrap();
        scene.particles.as_mut().unwrap().count = n;
        let b = scene.build().unwrap();
        System::new(b.config, &b.spheres, &b.fixed).unwrap()
    }

    #[test]
    fn skipping_the_spheres_far_from_walls_and_fixed_spheres_changes_no_bit() {
        for name in ["paper/steady-1000-40", "paper/undulation-1300"] {
            let (mut fast, mut every) = (bed(name, 300), bed(name, 300));
            let (mut walls, mut fixed, mut skipped) = (false, false, false);
            // a copy restored from `fast` once it holds a fixed spring, then run beside it: the
            // held bit is not in the checkpoint but read back from the slabs
            let mut back: Option<System> = None;
            for _ in 0..40 {
                fast.run(500);
                if let Some(b) = back.as_mut() {
                    b.run(500);
                    assert_eq!(b.state_bytes(), fast.state_bytes(), "{name} restored");
                    assert_eq!(b.wall_touch, fast.wall_touch, "{name} restored");
                } else if fast.wall_touch.iter().any(|&t| t & FIXED_HELD != 0) {
                    let mut b = bed(name, 300);
                    b.restore_state(&fast.state_bytes()).unwrap();
                    assert_eq!(b.wall_touch, fast.wall_touch, "{name} restored");
                    back = Some(b);
                }
                EVERY_SPHERE_NEAR.set(true);
                every.run(500);
                EVERY_SPHERE_NEAR.set(false);
                assert_eq!(fast.bodies, every.bodies, "{name} at step {}", fast.steps);
                assert_eq!(fast.slabs, every.slabs, "{name} at step {}", fast.steps);
                walls |= fast.wall_touch.iter().any(|&t| t & WALL_BITS != 0);
                fixed |= fast.slabs.iter().any(|s| s.fix_id[0] != NO_FIXED);
                skipped |= fast.near_spheres().len() < fast.len();
            }
            // the comparison saw wall contacts, fixed-sphere contacts where the bed has them,
            // and spheres left out of the wall and fixed-sphere checks
            assert!(walls && skipped, "{name}: walls {walls}, skipped {skipped}");
            assert!(fixed || fast.fixed.is_empty(), "{name}: no fixed contact");
            assert!(
                back.is_some() || fast.fixed.is_empty(),
                "{name}: no spring held to restore"
            );
        }
    }
}
