//! Contact forces: the mobile-pair stage (one result per listed pair) and the per-particle stage
//! (gravity, gathered pair forces, walls, fixed spheres). Each particle sums its terms in a fixed
//! order, so the result does not depend on the thread count.

use crate::contact::{normal_force, tangential_force, ContactGeom, ContactParams};
use crate::container::{Container, Wall, WALLS, WALL_NORMALS};
use crate::math::{Real, V3};
use crate::state::{
    Body, FixedList, PairList, PropTable, Props, Slab, FIXED_HELD, FIXED_SLOTS, J_SIDE, NO_FIXED,
    WALL_BITS,
};
use crate::system::{Families, SystemConfig};
use rayon::prelude::*;

/// Below this many items a stage runs on the calling thread (rayon's overhead would dominate).
pub(crate) const PAR_MIN: usize = 512;

/// Force on i and torques on i and j of one mobile pair; updates its spring.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
pub(crate) fn pair_force(
    p: &ContactParams,
    bi: &Body,
    bj: &Body,
    pi: &Props,
    pj: &Props,
    xi: &mut V3,
    dt_hist: Real,
    rot: bool,
) -> [V3; 3] {
    let d = bi.x - bj.x;
    let rsum = pi.r + pj.r;
    let d2 = d.norm2();
    if d2 >= rsum * rsum {
        *xi = V3::ZERO;
        return [V3::ZERO; 3];
    }
    let dist = d2.sqrt();
    let n = d / dist;
    let s = bi.w * pi.r + bj.w * pj.r;
    let g = ContactGeom::new(
        n,
        rsum - dist,
        bi.v - bj.v,
        s,
        p.damp_mass(pi.m, Some(pj.m)),
    );
    let fnorm = normal_force(p, &g);
    let ft = tangential_force(p, &g, fnorm, xi, dt_hist);
    let f = n * fnorm + ft;
    if rot {
        let tq = n.cross(ft);
        [f, -(tq * pi.r), -(tq * pj.r)]
    } else {
        [f, V3::ZERO, V3::ZERO]
    }
}

/// Pair stage: evaluates every listed pair into `out` (force on i, torque on i, torque on j).
pub(crate) fn pair_stage(
    p: &ContactParams,
    bodies: &[Body],
    props: &PropTable,
    pairs: &mut PairList,
    out: &mut [[V3; 3]],
    dt_hist: Real,
    rot: bool,
) {
    let (pi, pj) = (&pairs.i, &pairs.j);
    let work = |(k, (xi, o)): (usize, (&mut V3, &mut [V3; 3]))| {
        let (a, b) = (pi[k] as usize, pj[k] as usize);
        *o = pair_force(
            p, &bodies[a], &bodies[b], &props[a], &props[b], xi, dt_hist, rot,
        );
    };
    if pairs.xi.len() >= PAR_MIN {
        pairs
            .xi
            .par_iter_mut()
            .zip(out.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(work);
    } else {
        pairs
            .xi
            .iter_mut()
            .zip(out.iter_mut())
            .enumerate()
            .for_each(work);
    }
}

/// Read-only context of the per-particle stage.
pub(crate) struct ParticleCtx<'a> {
    pub fam: &'a Families,
    pub container: &'a Container,
    pub gravity: Real,
    /// Container position and velocity.
    pub zc: Real,
    pub vc: Real,
    /// Fixed-sphere candidates per sphere (None: the scene has no fixed spheres).
    pub fixed: Option<&'a FixedList>,
    pub pairs: &'a PairList,
    pub pair_out: &'a [[V3; 3]],
    pub dt_hist: Real,
    pub rot: bool,
}

impl<'a> ParticleCtx<'a> {
    #[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
    pub fn new(
        cfg: &'a SystemConfig,
        zc: Real,
        vc: Real,
        fixed: Option<&'a FixedList>,
        pairs: &'a PairList,
        pair_out: &'a [[V3; 3]],
        dt_hist: Real,
        rot: bool,
    ) -> Self {
        ParticleCtx {
            fam: &cfg.families,
            container: &cfg.container,
            gravity: cfg.gravity,
            zc,
            vc,
            fixed,
            pairs,
            pair_out,
            dt_hist,
            rot,
        }
    }
}

/// Force and torque of one contact of i with an immobile partner (wall or fixed sphere) moving at `vw`.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
fn immobile_contact(
    p: &ContactParams,
    b: &Body,
    pr: &Props,
    n: V3,
    delta: Real,
    vw: V3,
    xi: &mut V3,
    dt_hist: Real,
    rot: bool,
) -> (V3, V3) {
    let s = b.w * pr.r;
    let g = ContactGeom::new(n, delta, b.v - vw, s, p.damp_mass(pr.m, None));
    let fnorm = normal_force(p, &g);
    let ft = tangential_force(p, &g, fnorm, xi, dt_hist);
    let tq = if rot { -(n.cross(ft) * pr.r) } else { V3::ZERO };
    (n * fnorm + ft, tq)
}

/// Weight of a sphere, -m g e_z: where its force sum starts.
#[inline(always)]
pub(crate) fn weight(pr: &Props, gravity: Real) -> V3 {
    V3::new(0.0, 0.0, -pr.m * gravity)
}

/// Pair stage of one thread that owns every sphere: each listed pair in order, its force and
/// torques added to the sums `acc` (force, torque) of its two spheres; near misses add nothing
/// (the exact zero that a gathered near miss adds leaves a sum's bits as they are).
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
pub(crate) fn scatter_pairs(
    p: &ContactParams,
    bodies: &[Body],
    props: &PropTable,
    pairs: &PairList,
    xi: &mut [V3],
    acc: &mut [[V3; 2]],
    dt_hist: Real,
    rot: bool,
) {
    for (q, xi) in xi.iter_mut().enumerate() {
        let (a, b) = (pairs.i[q] as usize, pairs.j[q] as usize);
        let (ba, bb) = (&bodies[a], &bodies[b]);
        let (pa, pb) = (&props[a], &props[b]);
        let d = ba.x - bb.x;
        let rsum = pa.r + pb.r;
        if d.norm2() >= rsum * rsum {
            *xi = V3::ZERO;
            continue;
        }
        let o = pair_force(p, ba, bb, pa, pb, xi, dt_hist, rot);
        acc[a][0] += o[0];
        acc[b][0] -= o[0];
        if rot {
            acc[a][1] += o[1];
            acc[b][1] += o[2];
        }
    }
}

/// Total force and torque on a particle, from the weight and pair sums `(f0, tq0)` on; updates
/// its wall and fixed-sphere springs. Returns the number of fixed contacts that found no slot.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
pub(crate) fn particle_forces(
    c: &ParticleCtx,
    i: usize,
    b: &Body,
    pr: &Props,
    slab: &mut Slab,
    touch: &mut u8,
    f0: V3,
    tq0: V3,
) -> (V3, V3, u64) {
    let (mut f, mut tq) = (f0, tq0);
    let vw = V3::new(0.0, 0.0, c.vc);
    let zb = b.x.z - c.zc;
    (f, tq) = wall_forces(c, b, pr, zb, vw, slab, touch, f, tq);
    match c.fixed {
        Some(fl) => fixed_forces(c, fl, i, b, pr, zb, vw, slab, touch, f, tq),
        None => (f, tq, 0),
    }
}

/// Force and torque on sphere `i` from its pair contacts (the pair stage's outputs, each pair
/// computed once: the second sphere takes the reaction and its own torque), added to `f0`.
#[inline(always)]
pub(crate) fn pair_sums(c: &ParticleCtx, i: usize, f0: V3) -> (V3, V3) {
    let (mut f, mut tq) = (f0, V3::ZERO);
    let (s, e) = (c.pairs.start[i] as usize, c.pairs.start[i + 1] as usize);
    for &mk in &c.pairs.members[s..e] {
        let o = &c.pair_out[(mk & !J_SIDE) as usize];
        if mk & J_SIDE == 0 {
            f += o[0];
            tq += o[1];
        } else {
            f -= o[0];
            tq += o[2];
        }
    }
    (f, tq)
}

/// Force and torque from the box walls at height `zb` in the box frame: overlaps first; the
/// contact code runs only for touching walls or tangential springs still to clear.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
fn wall_forces(
    c: &ParticleCtx,
    b: &Body,
    pr: &Props,
    zb: f64,
    vw: V3,
    slab: &mut Slab,
    touch: &mut u8,
    mut f: V3,
    mut tq: V3,
) -> (V3, V3) {
    // a free sphere away from the walls (the common case) costs one test
    let was = *touch & WALL_BITS;
    if !c.container.touches_a_wall(b.x.x, b.x.y, zb, pr.r) && was == 0 {
        return (f, tq);
    }
    let deltas = c.container.wall_overlaps(b.x.x, b.x.y, zb, pr.r);
    let touching = deltas.iter().fold(0u8, |m, &d| (m << 1) | (d > 0.0) as u8);
    // only the walls touched now or at the last evaluation: the others' springs are already 0
    let active = touching | was;
    for k in 0..WALLS {
        if active & (1 << (WALLS - 1 - k)) == 0 {
            continue;
        }
        let xi = &mut slab.wall_xi[k];
        if deltas[k] > 0.0 {
            let p = match k {
                k if k == Wall::Bottom as usize => &c.fam.bottom,
                k if k == Wall::Top as usize => &c.fam.top,
                _ => &c.fam.side,
            };
            let (df, dt) = immobile_contact(
                p,
                b,
                pr,
                WALL_NORMALS[k],
                deltas[k],
                vw,
                xi,
                c.dt_hist,
                c.rot,
            );
            f += df;
            tq += dt;
        } else {
            *xi = V3::ZERO;
        }
    }
    *touch = touching | (*touch & FIXED_HELD);
    (f, tq)
}

/// Force and torque from the fixed spheres (scatterers, board) near sphere `i`, with their
/// tangential springs kept in the sphere's slots; the third value counts contacts beyond the slots.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
fn fixed_forces(
    c: &ParticleCtx,
    fl: &FixedList,
    i: usize,
    b: &Body,
    pr: &Props,
    zb: f64,
    vw: V3,
    slab: &mut Slab,
    touch: &mut u8,
    mut f: V3,
    mut tq: V3,
) -> (V3, V3, u64) {
    let mut overflow = 0;
    let r = pr.r;
    let pb = V3::new(b.x.x, b.x.y, zb);
    let cands = &fl.entries[fl.start[i] as usize..fl.start[i + 1] as usize];
    if cands.is_empty() {
        return (f, tq, 0);
    }
    let mut ids = [NO_FIXED; FIXED_SLOTS];
    let mut xis = [V3::ZERO; FIXED_SLOTS];
    let mut cnt = 0;
    for e in cands {
        let d = pb - V3::new(e.x, e.y, e.z);
        let rsum = r + e.r;
        let d2 = d.norm2();
        if d2 >= rsum * rsum {
            continue;
        }
        let dist = d2.sqrt();
        let mut xi = V3::ZERO;
        for q in 0..FIXED_SLOTS {
            if slab.fix_id[q] == e.id {
                xi = slab.fix_xi[q];
                break;
            }
        }
        let (df, dt) = immobile_contact(
            &c.fam.fixed,
            b,
            pr,
            d / dist,
            rsum - dist,
            vw,
            &mut xi,
            c.dt_hist,
            c.rot,
        );
        f += df;
        tq += dt;
        if cnt < FIXED_SLOTS {
            ids[cnt] = e.id;
            xis[cnt] = xi;
            cnt += 1;
        } else {
            overflow += 1;
        }
    }
    if cnt > 0 || *touch & FIXED_HELD != 0 {
        slab.fix_id = ids;
        slab.fix_xi = xis;
        *touch = (*touch & WALL_BITS) | if cnt > 0 { FIXED_HELD } else { 0 };
    }
    (f, tq, overflow)
}
