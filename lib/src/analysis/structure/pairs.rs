//! The pairs of one frame within r_max, from the engine's neighbour search (`grid::PairBins`): the
//! pair correlation g(r) with the exact edge correction of a rectangle, the velocity correlations
//! against distance, and the largest cluster of spheres within `cluster_distance` of one another.

use super::{set_covariance, StructureConfig};
use granvdf_dem::V3;
use serde::{Deserialize, Serialize};

/// Pair sums over frames, by distance bin.
#[derive(Clone, Debug)]
pub struct Pairs {
    /// Sum over frames of N (N - 1) / 2 (pairs of a frame), for the ideal-gas reference.
    pub(super) pair_norm: f64,
    pub(super) pairs: Vec<f64>,
    pub(super) vv: Vec<f64>,
    pub(super) vl: Vec<f64>,
    pub(super) vt: Vec<f64>,
    /// Per frame: the largest cluster's share of the spheres.
    pub(super) largest_cluster: Vec<f64>,
}

/// g(r) and the velocity correlations of one distance bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrBin {
    pub r: f64,
    pub pairs: u64,
    /// g(r) with its Poisson error.
    pub g: f64,
    pub g_err: f64,
    /// <v_i . v_j> / <|v|^2>, and its longitudinal and transverse parts (each / (<|v|^2>/2)).
    pub vv: f64,
    pub vl: f64,
    pub vt: f64,
}

/// What the pairs give over the frames.
pub struct PairReport {
    pub bins: Vec<CorrBin>,
    /// Where <v.v>(r)/<v^2> first falls below 1/e, d (None: not within r_max).
    pub velocity_correlation_length: Option<f64>,
    /// The mean over frames of the largest cluster's share.
    pub largest_cluster_fraction: f64,
}

/// The root of `a` in the union-find forest `p`, halving the path.
fn find(p: &mut [u32], mut a: u32) -> u32 {
    while p[a as usize] != a {
        p[a as usize] = p[p[a as usize] as usize];
        a = p[a as usize];
    }
    a
}

impl Pairs {
    /// Empty sums in the distance bins of `cfg`.
    pub fn new(cfg: &StructureConfig) -> Pairs {
        let nb = cfg.bins();
        Pairs {
            pair_norm: 0.0,
            pairs: vec![0.0; nb],
            vv: vec![0.0; nb],
            vl: vec![0.0; nb],
            vt: vec![0.0; nb],
            largest_cluster: Vec::new(),
        }
    }

    /// Adds the pairs of a frame, positions `x` in the region [0, lx] x [0, ly].
    pub fn add(&mut self, c: &StructureConfig, x: &[V3], v: &[V3]) {
        let n = x.len();
        self.pair_norm += n as f64 * (n as f64 - 1.0) / 2.0;
        // pairs within r_max and within the cluster distance, from the engine's neighbour search
        // in the plane (discs of diameter `reach` touch when their centres are closer than it)
        let reach = c.r_max.max(c.cluster_distance);
        let plane: Vec<V3> = x.iter().map(|p| V3::new(p.x, p.y, 0.0)).collect();
        let radius = vec![0.5 * reach; n];
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let (r2max, rc2) = (c.r_max * c.r_max, c.cluster_distance * c.cluster_distance);
        if let Some(bins) = granvdf_dem::grid::PairBins::new(&plane, &radius, 0.0) {
            let (ai, bi) = bins.pairs_of(0..n);
            for (&a, &b) in ai.iter().zip(&bi) {
                self.pair(c, x, v, a, b, (r2max, rc2), &mut parent);
            }
        }
        let mut size = vec![0u32; n];
        for a in 0..n as u32 {
            let r = find(&mut parent, a);
            size[r as usize] += 1;
        }
        self.largest_cluster
            .push(size.iter().copied().max().unwrap_or(0) as f64 / n.max(1) as f64);
    }

    /// The pair (a, b): joined in one cluster within the cluster distance, binned within r_max
    /// (`r2` holds both squared).
    #[allow(clippy::too_many_arguments)] // the frame, the pair and the forest it joins
    #[inline]
    fn pair(
        &mut self,
        c: &StructureConfig,
        x: &[V3],
        v: &[V3],
        a: u32,
        b: u32,
        (r2max, rc2): (f64, f64),
        parent: &mut [u32],
    ) {
        let (pa, pb) = (x[a as usize], x[b as usize]);
        let (dx, dy) = (pb.x - pa.x, pb.y - pa.y);
        let d2 = dx * dx + dy * dy;
        if d2 < rc2 {
            let (ra, rb) = (find(parent, a), find(parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
        if d2 >= r2max {
            return;
        }
        let r = d2.sqrt();
        let k = ((r / c.dr) as usize).min(self.pairs.len() - 1);
        let (va, vb) = (v[a as usize], v[b as usize]);
        let (ex, ey) = if r > 0.0 {
            (dx / r, dy / r)
        } else {
            (1.0, 0.0)
        };
        let (la, lb) = (va.x * ex + va.y * ey, vb.x * ex + vb.y * ey);
        let (ta, tb) = (-va.x * ey + va.y * ex, -vb.x * ey + vb.y * ex);
        self.pairs[k] += 1.0;
        self.vv[k] += va.x * vb.x + va.y * vb.y;
        self.vl[k] += la * lb;
        self.vt[k] += ta * tb;
    }

    /// The bounds of distance bin `k` (the last cut at r_max), d.
    pub(super) fn bin_bounds(c: &StructureConfig, k: usize) -> (f64, f64) {
        (k as f64 * c.dr, ((k + 1) as f64 * c.dr).min(c.r_max))
    }

    /// The centre of distance bin `k`, d.
    pub(super) fn bin_centre(&self, c: &StructureConfig, k: usize) -> f64 {
        let (lo, hi) = Self::bin_bounds(c, k);
        0.5 * (lo + hi)
    }

    /// The pairs uniform independent points would put in distance bin `k` over the frames
    /// added: pairs x 2 pi r dr A(r) / area^2.
    pub(super) fn ideal(&self, c: &StructureConfig, k: usize) -> f64 {
        let (lx, ly) = c.sides();
        let area = lx * ly;
        let (lo, hi) = Self::bin_bounds(c, k);
        // the product in this order (not pair_norm * uniform_share): g(r)'s bytes as before
        self.pair_norm
            * std::f64::consts::PI
            * (hi * hi - lo * lo)
            * set_covariance(lx, ly, 0.5 * (lo + hi))
            / (area * area)
    }

    /// The share of uniform independent points' pairs in distance bin `k`: 2 pi r dr A(r) /
    /// area^2.
    pub(super) fn uniform_share(c: &StructureConfig, k: usize) -> f64 {
        let (lx, ly) = c.sides();
        let area = lx * ly;
        let (lo, hi) = Self::bin_bounds(c, k);
        std::f64::consts::PI * (hi * hi - lo * lo) * set_covariance(lx, ly, 0.5 * (lo + hi))
            / (area * area)
    }

    /// The report, the frames' mean <|v|^2> being `v2`.
    pub fn report(&self, c: &StructureConfig, v2: f64) -> PairReport {
        let mut bins = Vec::new();
        for k in 0..self.pairs.len() {
            let r = self.bin_centre(c, k);
            let ideal = self.ideal(c, k);
            let np = self.pairs[k];
            bins.push(CorrBin {
                r,
                pairs: np as u64,
                g: np / ideal,
                g_err: np.sqrt() / ideal,
                vv: self.vv[k] / np / v2,
                vl: 2.0 * self.vl[k] / np / v2,
                vt: 2.0 * self.vt[k] / np / v2,
            });
        }
        // the correlation length: where <v.v>(r)/<v^2> first falls below 1/e (None: never within r_max)
        let velocity_correlation_length = bins
            .iter()
            .find(|b| b.pairs > 0 && b.vv < (-1f64).exp())
            .map(|b| b.r);
        PairReport {
            bins,
            velocity_correlation_length,
            largest_cluster_fraction: super::mean(&self.largest_cluster),
        }
    }
}
