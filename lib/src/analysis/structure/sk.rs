//! The structure factor S(k) = <|rho_k|^2> / N at the smallest wavenumbers of the region the
//! centres reach, where a uniform density has no Fourier component (so independent positions give
//! S(k) = 1 exactly at every mode).

use granvdf_dem::V3;
use serde::{Deserialize, Serialize};

/// Largest mode number per axis of the structure factor: k = 2 pi (n_x / lx, n_y / ly).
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

/// Sum over frames of |rho_k|^2 / N for each mode.
#[derive(Clone, Debug)]
pub struct StructureFactor {
    pub(super) sk: Vec<f64>,
}

/// S(k) at one wavenumber, averaged over its modes and the frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkBin {
    /// |k|, 1/d.
    pub k: f64,
    pub s: f64,
    pub modes: usize,
}

impl StructureFactor {
    pub fn new() -> StructureFactor {
        StructureFactor {
            sk: vec![0.0; sk_modes().len()],
        }
    }

    /// Adds |rho_k|^2 / N of a frame at every mode, positions in [0, lx] x [0, ly], by powers of
    /// exp(i 2 pi x / lx) and exp(i 2 pi y / ly) (no trigonometric call per mode).
    pub fn add(&mut self, x: &[V3], lx: f64, ly: f64) {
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
        for (q, a) in self.sk.iter_mut().enumerate() {
            *a += (re[q] * re[q] + im[q] * im[q]) / n;
        }
    }

    /// S(k) over `frames` frames, the modes of one |k| together, in increasing k.
    pub fn report(&self, lx: f64, ly: f64, frames: f64) -> Vec<SkBin> {
        let mut sk: Vec<SkBin> = Vec::new();
        let mut modes: Vec<(f64, f64)> = sk_modes()
            .iter()
            .zip(&self.sk)
            .map(|(&(nx, ny), s)| {
                let k = 2.0
                    * std::f64::consts::PI
                    * ((nx as f64 / lx).powi(2) + (ny as f64 / ly).powi(2)).sqrt();
                (k, s / frames)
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
        sk
    }
}

impl Default for StructureFactor {
    fn default() -> Self {
        Self::new()
    }
}
