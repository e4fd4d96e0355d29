//! What the AB2 update pass's memory traffic costs on this machine, with no contact work: the
//! solver's own pass over its body layout (a 144-byte body, 48 bytes of force sums, a 24-byte
//! list position: about 410 bytes a sphere read or written), beside the same arithmetic on a
//! structure of arrays (27 arrays, lanes across spheres), at a given bed size. It says whether the
//! pass is bound by its instructions or by its bytes, and how its cost grows once the bed leaves
//! the caches (`granvdf bench traffic`, docs/performance.md).

use crate::integrate::ab2_pass;
use crate::math::{max_fast, Real, V3};
use crate::state::{Body, PropTable, Props};
use crate::wide;

/// Bytes the update pass reads or writes per sphere: the body twice, the sums twice, the list
/// position once.
pub const PASS_BYTES: usize = 2 * std::mem::size_of::<Body>()
    + 2 * std::mem::size_of::<[V3; 2]>()
    + std::mem::size_of::<V3>();

/// One bed size timed: nanoseconds per sphere and step for the solver's pass and for the same
/// arithmetic on a structure of arrays (best of `repeats` runs of `steps` steps each).
#[derive(Clone, Copy, Debug)]
pub struct Traffic {
    /// Spheres N.
    pub particles: usize,
    /// Passes per timed run.
    pub steps: u64,
    /// ns per sphere and pass, the solver's pass over its bodies.
    pub body_ns: f64,
    /// ns per sphere and pass, the same arithmetic on the structure of arrays.
    pub soa_ns: f64,
}

/// Times both layouts at `n` spheres; `steps` passes per run, best of `repeats`.
pub fn update_traffic(n: usize, steps: u64, repeats: usize) -> Traffic {
    let n = n.max(1);
    let props = PropTable::new(vec![Props::of_diameter(1.0); n]);
    let mut bodies: Vec<Body> = (0..n)
        .map(|i| {
            let s = i as Real;
            Body {
                x: V3::new(s, 0.5 * s, 1.0),
                v: V3::new(0.1, -0.2, 0.3),
                w: V3::new(0.01, 0.02, 0.03),
                ..Body::default()
            }
        })
        .collect();
    let x_ref: Vec<V3> = bodies.iter().map(|b| b.x).collect();
    let mut acc = vec![[V3::ZERO; 2]; n];
    let mut soa = Soa::new(&bodies);
    let (dt, g) = (1e-4, 1.0);
    let mut best = (f64::INFINITY, f64::INFINITY);
    let mut sink = 0.0;
    let unit = wide::unit();
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            sink += body_pass(unit, &mut bodies, &mut acc, &props, &x_ref, g, dt);
        }
        best.0 = best.0.min(t0.elapsed().as_secs_f64());
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            sink += soa_pass(unit, &mut soa, g, dt);
        }
        best.1 = best.1.min(t0.elapsed().as_secs_f64());
    }
    std::hint::black_box(sink);
    let per = 1e9 / (n as f64 * steps.max(1) as f64);
    Traffic {
        particles: n,
        steps,
        body_ns: best.0 * per,
        soa_ns: best.1 * per,
    }
}

#[inline(always)]
fn body_inner(
    bodies: &mut [Body],
    acc: &mut [[V3; 2]],
    props: &PropTable,
    x_ref: &[V3],
    g: Real,
    dt: Real,
) -> Real {
    ab2_pass::<false, true>(bodies, acc, props, 0, x_ref, g, dt, 0.0)
}
wide::dispatch!(body_pass, body_inner, (bodies: &mut [Body], acc: &mut [[V3; 2]], props: &PropTable, x_ref: &[V3], g: Real, dt: Real) -> Real);

/// The state as 27 flat arrays: position, velocity, spin, the three histories, force and torque
/// sums, list position, each by component.
struct Soa {
    x: [Vec<Real>; 3],
    v: [Vec<Real>; 3],
    w: [Vec<Real>; 3],
    ap: [Vec<Real>; 3],
    alp: [Vec<Real>; 3],
    vp: [Vec<Real>; 3],
    f: [Vec<Real>; 3],
    t: [Vec<Real>; 3],
    xr: [Vec<Real>; 3],
}

impl Soa {
    fn new(bodies: &[Body]) -> Self {
        let c = |g: &dyn Fn(&Body) -> V3| -> [Vec<Real>; 3] {
            [
                bodies.iter().map(|b| g(b).x).collect(),
                bodies.iter().map(|b| g(b).y).collect(),
                bodies.iter().map(|b| g(b).z).collect(),
            ]
        };
        let zero = || c(&|_| V3::ZERO);
        Soa {
            x: c(&|b| b.x),
            v: c(&|b| b.v),
            w: c(&|b| b.w),
            ap: zero(),
            alp: zero(),
            vp: zero(),
            f: zero(),
            t: zero(),
            xr: c(&|b| b.x),
        }
    }
}

/// Spheres per tile of the structure-of-arrays pass (their squared displacements stay in L1).
const TILE: usize = 64;

#[inline(always)]
fn soa_inner(s: &mut Soa, g: Real, dt: Real) -> Real {
    let (inv_m, inv_i) = (1.0, 10.0);
    let n = s.x[0].len();
    let mut d2: Real = 0.0;
    for lo in (0..n).step_by(TILE) {
        let hi = (lo + TILE).min(n);
        let mut tile = [0.0; TILE];
        let d = &mut tile[..hi - lo];
        for k in 0..3 {
            let w0 = if k == 2 { -g } else { 0.0 };
            let x = &mut s.x[k][lo..hi];
            let v = &mut s.v[k][lo..hi];
            let w = &mut s.w[k][lo..hi];
            let ap = &mut s.ap[k][lo..hi];
            let alp = &mut s.alp[k][lo..hi];
            let vp = &mut s.vp[k][lo..hi];
            let f = &mut s.f[k][lo..hi];
            let t = &mut s.t[k][lo..hi];
            let xr = &s.xr[k][lo..hi];
            for i in 0..d.len() {
                let (a, al) = (f[i] * inv_m, t[i] * inv_i);
                let v_old = v[i];
                x[i] += (v_old * 1.5 - vp[i] * 0.5) * dt;
                v[i] += (a * 1.5 - ap[i] * 0.5) * dt;
                w[i] += (al * 1.5 - alp[i] * 0.5) * dt;
                (vp[i], ap[i], alp[i]) = (v_old, a, al);
                (f[i], t[i]) = (w0, 0.0);
                let dx = x[i] - xr[i];
                d[i] += dx * dx;
            }
        }
        d2 = d.iter().fold(d2, |m, &q| max_fast(m, q));
    }
    d2
}
wide::dispatch!(soa_pass, soa_inner, (s: &mut Soa, g: Real, dt: Real) -> Real);

#[cfg(test)]
mod tests {
    use super::*;

    /// The structure-of-arrays replica does the solver's arithmetic: after a few passes from the
    /// same state its positions, velocities and spins are the body pass's, bit for bit.
    #[test]
    fn the_replica_steps_as_the_solver_does() {
        let n = 70; // more than one tile
        let props = PropTable::new(vec![Props::of_diameter(1.0); n]);
        let mut bodies: Vec<Body> = (0..n)
            .map(|i| Body {
                x: V3::new(i as Real, 0.3, 1.0 + 0.01 * i as Real),
                v: V3::new(0.1 * i as Real, -0.2, 0.3),
                w: V3::new(0.01, 0.02 * i as Real, 0.03),
                ..Body::default()
            })
            .collect();
        let x_ref: Vec<V3> = bodies.iter().map(|b| b.x).collect();
        let mut acc = vec![[V3::ZERO; 2]; n];
        let mut soa = Soa::new(&bodies);
        let unit = wide::unit();
        for _ in 0..5 {
            let a = body_pass(unit, &mut bodies, &mut acc, &props, &x_ref, 1.0, 1e-3);
            let b = soa_pass(unit, &mut soa, 1.0, 1e-3);
            assert_eq!(a.to_bits(), b.to_bits());
        }
        for (i, b) in bodies.iter().enumerate() {
            for (k, (x, (v, w))) in [b.x.x, b.x.y, b.x.z]
                .into_iter()
                .zip([b.v.x, b.v.y, b.v.z].into_iter().zip([b.w.x, b.w.y, b.w.z]))
                .enumerate()
            {
                assert_eq!(x.to_bits(), soa.x[k][i].to_bits(), "x, sphere {i}");
                assert_eq!(v.to_bits(), soa.v[k][i].to_bits(), "v, sphere {i}");
                assert_eq!(w.to_bits(), soa.w[k][i].to_bits(), "w, sphere {i}");
            }
        }
        let t = update_traffic(100, 10, 1);
        assert!(t.body_ns > 0.0 && t.soa_ns > 0.0 && t.body_ns.is_finite());
    }
}
