//! The vibrated quasi-2D bed of the letter: box side from N and the area fraction, four corner
//! spheres, and initial placements (the scatterers under the top board are in [`crate::lid`]).

use crate::error::DemError;
use crate::math::{Real, V3};
use crate::system::{FixedSphere, Sphere};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};

/// Independent random streams of a scene, derived from its seed.
pub fn rng(seed: u64, stream: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(
        seed.wrapping_mul(0x9E3779B97F4A7C15) ^ stream.wrapping_mul(0xD1B54A32D192ED03),
    )
}

/// Diameters uniform in [lo, hi] (all equal when lo == hi).
pub fn diameters(n: usize, lo: Real, hi: Real, seed: u64) -> Vec<Real> {
    let mut r = rng(seed, 1);
    (0..n)
        .map(|_| if hi > lo { r.random_range(lo..hi) } else { lo })
        .collect()
}

/// The area the spheres of these diameters cover on the plate, sum(pi d_i^2 / 4), in d^2.
pub fn disc_area(d: &[Real]) -> Real {
    d.iter().map(|d| std::f64::consts::PI * d * d / 4.0).sum()
}

/// Side L of a square box in which spheres of these diameters cover the area fraction `psi`:
/// psi = sum(pi d_i^2 / 4) / L^2.
pub fn box_side(d: &[Real], psi: Real) -> Real {
    (disc_area(d) / psi).sqrt()
}

/// Uniform hash grid of discs in the plane, for overlap tests during random placement.
pub(crate) struct DiscGrid {
    cell: Real,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<(Real, Real, Real)>>,
}

impl DiscGrid {
    pub(crate) fn new(lx: Real, ly: Real, cell: Real) -> Self {
        let nx = ((lx / cell).ceil() as usize).max(1);
        let ny = ((ly / cell).ceil() as usize).max(1);
        DiscGrid {
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
        }
    }
    fn idx(&self, x: Real, y: Real) -> (usize, usize) {
        (
            ((x / self.cell) as usize).min(self.nx - 1),
            ((y / self.cell) as usize).min(self.ny - 1),
        )
    }
    /// Whether a disc (x, y, r) keeps at least `gap` from every stored disc.
    pub(crate) fn free(&self, x: Real, y: Real, r: Real, gap: Real) -> bool {
        let (ix, iy) = self.idx(x, y);
        let reach = ((2.0 * r + gap) / self.cell).ceil() as usize + 1;
        for cy in iy.saturating_sub(reach)..=(iy + reach).min(self.ny - 1) {
            for cx in ix.saturating_sub(reach)..=(ix + reach).min(self.nx - 1) {
                for &(a, b, q) in &self.cells[cy * self.nx + cx] {
                    let s = r + q + gap;
                    if (a - x).powi(2) + (b - y).powi(2) < s * s {
                        return false;
                    }
                }
            }
        }
        true
    }
    pub(crate) fn insert(&mut self, x: Real, y: Real, r: Real) {
        let (ix, iy) = self.idx(x, y);
        self.cells[iy * self.nx + ix].push((x, y, r));
    }
}

/// Four fixed spheres of diameter `d` on the bottom plate in the corners (box frame).
pub fn corners(lx: Real, ly: Real, d: Real) -> Vec<FixedSphere> {
    let r = 0.5 * d;
    [(r, r), (lx - r, r), (r, ly - r), (lx - r, ly - r)]
        .iter()
        .map(|&(x, y)| FixedSphere {
            x: V3::new(x, y, r),
            d,
        })
        .collect()
}

/// Mobile spheres at rest on the bottom plate at random places, clear of each other, of the walls
/// and of the fixed spheres near the plate; random sequential placement, and a jittered
/// hexagonal lattice when the packing is too dense for it.
pub fn on_plate(
    d: &[Real],
    lx: Real,
    ly: Real,
    fixed: &[FixedSphere],
    seed: u64,
) -> Result<Vec<Sphere>, DemError> {
    let dmax = d.iter().cloned().fold(0.0, Real::max);
    let gap = 1e-3;
    let mut r = rng(seed, 3);
    let mut grid = DiscGrid::new(lx, ly, dmax);
    // fixed spheres low enough to meet a sphere on the plate block their disc
    for f in fixed.iter().filter(|f| f.x.z - 0.5 * f.d < dmax) {
        grid.insert(f.x.x, f.x.y, 0.5 * f.d);
    }
    let mut out = Vec::with_capacity(d.len());
    let budget = 200 * d.len() as u64 + 10_000;
    let mut tries = 0;
    for &di in d {
        let rad = 0.5 * di;
        loop {
            tries += 1;
            if tries > budget {
                return hex_on_plate(d, lx, ly, fixed, seed);
            }
            let x = r.random_range(rad + gap..lx - rad - gap);
            let y = r.random_range(rad + gap..ly - rad - gap);
            if grid.free(x, y, rad, gap) {
                grid.insert(x, y, rad);
                out.push(Sphere {
                    x: V3::new(x, y, rad),
                    v: V3::ZERO,
                    w: V3::ZERO,
                    d: di,
                });
                break;
            }
        }
    }
    Ok(out)
}

/// Dense fallback of [`on_plate`]: a random subset of a hexagonal lattice of pitch d_max + gap.
fn hex_on_plate(
    d: &[Real],
    lx: Real,
    ly: Real,
    fixed: &[FixedSphere],
    seed: u64,
) -> Result<Vec<Sphere>, DemError> {
    let dmax = d.iter().cloned().fold(0.0, Real::max);
    let pitch = dmax * 1.002;
    let row = pitch * 3f64.sqrt() / 2.0;
    let mut sites = Vec::new();
    let mut iy = 0;
    while dmax / 2.0 + iy as Real * row <= ly - dmax / 2.0 {
        let y = dmax / 2.0 + iy as Real * row;
        let mut x = dmax / 2.0 + if iy % 2 == 1 { pitch / 2.0 } else { 0.0 };
        while x <= lx - dmax / 2.0 {
            let clear = fixed.iter().all(|f| {
                f.x.z - 0.5 * f.d >= dmax
                    || (f.x.x - x).hypot(f.x.y - y) >= 0.5 * (f.d + dmax) + 1e-3
            });
            if clear {
                sites.push((x, y));
            }
            x += pitch;
        }
        iy += 1;
    }
    if sites.len() < d.len() {
        return Err(DemError::Invalid(format!(
            "{} spheres do not fit on the plate ({} places); lower particles.area_fraction",
            d.len(),
            sites.len()
        )));
    }
    let mut r = rng(seed, 4);
    for k in 0..d.len() {
        let j = r.random_range(k..sites.len());
        sites.swap(k, j);
    }
    Ok(d.iter()
        .zip(&sites)
        .map(|(&di, &(x, y))| Sphere {
            x: V3::new(x, y, 0.5 * di),
            v: V3::ZERO,
            w: V3::ZERO,
            d: di,
        })
        .collect())
}

/// Spheres on a loose simple-cubic lattice filled layer by layer from the plate up (pitch
/// 1.05 d_max, small random jitter), at rest: a pile that settles under gravity.
pub fn layers(
    d: &[Real],
    lx: Real,
    ly: Real,
    height: Option<Real>,
    seed: u64,
) -> Result<Vec<Sphere>, DemError> {
    let dmax = d.iter().cloned().fold(0.0, Real::max);
    let pitch = 1.05 * dmax;
    let nx = ((lx - dmax) / pitch).floor() as usize + 1;
    let ny = ((ly - dmax) / pitch).floor() as usize + 1;
    if nx == 0 || ny == 0 || lx < dmax || ly < dmax {
        return Err(DemError::Invalid(format!(
            "the box {lx} x {ly} is narrower than the largest sphere {dmax}"
        )));
    }
    let n_layers = d.len().div_ceil(nx * ny);
    let top = dmax + (n_layers - 1) as Real * pitch;
    if let Some(h) = height.filter(|&h| top >= h) {
        return Err(DemError::range(
            "box.height",
            h,
            format!("the {} spheres stack in {n_layers} layers of {nx} x {ny}, up to z = {top:.3}: raise box.height, enlarge the box or use placement = \"random-on-plate\"", d.len()),
        ));
    }
    let mut r = rng(seed, 5);
    let jit = 0.02 * dmax;
    Ok(d.iter()
        .enumerate()
        .map(|(k, &di)| {
            let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
            let x = 0.5 * dmax
                + ix as Real * pitch
                + r.random_range(-jit..jit) * ((nx > 1) as u8 as Real);
            let y = 0.5 * dmax
                + iy as Real * pitch
                + r.random_range(-jit..jit) * ((ny > 1) as u8 as Real);
            let z = 0.5 * dmax + iz as Real * pitch;
            Sphere {
                x: V3::new(
                    x.clamp(0.5 * di, lx - 0.5 * di),
                    y.clamp(0.5 * di, ly - 0.5 * di),
                    z,
                ),
                v: V3::ZERO,
                w: V3::ZERO,
                d: di,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_side_gives_the_letters_volume_fraction() {
        let d = vec![1.0; 1000];
        let l = box_side(&d, 0.065);
        let vol = 1000.0 * std::f64::consts::PI / 6.0 / (l * l * 1.8);
        assert!((vol - 0.024).abs() < 5e-4, "volume fraction {vol}");
    }
}
