//! The profiles of density and temperature against the distance from the nearest side wall, and
//! the width of the layer where they differ from the bulk.

use super::StructureConfig;
use granvdf_dem::V3;
use serde::{Deserialize, Serialize};

/// Wall-profile sums over frames.
#[derive(Clone, Debug)]
pub struct Walls {
    pub(super) wall_n: Vec<f64>,
    pub(super) wall_v2: Vec<f64>,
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

/// What the wall profiles give over the frames.
pub struct WallReport {
    pub walls: Vec<WallBin>,
    /// Width of the layer next to the side walls whose density or T is off by more than 20 %, d.
    pub wall_layer_width: f64,
}

impl Walls {
    /// Empty profiles in the wall bins of `cfg`, out to half the shorter side.
    pub fn new(cfg: &StructureConfig) -> Walls {
        let (ax, ay) = cfg.sides();
        let nw = ((0.5 * ax.min(ay)) / cfg.wall_bin).ceil() as usize;
        Walls {
            wall_n: vec![0.0; nw],
            wall_v2: vec![0.0; nw],
        }
    }

    /// Adds a frame, positions `x` in the region [0, lx] x [0, ly].
    pub fn add(&mut self, c: &StructureConfig, x: &[V3], v: &[V3]) {
        let (lx, ly) = c.sides();
        for (p, w) in x.iter().zip(v) {
            let d = p.x.min(lx - p.x).min(p.y).min(ly - p.y).max(0.0);
            let k = ((d / c.wall_bin) as usize).min(self.wall_n.len() - 1);
            self.wall_n[k] += 1.0;
            self.wall_v2[k] += w.x * w.x + w.y * w.y;
        }
    }

    /// The report, the frames' mean <|v|^2> being `v2`.
    pub fn report(&self, c: &StructureConfig, v2: f64) -> WallReport {
        let (lx, ly) = c.sides();
        let area = lx * ly;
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
        let wall_layer_width = walls
            .iter()
            .take_while(|w| {
                let se = 4.0 / (w.samples.max(1) as f64).sqrt();
                (w.density_ratio - 1.0).abs() > se.max(0.2)
                    || (w.temperature_ratio.is_finite()
                        && (w.temperature_ratio - 1.0).abs() > (2f64.sqrt() * se).max(0.2))
            })
            .count() as f64
            * c.wall_bin;
        WallReport {
            walls,
            wall_layer_width,
        }
    }
}
