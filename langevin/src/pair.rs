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
    /// Pair energy U(r) at r < cutoff with U(cutoff) = 0, in \[m\]\[u\]^2. The default
    /// integrates the force, U(r) = int_r^cutoff F(s) ds ([`energy_from_force`]); a law with a
    /// closed form overrides it.
    fn energy(&self, r: f64) -> f64 {
        energy_from_force(|s| self.force(s), r, self.cutoff())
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

/// A user pair law given by its force magnitude F(r) (repulsive > 0) below `cutoff`; its energy
/// is the integral of the force ([`energy_from_force`]).
///
/// ```
/// use granvdf_langevin::pair::{PairFn, PairLaw};
/// let p = PairFn { cutoff: 1.0, force: |r: f64| (1.0 - r).powi(2) };
/// assert_eq!(p.force(0.5), 0.25);
/// assert!((p.energy(0.5) - 0.5f64.powi(3) / 3.0).abs() < 1e-15);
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

/// Panels of [`energy_from_force`], geometrically spaced between r and the cutoff.
const PANELS: usize = 4;
/// Step of the tanh-sinh rule in t, and the largest |t| (weights there are below 1e-20).
const TS_STEP: f64 = 0.125;
const TS_T_MAX: f64 = 3.5;

/// The integral of `f` over [a, b] by the tanh-sinh (double exponential) rule: nodes crowd
/// both ends doubly exponentially, so endpoint singularities such as (b - s)^1.5 converge as
/// fast as smooth integrands. The distance of each node to its nearer end is computed directly
/// (not as 1 - tanh), so nodes next to the ends keep full precision.
fn tanh_sinh(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let half = 0.5 * (b - a);
    let n = (TS_T_MAX / TS_STEP).round() as i32;
    let mut sum = 0.0;
    for k in -n..=n {
        let t = k as f64 * TS_STEP;
        let u = std::f64::consts::FRAC_PI_2 * t.sinh();
        // 1 - |x| = 2 / (1 + e^{2|u|}), x = tanh(u); weight (pi/2) cosh t / cosh^2 u.
        let gap = 2.0 / (1.0 + (2.0 * u.abs()).exp());
        let w = std::f64::consts::FRAC_PI_2 * t.cosh() / (u.cosh() * u.cosh());
        let s = if u < 0.0 {
            a + half * gap
        } else {
            b - half * gap
        };
        sum += w * f(s);
    }
    half * TS_STEP * sum
}

/// The pair energy of a force law, U(r) = int_r^rc F(s) ds (so U(rc) = 0), in \[m\]\[u\]^2:
/// the tanh-sinh rule (57 nodes) on 4 panels spaced geometrically from r to rc, for steep
/// cores near r and a non-smooth vanishing of F at rc (Hertz: (1 - r)^1.5) alike, to about
/// 1e-13 relative. 0 at r >= rc, NaN for r < 0 or a NaN argument. Called only when an energy is
/// asked for, never in the force loop.
///
/// ```
/// use granvdf_langevin::pair::energy_from_force;
/// // Lennard-Jones (eps = sigma = 1), cut at 2.5: U(r) - U(2.5).
/// let f = |r: f64| 24.0 * (2.0 * r.powi(-13) - r.powi(-7));
/// let u = |r: f64| 4.0 * (r.powi(-12) - r.powi(-6));
/// for r in [0.8, 1.0, 1.5, 2.4] {
///     assert!((energy_from_force(f, r, 2.5) - (u(r) - u(2.5))).abs() < 1e-12 * u(r).abs().max(1.0));
/// }
/// // Hertz: F = 6 (1 - r)^1.5, U = 2.4 (1 - r)^2.5.
/// let e = energy_from_force(|r: f64| 6.0 * (1.0 - r).powf(1.5), 0.6, 1.0);
/// assert!((e / (2.4 * 0.4f64.powf(2.5)) - 1.0).abs() < 1e-13);
/// assert_eq!(energy_from_force(f, 3.0, 2.5), 0.0);
/// assert!(energy_from_force(f, -0.1, 2.5).is_nan());
/// ```
pub fn energy_from_force(f: impl Fn(f64) -> f64, r: f64, rc: f64) -> f64 {
    if r.is_nan() || rc.is_nan() || r < 0.0 {
        return f64::NAN;
    }
    if r >= rc {
        return 0.0;
    }
    // Geometric panels when r > 0 (steep cores sit near r); uniform otherwise.
    let edge = |k: usize| {
        let t = k as f64 / PANELS as f64;
        if k == PANELS {
            rc
        } else if r > 0.0 {
            r * (rc / r).powf(t)
        } else {
            rc * t
        }
    };
    (0..PANELS)
        .map(|k| tanh_sinh(&f, edge(k), edge(k + 1)))
        .sum()
}

/// Adds the acceleration on particle `i` (position `xi`) from its neighbours in the cell list,
/// visited cell by cell in the fixed neighbour order, by index inside a cell. Returns the pair
/// energy of `i` with them when `energy` (each pair counted once per partner), else 0.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // flat operands that inline into the hot loop
fn gather_one<const D: usize, L: PairLaw>(
    cl: &CellList<D>,
    b: &BoxGeom,
    law: &L,
    inv_m: f64,
    i: usize,
    xi: &[f64; D],
    a: &mut [f64; D],
    energy: bool,
) -> f64 {
    let rc2 = law.cutoff() * law.cutoff();
    let mut e = 0.0;
    let wi = b.fold(xi);
    for &cell in cl.neighbour_cells(cl.cell(i)) {
        let (lo, hi) = (
            cl.start[cell as usize] as usize,
            cl.start[cell as usize + 1] as usize,
        );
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
                if energy {
                    e += law.energy(r);
                }
            }
        }
    }
    e
}

/// The pair acceleration of every particle at positions `x` (cell list `cl` already built from
/// `x`), in \[u\]/\[t\]: `out[i] = sum_j F(r_ij) (x_i - x_j) / (m r_ij)`. Parallel over particles,
/// each a fixed-order gather, so the result does not depend on the thread count. Returns the
/// total pair energy when `energy` (a step does not need it: a force-only law integrates its
/// force for it), else 0.
pub fn pair_accelerations<const D: usize, L: PairLaw>(
    cl: &CellList<D>,
    b: &BoxGeom,
    law: &L,
    mass: f64,
    x: &[[f64; D]],
    out: &mut [[f64; D]],
    energy: bool,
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
                e += gather_one(cl, b, law, inv_m, i, &x[i], a, energy);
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
