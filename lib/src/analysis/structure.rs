//! The spatial structure of the bed in the horizontal plane, from frames of positions and
//! velocities (the letter's claims of a uniform, uncorrelated bed without flow, clusters or wall
//! layers): the pair correlation g(r) with the exact edge correction of a rectangle, the velocity
//! correlations against distance, the coarse-grained density against the Poisson value, the mean
//! flow, the profiles of density and temperature against the distance from the side walls, and
//! the largest cluster of near spheres.

use crate::Result;
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::{DemError, System, V3};
use serde::{Deserialize, Serialize};

/// What to measure and at which resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureConfig {
    /// Box sides along x and y (the spheres in [0, lx] x [0, ly]), d.
    pub lx: f64,
    pub ly: f64,
    /// Largest distance of g(r) and the velocity correlations (at most half the shorter side), d.
    pub r_max: f64,
    /// Bin width in r, d.
    pub dr: f64,
    /// Cells per side of the coarse-grained density and momentum fields.
    pub cells: usize,
    /// Bin width of the wall profiles (distance to the nearest side wall), d.
    pub wall_bin: f64,
    /// Two spheres closer than this (centre to centre, horizontal) belong to one cluster, d.
    pub cluster_distance: f64,
    /// The centres keep this far from the side walls (a sphere's radius), d: the measurements
    /// are over the region [gap, lx - gap] x [gap, ly - gap] that the centres can reach.
    pub wall_gap: f64,
}

impl StructureConfig {
    /// The defaults for a box: r up to 10 d (or half the shorter side), bins of 0.1 d, 8 x 8
    /// cells, wall bins of 0.5 d, clusters of spheres within 1.1 d.
    pub fn for_box(lx: f64, ly: f64) -> StructureConfig {
        StructureConfig {
            lx,
            ly,
            r_max: 10f64.min(0.5 * (lx.min(ly) - 1.0)),
            dr: 0.1,
            cells: 8,
            wall_bin: 0.5,
            cluster_distance: 1.1,
            wall_gap: 0.5,
        }
    }

    /// The sides of the region the centres can reach.
    fn sides(&self) -> (f64, f64) {
        (self.lx - 2.0 * self.wall_gap, self.ly - 2.0 * self.wall_gap)
    }

    /// Refuses sizes that cannot be measured, by name.
    pub fn validate(&self) -> Result {
        let pos = |name: &str, v: f64| -> Result {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} is out of range: must be > 0").into());
            }
            Ok(())
        };
        pos("lx", self.lx)?;
        pos("ly", self.ly)?;
        pos("--r-max", self.r_max)?;
        pos("--dr", self.dr)?;
        pos("wall_bin", self.wall_bin)?;
        pos("cluster_distance", self.cluster_distance)?;
        let (ax, ay) = self.sides();
        if !(self.wall_gap >= 0.0 && ax > 0.0 && ay > 0.0) {
            return Err(format!(
                "wall_gap = {} is out of range: must be >= 0 and below half the shorter side",
                self.wall_gap
            )
            .into());
        }
        if self.r_max > 0.5 * ax.min(ay) {
            return Err(format!(
                "--r-max = {} is out of range: at most half the shorter side of the region the centres reach ({})",
                self.r_max,
                0.5 * ax.min(ay)
            )
            .into());
        }
        if !(1..=1000).contains(&self.cells) {
            return Err(format!("--cells = {} is out of range: 1 to 1000", self.cells).into());
        }
        Ok(())
    }

    fn bins(&self) -> usize {
        (self.r_max / self.dr).ceil() as usize
    }
}

/// The isotropised set covariance of the rectangle: the mean area of the box that a copy shifted
/// by r in a random direction shares with it, A(r) = lx ly - (2 r / pi)(lx + ly) + r^2 / pi
/// (r at most the shorter side). Uniform points give pairs at r with density proportional to
/// 2 pi r A(r): the edge correction of g(r).
pub fn set_covariance(lx: f64, ly: f64, r: f64) -> f64 {
    lx * ly - 2.0 * r * (lx + ly) / std::f64::consts::PI + r * r / std::f64::consts::PI
}

/// Sums over frames.
#[derive(Clone, Debug)]
pub struct Structure {
    cfg: StructureConfig,
    frames: u64,
    /// Sum over frames of N (N - 1) / 2 (pairs of a frame), for the ideal-gas reference.
    pair_norm: f64,
    pairs: Vec<f64>,
    vv: Vec<f64>,
    vl: Vec<f64>,
    vt: Vec<f64>,
    /// Sum over frames of the horizontal <|v|^2> and of the mean velocity.
    v2: f64,
    mean_v: [f64; 2],
    /// Per frame: variance of the cell counts / mean count, and rms of the cells' mean velocity.
    density_ratio: Vec<f64>,
    flow_rms: Vec<f64>,
    wall_n: Vec<f64>,
    wall_v2: Vec<f64>,
    largest_cluster: Vec<f64>,
    spheres: usize,
    /// Sum over frames of |rho_k|^2 / N for the modes of [`SK_MODES`].
    sk: Vec<f64>,
    /// Sum over frames of each cell's count / the mean count.
    cell_density: Vec<f64>,
}

/// Largest mode number per axis of the structure factor: k = 2 pi (n_x / lx, n_y / ly) over the
/// region the centres reach, where a uniform density has no Fourier component (so independent
/// positions give S(k) = 1 exactly at every mode).
pub const SK_MODES: i32 = 6;

/// The modes (n_x, n_y) of the half plane, (0, 0) left out.
fn sk_modes() -> Vec<(i32, i32)> {
    let mut m = Vec::new();
    for ny in 0..=SK_MODES {
        for nx in -SK_MODES..=SK_MODES {
            if ny > 0 || nx > 0 {
                m.push((nx, ny));
            }
        }
    }
    m
}

impl Structure {
    pub fn new(cfg: StructureConfig) -> Result<Structure> {
        cfg.validate()?;
        let nb = cfg.bins();
        let (ax, ay) = cfg.sides();
        let nw = ((0.5 * ax.min(ay)) / cfg.wall_bin).ceil() as usize;
        Ok(Structure {
            frames: 0,
            pair_norm: 0.0,
            pairs: vec![0.0; nb],
            vv: vec![0.0; nb],
            vl: vec![0.0; nb],
            vt: vec![0.0; nb],
            v2: 0.0,
            mean_v: [0.0; 2],
            density_ratio: Vec::new(),
            flow_rms: Vec::new(),
            wall_n: vec![0.0; nw],
            wall_v2: vec![0.0; nw],
            largest_cluster: Vec::new(),
            spheres: 0,
            sk: vec![0.0; sk_modes().len()],
            cell_density: vec![0.0; cfg.cells * cfg.cells],
            cfg,
        })
    }

    /// Adds a frame (horizontal components used; positions inside the box).
    pub fn add(&mut self, x: &[V3], v: &[V3]) {
        let n = x.len();
        let c = &self.cfg;
        let (lx, ly) = c.sides();
        let g0 = c.wall_gap;
        let x: Vec<V3> = x.iter().map(|p| V3::new(p.x - g0, p.y - g0, p.z)).collect();
        let x = &x[..];
        self.frames += 1;
        self.spheres = n;
        let sk = self.structure_factor_of(x, lx, ly);
        for (a, b) in self.sk.iter_mut().zip(sk) {
            *a += b;
        }
        let c = &self.cfg;
        self.pair_norm += n as f64 * (n as f64 - 1.0) / 2.0;
        // frame means: the flow, and <|v|^2>
        let (mut mx, mut my, mut v2) = (0.0, 0.0, 0.0);
        for p in v {
            mx += p.x;
            my += p.y;
            v2 += p.x * p.x + p.y * p.y;
        }
        let nf = n.max(1) as f64;
        self.mean_v[0] += mx / nf;
        self.mean_v[1] += my / nf;
        self.v2 += v2 / nf;
        // pairs within r_max and within the cluster distance, by a cell list of side r_max
        let reach = c.r_max.max(c.cluster_distance);
        let (gx, gy) = (
            ((lx / reach).floor() as usize).max(1),
            ((ly / reach).floor() as usize).max(1),
        );
        let cell_of = |p: &V3| {
            let i = ((p.x / lx * gx as f64).floor() as isize).clamp(0, gx as isize - 1) as usize;
            let j = ((p.y / ly * gy as f64).floor() as isize).clamp(0, gy as isize - 1) as usize;
            (i, j)
        };
        let mut heads = vec![Vec::new(); gx * gy];
        for (k, p) in x.iter().enumerate() {
            let (i, j) = cell_of(p);
            heads[i + gx * j].push(k as u32);
        }
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(p: &mut [u32], mut a: u32) -> u32 {
            while p[a as usize] != a {
                p[a as usize] = p[p[a as usize] as usize];
                a = p[a as usize];
            }
            a
        }
        let (r2max, rc2) = (c.r_max * c.r_max, c.cluster_distance * c.cluster_distance);
        for cj in 0..gy {
            for ci in 0..gx {
                let here = &heads[ci + gx * cj];
                for di in -1i64..=1 {
                    for dj in -1i64..=1 {
                        let (ni, nj) = (ci as i64 + di, cj as i64 + dj);
                        if ni < 0 || nj < 0 || ni >= gx as i64 || nj >= gy as i64 {
                            continue;
                        }
                        let other = &heads[ni as usize + gx * nj as usize];
                        for &a in here {
                            for &b in other {
                                if b <= a {
                                    continue;
                                }
                                let (pa, pb) = (x[a as usize], x[b as usize]);
                                let (dx, dy) = (pb.x - pa.x, pb.y - pa.y);
                                let d2 = dx * dx + dy * dy;
                                if d2 < rc2 {
                                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                                    if ra != rb {
                                        parent[ra.max(rb) as usize] = ra.min(rb);
                                    }
                                }
                                if d2 >= r2max {
                                    continue;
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
                        }
                    }
                }
            }
        }
        let mut size = vec![0u32; n];
        for a in 0..n as u32 {
            let r = find(&mut parent, a);
            size[r as usize] += 1;
        }
        self.largest_cluster
            .push(size.iter().copied().max().unwrap_or(0) as f64 / nf);
        // coarse-grained fields
        let m = c.cells;
        let mut count = vec![0.0f64; m * m];
        let mut mom = vec![[0.0f64; 2]; m * m];
        for (p, w) in x.iter().zip(v) {
            let i = ((p.x / lx * m as f64).floor() as isize).clamp(0, m as isize - 1) as usize;
            let j = ((p.y / ly * m as f64).floor() as isize).clamp(0, m as isize - 1) as usize;
            count[i + m * j] += 1.0;
            mom[i + m * j][0] += w.x;
            mom[i + m * j][1] += w.y;
        }
        let mean = n as f64 / (m * m) as f64;
        if mean > 0.0 {
            for (a, k) in self.cell_density.iter_mut().zip(&count) {
                *a += k / mean;
            }
        }
        let var = count.iter().map(|k| (k - mean).powi(2)).sum::<f64>() / (m * m) as f64;
        self.density_ratio
            .push(if mean > 0.0 { var / mean } else { f64::NAN });
        let (fx, fy) = (mx / nf, my / nf);
        let cells_with = count.iter().filter(|k| **k > 0.0).count().max(1) as f64;
        let flow2 = count
            .iter()
            .zip(&mom)
            .filter(|(k, _)| **k > 0.0)
            .map(|(k, p)| (p[0] / k - fx).powi(2) + (p[1] / k - fy).powi(2))
            .sum::<f64>()
            / cells_with;
        self.flow_rms.push(flow2.sqrt());
        // wall profiles: distance to the nearest side wall
        for (p, w) in x.iter().zip(v) {
            let d = p.x.min(lx - p.x).min(p.y).min(ly - p.y).max(0.0);
            let k = ((d / c.wall_bin) as usize).min(self.wall_n.len() - 1);
            self.wall_n[k] += 1.0;
            self.wall_v2[k] += w.x * w.x + w.y * w.y;
        }
    }

    /// |rho_k|^2 / N of one frame at every mode, by powers of exp(i 2 pi x / lx) and
    /// exp(i 2 pi y / ly) (no trigonometric call per mode).
    fn structure_factor_of(&self, x: &[V3], lx: f64, ly: f64) -> Vec<f64> {
        let modes = sk_modes();
        let nm = SK_MODES as usize;
        let mut re = vec![0.0; modes.len()];
        let mut im = vec![0.0; modes.len()];
        let mut px = vec![(0.0, 0.0); 2 * nm + 1];
        let mut py = vec![(0.0, 0.0); nm + 1];
        let tau = 2.0 * std::f64::consts::PI;
        for p in x {
            let (sx, cx) = (tau * p.x / lx).sin_cos();
            let (sy, cy) = (tau * p.y / ly).sin_cos();
            px[nm] = (1.0, 0.0);
            py[0] = (1.0, 0.0);
            for k in 1..=nm {
                let (a, b) = px[nm + k - 1];
                px[nm + k] = (a * cx - b * sx, a * sx + b * cx);
                px[nm - k] = (px[nm + k].0, -px[nm + k].1);
                let (a, b) = py[k - 1];
                py[k] = (a * cy - b * sy, a * sy + b * cy);
            }
            for (q, &(nx, ny)) in modes.iter().enumerate() {
                let (a, b) = px[(nx + SK_MODES) as usize];
                let (c, d) = py[ny as usize];
                re[q] += a * c - b * d;
                im[q] += a * d + b * c;
            }
        }
        let n = x.len().max(1) as f64;
        (0..modes.len())
            .map(|q| (re[q] * re[q] + im[q] * im[q]) / n)
            .collect()
    }

    /// Frames added.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The report over the frames added.
    pub fn report(&self) -> StructureReport {
        let c = &self.cfg;
        let (lx, ly) = c.sides();
        let f = self.frames.max(1) as f64;
        let area = lx * ly;
        let v2 = self.v2 / f;
        let mut bins = Vec::new();
        for k in 0..self.pairs.len() {
            let (lo, hi) = (k as f64 * c.dr, ((k + 1) as f64 * c.dr).min(c.r_max));
            let r = 0.5 * (lo + hi);
            // expected pairs of uniform points in the shell: pairs x 2 pi r dr A(r) / area^2
            let ideal = self.pair_norm
                * std::f64::consts::PI
                * (hi * hi - lo * lo)
                * set_covariance(lx, ly, r)
                / (area * area);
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
        let corr_length = bins
            .iter()
            .find(|b| b.pairs > 0 && b.vv < (-1f64).exp())
            .map(|b| b.r);
        let shell = |k: usize| {
            let (lo, hi) = (k as f64 * c.wall_bin, (k + 1) as f64 * c.wall_bin);
            // area of the frame of points at distance [lo, hi) from the nearest side
            let a = |d: f64| {
                let (w, h) = ((lx - 2.0 * d).max(0.0), (ly - 2.0 * d).max(0.0));
                w * h
            };
            a(lo) - a(hi)
        };
        let total_n: f64 = self.wall_n.iter().sum();
        let walls: Vec<WallBin> = (0..self.wall_n.len())
            .map(|k| {
                let n = self.wall_n[k];
                WallBin {
                    distance: (k as f64 + 0.5) * c.wall_bin,
                    samples: n as u64,
                    density_ratio: n / total_n.max(1.0) * area / shell(k),
                    temperature_ratio: self.wall_v2[k] / n / v2,
                }
            })
            .collect();
        // the wall layer: the bins next to the wall whose density or temperature is off by 20 %
        // and by more than 4 of their (independent-sample) standard errors
        let layer = walls
            .iter()
            .take_while(|w| {
                let se = 4.0 / (w.samples.max(1) as f64).sqrt();
                (w.density_ratio - 1.0).abs() > se.max(0.2)
                    || (w.temperature_ratio.is_finite()
                        && (w.temperature_ratio - 1.0).abs() > (2f64.sqrt() * se).max(0.2))
            })
            .count() as f64
            * c.wall_bin;
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        // S(k), modes of one |k| together
        let mut sk: Vec<SkBin> = Vec::new();
        let mut modes: Vec<(f64, f64)> = sk_modes()
            .iter()
            .zip(&self.sk)
            .map(|(&(nx, ny), s)| {
                let k = 2.0
                    * std::f64::consts::PI
                    * ((nx as f64 / lx).powi(2) + (ny as f64 / ly).powi(2)).sqrt();
                (k, s / f)
            })
            .collect();
        modes.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (k, s) in modes {
            match sk.last_mut() {
                Some(b) if (b.k - k).abs() < 1e-9 * k => {
                    b.s = (b.s * b.modes as f64 + s) / (b.modes + 1) as f64;
                    b.modes += 1;
                }
                _ => sk.push(SkBin { k, s, modes: 1 }),
            }
        }
        StructureReport {
            density_map: self.cell_density.iter().map(|d| d / f).collect(),
            s_k_min: sk.first().map_or(f64::NAN, |b| b.s),
            structure_factor: sk,
            frames: self.frames,
            spheres: self.spheres,
            mean_flow: [self.mean_v[0] / f, self.mean_v[1] / f],
            mean_flow_over_thermal: (self.mean_v[0].powi(2) + self.mean_v[1].powi(2)).sqrt()
                / f
                / v2.sqrt(),
            cell_flow_rms_over_thermal: mean(&self.flow_rms) / v2.sqrt(),
            density_variance_ratio: mean(&self.density_ratio),
            largest_cluster_fraction: mean(&self.largest_cluster),
            velocity_correlation_length: corr_length,
            wall_layer_width: layer,
            bins,
            walls,
            config: self.cfg.clone(),
        }
    }
}

/// The structure of one block of frames (a row of structure_series.csv).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    pub block: usize,
    /// Start of the block, sqrt(d/g).
    pub t_start: f64,
    pub frames: u64,
    pub density_variance_ratio: f64,
    pub mean_flow_over_thermal: f64,
    pub cell_flow_rms_over_thermal: f64,
    pub largest_cluster_fraction: f64,
    /// NaN: not within r_max.
    pub velocity_correlation_length: f64,
    /// The largest g(r) over the bins of at least 100 pairs (the contact peak of a dense bed).
    pub g_peak: f64,
    /// S(k) at the smallest k (above 1: density fluctuations on the scale of the box).
    pub s_k_min: f64,
    /// The block's density map (see [`StructureReport::density_map`]) and its cells per side.
    pub density_map: Vec<f64>,
    pub cells: usize,
}

impl SeriesRow {
    pub fn of(block: usize, t_start: f64, r: &StructureReport) -> SeriesRow {
        SeriesRow {
            block,
            t_start,
            frames: r.frames,
            density_variance_ratio: r.density_variance_ratio,
            mean_flow_over_thermal: r.mean_flow_over_thermal,
            cell_flow_rms_over_thermal: r.cell_flow_rms_over_thermal,
            largest_cluster_fraction: r.largest_cluster_fraction,
            velocity_correlation_length: r.velocity_correlation_length.unwrap_or(f64::NAN),
            g_peak: r
                .bins
                .iter()
                .filter(|b| b.pairs >= 100)
                .map(|b| b.g)
                .fold(f64::NAN, f64::max),
            s_k_min: r.s_k_min,
            density_map: r.density_map.clone(),
            cells: r.config.cells,
        }
    }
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

/// Density and temperature at a distance from the nearest side wall, against their means.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallBin {
    pub distance: f64,
    /// Sphere-samples in the bin.
    pub samples: u64,
    pub density_ratio: f64,
    pub temperature_ratio: f64,
}

/// What `granvdf structure` reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureReport {
    pub frames: u64,
    pub spheres: usize,
    /// Mean horizontal velocity, sqrt(g d), and its size against the thermal speed sqrt(<|v|^2>).
    pub mean_flow: [f64; 2],
    pub mean_flow_over_thermal: f64,
    /// rms of the cells' mean velocity (about the mean flow) against the thermal speed.
    pub cell_flow_rms_over_thermal: f64,
    /// Variance of the cell counts / their mean (1 for independent uniform positions).
    pub density_variance_ratio: f64,
    /// The largest cluster of spheres within cluster_distance, as a fraction of all.
    pub largest_cluster_fraction: f64,
    /// Where <v.v>(r)/<v^2> first falls below 1/e, d (None: not within r_max).
    pub velocity_correlation_length: Option<f64>,
    /// Width of the layer next to the side walls whose density or T is off by more than 20 %, d.
    pub wall_layer_width: f64,
    pub bins: Vec<CorrBin>,
    pub walls: Vec<WallBin>,
    /// S(k) = <|rho_k|^2> / N at the smallest wavenumbers of the region (1 for independent
    /// positions; above 1 where the spheres cluster on the scale 2 pi / k).
    pub structure_factor: Vec<SkBin>,
    /// S at the smallest k (2 pi over the longer side).
    pub s_k_min: f64,
    /// Each cell's mean count over the mean count (cells x cells, x fastest, from the low corner).
    pub density_map: Vec<f64>,
    pub config: StructureConfig,
}

/// S(k) at one wavenumber, averaged over its modes and the frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkBin {
    /// |k|, 1/d.
    pub k: f64,
    pub s: f64,
    pub modes: usize,
}

/// Writes a vector of f64 for a checkpoint (its length first).
fn save_vec(w: &mut Writer, v: &[f64]) {
    w.u64(v.len() as u64);
    v.iter().for_each(|&x| w.f64(x));
}

/// Reads what [`save_vec`] wrote.
fn restore_vec(r: &mut Reader) -> std::result::Result<Vec<f64>, DemError> {
    r.f64_vec()
}

/// [`restore_vec`] of a vector whose length the settings fix (bins of r, k or the cell grid).
fn restore_vec_of(
    r: &mut Reader,
    len: usize,
    what: &str,
) -> std::result::Result<Vec<f64>, DemError> {
    let v = r.f64_vec()?;
    if v.len() != len {
        return Err(DemError::Checkpoint(format!(
            "{} {what} where the settings give {len}: the file is damaged",
            v.len()
        )));
    }
    Ok(v)
}

impl Structure {
    /// Appends the sums to a checkpoint (the settings are the scene's, not saved).
    pub fn save(&self, w: &mut Writer) {
        w.u64(self.frames);
        w.f64(self.pair_norm);
        for v in [&self.pairs, &self.vv, &self.vl, &self.vt] {
            save_vec(w, v);
        }
        w.f64(self.v2);
        w.f64(self.mean_v[0]);
        w.f64(self.mean_v[1]);
        for v in [
            &self.density_ratio,
            &self.flow_rms,
            &self.wall_n,
            &self.wall_v2,
            &self.largest_cluster,
        ] {
            save_vec(w, v);
        }
        w.u64(self.spheres as u64);
        save_vec(w, &self.sk);
        save_vec(w, &self.cell_density);
    }

    /// Restores what [`Structure::save`] wrote.
    pub fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        self.frames = r.u64()?;
        self.pair_norm = r.f64()?;
        let nr = self.pairs.len();
        self.pairs = restore_vec_of(r, nr, "pair distance bins")?;
        self.vv = restore_vec_of(r, self.vv.len(), "correlation bins")?;
        self.vl = restore_vec_of(r, self.vl.len(), "correlation bins")?;
        self.vt = restore_vec_of(r, self.vt.len(), "correlation bins")?;
        self.v2 = r.f64()?;
        self.mean_v = [r.f64()?, r.f64()?];
        self.density_ratio = restore_vec(r)?;
        self.flow_rms = restore_vec(r)?;
        self.wall_n = restore_vec_of(r, self.wall_n.len(), "wall profile bins")?;
        self.wall_v2 = restore_vec_of(r, self.wall_v2.len(), "wall profile bins")?;
        self.largest_cluster = restore_vec(r)?;
        self.spheres = r.u64()? as usize;
        self.sk = restore_vec_of(r, self.sk.len(), "S(k) bins")?;
        self.cell_density = restore_vec_of(r, self.cell_density.len(), "density cells")?;
        Ok(())
    }
}

/// The structure of a run's frames, fed in time order: over the statistics window, and block by
/// block (a drive cycle; 2 time units when the box is still) over the whole run, free cooling
/// included. A dump's frames feed it after the run, a run's samples during it.
#[derive(Clone, Debug)]
pub struct StructureStream {
    cfg: StructureConfig,
    window: Structure,
    blocks: Vec<Structure>,
    /// The window [t0, t1] and the block length (time units).
    t0: f64,
    t1: f64,
    block: f64,
}

impl StructureStream {
    pub fn new(cfg: StructureConfig, t0: f64, t1: f64, block: f64) -> Result<StructureStream> {
        Ok(StructureStream {
            window: Structure::new(cfg.clone())?,
            cfg,
            blocks: Vec::new(),
            t0,
            t1,
            block,
        })
    }

    /// Adds the frame of time `t`.
    pub fn add(&mut self, t: f64, x: &[V3], v: &[V3]) -> Result {
        if t + 1e-9 >= self.t0 && t <= self.t1 {
            self.window.add(x, v);
        }
        let k = crate::analysis::block_index(t, self.block);
        while self.blocks.len() <= k {
            self.blocks.push(Structure::new(self.cfg.clone())?);
        }
        self.blocks[k].add(x, v);
        Ok(())
    }

    /// The window's report (None when no frame fell in it) and the series of the blocks that
    /// hold frames.
    pub fn finish(&self) -> (Option<StructureReport>, Vec<SeriesRow>) {
        let series = self
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, b)| b.frames() > 0)
            .map(|(k, b)| SeriesRow::of(k, k as f64 * self.block, &b.report()))
            .collect();
        let rep = (self.window.frames() > 0).then(|| self.window.report());
        (rep, series)
    }

    fn save(&self, w: &mut Writer) {
        self.window.save(w);
        w.u64(self.blocks.len() as u64);
        self.blocks.iter().for_each(|b| b.save(w));
    }

    fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        self.window.restore(r)?;
        let n = r.count(8 * 16)?;
        self.blocks = (0..n)
            .map(|_| {
                let mut b = Structure::new(self.cfg.clone())
                    .map_err(|e| DemError::Checkpoint(e.to_string()))?;
                b.restore(r).map(|_| b)
            })
            .collect::<std::result::Result<_, _>>()?;
        Ok(())
    }
}

/// The structure streamed during a run (`output.structure_interval`): no dump needed, kept in
/// the checkpoints, so a resumed run gives the same bytes as an uninterrupted one.
pub struct StructureObserver {
    stream: StructureStream,
    interval: u64,
    result: Option<(Option<StructureReport>, Vec<SeriesRow>)>,
}

impl StructureObserver {
    /// Every `interval` steps, with the window and block of the run's measurements.
    pub fn new(
        cfg: StructureConfig,
        m: &crate::analysis::MeasureConfig,
        interval: u64,
    ) -> Result<StructureObserver> {
        Ok(StructureObserver {
            stream: StructureStream::new(cfg, m.t_measure, f64::INFINITY, m.block)?,
            interval: interval.max(1),
            result: None,
        })
    }

    /// The window's report and the block series, once the run has finished.
    pub fn result(&self) -> Option<&(Option<StructureReport>, Vec<SeriesRow>)> {
        self.result.as_ref()
    }
}

impl Observer for StructureObserver {
    fn name(&self) -> &'static str {
        "structure"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, sys: &System) -> std::result::Result<(), DemError> {
        let (mut x, mut v) = (Vec::with_capacity(sys.len()), Vec::with_capacity(sys.len()));
        sys.for_each_sphere(|_, xi, vi, _, _| {
            x.push(xi);
            v.push(vi);
        });
        self.stream
            .add(sys.time(), &x, &v)
            .map_err(|e| DemError::Invalid(format!("structure: {e}")))
    }
    fn save(&mut self, w: &mut Writer) -> std::result::Result<(), DemError> {
        self.stream.save(w);
        Ok(())
    }
    fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        self.stream.restore(r)
    }
    fn finish(&mut self, _sys: &System) -> std::result::Result<(), DemError> {
        self.result = Some(self.stream.finish());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn frame(n: usize, l: f64, seed: u64) -> (Vec<V3>, Vec<V3>) {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
        let x = (0..n)
            .map(|_| V3::new(rng.random::<f64>() * l, rng.random::<f64>() * l, 0.5))
            .collect();
        let v = (0..n)
            .map(|_| V3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.0))
            .collect();
        (x, v)
    }

    #[test]
    fn an_ideal_gas_has_g_one_no_velocity_correlation_and_poisson_density() {
        let l = 40.0;
        let mut s = Structure::new(StructureConfig {
            wall_gap: 0.0,
            ..StructureConfig::for_box(l, l)
        })
        .unwrap();
        for seed in 0..40 {
            let (x, v) = frame(800, l, seed);
            s.add(&x, &v);
        }
        let r = s.report();
        // g = 1 within 4 Poisson errors in every bin with enough pairs (the edge correction is
        // exact: no drift with r up to half the box)
        let mut chi2 = 0.0;
        let mut n = 0;
        for b in r.bins.iter().filter(|b| b.pairs > 400) {
            let z = (b.g - 1.0) / b.g_err;
            assert!(z.abs() < 4.5, "g({}) = {} ± {}", b.r, b.g, b.g_err);
            chi2 += z * z;
            n += 1;
        }
        assert!(chi2 / (n as f64) < 1.3, "chi2/dof {}", chi2 / n as f64);
        // <v.v>/<v^2> has standard error ~ 1/sqrt(pairs): zero within 4 of them
        for b in r.bins.iter().filter(|b| b.pairs > 400) {
            assert!(
                b.vv.abs() < 4.0 / (b.pairs as f64).sqrt(),
                "vv({}) = {}",
                b.r,
                b.vv
            );
        }
        // S(k) of independent uniform points is 1 at every mode: each mode's |rho_k|^2 / N is
        // exponential with mean 1 - 1/N, so a bin of m modes over 40 frames has error 1/sqrt(40 m)
        for b in &r.structure_factor {
            let se = 1.0 / (40.0 * b.modes as f64).sqrt();
            assert!(
                (b.s - (1.0 - 1.0 / 800.0)).abs() < 4.0 * se,
                "S({}) = {} over {} modes",
                b.k,
                b.s,
                b.modes
            );
        }
        assert_eq!(r.structure_factor[0].modes, 2);
        assert!((r.structure_factor[0].k - 2.0 * std::f64::consts::PI / l).abs() < 1e-12);
        // cell counts of independent uniform points: variance / mean = 1 - 1/cells^2 (multinomial)
        let expect = 1.0 - 1.0 / 64.0;
        let se = expect * (2.0 / 63.0f64).sqrt() / (40f64).sqrt();
        assert!(
            (r.density_variance_ratio - expect).abs() < 4.0 * se,
            "{}",
            r.density_variance_ratio
        );
        // the wall profile of uniform points is flat, within the Poisson error of each frame
        // of points (800 x 40 samples spread over the shells by their area)
        for (k, w) in r.walls.iter().enumerate() {
            let (lo, hi) = (k as f64 * 0.5, (k + 1) as f64 * 0.5);
            let shell = (l - 2.0 * lo).powi(2) - (l - 2.0 * hi).max(0.0).powi(2);
            let expected = 800.0 * 40.0 * shell / (l * l);
            assert!(
                (w.density_ratio - 1.0).abs() < 4.0 / expected.sqrt(),
                "{w:?}, {expected} expected"
            );
        }
        assert_eq!(r.wall_layer_width, 0.0);
    }

    #[test]
    fn a_square_lattice_puts_its_peaks_at_the_lattice_distances() {
        let (a, m) = (2.0, 20);
        let l = a * m as f64;
        let x: Vec<V3> = (0..m * m)
            .map(|k| V3::new((k % m) as f64 * a + 1.0, (k / m) as f64 * a + 1.0, 0.5))
            .collect();
        let v = vec![V3::new(1.0, 0.0, 0.0); x.len()];
        let mut s = Structure::new(StructureConfig {
            wall_gap: 0.0,
            ..StructureConfig::for_box(l, l)
        })
        .unwrap();
        s.add(&x, &v);
        let r = s.report();
        let occupied: Vec<f64> = r.bins.iter().filter(|b| b.pairs > 0).map(|b| b.r).collect();
        // the first shells: a, a sqrt 2, 2a, a sqrt 5 (each within its bin)
        for d in [a, a * 2f64.sqrt(), 2.0 * a, a * 5f64.sqrt()] {
            assert!(
                occupied.iter().any(|r| (r - d).abs() <= 0.05 + 1e-9),
                "no peak at {d}"
            );
        }
        assert!(
            occupied.iter().all(|r| *r >= a - 0.05),
            "a pair closer than the spacing"
        );
        // a rigid translation: every pair correlated, the flow is all the velocity, one cluster
        // of nothing (spacing 2 > 1.1)
        assert!(r
            .bins
            .iter()
            .filter(|b| b.pairs > 0)
            .all(|b| (b.vv - 1.0).abs() < 1e-12));
        assert!((r.mean_flow_over_thermal - 1.0).abs() < 1e-12);
        assert!((r.largest_cluster_fraction - 1.0 / 400.0).abs() < 1e-12);
    }

    #[test]
    fn a_shear_flow_shows_its_mean_profile_and_its_cells() {
        // v_x = u (y / L - 1/2): no mean flow, cells' mean velocities spread as the profile
        let l = 40.0;
        let (x, _) = frame(4000, l, 9);
        let u = 2.0;
        let v: Vec<V3> = x
            .iter()
            .map(|p| V3::new(u * (p.y / l - 0.5), 0.0, 0.0))
            .collect();
        let mut s = Structure::new(StructureConfig {
            wall_gap: 0.0,
            ..StructureConfig::for_box(l, l)
        })
        .unwrap();
        s.add(&x, &v);
        let r = s.report();
        assert!(
            r.mean_flow[0].abs() < 0.02 && r.mean_flow[1] == 0.0,
            "{:?}",
            r.mean_flow
        );
        // the cells' means follow the profile: their rms is the profile's rms over 8 rows,
        // u sqrt((1 - 1/64)/12), against a thermal speed of u / sqrt(12)
        let expect = (1.0f64 - 1.0 / 64.0).sqrt();
        assert!(
            (r.cell_flow_rms_over_thermal - expect).abs() < 0.05,
            "{}",
            r.cell_flow_rms_over_thermal
        );
        // near pairs move alike: the velocity correlation starts near 1
        assert!(r.bins[5].vv > 0.9, "{}", r.bins[5].vv);
    }

    #[test]
    fn the_set_covariance_is_the_shared_area_of_shifted_rectangles() {
        // Monte-Carlo of the shared area of the box and its copy shifted by r at a random angle
        let (lx, ly, r) = (30.0, 20.0, 7.0);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        let n = 200_000;
        let mut acc = 0.0;
        for _ in 0..n {
            let t = rng.random::<f64>() * std::f64::consts::TAU;
            acc += (lx - (r * t.cos()).abs()) * (ly - (r * t.sin()).abs());
        }
        assert!((acc / n as f64 - set_covariance(lx, ly, r)).abs() < 0.5);
        assert!(Structure::new(StructureConfig {
            r_max: 30.0,
            ..StructureConfig::for_box(lx, ly)
        })
        .is_err());
    }

    /// A square lattice of spacing l/6 has its Bragg peak S = N at the mode (6, 0) and nothing at
    /// the modes between (S = 0 up to rounding).
    #[test]
    fn a_lattice_has_its_bragg_peak_in_the_structure_factor() {
        let l = 12.0;
        let mut s = Structure::new(StructureConfig {
            wall_gap: 0.0,
            ..StructureConfig::for_box(l, l)
        })
        .unwrap();
        let x: Vec<V3> = (0..36)
            .map(|k| V3::new((k % 6) as f64 * 2.0 + 1.0, (k / 6) as f64 * 2.0 + 1.0, 0.5))
            .collect();
        s.add(&x, &vec![V3::ZERO; 36]);
        let r = s.report();
        let peak = 2.0 * std::f64::consts::PI * 6.0 / l;
        for b in &r.structure_factor {
            if (b.k - peak).abs() < 1e-9 {
                // (6, 0) and (0, 6): both Bragg peaks
                assert!((b.s - 36.0).abs() < 1e-9, "{b:?}");
            } else if b.k < peak {
                assert!(b.s < 1e-9, "{b:?}");
            }
        }
    }
}
