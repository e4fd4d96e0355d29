//! A geometric multigrid V-cycle for the 5-point systems of the square, used as the
//! preconditioner of BiCGSTAB: vertex-centred grids nest (cells, cells/2, ...), the coarse
//! operators are the SG rediscretisation of the same model, the smoother is ILU(0) (one sweep
//! before and after), transfers are bilinear prolongation P and its transpose (the residuals are
//! integrated over control volumes), and the coarsest grid is solved by dense LU.

use super::assemble::Stencil5;
use super::grid::out_of_range;
use super::linalg::Ilu0;
use crate::LangevinError;

/// One level: its system, smoother and the pinned node whose correction is kept at zero.
struct Level {
    a: Stencil5,
    ilu: Ilu0,
    pin: Option<usize>,
}

/// The V-cycle; level 0 is the finest.
pub struct Multigrid {
    levels: Vec<Level>,
    coarse: DenseLu,
}

/// LU with partial pivoting of a small dense matrix (row-major).
struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    perm: Vec<usize>,
}

impl DenseLu {
    fn new(a: &Stencil5) -> Result<Self, LangevinError> {
        let (m, n) = (a.m, a.diag.len());
        let mut lu = vec![0.0; n * n];
        for k in 0..n {
            lu[k * n + k] = a.diag[k];
            if k % m > 0 {
                lu[k * n + k - 1] = a.west[k];
            }
            if k % m + 1 < m {
                lu[k * n + k + 1] = a.east[k];
            }
            if k >= m {
                lu[k * n + k - m] = a.south[k];
            }
            if k + m < n {
                lu[k * n + k + m] = a.north[k];
            }
        }
        let mut perm: Vec<usize> = (0..n).collect();
        for c in 0..n {
            let p = (c..n).fold(c, |b, r| {
                if lu[r * n + c].abs() > lu[b * n + c].abs() {
                    r
                } else {
                    b
                }
            });
            if lu[p * n + c] == 0.0 {
                return Err(out_of_range(
                    "coarse_pivot",
                    0.0,
                    "non-zero (singular coarse system)",
                ));
            }
            if p != c {
                for j in 0..n {
                    lu.swap(p * n + j, c * n + j);
                }
                perm.swap(p, c);
            }
            let piv = lu[c * n + c];
            for r in c + 1..n {
                let f = lu[r * n + c] / piv;
                lu[r * n + c] = f;
                if f != 0.0 {
                    for j in c + 1..n {
                        lu[r * n + j] -= f * lu[c * n + j];
                    }
                }
            }
        }
        Ok(DenseLu { n, lu, perm })
    }

    fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let mut s = b[self.perm[i]];
            for j in 0..i {
                s -= self.lu[i * n + j] * x[j];
            }
            x[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for j in i + 1..n {
                s -= self.lu[i * n + j] * x[j];
            }
            x[i] = s / self.lu[i * n + i];
        }
    }
}

fn restrict(fine: &[f64], mf: usize, coarse: &mut [f64], mc: usize) {
    coarse.iter_mut().for_each(|v| *v = 0.0);
    for jf in 0..mf {
        for if_ in 0..mf {
            let r = fine[if_ + mf * jf];
            let (ic, jc) = (if_ / 2, jf / 2);
            match (if_ % 2, jf % 2) {
                (0, 0) => coarse[ic + mc * jc] += r,
                (1, 0) => {
                    coarse[ic + mc * jc] += 0.5 * r;
                    coarse[ic + 1 + mc * jc] += 0.5 * r;
                }
                (0, 1) => {
                    coarse[ic + mc * jc] += 0.5 * r;
                    coarse[ic + mc * (jc + 1)] += 0.5 * r;
                }
                _ => {
                    for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        coarse[ic + di + mc * (jc + dj)] += 0.25 * r;
                    }
                }
            }
        }
    }
}

fn prolong_add(coarse: &[f64], mc: usize, fine: &mut [f64], mf: usize) {
    for jf in 0..mf {
        for if_ in 0..mf {
            let (ic, jc) = (if_ / 2, jf / 2);
            let c = |di: usize, dj: usize| coarse[ic + di + mc * (jc + dj)];
            fine[if_ + mf * jf] += match (if_ % 2, jf % 2) {
                (0, 0) => c(0, 0),
                (1, 0) => 0.5 * (c(0, 0) + c(1, 0)),
                (0, 1) => 0.5 * (c(0, 0) + c(0, 1)),
                _ => 0.25 * (c(0, 0) + c(1, 0) + c(0, 1) + c(1, 1)),
            };
        }
    }
}

impl Multigrid {
    /// From the systems of each level (finest first, node counts per axis m, (m+1)/2, ...) and
    /// their pinned nodes; the last level is solved directly.
    pub fn new(systems: Vec<(Stencil5, Option<usize>)>) -> Result<Self, LangevinError> {
        let mut levels = Vec::with_capacity(systems.len());
        for (a, pin) in systems {
            let ilu = Ilu0::new(&a)?;
            levels.push(Level { a, ilu, pin });
        }
        let coarse = DenseLu::new(&levels.last().expect("at least one level").a)?;
        Ok(Multigrid { levels, coarse })
    }

    /// The levels (including the coarsest).
    pub fn depth(&self) -> usize {
        self.levels.len()
    }

    /// z ~ A^-1 r by one V-cycle from z = 0.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.cycle(0, r, z);
    }

    fn cycle(&self, l: usize, b: &[f64], x: &mut [f64]) {
        if l + 1 == self.levels.len() {
            self.coarse.solve(b, x);
            return;
        }
        let lv = &self.levels[l];
        let n = b.len();
        let mut res = vec![0.0; n];
        let mut dz = vec![0.0; n];
        lv.ilu.solve(&lv.a, b, x);
        lv.a.apply(x, &mut res);
        res.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
        let next = &self.levels[l + 1];
        let (mf, mc) = (lv.a.m, next.a.m);
        let mut rc = vec![0.0; mc * mc];
        restrict(&res, mf, &mut rc, mc);
        if let Some(p) = next.pin {
            rc[p] = 0.0;
        }
        let mut xc = vec![0.0; mc * mc];
        self.cycle(l + 1, &rc, &mut xc);
        prolong_add(&xc, mc, x, mf);
        lv.a.apply(x, &mut res);
        res.iter_mut().zip(b).for_each(|(r, bi)| *r = bi - *r);
        lv.ilu.solve(&lv.a, &res, &mut dz);
        x.iter_mut().zip(&dz).for_each(|(xi, d)| *xi += d);
    }
}
