//! Neighbour search: linked cells that build the mobile-pair list, and the static grid of the fixed
//! spheres in the box frame (they never move relative to the box, so it is built once).

use crate::math::{Real, V3};
use crate::team::map_sphere_chunks;

/// Sorted candidate pairs (i < j, lexicographic) of mobile spheres closer than r_i + r_j + skin.
pub fn build_pairs(
    x: &[V3],
    radius: &[Real],
    skin: Real,
    out_i: &mut Vec<u32>,
    out_j: &mut Vec<u32>,
) {
    out_i.clear();
    out_j.clear();
    let Some(bins) = PairBins::new(x, radius, skin) else {
        return;
    };
    // each chunk of spheres lists its pairs apart (in parallel for a large cloud), joined in order
    for (ci, cj) in map_sphere_chunks(x.len(), |spheres| bins.pairs_of(spheres)) {
        out_i.extend_from_slice(&ci);
        out_j.extend_from_slice(&cj);
    }
}

/// The mobile spheres binned in cells at least as wide as the largest interaction range, for the
/// pair search ([`build_pairs`]); the search of any range of spheres is then independent of the
/// others, so that ranges can run in parallel, or beside other work of a list rebuild.
pub struct PairBins<'a> {
    x: &'a [V3],
    radius: &'a [Real],
    skin: Real,
    lo: V3,
    c: Real,
    dims: [usize; 3],
    start: Vec<u32>,
    members: Vec<u32>,
}

impl<'a> PairBins<'a> {
    /// The bins of the spheres at `x` (None for fewer than two spheres).
    pub fn new(x: &'a [V3], radius: &'a [Real], skin: Real) -> Option<Self> {
        let n = x.len();
        if n < 2 {
            return None;
        }
        let rmax = radius.iter().cloned().fold(0.0, Real::max);
        let (mut lo, mut hi) = (x[0], x[0]);
        for p in x {
            lo = V3::new(lo.x.min(p.x), lo.y.min(p.y), lo.z.min(p.z));
            hi = V3::new(hi.x.max(p.x), hi.y.max(p.y), hi.z.max(p.z));
        }
        // Cell edge >= the largest interaction range; grown if the cloud is so spread that the
        // cell count would exceed a few per particle.
        let mut c = 2.0 * rmax + skin;
        let ext = hi - lo;
        // counted in floating point, so that a cloud of any finite extent cannot overflow it
        let cells_for = |c: Real| {
            ((ext.x / c).floor() + 1.0) * ((ext.y / c).floor() + 1.0) * ((ext.z / c).floor() + 1.0)
        };
        while cells_for(c) > (8 * n + 64) as Real {
            c *= 1.5;
        }
        let dims = [
            (ext.x / c) as usize + 1,
            (ext.y / c) as usize + 1,
            (ext.z / c) as usize + 1,
        ];
        let mut bins = PairBins {
            x,
            radius,
            skin,
            lo,
            c,
            dims,
            start: Vec::new(),
            members: vec![0u32; n],
        };
        let ncell = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; ncell + 1];
        let cells: Vec<usize> = x.iter().map(|p| bins.flat(bins.cell_of(p))).collect();
        for &k in &cells {
            start[k + 1] += 1;
        }
        for k in 0..ncell {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        for (i, &k) in cells.iter().enumerate() {
            bins.members[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
        bins.start = start;
        Some(bins)
    }

    #[inline]
    fn cell_of(&self, p: &V3) -> [usize; 3] {
        let (lo, c, dims) = (self.lo, self.c, self.dims);
        [
            (((p.x - lo.x) / c) as usize).min(dims[0] - 1),
            (((p.y - lo.y) / c) as usize).min(dims[1] - 1),
            (((p.z - lo.z) / c) as usize).min(dims[2] - 1),
        ]
    }

    #[inline]
    fn flat(&self, q: [usize; 3]) -> usize {
        (q[2] * self.dims[1] + q[1]) * self.dims[0] + q[0]
    }

    /// The pairs (i, j), j > i, of the spheres i in `spheres`, sorted.
    pub fn pairs_of(&self, spheres: std::ops::Range<usize>) -> (Vec<u32>, Vec<u32>) {
        let (x, radius, skin, dims) = (self.x, self.radius, self.skin, self.dims);
        let (mut ci, mut cj) = (Vec::new(), Vec::new());
        let mut js: Vec<u32> = Vec::new();
        for i in spheres {
            let q = self.cell_of(&x[i]);
            js.clear();
            for dz in -1i64..=1 {
                let cz = q[2] as i64 + dz;
                if cz < 0 || cz >= dims[2] as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let cy = q[1] as i64 + dy;
                    if cy < 0 || cy >= dims[1] as i64 {
                        continue;
                    }
                    for dx in -1i64..=1 {
                        let cx = q[0] as i64 + dx;
                        if cx < 0 || cx >= dims[0] as i64 {
                            continue;
                        }
                        let k = self.flat([cx as usize, cy as usize, cz as usize]);
                        for &j in &self.members[self.start[k] as usize..self.start[k + 1] as usize]
                        {
                            if (j as usize) <= i {
                                continue;
                            }
                            let r = radius[i] + radius[j as usize] + skin;
                            if (x[i] - x[j as usize]).norm2() < r * r {
                                js.push(j);
                            }
                        }
                    }
                }
            }
            js.sort_unstable();
            ci.extend(std::iter::repeat_n(i as u32, js.len()));
            cj.extend_from_slice(&js);
        }
        (ci, cj)
    }
}

/// One fixed sphere as stored in a grid column: box-frame centre, radius, index.
#[derive(Clone, Copy, Debug)]
pub struct FixedEntry {
    pub x: Real,
    pub y: Real,
    pub z: Real,
    pub r: Real,
    pub id: u32,
}

/// Fixed spheres whose z-bands overlap, with the band they fill; a large group is searched
/// through columns over the floor, a small one (corner spheres) by a direct scan.
#[derive(Clone, Debug)]
struct Group {
    zlo: Real,
    zhi: Real,
    /// Columns: start offsets into `entries` (empty for a direct scan).
    start: Vec<u32>,
    entries: Vec<FixedEntry>,
}

/// Static search structure for the fixed spheres in the box frame: groups by height (scatterers
/// under the board, corner spheres on the plate), each with a z-band for a quick reject, so a
/// sphere far from every fixed sphere costs two comparisons per group.
#[derive(Clone, Debug)]
pub struct StaticGrid {
    cell: Real,
    nx: usize,
    ny: usize,
    groups: Vec<Group>,
}

/// Groups up to this size are scanned directly.
const SCAN_MAX: usize = 16;

/// The fixed spheres `(centre, radius)` clustered by overlapping z-bands: (lowest bottom,
/// highest top, member indices), the lowest cluster first, members in the order of their bottoms.
fn height_clusters(fixed: &[(V3, Real)]) -> Vec<(Real, Real, Vec<usize>)> {
    let mut order: Vec<usize> = (0..fixed.len()).collect();
    order.sort_by(|&a, &b| (fixed[a].0.z - fixed[a].1).total_cmp(&(fixed[b].0.z - fixed[b].1)));
    let mut clusters: Vec<(Real, Real, Vec<usize>)> = Vec::new();
    for id in order {
        let (c, r) = fixed[id];
        match clusters.last_mut() {
            Some(cl) if c.z - r <= cl.1 => {
                cl.1 = cl.1.max(c.z + r);
                cl.2.push(id);
            }
            _ => clusters.push((c.z - r, c.z + r, vec![id])),
        }
    }
    clusters
}

/// Fixed sphere `id` as a grid entry.
fn fixed_entry(fixed: &[(V3, Real)], id: usize) -> FixedEntry {
    let (c, r) = fixed[id];
    FixedEntry {
        x: c.x,
        y: c.y,
        z: c.z,
        r,
        id: id as u32,
    }
}

/// The columns over the floor: `nx` x `ny` squares of edge `cell` (d), a fixed sphere listed
/// in every column a mobile sphere of radius up to `reach` (d) touching it may stand over.
#[derive(Clone, Copy)]
struct Columns {
    cell: Real,
    nx: usize,
    ny: usize,
    reach: Real,
}

impl Columns {
    /// The column lists of the fixed spheres `ids`: start offsets (nx ny + 1) into the entries,
    /// each column's entries in the order of `ids`.
    fn fill(&self, fixed: &[(V3, Real)], ids: &[usize]) -> (Vec<u32>, Vec<FixedEntry>) {
        let Columns {
            cell,
            nx,
            ny,
            reach,
        } = *self;
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for &id in ids {
            let (c, r) = fixed[id];
            let range = r + reach;
            let ix0 = (((c.x - range) / cell).floor().max(0.0) as usize).min(nx - 1);
            let ix1 = (((c.x + range) / cell).floor().max(0.0) as usize).min(nx - 1);
            let iy0 = (((c.y - range) / cell).floor().max(0.0) as usize).min(ny - 1);
            let iy1 = (((c.y + range) / cell).floor().max(0.0) as usize).min(ny - 1);
            for iy in iy0..=iy1 {
                for ix in ix0..=ix1 {
                    // distance from the centre to the column rectangle
                    let (x0, y0) = (ix as Real * cell, iy as Real * cell);
                    let dx = (x0 - c.x).max(0.0).max(c.x - (x0 + cell));
                    let dy = (y0 - c.y).max(0.0).max(c.y - (y0 + cell));
                    if dx * dx + dy * dy < range * range {
                        lists[iy * nx + ix].push(id as u32);
                    }
                }
            }
        }
        let mut start = Vec::with_capacity(nx * ny + 1);
        let mut entries = Vec::new();
        start.push(0);
        for l in &lists {
            entries.extend(l.iter().map(|&id| fixed_entry(fixed, id as usize)));
            start.push(entries.len() as u32);
        }
        (start, entries)
    }
}

impl StaticGrid {
    /// Builds the groups and columns (edge `cell`) over [0, lx] x [0, ly] for fixed spheres
    /// `(centre, radius)` and mobile radii up to `reach`.
    pub fn new(fixed: &[(V3, Real)], lx: Real, ly: Real, reach: Real, cell: Real) -> StaticGrid {
        let nx = ((lx / cell).ceil() as usize).max(1);
        let ny = ((ly / cell).ceil() as usize).max(1);
        let columns = Columns {
            cell,
            nx,
            ny,
            reach,
        };
        let groups = height_clusters(fixed)
            .into_iter()
            .map(|(zlo, zhi, mut ids)| {
                ids.sort_unstable();
                if ids.len() <= SCAN_MAX {
                    return Group {
                        zlo,
                        zhi,
                        start: Vec::new(),
                        entries: ids.into_iter().map(|id| fixed_entry(fixed, id)).collect(),
                    };
                }
                let (start, entries) = columns.fill(fixed, &ids);
                Group {
                    zlo,
                    zhi,
                    start,
                    entries,
                }
            })
            .collect();
        StaticGrid {
            cell,
            nx,
            ny,
            groups,
        }
    }

    /// Calls `f` for every fixed sphere that may touch a mobile sphere at box-frame `p` with radius
    /// `r` (a superset of the touching ones), in a fixed order.
    #[inline(always)]
    pub fn for_candidates(&self, p: V3, r: Real, mut f: impl FnMut(&FixedEntry)) {
        for g in &self.groups {
            if p.z + r <= g.zlo || p.z - r >= g.zhi {
                continue;
            }
            if g.start.is_empty() {
                for e in &g.entries {
                    let reach = r + e.r;
                    if (p.x - e.x).abs() < reach && (p.y - e.y).abs() < reach {
                        f(e);
                    }
                }
            } else {
                let ix = ((p.x / self.cell).max(0.0) as usize).min(self.nx - 1);
                let iy = ((p.y / self.cell).max(0.0) as usize).min(self.ny - 1);
                let k = iy * self.nx + ix;
                g.entries[g.start[k] as usize..g.start[k + 1] as usize]
                    .iter()
                    .for_each(&mut f);
            }
        }
    }

    /// Whether a mobile sphere at box-frame height z with radius r is within the band of any group.
    #[inline(always)]
    pub fn in_reach(&self, z: Real, r: Real) -> bool {
        self.groups.iter().any(|g| z + r > g.zlo && z - r < g.zhi)
    }

    /// Number of height groups (for diagnostics).
    pub fn groups(&self) -> usize {
        self.groups.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_pairs_equal_brute_force_pairs() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let x: Vec<V3> = (0..400)
            .map(|_| V3::new(20.0 * rnd(), 20.0 * rnd(), 3.0 * rnd()))
            .collect();
        let r: Vec<Real> = (0..400).map(|_| 0.4 + 0.1 * rnd()).collect();
        let (mut pi, mut pj) = (Vec::new(), Vec::new());
        build_pairs(&x, &r, 0.1, &mut pi, &mut pj);
        let mut brute = Vec::new();
        for i in 0..400 {
            for j in i + 1..400 {
                let rr = r[i] + r[j] + 0.1;
                if (x[i] - x[j]).norm2() < rr * rr {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let got: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        assert_eq!(got, brute);
    }

    #[test]
    fn static_grid_finds_every_touching_fixed_sphere() {
        let mut fixed: Vec<(V3, Real)> = (0..50)
            .map(|k| {
                (
                    V3::new(0.37 * k as Real % 9.0, 0.71 * k as Real % 9.0, 1.9),
                    0.35,
                )
            })
            .collect();
        fixed.extend([(V3::new(0.5, 0.5, 0.5), 0.5), (V3::new(8.5, 8.5, 0.5), 0.5)]);
        let g = StaticGrid::new(&fixed, 9.0, 9.0, 0.5, 0.5);
        for a in 0..90 {
            for b in 0..90 {
                for z in [0.5, 1.0, 1.3] {
                    let p = V3::new(0.1 * a as Real, 0.1 * b as Real, z);
                    let mut got: Vec<u32> = Vec::new();
                    g.for_candidates(p, 0.5, |e| got.push(e.id));
                    for (id, &(c, r)) in fixed.iter().enumerate() {
                        if (p - c).norm() < r + 0.5 {
                            assert!(got.contains(&(id as u32)), "missed {id} at {p:?}");
                        }
                    }
                }
            }
        }
    }
}
