//! Pair forces of an interacting ensemble: the pair law (harmonic soft spheres or a user closure
//! for the force magnitude), the gather of per-particle accelerations over the cell list (each
//! particle sums its own neighbours in a fixed order: no atomics, no scatter, the same bits on any
//! thread count), the O(N^2) brute-force reference, and the potential energy.

use crate::cells::{BoxGeom, CellList};
use rayon::prelude::*;

/// A central, repulsive or attractive pair interaction with a finite cutoff.
pub trait PairLaw: Sync {
    /// Cutoff distance > 0 beyond which the force is zero, in \[x\].
    fn cutoff(&self) -> f64;
    /// Force magnitude F(r) = -dU/dr (positive = repulsive) at 0 < r < cutoff, in \[m\]\[u\]/\[t\].
    fn force(&self, r: f64) -> f64;
    /// Pair energy U(r) at r < cutoff, in \[m\]\[u\]^2; NaN when unknown (a force-only closure).
    fn energy(&self, _r: f64) -> f64 {
        f64::NAN
    }
}

/// Harmonic soft spheres of diameter sigma: U(r) = eps/2 (1 - r/sigma)^2 for r < sigma.
///
/// ```
/// use granvdf_langevin::pair::{PairLaw, SoftSphere};
/// let p = SoftSphere { eps: 2.0, sigma: 0.5 };
/// assert_eq!(p.force(0.25), 2.0);          // eps/sigma (1 - r/sigma)
/// assert_eq!(p.energy(0.25), 0.25);
/// assert_eq!(p.cutoff(), 0.5);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftSphere {
    /// Strength eps >= 0 (the energy at full overlap is eps/2), in \[m\]\[u\]^2.
    pub eps: f64,
    /// Diameter sigma > 0 (the cutoff), in \[x\].
    pub sigma: f64,
}

impl PairLaw for SoftSphere {
    #[inline(always)]
    fn cutoff(&self) -> f64 {
        self.sigma
    }
    #[inline(always)]
    fn force(&self, r: f64) -> f64 {
        self.eps / self.sigma * (1.0 - r / self.sigma)
    }
    #[inline(always)]
    fn energy(&self, r: f64) -> f64 {
        let s = 1.0 - r / self.sigma;
        0.5 * self.eps * s * s
    }
}

/// A user pair law given by its force magnitude F(r) (repulsive > 0) below `cutoff`.
///
/// ```
/// use granvdf_langevin::pair::{PairFn, PairLaw};
/// let p = PairFn { cutoff: 1.0, force: |r: f64| (1.0 - r).powi(2) };
/// assert_eq!(p.force(0.5), 0.25);
/// assert!(p.energy(0.5).is_nan());
/// ```
pub struct PairFn<F> {
    /// Cutoff distance > 0, in \[x\].
    pub cutoff: f64,
    /// The force magnitude F(r), in \[m\]\[u\]/\[t\].
    pub force: F,
}

impl<F: Fn(f64) -> f64 + Sync> PairLaw for PairFn<F> {
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    fn force(&self, r: f64) -> f64 {
        (self.force)(r)
    }
}

/// Adds the acceleration on particle `i` (position `xi`) from its neighbours in the cell list,
/// visited cell by cell in the fixed neighbour order, by index inside a cell. Returns the pair
/// energy of `i` with them (each pair counted once per partner; NaN for a force-only law).
#[inline(always)]
fn gather_one<const D: usize, L: PairLaw>(
    cl: &CellList<D>,
    b: &BoxGeom,
    law: &L,
    inv_m: f64,
    i: usize,
    xi: &[f64; D],
    a: &mut [f64; D],
) -> f64 {
    let rc2 = law.cutoff() * law.cutoff();
    let mut e = 0.0;
    let wi = b.fold(xi);
    for &cell in cl.neighbour_cells(cl.cell(i)) {
        let (lo, hi) = (cl.start[cell as usize] as usize, cl.start[cell as usize + 1] as usize);
        for slot in lo..hi {
            if cl.order[slot] as usize == i {
                continue;
            }
            let d = b.separation(&wi, &cl.pos[slot]);
            let r2: f64 = d.iter().map(|v| v * v).sum();
            if r2 < rc2 && r2 > 0.0 {
                let r = r2.sqrt();
                let f = law.force(r) * inv_m / r;
                for c in 0..D {
                    a[c] += f * d[c];
                }
                e += law.energy(r);
            }
        }
    }
    e
}

/// The pair acceleration of every particle at positions `x` (cell list `cl` already built from
/// `x`), in \[u\]/\[t\]: `out[i] = sum_j F(r_ij) (x_i - x_j) / (m r_ij)`. Parallel over particles,
/// each a fixed-order gather, so the result does not depend on the thread count. Returns the
/// total pair energy (NaN for a force-only law).
pub fn pair_accelerations<const D: usize, L: PairLaw>(
    cl: &CellList<D>,
    b: &BoxGeom,
    law: &L,
    mass: f64,
    x: &[[f64; D]],
    out: &mut [[f64; D]],
) -> f64 {
    let inv_m = 1.0 / mass;
    let energies: Vec<f64> = out
        .par_chunks_mut(256)
        .enumerate()
        .map(|(ch, block)| {
            let mut e = 0.0;
            for (k, a) in block.iter_mut().enumerate() {
                let i = ch * 256 + k;
                *a = [0.0; D];
                e += gather_one(cl, b, law, inv_m, i, &x[i], a);
            }
            e
        })
        .collect();
    0.5 * energies.iter().sum::<f64>()
}

/// The same accelerations and energy by the O(N^2) double loop over all pairs (the reference for
/// the cell list; not for production).
///
/// ```
/// use granvdf_langevin::cells::{BoxGeom, Boundary};
/// use granvdf_langevin::pair::{brute_force_accelerations, SoftSphere};
/// let b = BoxGeom { length: 4.0, boundary: Boundary::Periodic };
/// let mut a = vec![[0.0]; 2];
/// let e = brute_force_accelerations(&b, &SoftSphere { eps: 1.0, sigma: 1.0 }, 1.0, &[[0.25], [3.75]], &mut a);
/// assert_eq!(a, vec![[0.5], [-0.5]]); // overlap 1/2 across the periodic face
/// assert_eq!(e, 0.125);
/// ```
pub fn brute_force_accelerations<const D: usize, L: PairLaw>(
    b: &BoxGeom,
    law: &L,
    mass: f64,
    x: &[[f64; D]],
    out: &mut [[f64; D]],
) -> f64 {
    let rc2 = law.cutoff() * law.cutoff();
    let mut e = 0.0;
    out.iter_mut().for_each(|a| *a = [0.0; D]);
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = b.separation(&b.fold(&x[i]), &b.fold(&x[j]));
            let r2: f64 = d.iter().map(|v| v * v).sum();
            if r2 < rc2 && r2 > 0.0 {
                let r = r2.sqrt();
                let f = law.force(r) / (mass * r);
                for c in 0..D {
                    out[i][c] += f * d[c];
                    out[j][c] -= f * d[c];
                }
                e += law.energy(r);
            }
        }
    }
    e
}
