//! The box and the neighbour search of an interacting ensemble: the cubic box [0, L]^d with a
//! periodic, reflecting or soft-wall boundary, and a cell list (cells of side >= the pair
//! cutoff, particles sorted by cell with a counting sort that keeps index order inside a cell),
//! so that every neighbour loop visits the same particles in the same order on any thread count.

use crate::error::{check_positive, LangevinError};
use rayon::prelude::*;

/// What happens at the faces of the box [0, L]^d.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Boundary {
    /// Periodic in every direction (minimum image; needs L >= 2 cutoff). Positions are stored
    /// unwrapped, so the mean square displacement is measured across the faces.
    Periodic,
    /// Specular reflection: a particle past a face is mirrored back and its normal velocity
    /// flipped (applied after each step).
    Reflecting,
    /// Harmonic soft walls: a particle at distance z < `range` from a face feels the potential
    /// eps/2 (1 - z/range)^2 (energy, continued quadratically past the face).
    Soft {
        /// Wall strength eps > 0, in \[m\]\[u\]^2 (energy).
        eps: f64,
        /// Wall range > 0, in \[x\].
        range: f64,
    },
}

/// The box: side L and its boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxGeom {
    /// Side L > 0, in \[x\] = \[u\]\[t\].
    pub length: f64,
    /// The boundary at the faces.
    pub boundary: Boundary,
}

impl BoxGeom {
    /// Checks L > 0, the soft-wall parameters, and L >= 2 `cutoff` when periodic.
    ///
    /// ```
    /// use granvdf_langevin::cells::{BoxGeom, Boundary};
    /// assert!(BoxGeom { length: 1.0, boundary: Boundary::Periodic }.validate(0.5).is_ok());
    /// let e = BoxGeom { length: 1.0, boundary: Boundary::Periodic }.validate(0.6).unwrap_err();
    /// assert!(e.to_string().contains("box_length"));
    /// ```
    pub fn validate(&self, cutoff: f64) -> Result<(), LangevinError> {
        check_positive("box_length", self.length)?;
        match self.boundary {
            Boundary::Periodic if self.length < 2.0 * cutoff => Err(LangevinError::OutOfRange {
                field: "box_length",
                value: self.length,
                allowed: format!(
                    "box_length >= 2 cutoff = {} in a periodic box (one image)",
                    2.0 * cutoff
                ),
            }),
            Boundary::Soft { eps, range } => {
                check_positive("wall_eps", eps)?;
                check_positive("wall_range", range)
            }
            _ => Ok(()),
        }
    }

    /// The separation x_i - x_j of two folded positions (each in [0, L) per axis when periodic),
    /// by minimum image when periodic, in \[x\]. Selects, not `round` (a libm call on
    /// baseline x86-64, 12 % of an interacting run's profile).
    ///
    /// ```
    /// use granvdf_langevin::cells::{BoxGeom, Boundary};
    /// let b = BoxGeom { length: 10.0, boundary: Boundary::Periodic };
    /// assert_eq!(b.separation(&[9.5], &[0.5]), [-1.0]);
    /// ```
    #[inline(always)]
    pub fn separation<const D: usize>(&self, xi: &[f64; D], xj: &[f64; D]) -> [f64; D] {
        let l = self.length;
        std::array::from_fn(|c| {
            let d = xi[c] - xj[c];
            if self.boundary == Boundary::Periodic {
                if d > 0.5 * l {
                    d - l
                } else if d < -0.5 * l {
                    d + l
                } else {
                    d
                }
            } else {
                d
            }
        })
    }

    /// The position folded into the box when periodic, unchanged with walls (a soft wall lets a
    /// particle sit past the face; the cell index clamps it), in \[x\].
    #[inline(always)]
    pub fn fold<const D: usize>(&self, x: &[f64; D]) -> [f64; D] {
        let l = self.length;
        std::array::from_fn(|c| match self.boundary {
            Boundary::Periodic => {
                let w = x[c] - l * floor(x[c] / l);
                if w >= l {
                    0.0
                } else {
                    w
                }
            }
            _ => x[c],
        })
    }

    /// Specular reflection of one coordinate into [0, L]: returns the folded coordinate and
    /// whether the velocity component flips (an odd number of faces crossed).
    ///
    /// ```
    /// use granvdf_langevin::cells::{BoxGeom, Boundary};
    /// let b = BoxGeom { length: 2.0, boundary: Boundary::Reflecting };
    /// assert_eq!(b.reflect(2.5), (1.5, true));
    /// assert_eq!(b.reflect(-0.5), (0.5, true));
    /// assert_eq!(b.reflect(4.5), (0.5, false));
    /// ```
    #[inline(always)]
    pub fn reflect(&self, x: f64) -> (f64, bool) {
        let l = self.length;
        if (0.0..=l).contains(&x) {
            return (x, false);
        }
        let t = x.rem_euclid(2.0 * l);
        if t > l {
            (2.0 * l - t, true)
        } else {
            (t, false)
        }
    }

    /// The soft-wall acceleration per component at `x` for mass `m`, in \[u\]/\[t\] (zero for
    /// the other boundaries), and its potential energy.
    #[inline(always)]
    pub fn wall_force<const D: usize>(&self, x: &[f64; D], m: f64) -> ([f64; D], f64) {
        let mut a = [0.0; D];
        let mut e = 0.0;
        if let Boundary::Soft { eps, range } = self.boundary {
            for c in 0..D {
                for (z, sign) in [(x[c], 1.0), (self.length - x[c], -1.0)] {
                    if z < range {
                        let s = 1.0 - z / range;
                        a[c] += sign * eps / range * s / m;
                        e += 0.5 * eps * s * s;
                    }
                }
            }
        }
        (a, e)
    }
}

/// A cell list over the box: `per_axis` cells of side L / `per_axis` >= cutoff along each axis.
#[derive(Clone, Debug)]
pub struct CellList<const D: usize> {
    /// Cells per axis (>= 1).
    pub per_axis: usize,
    /// Side of a cell, in \[x\].
    pub side: f64,
    /// For each cell, the start of its neighbour cells in `neighbours` (length cells + 1).
    nb_start: Vec<u32>,
    /// The neighbour cells of each cell (itself included), each once, in a fixed order.
    neighbours: Vec<u32>,
    /// Start of each cell's particles in `order` (length cells + 1).
    pub start: Vec<u32>,
    /// Particle indices sorted by cell, ascending within a cell.
    pub order: Vec<u32>,
    /// Folded positions in the order of `order`.
    pub pos: Vec<[f64; D]>,
    cell_of: Vec<u32>,
    /// Folded positions by particle index (scratch of `build`).
    folded: Vec<[f64; D]>,
}

impl<const D: usize> CellList<D> {
    /// An empty list for the box `b`, pair cutoff `cutoff` > 0 and `particles` particles.
    ///
    /// At most max(2 `particles`, 64) cells in all (cells larger than the cutoff when dilute):
    /// more would cost more to clear and scan than they save.
    pub fn new(b: &BoxGeom, cutoff: f64, particles: usize) -> Self {
        let budget = (2 * particles).max(64) as f64;
        let cap = (budget.powf(1.0 / D as f64).floor() as usize).max(1);
        let per_axis = ((b.length / cutoff).floor() as usize).clamp(1, cap);
        let side = b.length / per_axis as f64;
        let cells = per_axis.pow(D as u32);
        let periodic = b.boundary == Boundary::Periodic;
        let mut nb_start = Vec::with_capacity(cells + 1);
        let mut neighbours = Vec::new();
        for cell in 0..cells {
            nb_start.push(neighbours.len() as u32);
            let coord = Self::coords(cell, per_axis);
            // Neighbour coordinates per axis, each once (a 1- or 2-cell periodic axis would
            // otherwise list a cell twice).
            let axis: [Vec<usize>; D] = std::array::from_fn(|c| {
                let mut v = Vec::with_capacity(3);
                for off in -1i64..=1 {
                    let q = coord[c] as i64 + off;
                    let q = if periodic {
                        q.rem_euclid(per_axis as i64)
                    } else {
                        q
                    };
                    if (0..per_axis as i64).contains(&q) && !v.contains(&(q as usize)) {
                        v.push(q as usize);
                    }
                }
                v
            });
            let mut idx = [0usize; D];
            'outer: loop {
                let mut id = 0;
                for c in (0..D).rev() {
                    id = id * per_axis + axis[c][idx[c]];
                }
                neighbours.push(id as u32);
                for c in 0..D {
                    idx[c] += 1;
                    if idx[c] < axis[c].len() {
                        continue 'outer;
                    }
                    idx[c] = 0;
                }
                break;
            }
        }
        nb_start.push(neighbours.len() as u32);
        Self {
            per_axis,
            side,
            nb_start,
            neighbours,
            start: vec![0; cells + 1],
            order: Vec::new(),
            pos: Vec::new(),
            cell_of: Vec::new(),
            folded: Vec::new(),
        }
    }

    fn coords(mut cell: usize, n: usize) -> [usize; D] {
        std::array::from_fn(|_| {
            let q = cell % n;
            cell /= n;
            q
        })
    }

    /// The cell of a folded position.
    #[inline(always)]
    pub fn cell_of_position(&self, w: &[f64; D]) -> usize {
        cell_index(w, self.per_axis, self.side)
    }

    /// Sorts the particles at positions `x` (any order of magnitude; folded with `b`) into cells:
    /// a counting sort, stable in the particle index.
    pub fn build(&mut self, b: &BoxGeom, x: &[[f64; D]]) {
        let cells = self.start.len() - 1;
        // Folding and binning in parallel (each particle alone: the same for any thread count),
        // the counting sort itself serially (a pass of increments).
        self.folded.resize(x.len(), [0.0; D]);
        self.cell_of.resize(x.len(), 0);
        let (per_axis, side) = (self.per_axis, self.side);
        self.folded
            .par_iter_mut()
            .zip(self.cell_of.par_iter_mut())
            .zip(x.par_iter())
            .with_min_len(4096)
            .for_each(|((f, c), p)| {
                *f = b.fold(p);
                *c = cell_index(f, per_axis, side) as u32;
            });
        self.start.iter_mut().for_each(|s| *s = 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        let mut fill: Vec<u32> = self.start[..cells].to_vec();
        self.order.resize(x.len(), 0);
        self.pos.resize(x.len(), [0.0; D]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = fill[c as usize] as usize;
            fill[c as usize] += 1;
            self.order[slot] = i as u32;
            self.pos[slot] = self.folded[i];
        }
    }

    /// The cell that particle `i` was sorted into by the last [`CellList::build`].
    #[inline(always)]
    pub fn cell(&self, i: usize) -> usize {
        self.cell_of[i] as usize
    }

    /// The neighbour cells of `cell` (itself included), in a fixed order.
    #[inline(always)]
    pub fn neighbour_cells(&self, cell: usize) -> &[u32] {
        &self.neighbours[self.nb_start[cell] as usize..self.nb_start[cell + 1] as usize]
    }
}

/// The cell of a folded position `w` in a grid of `per_axis` cells of side `side` per axis
/// (coordinates past the last face clamp to the last cell).
#[inline(always)]
fn cell_index<const D: usize>(w: &[f64; D], per_axis: usize, side: f64) -> usize {
    let mut id = 0;
    for c in (0..D).rev() {
        let q = ((w[c] / side) as usize).min(per_axis - 1);
        id = id * per_axis + q;
    }
    id
}

/// floor(t) for |t| < 2^62 by truncation (inlined; `f64::floor` is a libm call on baseline
/// x86-64), the same value as `f64::floor` there.
#[inline(always)]
fn floor(t: f64) -> f64 {
    if t.abs() < 4.0e18 {
        let q = t as i64 as f64;
        if q > t {
            q - 1.0
        } else {
            q
        }
    } else {
        t.floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_lists_each_neighbour_once_even_on_narrow_periodic_axes() {
        for n in [1.0, 2.0, 3.0, 5.0] {
            let b = BoxGeom {
                length: n,
                boundary: Boundary::Periodic,
            };
            let cl = CellList::<2>::new(&b, 0.5 * n.min(1.0), 100);
            for cell in 0..cl.per_axis.pow(2) {
                let mut v = cl.neighbour_cells(cell).to_vec();
                let len = v.len();
                v.sort();
                v.dedup();
                assert_eq!(v.len(), len);
                assert_eq!(len, cl.per_axis.min(3).pow(2));
            }
        }
    }

    #[test]
    fn the_counting_sort_keeps_index_order_within_a_cell() {
        let b = BoxGeom {
            length: 4.0,
            boundary: Boundary::Reflecting,
        };
        let mut cl = CellList::<1>::new(&b, 1.0, 5);
        cl.build(&b, &[[3.5], [0.2], [3.9], [0.1], [2.0]]);
        assert_eq!(cl.order, vec![1, 3, 4, 0, 2]);
        assert_eq!(cl.start, vec![0, 2, 2, 3, 5]);
    }

    #[test]
    fn truncating_floor_and_select_minimum_image_match_the_libm_forms() {
        let mut r = crate::rng::Xoshiro256pp::stream(3, 0);
        for _ in 0..100_000 {
            let t = (r.uniform() - 0.5) * 10f64.powi((r.uniform() * 30.0) as i32 - 10);
            assert_eq!(floor(t), t.floor(), "{t}");
        }
        for t in [
            -1.0,
            -0.5,
            0.0,
            0.5,
            1.0,
            3.0,
            -3.0,
            1e300,
            -1e300,
            f64::MAX,
        ] {
            assert_eq!(floor(t), t.floor(), "{t}");
        }
        assert!(floor(f64::NAN).is_nan());
        let b = BoxGeom {
            length: 7.0,
            boundary: Boundary::Periodic,
        };
        for _ in 0..100_000 {
            let (xi, xj) = ([r.uniform() * 7.0], [r.uniform() * 7.0]);
            let d = xi[0] - xj[0];
            let want = d - 7.0 * (d / 7.0).round();
            if (d.abs() - 3.5).abs() > 1e-12 {
                assert_eq!(b.separation(&xi, &xj)[0], want);
            }
        }
    }
}
