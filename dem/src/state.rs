//! Solver storage: dense per-particle arrays for the hot loop (dynamic state, constant properties,
//! contact history slabs), separate from the user-facing [`crate::Sphere`] description.

use crate::container::WALLS;
use crate::math::{Real, V3};

/// History slots for contacts with fixed spheres, per mobile sphere.
pub const FIXED_SLOTS: usize = 6;
/// Marks an empty fixed-contact slot.
pub const NO_FIXED: u32 = u32::MAX;
/// The bits of a sphere's contact byte that say which walls it touched at the last evaluation
/// (bit 5 - k for wall k).
pub const WALL_BITS: u8 = 0b11_1111;
/// The bit of a sphere's contact byte set while its fixed-contact slots hold a spring (its
/// slab's first slot is taken): a sphere near fixed spheres but touching none reads this byte,
/// not its slab (which, at 10^5 spheres, is not in any cache).
pub const FIXED_HELD: u8 = 1 << 7;

/// Dynamic state of one mobile sphere (lab frame). For AB2, `a_prev`, `alpha_prev`, `v_prev` hold
/// the previous step's accelerations and velocity; for velocity Verlet `a_prev`, `alpha_prev` hold
/// the accelerations at the current positions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Body {
    pub x: V3,
    pub v: V3,
    pub w: V3,
    pub a_prev: V3,
    pub alpha_prev: V3,
    pub v_prev: V3,
}

/// Constant properties of one mobile sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Props {
    pub r: Real,
    pub m: Real,
    pub inv_m: Real,
    pub inv_i: Real,
}

impl Props {
    /// Sphere of diameter d: m = d^3, I = m d^2 / 10.
    pub fn of_diameter(d: Real) -> Props {
        let m = d * d * d;
        Props {
            r: 0.5 * d,
            m,
            inv_m: 1.0 / m,
            inv_i: 10.0 / (m * d * d),
        }
    }
}

/// The properties of every mobile sphere, indexed by slot: one shared entry when the bed is
/// monodisperse, so that the hot loops read no per-sphere bytes for them (32 of about 350 bytes
/// a free sphere moves per step), one entry per sphere otherwise.
#[derive(Clone, Debug, PartialEq)]
pub struct PropTable {
    /// One entry (shared by every slot) or one per slot.
    all: Vec<Props>,
    n: usize,
}

impl PropTable {
    /// The table of `p` (slot order); shared when every entry is the same.
    pub fn new(p: Vec<Props>) -> Self {
        let n = p.len();
        let all = if n > 0 && p.iter().all(|q| *q == p[0]) {
            vec![p[0]]
        } else {
            p
        };
        Self { all, n }
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True for a table of no sphere.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The properties in slot order.
    pub fn iter(&self) -> impl Iterator<Item = &Props> + '_ {
        (0..self.n).map(move |i| &self[i])
    }

    /// The table with slot k taking the sphere of slot `take(k)`.
    pub fn permuted(&self, take: impl Fn(usize) -> usize) -> Self {
        if self.all.len() == 1 {
            return self.clone();
        }
        Self::new((0..self.n).map(|k| self.all[take(k)]).collect())
    }
}

impl std::ops::Index<usize> for PropTable {
    type Output = Props;

    #[inline(always)]
    fn index(&self, i: usize) -> &Props {
        &self.all[if self.all.len() == 1 { 0 } else { i }]
    }
}

/// Tangential springs of one mobile sphere's contacts with the walls and fixed spheres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    pub wall_xi: [V3; WALLS],
    pub fix_id: [u32; FIXED_SLOTS],
    pub fix_xi: [V3; FIXED_SLOTS],
}

impl Default for Slab {
    fn default() -> Self {
        Slab {
            wall_xi: [V3::ZERO; WALLS],
            fix_id: [NO_FIXED; FIXED_SLOTS],
            fix_xi: [V3::ZERO; FIXED_SLOTS],
        }
    }
}

/// The mobile-pair list: sorted pairs (i < j) within range + skin, their history springs, and for
/// each particle the pairs it belongs to (high bit set when it is the j side), in pair order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairList {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub xi: Vec<V3>,
    pub start: Vec<u32>,
    pub members: Vec<u32>,
    /// Box-frame positions at the last rebuild (a common vertical shift does not move pairs, and
    /// the fixed spheres are at rest in the box frame).
    pub x_ref: Vec<V3>,
}

/// For each mobile sphere, the fixed spheres within r + r_f + skin at the last rebuild (box frame).
#[derive(Clone, Debug, Default)]
pub struct FixedList {
    pub start: Vec<u32>,
    pub entries: Vec<crate::grid::FixedEntry>,
}

/// Marks the j side in [`PairList::members`].
pub const J_SIDE: u32 = 1 << 31;

impl PairList {
    /// Replaces the pairs by `(ni, nj)`, carrying the springs of pairs present in both lists, and
    /// rebuilds the per-particle membership.
    pub fn replace(&mut self, ni: Vec<u32>, nj: Vec<u32>, n: usize) {
        let mut xi = vec![V3::ZERO; ni.len()];
        let mut k = 0;
        for (q, slot) in xi.iter_mut().enumerate() {
            let key = (ni[q], nj[q]);
            while k < self.i.len() && (self.i[k], self.j[k]) < key {
                k += 1;
            }
            if k < self.i.len() && (self.i[k], self.j[k]) == key {
                *slot = self.xi[k];
            }
        }
        self.i = ni;
        self.j = nj;
        self.xi = xi;
        self.rebuild_members(n);
    }

    /// Per-particle membership lists from the pairs.
    pub fn rebuild_members(&mut self, n: usize) {
        let mut count = vec![0u32; n + 1];
        for (&a, &b) in self.i.iter().zip(&self.j) {
            count[a as usize + 1] += 1;
            count[b as usize + 1] += 1;
        }
        for p in 0..n {
            count[p + 1] += count[p];
        }
        let mut fill = count.clone();
        let mut members = vec![0u32; 2 * self.i.len()];
        for (k, (&a, &b)) in self.i.iter().zip(&self.j).enumerate() {
            members[fill[a as usize] as usize] = k as u32;
            fill[a as usize] += 1;
            members[fill[b as usize] as usize] = k as u32 | J_SIDE;
            fill[b as usize] += 1;
        }
        self.start = count;
        self.members = members;
    }
}
