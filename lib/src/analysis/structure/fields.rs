//! The coarse-grained fields of a frame on `cells` x `cells` cells: the density map, the variance
//! of the cell counts against the Poisson value, and the rms of the cells' mean flow.

use super::StructureConfig;
use granvdf_dem::V3;

/// Field sums over frames.
#[derive(Clone, Debug)]
pub struct Fields {
    /// Per frame: variance of the cell counts / mean count, and rms of the cells' mean velocity.
    pub(super) density_ratio: Vec<f64>,
    pub(super) flow_rms: Vec<f64>,
    /// Sum over frames of each cell's count / the mean count.
    pub(super) cell_density: Vec<f64>,
}

/// What the fields give over the frames.
pub struct FieldReport {
    /// Each cell's mean count over the mean count (x fastest, from the low corner).
    pub density_map: Vec<f64>,
    /// Variance of the cell counts / their mean (1 for independent uniform positions).
    pub density_variance_ratio: f64,
    /// rms of the cells' mean velocity (about the mean flow), mean over frames, sqrt(g d).
    pub cell_flow_rms: f64,
}

impl Fields {
    /// Empty sums on the cells of `cfg`.
    pub fn new(cfg: &StructureConfig) -> Fields {
        Fields {
            density_ratio: Vec::new(),
            flow_rms: Vec::new(),
            cell_density: vec![0.0; cfg.cells * cfg.cells],
        }
    }

    /// Adds a frame, positions `x` in the region [0, lx] x [0, ly], its mean flow `flow`.
    pub fn add(&mut self, c: &StructureConfig, x: &[V3], v: &[V3], flow: (f64, f64)) {
        let (lx, ly) = c.sides();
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
        let mean = x.len() as f64 / (m * m) as f64;
        if mean > 0.0 {
            for (a, k) in self.cell_density.iter_mut().zip(&count) {
                *a += k / mean;
            }
        }
        let var = count.iter().map(|k| (k - mean).powi(2)).sum::<f64>() / (m * m) as f64;
        self.density_ratio
            .push(if mean > 0.0 { var / mean } else { f64::NAN });
        let (fx, fy) = flow;
        let cells_with = count.iter().filter(|k| **k > 0.0).count().max(1) as f64;
        let flow2 = count
            .iter()
            .zip(&mom)
            .filter(|(k, _)| **k > 0.0)
            .map(|(k, p)| (p[0] / k - fx).powi(2) + (p[1] / k - fy).powi(2))
            .sum::<f64>()
            / cells_with;
        self.flow_rms.push(flow2.sqrt());
    }

    /// The report over `frames` frames (at least one counted).
    pub fn report(&self, frames: f64) -> FieldReport {
        FieldReport {
            density_map: self.cell_density.iter().map(|d| d / frames).collect(),
            density_variance_ratio: super::mean(&self.density_ratio),
            cell_flow_rms: super::mean(&self.flow_rms),
        }
    }
}
